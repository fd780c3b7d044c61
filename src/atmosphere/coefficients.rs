//! Rayleigh and Mie scattering coefficients (paper eqs (6) and (8), after Preetham 1999).

use crate::settings::AtmosphereSettings;
use glam::DVec3;
use std::f64::consts::PI;

/// Wavelengths of the R, G, B channels, metres.
pub const WAVELENGTHS: [f64; 3] = [680e-9, 550e-9, 440e-9];
/// Refractive index of air, molecular number density (m⁻³), depolarisation factor.
const N_AIR: f64 = 1.0003;
const N_MOLECULES: f64 = 2.545e25;
const P_N: f64 = 0.035;
/// Preetham's Table 2: K at 680, 550, 440 nm.
const MIE_K: [f64; 3] = [0.68455, 0.678781, 0.6692];
/// Junge exponent.
const JUNGE_V: f64 = 4.0;

/// Clear-air Mie scattering at 550 nm for turbidity 2, m⁻¹.
///
/// Eq (6) taken literally with Preetham's concentration gives about 7.9e-3 m⁻¹ here,
/// ~400× real clear air (a visibility of ~500 m). We keep eq (6)'s wavelength and
/// turbidity dependence and scale it so that T = 2 gives this value, within the usual
/// 4e-6..2e-5 m⁻¹ of sea-level aerosol. Forest haze is the separate `atmosphere.haze`.
pub const MIE_CLEAR_AIR_550_T2: f64 = 2.0e-5;

/// Eq (8): β_R(λ) = 8π³(n²−1)²/(3Nλ⁴) · (6+3p_n)/(6−7p_n).
pub fn rayleigh_beta(lambda: f64) -> f64 {
    let n2 = N_AIR * N_AIR - 1.0;
    8.0 * PI.powi(3) * n2 * n2 / (3.0 * N_MOLECULES * lambda.powi(4)) * (6.0 + 3.0 * P_N) / (6.0 - 7.0 * P_N)
}

/// Preetham's aerosol concentration c(T) = (0.6544T − 0.6510)·10⁻¹⁶.
pub fn mie_concentration(turbidity: f64) -> f64 {
    (0.6544 * turbidity - 0.6510) * 1e-16
}

/// Eq (6) literally: β_M(λ) = 0.434·c·π·(2π/λ)^(v−2)·K.
pub fn mie_beta_eq6(lambda: f64, k: f64, turbidity: f64) -> f64 {
    0.434 * mie_concentration(turbidity) * PI * (2.0 * PI / lambda).powf(JUNGE_V - 2.0) * k
}

/// Eq (6) rescaled to clear air (see [`MIE_CLEAR_AIR_550_T2`]).
pub fn mie_beta(channel: usize, turbidity: f64) -> f64 {
    let norm = MIE_CLEAR_AIR_550_T2 / mie_beta_eq6(WAVELENGTHS[1], MIE_K[1], 2.0);
    mie_beta_eq6(WAVELENGTHS[channel], MIE_K[channel], turbidity) * norm
}

/// The medium's coefficients for a frame, m⁻¹ per RGB channel. Scattering only: no
/// absorption, so extinction equals scattering.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Coefficients {
    /// Clear-air Rayleigh (molecular) scattering, eq (8), times `rayleigh_scale`.
    pub beta_rayleigh: DVec3,
    /// Clear-air Mie (eq (6), scaled) plus the grey forest haze when it is homogeneous.
    pub beta_mie: DVec3,
    /// Henyey–Greenstein asymmetry g of the Mie phase function, -0.99 to 0.99.
    pub mie_g: f64,
}

impl Coefficients {
    /// The coefficients the settings ask for: Rayleigh and Mie scaled by `rayleigh_scale` and
    /// `mie_scale`, with the forest haze added to Mie when it is homogeneous
    /// (`haze_height_m = 0`).
    pub fn from_settings(a: &AtmosphereSettings) -> Self {
        let t = a.turbidity as f64;
        let r = |c| rayleigh_beta(WAVELENGTHS[c]) * a.rayleigh_scale as f64;
        let m = |c| mie_beta(c, t) * a.mie_scale as f64;
        let clear = Coefficients {
            beta_rayleigh: DVec3::new(r(0), r(1), r(2)),
            beta_mie: DVec3::new(m(0), m(1), m(2)),
            mie_g: a.mie_g as f64,
        };
        clear.with_haze(a)
    }

    /// These clear-air coefficients with the forest's haze added to Mie when it is
    /// homogeneous (a haze with a height profile or noise is its own term,
    /// [`super::HeightFog`]).
    pub fn with_haze(self, a: &AtmosphereSettings) -> Self {
        let haze = if super::HeightFog::from_settings(a).is_some() { 0.0 } else { a.haze as f64 };
        Coefficients { beta_mie: self.beta_mie + DVec3::splat(haze), ..self }
    }

    /// The clear atmosphere without the forest's haze: what aerial perspective over
    /// kilometres sees.
    pub fn clear_air(a: &AtmosphereSettings) -> Self {
        Self::from_settings(&AtmosphereSettings { haze: 0.0, ..a.clone() })
    }

    /// Extinction β_R + β_M, m⁻¹ per channel (equal to scattering: there is no absorption).
    pub fn extinction(&self) -> DVec3 {
        self.beta_rayleigh + self.beta_mie
    }

    /// Angular scattering coefficient β_R·P_R(θ) + β_M·P_HG(θ), m⁻¹ sr⁻¹.
    pub fn angular_scattering(&self, cos_theta: f64) -> DVec3 {
        self.beta_rayleigh * super::phase::rayleigh(cos_theta)
            + self.beta_mie * super::phase::henyey_greenstein(cos_theta, self.mie_g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayleigh_matches_the_reference_values() {
        let expect = [5.80e-6, 13.56e-6, 33.1e-6];
        for (c, e) in expect.iter().enumerate() {
            let b = rayleigh_beta(WAVELENGTHS[c]);
            assert!((b - e).abs() / e < 0.01, "{}: {b:e} vs {e:e}", WAVELENGTHS[c]);
        }
    }

    #[test]
    fn literal_eq6_is_the_known_400x_value_and_ours_is_clear_air() {
        let lit = mie_beta_eq6(550e-9, 0.678781, 2.0);
        assert!((lit - 7.9e-3).abs() / 7.9e-3 < 0.02, "{lit:e}");
        let ours = mie_beta(1, 2.0);
        assert!((ours - 2.0e-5).abs() < 1e-12);
        // The wavelength dependence of eq (6) is kept: ratios as in the literal values.
        let ratio = mie_beta(2, 2.0) / mie_beta(0, 2.0);
        let lit_ratio = mie_beta_eq6(440e-9, 0.6692, 2.0) / mie_beta_eq6(680e-9, 0.68455, 2.0);
        assert!((ratio - lit_ratio).abs() < 1e-12);
        assert!(mie_beta(1, 4.0) > mie_beta(1, 2.0));
    }
}
