//! The sun as a disk, in plain f64 CPU code: the reference the `sun_disk` shadows are
//! tested against (../shared/briefs/sunflecks.md). A receiver sees the fraction of the
//! disk whose rays are not blocked; a gap in a thin layer H above the ground projects
//! the disk's image, so its sunfleck is the gap convolved with that image (Soler &
//! Sillion 1998), exact for parallel planes.

use super::sun::{sky_basis, Eclipse};
use glam::{DMat2, DVec2, DVec3};

/// The sun's disk: its direction, angular diameter and eclipse.
#[derive(Clone, Copy, Debug)]
pub struct SunDisk {
    /// Unit vector toward the disk's centre.
    pub to_sun: DVec3,
    /// Angular diameter α, radians.
    pub angular_diameter: f64,
    /// The moon's part.
    pub eclipse: Eclipse,
}

impl SunDisk {
    /// The `i`-th of `n` directions spread uniformly (in solid angle) over the whole
    /// disk, on a Vogel spiral, and whether the moon hides it.
    pub fn direction(&self, i: usize, n: usize) -> (DVec3, bool) {
        let (up, right) = sky_basis(self.to_sun);
        let r = (0.5 * self.angular_diameter).tan();
        let u = (i as f64 + 0.5) / n as f64;
        let t = i as f64 * 2.399963229728653;
        // Uniform in solid angle: cos θ uniform on [cos(α/2), 1]; small-angle exact enough,
        // but done properly since it costs nothing.
        let cos_max = (0.5 * self.angular_diameter).cos();
        let cos_t = 1.0 - u * (1.0 - cos_max);
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let tangent = up * t.cos() + right * t.sin();
        let dir = (self.to_sun * cos_t + tangent * sin_t).normalize();
        // Disk coordinates in sun radii, as the shaders measure them.
        let offset = dir / dir.dot(self.to_sun) - self.to_sun;
        (dir, self.eclipse.covers(self.to_sun, offset / r))
    }

    /// Fraction of the whole disk visible from `p`: `n` directions (Vogel, so the error
    /// falls like 1/n), each ray cast by `reaches_sky(p, dir)`.
    pub fn visibility(&self, p: DVec3, n: usize, reaches_sky: impl Fn(DVec3, DVec3) -> bool) -> f64 {
        let lit = (0..n)
            .filter(|&i| {
                let (dir, hidden) = self.direction(i, n);
                !hidden && reaches_sky(p, dir)
            })
            .count();
        lit as f64 / n as f64
    }

    /// Where a ray toward `dir` from the ground crosses a horizontal layer `height`
    /// above it, relative to its ground point: H·(ω_x, ω_z)/ω_y.
    fn layer_offset(dir: DVec3, height: f64) -> DVec2 {
        DVec2::new(dir.x, dir.z) * (height / dir.y)
    }

    /// The sunfleck of a square gap of side `side` centred at `centre` (x, z) in a
    /// layer `height` above the ground: its flux (∫ visibility dA, m²), centroid (x, z)
    /// and covariance (m²) on the ground. The fleck is the gap convolved with the
    /// disk's image −H·(ω_x, ω_z)/ω_y over the visible disk, so flux is the gap's area
    /// times the visible fraction, means add and covariances add.
    pub fn square_gap_fleck(&self, centre: DVec2, side: f64, height: f64, n: usize) -> Fleck {
        let (mut sum, mut sum2, mut seen) = (DVec2::ZERO, DMat2::ZERO, 0usize);
        for i in 0..n {
            let (dir, hidden) = self.direction(i, n);
            if hidden {
                continue;
            }
            let q = -Self::layer_offset(dir, height);
            sum += q;
            sum2 += DMat2::from_cols(q * q.x, q * q.y);
            seen += 1;
        }
        let k = seen.max(1) as f64;
        let mean = sum / k;
        let disk_cov = sum2 * (1.0 / k) - DMat2::from_cols(mean * mean.x, mean * mean.y);
        let square = DMat2::from_diagonal(DVec2::splat(side * side / 12.0));
        Fleck { flux: side * side * seen as f64 / n as f64, centroid: centre + mean, covariance: disk_cov + square }
    }
}

