//! A physically based atmosphere in f64 (Hillaire 2020, after Bruneton & Neyret 2008): a
//! spherical shell of air with Rayleigh molecules, Mie aerosols and an ozone layer, over
//! a Lambertian ground. `sky.model = physical` renders the sky, the sunlight, the aerial
//! perspective and the shafts' air from it.
//!
//! Everything here is the CPU reference of `shaders/atmosphere.wgsl`:
//! - this module: the medium and the geometry of the shell;
//! - [`luts`]: Hillaire's tables (transmittance, multiple scattering with his
//!   f_ms = 1/(1 − L_f) series, the sky view) and the sky's radiance from them;
//! - [`orders`]: multiple scattering by iterated orders (Bruneton's method), which
//!   measures Hillaire's approximation instead of assuming it.
//!
//! Units: kilometres and km⁻¹, as in both papers, so optical depths are products of the
//! two. Radiance comes out per unit of the sun's illuminance above the atmosphere; the
//! frame multiplies by `atmosphere.sun_intensity` (klx), which makes it kcd/m².

pub mod luts;
pub mod orders;
mod parallel;
pub mod sky;

pub use parallel::par_map;
pub use sky::PhysicalSky;

use crate::settings::{AtmosphereSettings, SkySettings};
use glam::DVec3;

/// Preetham's turbidity at which the Mie density is Hillaire's Earth value: the default
/// `atmosphere.turbidity`.
pub const EARTH_TURBIDITY: f64 = 2.5;

/// The atmosphere's constituents and extent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Atmosphere {
    /// Radius of the ground, km.
    pub bottom_km: f64,
    /// Radius of the top of the atmosphere, km.
    pub top_km: f64,
    /// Rayleigh scattering at the ground, km⁻¹ per channel (680, 550, 440 nm).
    pub rayleigh_scattering: DVec3,
    /// Scale height of the molecules, km.
    pub rayleigh_height_km: f64,
    /// Mie scattering at the ground, km⁻¹.
    pub mie_scattering: DVec3,
    /// Mie extinction at the ground, km⁻¹ (scattering plus the aerosols' absorption).
    pub mie_extinction: DVec3,
    /// Scale height of the aerosols, km.
    pub mie_height_km: f64,
    /// Henyey–Greenstein asymmetry of the aerosols.
    pub mie_g: f64,
    /// Ozone absorption at the layer's peak, km⁻¹.
    pub ozone_absorption: DVec3,
    /// The ozone tent: density 0 at `[0]`, 1 at `[1]` and 0 again at `[2]`, km above the ground.
    pub ozone_tent_km: [f64; 3],
    /// Lambertian albedo of the ground.
    pub ground_albedo: DVec3,
}

/// The medium at one altitude, km⁻¹.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Medium {
    /// Rayleigh scattering.
    pub rayleigh: DVec3,
    /// Mie scattering.
    pub mie: DVec3,
    /// Total extinction: both scatterings, the aerosols' and the ozone's absorption.
    pub extinction: DVec3,
}

impl Medium {
    /// Total scattering.
    pub fn scattering(&self) -> DVec3 {
        self.rayleigh + self.mie
    }
}

impl Atmosphere {
    /// Hillaire's Earth (sebh/UnrealEngineSkyAtmosphere's defaults), with no ground albedo.
    pub const EARTH: Atmosphere = Atmosphere {
        bottom_km: 6360.0,
        top_km: 6460.0,
        rayleigh_scattering: DVec3::new(5.802e-3, 13.558e-3, 33.100e-3),
        rayleigh_height_km: 8.0,
        mie_scattering: DVec3::splat(3.996e-3),
        mie_extinction: DVec3::splat(4.440e-3),
        mie_height_km: 1.2,
        mie_g: 0.8,
        ozone_absorption: DVec3::new(0.650e-3, 1.881e-3, 0.085e-3),
        ozone_tent_km: [10.0, 25.0, 40.0],
        ground_albedo: DVec3::ZERO,
    };

