//! Local lights (`[[lights]]`): spot and point lights, the f64 reference of the shaders'
//! `light_*` functions (shaders/common.wgsl) and of their single scattering.
//!
//! A light of luminous intensity I (cd; HDR radiance is kcd/m², so the shaders take
//! I/1000) and normalised colour c gives, at distance d in direction ω from it, the
//! illuminance
//!
//!   E = (I/1000)·c · cone(ω) · window(d) / d²,
//!   cone(ω)   = smoothstep(cos θ_outer, cos θ_inner, ω·axis)    (1 for a point light),
//!   window(d) = clamp(1 − (d/range)⁴, 0, 1)²                     (Karis 2013),
//!
//! so a spot is full inside its inner cone, dark outside its outer cone, and every light
//! reaches exactly 0 at its range. Its single scattering along a view ray is
//!
//!   L = ∫ σs(θ(t))·E(t)·exp(−σt·(t + d(t))) dt,
//!
//! σs(θ) the same Rayleigh and Henyey–Greenstein phase functions as the sun's. The
//! shaders sample it equiangularly (Kulla & Fajardo 2012), which cancels the 1/d² peak
//! where the ray passes close to the light; [`inscatter_quadrature`] integrates it by
//! brute force, as their reference.

use super::coefficients::Coefficients;
use crate::settings::{LightKind, LightSettings};
use glam::DVec3;

/// The radius within which a light's scattering treats the ray as passing at this
/// distance (m): a light is a small sphere to the medium, not a point, so that a ray
/// straight through it stays finite.
pub const MEDIUM_RADIUS_M: f64 = 0.05;

/// A light in f64, from [`LightSettings`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalLight {
    /// Spot or point.
    pub kind: LightKind,
    /// Position, metres.
    pub position: DVec3,
    /// Unit axis of a spot.
    pub axis: DVec3,
    /// Intensity per channel, kcd (the colour normalised to unit luminance times I/1000).
    pub intensity: DVec3,
    /// cos of the inner and outer half-angles.
    pub cos_inner: f64,
    /// See `cos_inner`.
    pub cos_outer: f64,
    /// Where the window reaches 0, metres.
    pub range: f64,
}

/// Rec. 709 luminance.
fn luminance(c: DVec3) -> f64 {
    c.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}

/// smoothstep(e0, e1, x), with e0 < e1.
fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl LocalLight {
    /// The light a preset's table describes (validated: a colour with some luminance, a
    /// non-zero axis, inner < outer).
    pub fn from_settings(l: &LightSettings) -> Self {
        let color = DVec3::from(l.color.map(f64::from));
        let color = color / luminance(color).max(1e-12);
        let axis = DVec3::from(l.direction.map(f64::from)).normalize_or(DVec3::NEG_Y);
        LocalLight {
            kind: l.kind,
            position: DVec3::from(l.position.map(f64::from)),
            axis,
            intensity: color * (l.intensity_cd as f64 / 1000.0),
            cos_inner: (l.inner_deg as f64).to_radians().cos(),
            cos_outer: (l.outer_deg as f64).to_radians().cos(),
            range: l.range_m as f64,
        }
    }

    /// The spot's cone toward unit direction `w` from the light (1 for a point light).
    pub fn cone(&self, w: DVec3) -> f64 {
        match self.kind {
            LightKind::Point => 1.0,
            LightKind::Spot => smoothstep(self.cos_outer, self.cos_inner, w.dot(self.axis)),
        }
    }

    /// The range window at distance `d`.
    pub fn window(&self, d: f64) -> f64 {
        let x = d / self.range;
        (1.0 - x * x * x * x).clamp(0.0, 1.0).powi(2)
    }

    /// Illuminance at `p` from the light, unshadowed, without extinction (klx per channel).
    pub fn illuminance_at(&self, p: DVec3) -> DVec3 {
        let v = p - self.position;
        let d2 = v.length_squared().max(MEDIUM_RADIUS_M * MEDIUM_RADIUS_M);
        let d = v.length();
        let w = if d > 0.0 { v / d } else { self.axis };
        self.intensity * (self.cone(w) * self.window(d) / d2)
    }
}

