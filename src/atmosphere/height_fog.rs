//! Haze that thins with height, the f64 reference of the shaders' `haze_*` functions
//! (shaders/common.wgsl).
//!
//! Density β(h) = β₀ below the base height h_b and β₀·exp(−(h − h_b)/H) above it, grey
//! Mie scattering with no absorption, so extinction equals scattering. With the sun at
//! elevation ε the optical depth from height h up to the sun has a closed form,
//!
//!   τ_sun(h) = β₀·(H·exp(−max(h − h_b, 0)/H) + max(h_b − h, 0)) / sin ε,
//!
//! (above the base the τ(h) = β₀·H·exp(−h/H)/sin ε, h measured from the base),
//! and so has the optical depth along any straight segment. The in-scattering along a
//! view ray is then a single integral, marched here in f64 as the GPU's reference.

use super::coefficients::Coefficients;
use super::phase;
use super::volumes::{self, LocalVolume};
use crate::settings::AtmosphereSettings;
use glam::DVec3;

/// The height profile of the haze.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HeightFog {
    /// Density at and below the base, m⁻¹ (`atmosphere.haze`).
    pub beta0: f64,
    /// Scale height H, metres (`atmosphere.haze_height_m`).
    pub scale_height: f64,
    /// Base height h_b, metres (`atmosphere.haze_base_m`).
    pub base: f64,
}

/// (1 − e^{−x})/x, exact near 0 where the quotient would cancel.
pub fn one_minus_exp_over(x: f64) -> f64 {
    if x.abs() < 1e-5 {
        1.0 - x * 0.5 + x * x / 6.0
    } else {
        -(-x).exp_m1() / x
    }
}

impl HeightFog {
    /// The haze as its own term: with a height profile, or with noise (then a profile of
    /// infinite scale height, homogeneous). `None` for today's plain homogeneous haze,
    /// which [`Coefficients`] carries in its Mie term.
    pub fn from_settings(a: &AtmosphereSettings) -> Option<Self> {
        let scale_height = if a.haze_height_m > 0.0 { a.haze_height_m as f64 } else { f64::INFINITY };
        let fog = HeightFog { beta0: a.haze as f64, scale_height, base: a.haze_base_m as f64 };
        (a.haze_height_m > 0.0 || a.noise > 0.0).then_some(fog)
    }

    /// β(h), m⁻¹.
    pub fn density(&self, h: f64) -> f64 {
        self.beta0 * (-(h - self.base).max(0.0) / self.scale_height).exp()
    }

    /// τ_sun(h): optical depth from height `h` to the sun, whose direction has vertical
    /// component `sin_elevation`. Infinite for a sun on or below the horizon (the layer
    /// is infinitely wide), unless the haze is empty.
    pub fn optical_depth_to_sun(&self, h: f64, sin_elevation: f64) -> f64 {
        // A homogeneous haze keeps the model it always had: no attenuation toward the
        // sun (an infinite homogeneous layer would put out the sun).
        if self.beta0 <= 0.0 || self.scale_height.is_infinite() {
            return 0.0;
        }
        if sin_elevation <= 0.0 {
            return f64::INFINITY;
        }
        let above = self.scale_height * (-(h - self.base).max(0.0) / self.scale_height).exp();
        self.beta0 * (above + (self.base - h).max(0.0)) / sin_elevation
    }

    /// Optical depth along the segment from `p` in unit direction `d` over `s` metres.
    pub fn optical_depth_along(&self, p: DVec3, d: DVec3, s: f64) -> f64 {
        let crossing = if d.y != 0.0 { (self.base - p.y) / d.y } else { f64::NAN };
        if crossing > 0.0 && crossing < s {
            let q = p + d * crossing;
            return self.one_side(p, d, crossing) + self.one_side(q, d, s - crossing);
        }
        self.one_side(p, d, s)
    }

    /// A segment wholly on one side of the base (its midpoint says which). Above it,
    /// ∫β = β(h_low)·s·(1 − e^{−x})/x with x = |d_y|·s/H ≥ 0, taken from the segment's
    /// lower end so that nothing overflows however steep or long the segment is.
    fn one_side(&self, p: DVec3, d: DVec3, s: f64) -> f64 {
        if p.y + d.y * s * 0.5 <= self.base {
            return self.beta0 * s;
        }
        let low = p.y.min(p.y + d.y * s);
        self.density(low) * s * one_minus_exp_over(d.y.abs() * s / self.scale_height)
    }
}

