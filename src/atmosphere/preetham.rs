//! The Preetham, Shirley & Smits (1999) analytic daylight sky, in f64: the CPU reference
//! that `shaders/sky_model.wgsl` is tested against.
//!
//! Units: Komorebi's HDR radiance unit is 1 kcd/m² of luminance, Preetham's unit for
//! the zenith luminance. Sunlight irradiance is then in klx: a white Lambertian surface
//! under E klx has a luminance of E/π kcd/m², i.e. E/π HDR units.

use glam::DVec3;
use std::f64::consts::PI;

/// Perez distribution coefficients A..E for one channel.
pub type Perez = [f64; 5];

/// Perez coefficients for luminance Y and chromaticities x, y, linear in turbidity.
pub fn perez_coefficients(t: f64) -> [Perez; 3] {
    [
        [0.1787 * t - 1.4630, -0.3554 * t + 0.4275, -0.0227 * t + 5.3251, 0.1206 * t - 2.5771, -0.0670 * t + 0.3703],
        [-0.0193 * t - 0.2592, -0.0665 * t + 0.0008, -0.0004 * t + 0.2125, -0.0641 * t - 0.8989, -0.0033 * t + 0.0452],
        [-0.0167 * t - 0.2608, -0.0950 * t + 0.0092, -0.0079 * t + 0.2102, -0.0441 * t - 1.6537, -0.0109 * t + 0.0529],
    ]
}

/// F(θ, γ) = (1 + A·e^{B/cosθ})·(1 + C·e^{Dγ} + E·cos²γ), with θ the view zenith angle
/// and γ the angle to the sun.
pub fn perez(c: &Perez, cos_theta: f64, gamma: f64) -> f64 {
    let [a, b, cc, d, e] = *c;
    (1.0 + a * (b / cos_theta).exp()) * (1.0 + cc * (d * gamma).exp() + e * gamma.cos().powi(2))
}

/// Zenith luminance in kcd/m²: Y_z = (4.0453T − 4.9710)·tan χ − 0.2155T + 2.4192,
/// χ = (4/9 − T/120)(π − 2θ_s).
pub fn zenith_luminance(t: f64, theta_s: f64) -> f64 {
    let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_s);
    (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192
}

const MX: [[f64; 4]; 3] =
    [[0.00166, -0.00375, 0.00209, 0.0], [-0.02903, 0.06377, -0.03202, 0.00394], [0.11693, -0.21196, 0.06052, 0.25886]];
const MY: [[f64; 4]; 3] =
    [[0.00275, -0.00610, 0.00317, 0.0], [-0.04214, 0.08970, -0.04153, 0.00516], [0.15346, -0.26756, 0.06670, 0.26688]];

/// Zenith chromaticity (x, y) = [T² T 1]·M·[θ_s³ θ_s² θ_s 1]ᵀ.
pub fn zenith_chromaticity(t: f64, theta_s: f64) -> (f64, f64) {
    let tv = [t * t, t, 1.0];
    let sv = [theta_s.powi(3), theta_s.powi(2), theta_s, 1.0];
    let eval = |m: &[[f64; 4]; 3]| (0..3).map(|i| tv[i] * (0..4).map(|j| m[i][j] * sv[j]).sum::<f64>()).sum();
    (eval(&MX), eval(&MY))
}

/// CIE Yxy → XYZ.
pub fn yxy_to_xyz(y_lum: f64, x: f64, y: f64) -> DVec3 {
    if y <= 0.0 {
        return DVec3::ZERO;
    }
    DVec3::new(x / y * y_lum, y_lum, (1.0 - x - y) / y * y_lum)
}

/// CIE XYZ → linear sRGB (D65 white).
pub fn xyz_to_linear_srgb(c: DVec3) -> DVec3 {
    DVec3::new(
        3.2404542 * c.x - 1.5371385 * c.y - 0.4985314 * c.z,
        -0.9692660 * c.x + 1.8760108 * c.y + 0.0415560 * c.z,
        0.0556434 * c.x - 0.2040259 * c.y + 1.0572252 * c.z,
    )
}

