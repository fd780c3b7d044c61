//! Direct sunlight at the ground: the sun's irradiance attenuated along its path
//! through the atmosphere (optical air mass × clear-air Rayleigh and Mie extinction).

use super::coefficients::{mie_beta, rayleigh_beta, WAVELENGTHS};
use crate::settings::AtmosphereSettings;
use glam::DVec3;

/// Scale height of the molecules (Rayleigh scattering), metres.
pub const RAYLEIGH_SCALE_HEIGHT: f64 = 8000.0;
/// Scale height of the aerosols (Mie scattering), metres.
pub const MIE_SCALE_HEIGHT: f64 = 1200.0;

/// Relative optical air mass, Kasten & Young (1989): 1 at the zenith, about 38 at the
/// horizon, finite everywhere. Elevations below the horizon use the horizon's value.
pub fn air_mass(elevation_deg: f64) -> f64 {
    let h = elevation_deg.max(0.0);
    1.0 / (h.to_radians().sin() + 0.50572 * (h + 6.07995).powf(-1.6364))
}

/// Vertical optical depth of the clear atmosphere per channel.
pub fn zenith_optical_depth(a: &AtmosphereSettings) -> DVec3 {
    let t = a.turbidity as f64;
    let tau = |c: usize| {
        rayleigh_beta(WAVELENGTHS[c]) * a.rayleigh_scale as f64 * RAYLEIGH_SCALE_HEIGHT
            + mie_beta(c, t) * a.mie_scale as f64 * MIE_SCALE_HEIGHT
    };
    DVec3::new(tau(0), tau(1), tau(2))
}

/// Transmittance of direct sunlight, linear RGB: near white at noon, orange-red at the
/// horizon. (The disk's setting below the horizon is applied by the caller.)
pub fn sun_transmittance(a: &AtmosphereSettings, elevation_deg: f64) -> DVec3 {
    (-zenith_optical_depth(a) * air_mass(elevation_deg)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn air_mass_is_one_overhead_and_finite_at_the_horizon() {
        assert!((air_mass(90.0) - 1.0).abs() < 1e-3);
        assert!((air_mass(0.0) - 38.1).abs() < 0.5);
        assert!(air_mass(-10.0).is_finite());
    }

    #[test]
    fn transmittance_falls_monotonically_toward_the_horizon_and_reddens() {
        let a = AtmosphereSettings::default();
        let mut last = DVec3::splat(2.0);
        for el in (0..=90).rev() {
            let t = sun_transmittance(&a, el as f64);
            assert!(t.cmplt(last).all() || el == 90, "elevation {el}: {t} vs {last}");
            last = t;
        }
        let noon = sun_transmittance(&a, 90.0);
        let low = sun_transmittance(&a, 2.0);
        // Near white at noon: a clear sky's vertical Rayleigh depth at 440 nm is about 0.26.
        assert!(noon.min_element() > 0.7 && noon.x / noon.z < 1.35, "noon {noon}");
        assert!(low.x / low.z > 5.0 * noon.x / noon.z, "sunset {low} vs noon {noon}");
    }
}
