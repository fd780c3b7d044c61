//! The sunfleck test scene: a thin, opaque, horizontal plate 30 m × 30 m centred over the
//! origin at height `scene.pinhole_height`, with six square holes along the x axis, over
//! the ground and nothing else. The holes are cut from the geometry (a conforming grid
//! of cells with the hole cells left out, so no T-junctions can crack open), and the
//! plate has no thickness, so oblique rays are never clipped by hole walls.

use super::{avenue, layer, Aabb, Mesh, Scene};
use crate::settings::{SceneKind, SceneSettings};
use glam::{Vec2, Vec3};

/// Half the plate's side, metres.
pub const PLATE_HALF: f32 = 15.0;
/// The holes' centres on the x axis (z = 0), metres.
pub const HOLE_X: [f32; 6] = [-5.0, -3.0, -1.0, 1.0, 3.0, 5.0];
/// The holes' sides, metres, in the order of [`HOLE_X`].
pub const HOLE_SIDE: [f32; 6] = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5];

/// Whether the point (x, z) of the plate's plane lies in a hole (edges count as open).
pub fn in_hole(x: f64, z: f64) -> bool {
    HOLE_X.iter().zip(HOLE_SIDE).any(|(&c, s)| {
        let h = s as f64 * 0.5;
        (x - c as f64).abs() <= h && z.abs() <= h
    })
}

/// Whether a ray from `p` (below the plate) along `dir` (upward) reaches the sky: it
/// crosses the plate's plane in a hole or outside the plate. The f64 ray cast the tests'
/// Monte Carlo reference uses.
pub fn ray_passes(p: glam::DVec3, dir: glam::DVec3, height: f64) -> bool {
    if dir.y <= 0.0 || p.y >= height {
        return true;
    }
    let t = (height - p.y) / dir.y;
    let (x, z) = (p.x + t * dir.x, p.z + t * dir.z);
    let half = PLATE_HALF as f64;
    x.abs() > half || z.abs() > half || in_hole(x, z)
}

pub(super) fn build(settings: &SceneSettings) -> Scene {
    let mut opaque = Mesh::default();
    avenue::add_ground(&mut opaque);
    add_plate(&mut opaque, settings.pinhole_height);
    Scene {
        kind: SceneKind::Pinhole,
        opaque,
        foliage: Mesh::default(),
        capsules: Vec::new(),
        bounds: Aabb::EMPTY,
        casters: Aabb::EMPTY,
        material_layers: Vec::new(),
    }
}

/// The breaks of the conforming grid along one axis: the plate's edges and every
/// hole's edges on that axis.
fn breaks(hole_edges: impl Iterator<Item = f32>) -> Vec<f32> {
    let mut b: Vec<f32> = hole_edges.chain([-PLATE_HALF, PLATE_HALF]).collect();
    b.sort_by(f32::total_cmp);
    b.dedup();
    b
}

/// The plate as two faces (up and down) per grid cell, hole cells left out.
fn add_plate(mesh: &mut Mesh, height: f32) {
    let xs = breaks(HOLE_X.iter().zip(HOLE_SIDE).flat_map(|(&c, s)| [c - s * 0.5, c + s * 0.5]));
    let zs = breaks(HOLE_SIDE.iter().flat_map(|&s| [-s * 0.5, s * 0.5]));
    let tile = 2.0;
    for x in xs.windows(2) {
        for z in zs.windows(2) {
            let centre = Vec2::new((x[0] + x[1]) * 0.5, (z[0] + z[1]) * 0.5);
            if in_hole(centre.x as f64, centre.y as f64) {
                continue;
            }
            let (dx, dz) = (x[1] - x[0], z[1] - z[0]);
            let o = Vec3::new(x[0], height, z[0]);
            let uv = Vec2::new(dz / tile, dx / tile);
            mesh.add_quad(o, Vec3::Z * dz, Vec3::X * dx, uv, layer::WALL); // facing up
            mesh.add_quad(o, Vec3::X * dx, Vec3::Z * dz, Vec2::new(uv.y, uv.x), layer::WALL);
            // facing down
        }
    }
}

/// Where the default camera looks on the pinhole scene: the centre of the row of
/// sunflecks on the ground, H·cot β from the plate's centre away from the sun, kept
/// within 40 m.
pub fn fleck_row_centre(to_sun: Vec3, height: f32) -> Vec3 {
    if to_sun.y <= 1e-3 {
        return Vec3::ZERO;
    }
    let shift = -Vec2::new(to_sun.x, to_sun.z) * (height / to_sun.y);
    let shift = shift.clamp_length_max(40.0);
    Vec3::new(shift.x, 0.0, shift.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plate_has_exactly_the_six_holes() {
        let mut m = Mesh::default();
        add_plate(&mut m, 10.0);
        // Area of the faces facing up equals the plate minus the holes.
        let mut up = 0.0f64;
        for q in m.indices.chunks_exact(6) {
            let v = |i: u32| Vec3::from(m.vertices[i as usize].position);
            let (a, b, c) = (v(q[0]), v(q[1]), v(q[2]));
            let n = (b - a).cross(c - a);
            if n.y > 0.0 {
                up += n.length() as f64; // two triangles of half this each
            }
        }
        let holes: f64 = HOLE_SIDE.iter().map(|&s| (s as f64).powi(2)).sum();
        let expected = (2.0 * PLATE_HALF as f64).powi(2) - holes;
        assert!((up - expected).abs() < 1e-3, "{up} vs {expected}");
        assert!(in_hole(1.0, 0.0) && in_hole(5.24, 0.24) && !in_hole(5.26, 0.0) && !in_hole(0.0, 0.0));
    }

    #[test]
    fn a_ray_through_a_hole_passes_and_one_beside_it_does_not() {
        let up = glam::DVec3::Y;
        assert!(ray_passes(glam::DVec3::new(3.0, 0.0, 0.0), up, 10.0));
        assert!(!ray_passes(glam::DVec3::new(3.2, 0.0, 0.0), up, 10.0));
        assert!(ray_passes(glam::DVec3::new(20.0, 0.0, 0.0), up, 10.0));
    }
}