/// The sky for one sun position and turbidity, ready to evaluate in any direction.
#[derive(Clone, Copy, Debug)]
pub struct PreethamSky {
    /// Preetham turbidity T: 2 is clear, 10 hazy.
    pub turbidity: f64,
    /// Sun zenith angle, clamped to the horizon (the model is undefined below it).
    pub theta_s: f64,
    /// Perez coefficients for Y, x and y at this turbidity (see [`perez_coefficients`]).
    pub coefficients: [Perez; 3],
    /// Zenith Y (kcd/m²), x, y.
    pub zenith: [f64; 3],
    /// Radiance scale for twilight: 1 with the sun up, fading to 0 six degrees below.
    pub twilight: f64,
}

/// Smallest cos of the view zenith angle used (0.6° above the horizon): e^{B/cosθ}
/// diverges at the horizon, and views below it reuse the horizon's value.
pub const MIN_COS_THETA: f64 = 0.01;

impl PreethamSky {
    /// The sky at turbidity `turbidity` with the sun `sun_elevation_deg` degrees above the
    /// horizon (negative below it).
    pub fn new(turbidity: f64, sun_elevation_deg: f64) -> Self {
        let theta_s = (90.0 - sun_elevation_deg).clamp(0.0, 90.0).to_radians();
        let (x, y) = zenith_chromaticity(turbidity, theta_s);
        let t = ((sun_elevation_deg + 6.0) / 6.0).clamp(0.0, 1.0);
        PreethamSky {
            turbidity,
            theta_s,
            coefficients: perez_coefficients(turbidity),
            zenith: [zenith_luminance(turbidity, theta_s), x, y],
            twilight: t * t * (3.0 - 2.0 * t),
        }
    }

    /// Yxy of the sky in direction `dir` (unit, y up), for a sun in direction `to_sun`.
    pub fn yxy(&self, dir: DVec3, to_sun: DVec3) -> [f64; 3] {
        let cos_theta = dir.y.max(MIN_COS_THETA);
        let gamma = dir.dot(to_sun).clamp(-1.0, 1.0).acos();
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let c = &self.coefficients[k];
            *o = self.zenith[k] * perez(c, cos_theta, gamma) / perez(c, 1.0, self.theta_s);
        }
        out[0] *= self.twilight;
        out
    }

    /// The terms the shader needs: per channel, zenith value / F(0, θ_s).
    pub fn normalisation(&self) -> [f64; 3] {
        let mut n = [0.0; 3];
        for (k, o) in n.iter_mut().enumerate() {
            *o = self.zenith[k] / perez(&self.coefficients[k], 1.0, self.theta_s);
        }
        n
    }

    /// Linear sRGB radiance in HDR units (kcd/m²).
    pub fn radiance(&self, dir: DVec3, to_sun: DVec3) -> DVec3 {
        let [y, cx, cy] = self.yxy(dir, to_sun);
        xyz_to_linear_srgb(yxy_to_xyz(y, cx, cy)).max(DVec3::ZERO)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perez_normalises_to_the_zenith_value_at_the_zenith() {
        for (t, el) in [(2.0, 60.0), (2.5, 20.0), (4.0, 5.0), (6.0, 45.0)] {
            let sky = PreethamSky::new(t, el);
            let sun = DVec3::new(0.0, el.to_radians().sin(), -el.to_radians().cos());
            let z = sky.yxy(DVec3::Y, sun);
            let expect = [sky.zenith[0] * sky.twilight, sky.zenith[1], sky.zenith[2]];
            for (got, want) in z.iter().zip(expect) {
                assert!((got - want).abs() < 1e-9 * want.abs().max(1.0), "{got} vs {want}");
            }
        }
    }

    #[test]
    fn a_clear_high_sun_gives_a_bluish_zenith() {
        // x, y below D65 white's 0.3127, 0.3290. The tables themselves are checked against
        // the paper's, kept apart from this file, in tests/sky.rs.
        let (x, y) = zenith_chromaticity(2.0, 30f64.to_radians());
        assert!(x < 0.3127 && y < 0.3290, "({x}, {y})");
    }

    #[test]
    fn d65_white_maps_to_equal_rgb() {
        let rgb = xyz_to_linear_srgb(yxy_to_xyz(1.0, 0.3127, 0.3290));
        assert!((rgb - DVec3::ONE).abs().max_element() < 2e-3, "{rgb}");
    }
}
