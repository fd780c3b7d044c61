//! Local fog volumes (`[[atmosphere.volumes]]`), the f64 reference of the shaders'
//! `volume_*` functions (shaders/common.wgsl).
//!
//! A volume is an axis-aligned box or ellipsoid of grey Mie haze (extinction equals
//! scattering) whose density rises from 0 at its surface to its full value `edge_m`
//! inside, along a smoothstep of the depth below the surface:
//!
//!   β(p) = β_v · smoothstep(0, e, depth(p)),
//!   depth = min_i (h_i − |p_i − c_i|)          (box, half extents h),
//!   depth = (1 − |(p − c)/h|) · min_i h_i      (ellipsoid, radii h; exact for a sphere).
//!
//! The view ray sums this density as it marches. Toward the sun no second ray is
//! marched: the optical depth there is β_v times the chord through the volume's
//! half-density surface (the box shrunk by e/2, the ellipsoid scaled to where the ramp
//! is ½), in closed form. The ramp is point-symmetric about its middle, so a chord
//! entering and leaving through the ramp's full width is exact (a ray along a box's
//! axis, one through a sphere's centre); grazing chords are approximate.

use crate::settings::{FogVolume, VolumeShape};
use glam::DVec3;

/// A fog volume in f64, from [`FogVolume`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalVolume {
    /// Box or ellipsoid.
    pub shape: VolumeShape,
    /// Centre, metres.
    pub centre: DVec3,
    /// Half extents (box) or radii (ellipsoid), metres.
    pub half: DVec3,
    /// Full density β_v, m⁻¹.
    pub density: f64,
    /// Width e of the soft edge, metres (0: a hard edge).
    pub edge: f64,
}

/// smoothstep(0, 1, x) with x clamped.
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

impl LocalVolume {
    /// The volume a preset's table describes.
    pub fn from_settings(v: &FogVolume) -> Self {
        LocalVolume {
            shape: v.shape,
            centre: DVec3::from(v.center.map(f64::from)),
            half: DVec3::from(v.size.map(f64::from)) * 0.5,
            density: v.density as f64,
            edge: v.edge_m as f64,
        }
    }

    /// Depth of `p` below the surface, metres (negative outside).
    pub fn depth_inside(&self, p: DVec3) -> f64 {
        let q = p - self.centre;
        match self.shape {
            VolumeShape::Box => (self.half - q.abs()).min_element(),
            VolumeShape::Ellipsoid => (1.0 - (q / self.half).length()) * self.half.min_element(),
        }
    }

    /// β(p), m⁻¹.
    pub fn density_at(&self, p: DVec3) -> f64 {
        let depth = self.depth_inside(p);
        let ramp = if self.edge > 0.0 { smoothstep(depth / self.edge) } else { (depth > 0.0) as u8 as f64 };
        self.density * ramp
    }

    /// The radius of the smallest sphere about the centre that holds the volume.
    pub fn bounding_radius(&self) -> f64 {
        match self.shape {
            VolumeShape::Box => self.half.length(),
            VolumeShape::Ellipsoid => self.half.max_element(),
        }
    }

    /// The half extents (radii) of the half-density surface.
    pub fn half_density_extents(&self) -> DVec3 {
        match self.shape {
            VolumeShape::Box => (self.half - DVec3::splat(self.edge * 0.5)).max(DVec3::ZERO),
            VolumeShape::Ellipsoid => self.half * (1.0 - self.edge * 0.5 / self.half.min_element()).max(0.0),
        }
    }

    /// Length of the segment p + d·t, t ∈ [0, s] (d a unit vector), inside the
    /// half-density surface.
    pub fn chord(&self, p: DVec3, d: DVec3, s: f64) -> f64 {
        let h = self.half_density_extents();
        let q = p - self.centre;
        let (t0, t1) = match self.shape {
            VolumeShape::Box => slab_interval(q, d, h),
            VolumeShape::Ellipsoid => ellipsoid_interval(q, d, h),
        };
        (t1.min(s) - t0.max(0.0)).max(0.0)
    }

    /// Optical depth toward the sun from `p` (the closed form the shaders use).
    pub fn optical_depth_toward(&self, p: DVec3, to_sun: DVec3) -> f64 {
        self.density * self.chord(p, to_sun, f64::INFINITY)
    }
}

/// The ray parameters where q + d·t enters and leaves the box |x_i| ≤ h_i; an empty
/// interval (t1 ≤ t0) if it misses. Axes along which the ray does not move are tested
/// directly, so no 0/0 arises.
fn slab_interval(q: DVec3, d: DVec3, h: DVec3) -> (f64, f64) {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..3 {
        if d[i].abs() < 1e-12 {
            if q[i].abs() > h[i] {
                return (0.0, 0.0);
            }
            continue;
        }
        let (a, b) = ((-h[i] - q[i]) / d[i], (h[i] - q[i]) / d[i]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t0, t1)
}

/// The ray parameters where q + d·t crosses the ellipsoid with radii h (a unit sphere
/// after scaling each axis by 1/h).
fn ellipsoid_interval(q: DVec3, d: DVec3, h: DVec3) -> (f64, f64) {
    if h.min_element() <= 0.0 {
        return (0.0, 0.0);
    }
    let (qs, ds) = (q / h, d / h);
    let (a, b, c) = (ds.dot(ds), qs.dot(ds), qs.dot(qs) - 1.0);
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return (0.0, 0.0);
    }
    let root = disc.sqrt();
    ((-b - root) / a, (-b + root) / a)
}

