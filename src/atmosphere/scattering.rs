//! The single-scattering integral along a view ray, in closed form and by quadrature.
//!
//! L_in(s) = ∫₀ˢ β(θ)·E_sun·V(t)·exp(−β_ext·t) dt, with β(θ) the angular scattering
//! coefficient. For V ≡ 1 in a homogeneous medium this is the paper's eq (4):
//! β(θ)/β_ext · E_sun · (1 − F_ex(s)), F_ex(s) = exp(−β_ext·s).

use super::Coefficients;
use glam::DVec3;

/// Transmittance F_ex(s) = exp(−β_ext·s) per channel.
pub fn transmittance(c: &Coefficients, s: f64) -> DVec3 {
    (-c.extinction() * s).exp()
}

/// In-scattering over [a, b] of an unoccluded homogeneous medium, closed form.
pub fn inscatter_interval(c: &Coefficients, cos_theta: f64, e_sun: DVec3, a: f64, b: f64) -> DVec3 {
    let ext = c.extinction();
    let beta = c.angular_scattering(cos_theta);
    let f = |k: usize| {
        if ext[k] <= 0.0 {
            // The limit β_ext → 0 of (e^{−βa} − e^{−βb})/β is b − a.
            beta[k] * e_sun[k] * (b - a)
        } else {
            beta[k] / ext[k] * e_sun[k] * ((-ext[k] * a).exp() - (-ext[k] * b).exp())
        }
    };
    DVec3::new(f(0), f(1), f(2))
}

/// The paper's eq (4): in-scattering over [0, s] with no occluders.
pub fn inscatter_closed_form(c: &Coefficients, cos_theta: f64, e_sun: DVec3, s: f64) -> DVec3 {
    inscatter_interval(c, cos_theta, e_sun, 0.0, s)
}

/// The shader's quadrature: `samples` points at (i + offset)·Δt, each weighted by
/// visibility and transmittance. offset = 0.5 is the midpoint rule (no jitter).
pub fn inscatter_march(
    c: &Coefficients,
    cos_theta: f64,
    e_sun: DVec3,
    s: f64,
    samples: u32,
    offset: f64,
    visibility: impl Fn(f64) -> f64,
) -> DVec3 {
    let dt = s / samples as f64;
    let beta = c.angular_scattering(cos_theta);
    let ext = c.extinction();
    (0..samples)
        .map(|i| {
            let t = (i as f64 + offset) * dt;
            beta * e_sun * (-ext * t).exp() * visibility(t) * dt
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::AtmosphereSettings;

    #[test]
    fn march_converges_to_the_closed_form() {
        let c = Coefficients::from_settings(&AtmosphereSettings { haze: 0.02, ..Default::default() });
        let e = DVec3::splat(3.0);
        let exact = inscatter_closed_form(&c, 0.8, e, 120.0);
        let err = |n| ((inscatter_march(&c, 0.8, e, 120.0, n, 0.5, |_| 1.0) - exact).abs() / exact).max_element();
        assert!(err(8) > err(32) && err(32) > err(128) && err(512) < 1e-4, "{} {} {}", err(8), err(32), err(512));
    }

    #[test]
    fn zero_extinction_limit_is_linear() {
        let c = Coefficients { beta_rayleigh: DVec3::ZERO, beta_mie: DVec3::ZERO, mie_g: 0.76 };
        assert_eq!(inscatter_closed_form(&c, 0.3, DVec3::ONE, 50.0), DVec3::ZERO);
    }
}