    /// The Earth the settings ask for: turbidity scales the aerosols' density as
    /// Preetham's concentration c(T) = 0.6544T − 0.6510 does (c(2.5) is Hillaire's
    /// value), `rayleigh_scale` and `mie_scale` multiply as for the shafts' air, and g
    /// is `atmosphere.mie_g`, so that the sky and the shafts scatter alike.
    pub fn from_settings(sky: &SkySettings, a: &AtmosphereSettings) -> Self {
        let e = Self::EARTH;
        let conc = |t: f64| 0.6544 * t - 0.6510;
        let mie = conc(a.turbidity as f64) / conc(EARTH_TURBIDITY) * a.mie_scale as f64;
        Atmosphere {
            rayleigh_scattering: e.rayleigh_scattering * a.rayleigh_scale as f64,
            mie_scattering: e.mie_scattering * mie,
            mie_extinction: e.mie_extinction * mie,
            mie_g: a.mie_g as f64,
            ground_albedo: DVec3::splat(sky.ground_albedo as f64),
            ..e
        }
    }

    /// Relative density of the ozone: the tent of `ozone_tent_km`.
    pub fn ozone_density(&self, h_km: f64) -> f64 {
        let [lo, peak, hi] = self.ozone_tent_km;
        if h_km < peak {
            ((h_km - lo) / (peak - lo)).clamp(0.0, 1.0)
        } else {
            ((hi - h_km) / (hi - peak)).clamp(0.0, 1.0)
        }
    }

    /// The medium `h_km` above the ground (clamped to the ground below it).
    pub fn medium(&self, h_km: f64) -> Medium {
        let h = h_km.max(0.0);
        let rd = (-h / self.rayleigh_height_km).exp();
        let md = (-h / self.mie_height_km).exp();
        let rayleigh = self.rayleigh_scattering * rd;
        let mie = self.mie_scattering * md;
        let extinction = rayleigh + self.mie_extinction * md + self.ozone_absorption * self.ozone_density(h);
        Medium { rayleigh, mie, extinction }
    }

    /// The medium at radius `r`.
    pub fn medium_at(&self, r: f64) -> Medium {
        self.medium(r - self.bottom_km)
    }

    /// Distance from radius `r` along a ray of zenith cosine `mu` to the top boundary
    /// (from inside it).
    pub fn distance_to_top(&self, r: f64, mu: f64) -> f64 {
        let disc = r * r * (mu * mu - 1.0) + self.top_km * self.top_km;
        (-r * mu + disc.max(0.0).sqrt()).max(0.0)
    }

    /// Distance from radius `r` along a ray of zenith cosine `mu` to the ground, if the
    /// ray meets it.
    pub fn distance_to_ground(&self, r: f64, mu: f64) -> Option<f64> {
        let disc = r * r * (mu * mu - 1.0) + self.bottom_km * self.bottom_km;
        (mu < 0.0 && disc >= 0.0).then(|| (-r * mu - disc.sqrt()).max(0.0))
    }

    /// Where a ray from radius `r` with zenith cosine `mu` leaves the air: its length
    /// and whether it ends on the ground.
    pub fn ray_length(&self, r: f64, mu: f64) -> (f64, bool) {
        match self.distance_to_ground(r, mu) {
            Some(d) => (d, true),
            None => (self.distance_to_top(r, mu), false),
        }
    }

    /// Optical depth along a ray from radius `r`, zenith cosine `mu`, over `[0, d]` km:
    /// the midpoint rule in u with t = d·u², which puts the samples where the air is
    /// densest on a ray leaving the ground.
    pub fn optical_depth(&self, r: f64, mu: f64, d: f64, steps: usize) -> DVec3 {
        let du = 1.0 / steps as f64;
        (0..steps)
            .map(|i| {
                let u = (i as f64 + 0.5) * du;
                let t = d * u * u;
                self.medium_at(radius_along(r, mu, t)).extinction * (2.0 * d * u * du)
            })
            .sum()
    }