/// Single scattering along a view ray through clear air (`clear`, without the haze),
/// the height fog and the fog volumes: the midpoint rule with `steps` points,
///
///   L = Σ (β_clear(θ) + (β(h) + β_v(p))·P_HG(θ)) · E_sun · T_view(t) · T_sun(p) · V(t) · Δt,
///
/// with T_view the transmittance back to the eye (clear air and haze in closed form, the
/// volumes' density summed by the same rule), T_sun = `sun_transmittance(h)` times the
/// volumes' closed form toward the sun ([`LocalVolume::optical_depth_toward`]) and
/// V = `visibility(t)`. Pass `|h| (-fog.optical_depth_to_sun(h, sin ε)).exp()` for the
/// full model.
#[allow(clippy::too_many_arguments)]
pub fn inscatter_march(
    clear: &Coefficients,
    fog: &HeightFog,
    volumes: &[LocalVolume],
    origin: DVec3,
    dir: DVec3,
    to_sun: DVec3,
    e_sun: DVec3,
    s: f64,
    steps: u32,
    sun_transmittance: impl Fn(f64) -> f64,
    visibility: impl Fn(f64) -> f64,
) -> DVec3 {
    let cos_theta = dir.dot(to_sun);
    let beta_clear = clear.angular_scattering(cos_theta);
    let hg = phase::henyey_greenstein(cos_theta, clear.mie_g);
    let ext = clear.extinction();
    let dt = s / steps as f64;
    let mut local_depth = 0.0;
    (0..steps)
        .map(|i| {
            let t = (i as f64 + 0.5) * dt;
            let p = origin + dir * t;
            let local = volumes::density_at(volumes, p);
            let depth = fog.optical_depth_along(origin, dir, t) + local_depth + local * dt * 0.5;
            local_depth += local * dt;
            let view = (-ext * t - DVec3::splat(depth)).exp();
            let sun = sun_transmittance(p.y) * (-volumes::optical_depth_toward(volumes, p, to_sun)).exp();
            let beta = beta_clear + DVec3::splat((fog.density(p.y) + local) * hg);
            beta * e_sun * view * sun * visibility(t) * dt
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::scattering::inscatter_closed_form;

    const FOG: HeightFog = HeightFog { beta0: 0.02, scale_height: 3.0, base: 0.5 };

    /// ∫ β along a ray by the midpoint rule with `n` steps over `length` metres.
    fn numeric(fog: &HeightFog, p: DVec3, d: DVec3, length: f64, n: u32) -> f64 {
        let dt = length / n as f64;
        (0..n).map(|i| fog.density((p + d * ((i as f64 + 0.5) * dt)).y) * dt).sum()
    }

    #[test]
    fn the_closed_form_optical_depth_to_the_sun_matches_integration() {
        for elevation_deg in [5.0f64, 30.0, 90.0] {
            let to_sun = DVec3::new(elevation_deg.to_radians().cos(), elevation_deg.to_radians().sin(), 0.0);
            for h in [0.0, 0.5, 2.0, 10.0] {
                let exact = FOG.optical_depth_to_sun(h, to_sun.y);
                // Far enough that the rest of the layer holds under 1e-9 of the total.
                let length = ((FOG.base - h).max(0.0) + 25.0 * FOG.scale_height) / to_sun.y;
                let numeric = numeric(&FOG, DVec3::new(0.0, h, 0.0), to_sun, length, 400_000);
                let rel = (numeric - exact).abs() / exact;
                assert!(rel < 1e-4, "elevation {elevation_deg}°, h {h}: {numeric} against {exact} ({rel:.1e})");
            }
        }
    }

    #[test]
    fn the_closed_form_along_a_segment_matches_integration_across_the_base() {
        let cases = [
            (DVec3::new(0.0, 1.7, 0.0), DVec3::new(1.0, -0.4, 0.2)), // down through the base
            (DVec3::new(0.0, 0.1, 0.0), DVec3::new(0.3, 1.0, 0.0)),  // up through it
            (DVec3::new(0.0, 2.0, 0.0), DVec3::X),                   // level, above it
            (DVec3::new(0.0, 0.2, 0.0), DVec3::Z),                   // level, below it
            (DVec3::new(0.0, 5.0, 0.0), DVec3::new(1.0, 1e-9, 0.0)), // nearly level
        ];
        for (p, d) in cases {
            let d = d.normalize();
            let exact = FOG.optical_depth_along(p, d, 40.0);
            let numeric = numeric(&FOG, p, d, 40.0, 200_000);
            assert!((numeric - exact).abs() / exact < 1e-6, "{p} {d}: {numeric} against {exact}");
        }
    }

    #[test]
    fn without_its_sun_path_a_tall_layer_gives_the_homogeneous_closed_form() {
        let settings = AtmosphereSettings { haze: 0.0, ..Default::default() };
        let clear = Coefficients::from_settings(&settings);
        let homogeneous = Coefficients::from_settings(&AtmosphereSettings { haze: 0.02, ..settings.clone() });
        let tall = HeightFog { beta0: 0.02, scale_height: 1e9, base: 0.0 };
        let (origin, dir, to_sun) = (DVec3::new(0.0, 1.6, 0.0), DVec3::new(0.8, 0.1, -0.6).normalize(), DVec3::Y);
        let e = DVec3::new(3.0, 2.5, 2.0);
        let marched = inscatter_march(&clear, &tall, &[], origin, dir, to_sun, e, 120.0, 4096, |_| 1.0, |_| 1.0);
        let exact = inscatter_closed_form(&homogeneous, dir.dot(to_sun), e, 120.0);
        let rel = ((marched - exact).abs() / exact).max_element();
        assert!(rel < 1e-5, "{marched} against {exact} ({rel:.1e})");
    }

    #[test]
    fn sunlight_dims_inside_the_mist_and_not_above_it() {
        let sin = 0.3;
        let t = |h: f64| (-FOG.optical_depth_to_sun(h, sin)).exp();
        assert!(t(0.0) < t(1.0) && t(1.0) < t(5.0) && t(5.0) < t(50.0), "monotone in height");
        assert!((t(200.0) - 1.0).abs() < 1e-9, "clear far above the layer");
        assert_eq!(FOG.optical_depth_to_sun(1.0, 0.0), f64::INFINITY, "a sun on the horizon");
        let empty = HeightFog { beta0: 0.0, ..FOG };
        assert_eq!(empty.optical_depth_to_sun(1.0, 0.0), 0.0, "no haze, no attenuation, no NaN");
    }
}