/// A sunfleck's moments on the ground.
#[derive(Clone, Copy, Debug)]
pub struct Fleck {
    /// ∫ visibility dA, m².
    pub flux: f64,
    /// Visibility-weighted centroid (x, z), metres.
    pub centroid: DVec2,
    /// Visibility-weighted covariance of (x, z), m².
    pub covariance: DMat2,
}

impl Fleck {
    /// The moments of sampled visibility: (x, z, visibility, area) per sample.
    pub fn measure(samples: impl Iterator<Item = (DVec2, f64, f64)>) -> Fleck {
        let (mut w, mut m1, mut m2) = (0.0, DVec2::ZERO, DMat2::ZERO);
        for (p, v, a) in samples {
            w += v * a;
            m1 += p * (v * a);
            m2 += DMat2::from_cols(p * (p.x * v * a), p * (p.y * v * a));
        }
        let centroid = m1 / w.max(1e-300);
        let covariance = m2 * (1.0 / w.max(1e-300)) - DMat2::from_cols(centroid * centroid.x, centroid * centroid.y);
        Fleck { flux: w, centroid, covariance }
    }

    /// Variance along the unit direction `u` (x, z).
    pub fn variance_along(&self, u: DVec2) -> f64 {
        u.dot(self.covariance * u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disk(elevation_deg: f64, magnitude: f64) -> SunDisk {
        let e = elevation_deg.to_radians();
        SunDisk {
            to_sun: DVec3::new(0.0, e.sin(), -e.cos()).normalize(),
            angular_diameter: 0.53f64.to_radians(),
            eclipse: Eclipse { magnitude, angle_deg: 45.0 },
        }
    }

    #[test]
    fn a_pinhole_image_is_the_ellipse_of_the_physics_teacher() {
        // b = Lα across the azimuth, a = b / sin β along it (L = H / sin β); a uniform
        // disk of diameter D has variance D²/16 along any axis.
        for el in [30.0f64, 60.0, 90.0] {
            let sun = disk(el, 0.0);
            let f = sun.square_gap_fleck(DVec2::ZERO, 0.0, 10.0, 20_000);
            let (s, l) = (el.to_radians().sin(), 10.0 / el.to_radians().sin());
            let b = l * sun.angular_diameter;
            let across = 4.0 * f.variance_along(DVec2::X).sqrt();
            let along = 4.0 * f.variance_along(DVec2::Y).sqrt();
            assert!((across / b - 1.0).abs() < 0.01, "{el}: {across} vs {b}");
            assert!((along / (b / s) - 1.0).abs() < 0.01, "{el}: {along} vs {}", b / s);
            // The fleck lies H·cot β away from the sun (the sun is to the north, −z).
            assert!((f.centroid.y - 10.0 / el.to_radians().tan()).abs() < 1e-3);
        }
    }

    #[test]
    fn an_eclipse_dims_the_fleck_by_the_hidden_area_and_moves_it() {
        let (clear, eclipsed) = (disk(60.0, 0.0), disk(60.0, 0.6));
        let a = clear.square_gap_fleck(DVec2::ZERO, 0.02, 10.0, 50_000);
        let b = eclipsed.square_gap_fleck(DVec2::ZERO, 0.02, 10.0, 50_000);
        let expected = eclipsed.eclipse.visible_fraction();
        assert!((b.flux / a.flux - expected).abs() < 0.01, "{} vs {expected}", b.flux / a.flux);
        // A pinhole inverts the image: the moon's part of the disk would land at −H·m
        // on the ground, so the crescent's centroid moves the other way, toward +m
        // (m the moon's offset on the sky, projected onto the ground).
        let shift = b.centroid - a.centroid;
        let m = eclipsed.eclipse.moon_offset(eclipsed.to_sun);
        let toward_moon = DVec2::new(m.x, m.z).normalize();
        assert!(shift.length() > 0.005 && shift.normalize().dot(toward_moon) > 0.7, "{shift} vs {toward_moon}");
    }

    #[test]
    fn visibility_through_a_wide_opening_is_the_visible_fraction() {
        let sun = disk(40.0, 0.5);
        let v = sun.visibility(DVec3::ZERO, 4096, |_, _| true);
        assert!((v - sun.eclipse.visible_fraction()).abs() < 0.01);
        assert_eq!(sun.visibility(DVec3::ZERO, 512, |_, _| false), 0.0);
    }
}