    /// Transmittance from radius `r` to the top along zenith cosine `mu`, 0 where the
    /// ray meets the ground (the planet's shadow on a point sun).
    pub fn transmittance_to_top(&self, r: f64, mu: f64, steps: usize) -> DVec3 {
        if self.distance_to_ground(r, mu).is_some() {
            return DVec3::ZERO;
        }
        (-self.optical_depth(r, mu, self.distance_to_top(r, mu), steps)).exp()
    }
}

/// The radius at distance `t` along a ray from radius `r` with zenith cosine `mu`.
pub fn radius_along(r: f64, mu: f64, t: f64) -> f64 {
    (t * t + 2.0 * r * mu * t + r * r).max(0.0).sqrt()
}

/// A direction's zenith cosine, the sun's zenith cosine and the cosine of the angle
/// between them, seen from `p` (relative to the planet's centre): the three numbers a
/// spherically symmetric atmosphere's radiance depends on, with the radius.
pub fn local_angles(p: DVec3, dir: DVec3, sun: DVec3) -> (f64, f64, f64) {
    let up = p.normalize();
    (up.dot(dir), up.dot(sun), dir.dot(sun))
}

/// The Rec. 709 luminance weights of the three channels.
pub fn luminance(rgb: DVec3) -> f64 {
    rgb.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}

#[cfg(test)]
mod tests {
    use super::*;

    const EARTH: Atmosphere = Atmosphere::EARTH;

    #[test]
    fn vertical_optical_depth_is_the_closed_form_of_each_layer() {
        let h = EARTH.top_km - EARTH.bottom_km;
        let od = EARTH.optical_depth(EARTH.bottom_km, 1.0, h, 4096);
        let layer = |beta: DVec3, hs: f64| beta * hs * (1.0 - (-h / hs).exp());
        // The ozone tent's column is 15 km of full density.
        let exact =
            layer(EARTH.rayleigh_scattering, 8.0) + layer(EARTH.mie_extinction, 1.2) + EARTH.ozone_absorption * 15.0;
        assert!(((od - exact) / exact).abs().max_element() < 1e-5, "{od} vs {exact}");
    }

    #[test]
    fn ray_lengths_meet_the_shell_where_geometry_says() {
        let r = EARTH.bottom_km + 1.0;
        assert!((EARTH.distance_to_top(r, 1.0) - 99.0).abs() < 1e-9);
        assert!((EARTH.distance_to_ground(r, -1.0).unwrap() - 1.0).abs() < 1e-9);
        // Just above the horizon the ray misses the ground; the horizon's cosine is
        // −sqrt(1 − (R/r)²).
        let horizon = -(1.0 - (EARTH.bottom_km / r).powi(2)).sqrt();
        assert!(EARTH.distance_to_ground(r, horizon + 1e-6).is_none());
        assert!(EARTH.distance_to_ground(r, horizon - 1e-6).is_some());
        let t = EARTH.distance_to_top(r, 0.3);
        assert!((radius_along(r, 0.3, t) - EARTH.top_km).abs() < 1e-9);
    }

    #[test]
    fn turbidity_maps_onto_the_aerosols_and_the_default_is_earth() {
        let (sky, a) = (SkySettings::default(), AtmosphereSettings::default());
        let atm = Atmosphere::from_settings(&sky, &a);
        assert!((atm.mie_scattering - EARTH.mie_scattering).abs().max_element() < 1e-12);
        let hazy = Atmosphere::from_settings(&sky, &AtmosphereSettings { turbidity: 6.0, ..a });
        assert!(hazy.mie_scattering.x > 3.0 * atm.mie_scattering.x);
        assert_eq!(hazy.rayleigh_scattering, atm.rayleigh_scattering);
    }
}