/// Total density of all volumes at `p`, m⁻¹.
pub fn density_at(volumes: &[LocalVolume], p: DVec3) -> f64 {
    volumes.iter().map(|v| v.density_at(p)).sum()
}

/// Total optical depth of all volumes toward the sun from `p`.
pub fn optical_depth_toward(volumes: &[LocalVolume], p: DVec3, to_sun: DVec3) -> f64 {
    volumes.iter().map(|v| v.optical_depth_toward(p, to_sun)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume(shape: VolumeShape, half: f64, edge: f64) -> LocalVolume {
        LocalVolume {
            shape,
            centre: DVec3::new(1.0, 2.0, -3.0),
            half: DVec3::new(half, half * 0.5, half * 1.5),
            density: 0.04,
            edge,
        }
    }

    /// ∫ β along a segment by the midpoint rule.
    fn integrate(v: &LocalVolume, p: DVec3, d: DVec3, s: f64, n: u32) -> f64 {
        let dt = s / n as f64;
        (0..n).map(|i| v.density_at(p + d * ((i as f64 + 0.5) * dt)) * dt).sum()
    }

    #[test]
    fn density_is_full_deep_inside_zero_outside_and_ramps_between() {
        for shape in [VolumeShape::Box, VolumeShape::Ellipsoid] {
            let v = volume(shape, 4.0, 1.0);
            assert_eq!(v.density_at(v.centre), 0.04, "{shape:?}: full at the centre");
            assert_eq!(v.density_at(v.centre + DVec3::new(4.01, 0.0, 0.0)), 0.0, "{shape:?}: none outside");
            let inside = v.density_at(v.centre + DVec3::new(0.0, 1.5, 0.0));
            assert!((inside - 0.02).abs() < 1e-12, "{shape:?}: half-way up the ramp: {inside}");
        }
    }

    /// The closed-form chord against integration of the soft density: exact along a
    /// box's axes and through a sphere's centre, where the ramp is crossed whole.
    #[test]
    fn the_half_density_chord_integrates_the_soft_edge_exactly_where_it_should() {
        let b = volume(VolumeShape::Box, 4.0, 1.5);
        for d in [DVec3::X, DVec3::Y, DVec3::NEG_Z] {
            let p = b.centre - d * 20.0;
            let exact = b.density * b.chord(p, d, 40.0);
            let numeric = integrate(&b, p, d, 40.0, 400_000);
            assert!((numeric - exact).abs() / exact < 1e-6, "box along {d}: {numeric} against {exact}");
        }
        let sphere = LocalVolume { half: DVec3::splat(3.0), ..volume(VolumeShape::Ellipsoid, 3.0, 1.0) };
        let d = DVec3::new(0.3, -0.5, 0.8).normalize();
        let p = sphere.centre - d * 10.0;
        let (exact, numeric) = (sphere.density * sphere.chord(p, d, 20.0), integrate(&sphere, p, d, 20.0, 400_000));
        assert!((exact - 0.04 * 5.0).abs() < 1e-12, "2r − e through the centre");
        assert!((numeric - exact).abs() / exact < 1e-6, "sphere: {numeric} against {exact}");
        // An oblique ray through a box's corner region: close, not exact.
        let d = DVec3::new(1.0, 0.4, 0.7).normalize();
        let p = b.centre - d * 20.0 + DVec3::new(0.0, 0.5, 0.0);
        let (exact, numeric) = (b.density * b.chord(p, d, 40.0), integrate(&b, p, d, 40.0, 400_000));
        assert!((numeric - exact).abs() / exact < 0.1, "oblique box: {numeric} against {exact}");
    }

    #[test]
    fn chords_start_at_the_point_and_stop_at_the_segments_end() {
        let v = volume(VolumeShape::Box, 4.0, 0.0);
        assert_eq!(v.chord(v.centre, DVec3::X, f64::INFINITY), 4.0, "from the centre out");
        assert_eq!(v.chord(v.centre, DVec3::X, 1.5), 1.5, "cut at s");
        assert_eq!(v.chord(v.centre + DVec3::X * 10.0, DVec3::X, f64::INFINITY), 0.0, "pointing away");
        assert_eq!(v.chord(v.centre + DVec3::Y * 10.0, DVec3::X, f64::INFINITY), 0.0, "parallel, outside");
        assert_eq!(v.optical_depth_toward(v.centre, DVec3::Y), 0.04 * 2.0);
        let e = volume(VolumeShape::Ellipsoid, 4.0, 0.0);
        assert!((e.chord(e.centre, DVec3::Z, f64::INFINITY) - 6.0).abs() < 1e-12, "a radius");
    }

    #[test]
    fn degenerate_volumes_give_finite_numbers() {
        for shape in [VolumeShape::Box, VolumeShape::Ellipsoid] {
            let v = LocalVolume { half: DVec3::new(1e-3, 5.0, 5.0), ..volume(shape, 1.0, 2e-3) };
            for d in [DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 1.0).normalize()] {
                assert!(v.chord(v.centre, d, f64::INFINITY).is_finite());
                assert!(v.density_at(v.centre + d * 1e-4).is_finite());
            }
        }
    }
}
