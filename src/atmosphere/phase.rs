//! Phase functions, each normalised so that it integrates to 1 over the sphere.

use std::f64::consts::PI;

/// Rayleigh phase function 3/(16π)(1 + cos²θ).
pub fn rayleigh(cos_theta: f64) -> f64 {
    3.0 / (16.0 * PI) * (1.0 + cos_theta * cos_theta)
}

/// Henyey–Greenstein: (1/4π)(1 − g²)/(1 + g² − 2g cosθ)^{3/2}.
///
/// The paper's eq (5) prints (1 − g)² in the numerator; that form does not integrate
/// to 1 (for g = 0.76 it integrates to 0.136), so we use the standard (1 − g²).
pub fn henyey_greenstein(cos_theta: f64, g: f64) -> f64 {
    let denom = (1.0 + g * g - 2.0 * g * cos_theta).max(1e-12);
    (1.0 - g * g) / (4.0 * PI * denom.powf(1.5))
}

/// ∫ f(cosθ) dΩ over the sphere by Gauss–Legendre-free midpoint quadrature in cosθ.
pub fn integrate_over_sphere(f: impl Fn(f64) -> f64, steps: usize) -> f64 {
    let h = 2.0 / steps as f64;
    (0..steps).map(|i| f(-1.0 + (i as f64 + 0.5) * h)).sum::<f64>() * h * 2.0 * PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_functions_integrate_to_one() {
        assert!((integrate_over_sphere(rayleigh, 20_000) - 1.0).abs() < 1e-4);
        for g in [0.0, 0.3, 0.76, 0.8, -0.5] {
            let i = integrate_over_sphere(|c| henyey_greenstein(c, g), 200_000);
            assert!((i - 1.0).abs() < 1e-4, "g = {g}: {i}");
        }
    }

    #[test]
    fn the_papers_printed_hg_form_is_not_normalised() {
        let g: f64 = 0.76;
        let printed =
            integrate_over_sphere(|c| (1.0 - g).powi(2) / (4.0 * PI * (1.0 + g * g - 2.0 * g * c).powf(1.5)), 200_000);
        assert!((printed - 1.0).abs() > 0.5, "{printed}");
    }
}