/// The light's single scattering along the view ray from `origin` in unit direction
/// `dir` over `s` metres, through the homogeneous medium `c`, by the midpoint rule with
/// `steps` points (no shadows).
pub fn inscatter_quadrature(
    c: &Coefficients,
    light: &LocalLight,
    origin: DVec3,
    dir: DVec3,
    s: f64,
    steps: u32,
) -> DVec3 {
    inscatter_quadrature_visible(c, light, origin, dir, s, steps, |_| 1.0)
}

/// [`inscatter_quadrature`] with the light's visibility V(p) (0 to 1) at each point,
/// as a shadow ray test says: ∫ σs·p·I/d²·V·exp(−σt·(t + d)) dt.
pub fn inscatter_quadrature_visible(
    c: &Coefficients,
    light: &LocalLight,
    origin: DVec3,
    dir: DVec3,
    s: f64,
    steps: u32,
    visible: impl Fn(DVec3) -> f64,
) -> DVec3 {
    let ext = c.extinction();
    let dt = s / steps as f64;
    (0..steps)
        .map(|i| {
            let t = (i as f64 + 0.5) * dt;
            let p = origin + dir * t;
            let e = light.illuminance_at(p);
            if e == DVec3::ZERO {
                return DVec3::ZERO;
            }
            let to_light = light.position - p;
            let d = to_light.length();
            let cos_theta = if d > 0.0 { dir.dot(to_light / d) } else { 1.0 };
            c.angular_scattering(cos_theta) * e * (-ext * (t + d)).exp() * visible(p) * dt
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot() -> LocalLight {
        LocalLight::from_settings(&LightSettings {
            kind: LightKind::Spot,
            position: [0.0, 2.0, 0.0],
            direction: [0.0, -1.0, 0.0],
            inner_deg: 20.0,
            outer_deg: 30.0,
            ..Default::default()
        })
    }

    #[test]
    fn the_cone_is_full_inside_dark_outside_and_smooth_between() {
        let s = spot();
        let at = |deg: f64| {
            let r = deg.to_radians();
            s.cone(DVec3::new(r.sin(), -r.cos(), 0.0))
        };
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(19.9), 1.0);
        assert_eq!(at(30.1), 0.0);
        assert_eq!(at(90.0), 0.0);
        let (a, b, c) = (at(22.0), at(25.0), at(28.0));
        assert!(1.0 > a && a > b && b > c && c > 0.0, "monotone between: {a} {b} {c}");
    }

    #[test]
    fn the_window_reaches_zero_at_the_range_and_is_near_one_close_by() {
        let s = spot();
        assert_eq!(s.window(s.range), 0.0);
        assert_eq!(s.window(2.0 * s.range), 0.0);
        assert!(s.window(0.1 * s.range) > 0.999);
    }

    #[test]
    fn a_colour_is_normalised_to_unit_luminance() {
        let l = LocalLight::from_settings(&LightSettings {
            color: [1.0, 0.5, 0.1],
            intensity_cd: 2000.0,
            ..Default::default()
        });
        assert!((luminance(l.intensity) - 2.0).abs() < 1e-12, "2000 cd is 2 kcd whatever the colour");
    }

    /// Without extinction and with isotropic scattering, a point light beside an
    /// infinite ray gives ∫ σ·I/(D² + x²) dx = σ·I·π/D.
    #[test]
    fn the_quadrature_gives_the_closed_form_of_an_infinite_ray() {
        let c = Coefficients { beta_rayleigh: DVec3::ZERO, beta_mie: DVec3::splat(1e-9), mie_g: 0.0 };
        let light = LocalLight {
            kind: LightKind::Point,
            position: DVec3::new(0.0, 1.0, 0.0),
            axis: DVec3::NEG_Y,
            intensity: DVec3::ONE,
            cos_inner: 1.0,
            cos_outer: 0.0,
            range: 1e9,
        };
        let (s, origin) = (2e4, DVec3::new(-1e4, 0.0, 0.0));
        let got = inscatter_quadrature(&c, &light, origin, DVec3::X, s, 2_000_000).x;
        let exact = 1e-9 / (4.0 * std::f64::consts::PI) * std::f64::consts::PI / 1.0;
        assert!((got - exact).abs() / exact < 1e-3, "{got} against {exact}");
    }
}
