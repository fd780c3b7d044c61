//! The avenue (German *Allee*): two rows of trees along a straight path running
//! north-south (along Z), so a sun low in the north shines down the path through the
//! canopies.

use super::{layer, Aabb, Capsule, Mesh, Scene};
use crate::settings::{SceneKind, SceneSettings};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg32;

/// Half-width of the path in metres.
pub const PATH_HALF_WIDTH: f32 = 1.4;
/// Distance of each tree row from the path's centre line, metres.
pub const ROW_OFFSET: f32 = 3.8;
/// Spacing of trees along a row, metres.
pub const TREE_SPACING: f32 = 7.0;
const GROUND_HALF: f32 = 400.0;

pub fn build(s: &SceneSettings) -> Scene {
    let mut rng = Pcg32::seed_from_u64(s.seed as u64);
    let mut opaque = Mesh::default();
    let mut foliage = Mesh::default();
    let mut capsules = Vec::new();
    add_ground(&mut opaque);
    let n = s.trees_per_row;
    let z0 = -(n as f32 - 1.0) * TREE_SPACING * 0.5;
    for row in [-1.0f32, 1.0] {
        for i in 0..n {
            let base = Vec3::new(
                row * (ROW_OFFSET + rng.random_range(-0.4..0.4)),
                0.0,
                z0 + i as f32 * TREE_SPACING + rng.random_range(-1.2..1.2),
            );
            add_tree(&mut rng, base, row, s.leaves_per_tree, &mut opaque, &mut foliage, &mut capsules);
        }
    }
    Scene {
        kind: SceneKind::Avenue,
        opaque,
        foliage,
        capsules,
        bounds: Aabb::EMPTY,
        casters: Aabb::EMPTY,
        material_layers: Vec::new(),
    }
}

/// Grass either side of a gravel path: three strips so the path is its own material.
pub(super) fn add_ground(mesh: &mut Mesh) {
    let tile = 2.0;
    let strips = [
        (-GROUND_HALF, -PATH_HALF_WIDTH, layer::GRASS),
        (-PATH_HALF_WIDTH, PATH_HALF_WIDTH, layer::PATH),
        (PATH_HALF_WIDTH, GROUND_HALF, layer::GRASS),
    ];
    for (x0, x1, l) in strips {
        let o = Vec3::new(x0, 0.0, -GROUND_HALF);
        let u = Vec3::Z * (2.0 * GROUND_HALF);
        let v = Vec3::X * (x1 - x0);
        mesh.add_quad(o, u, v, Vec2::new(u.length() / tile, v.length() / tile), l);
    }
}

fn add_tree(
    rng: &mut Pcg32,
    base: Vec3,
    row: f32,
    leaves: u32,
    opaque: &mut Mesh,
    foliage: &mut Mesh,
    capsules: &mut Vec<Capsule>,
) {
    let height = rng.random_range(6.5..8.0);
    let radius = rng.random_range(0.22..0.32);
    // Trees lean slightly toward the path, as avenue trees grow toward the open light.
    let lean = Vec3::new(-row * rng.random_range(0.4..1.0), 0.0, rng.random_range(-0.3..0.3));
    let top = base + Vec3::Y * height + lean;
    let (r_base, r_top) = (radius * 1.15, radius * 0.5);
    opaque.add_cylinder(base - Vec3::Y * 0.3, top, r_base, r_top, 12, layer::BARK);
    // A 12-sided prism's inradius is cos(15°) of its radius.
    capsules.push(Capsule { a: base, b: top, radius: r_top * 0.96, outer_radius: r_base });

    let branch_count = rng.random_range(5..8);
    let mut tips = vec![top];
    for b in 0..branch_count {
        let t = rng.random_range(0.45..0.9);
        let start = base.lerp(top, t);
        let angle = b as f32 / branch_count as f32 * std::f32::consts::TAU + rng.random_range(-0.4..0.4);
        // Branches reach over the path more than away from it, so the crowns arch.
        let toward_path = if angle.cos() * row < 0.0 { 1.6 } else { 1.0 };
        let out = Vec3::new(angle.cos() * toward_path, rng.random_range(0.5..1.1), angle.sin()).normalize();
        let len = rng.random_range(2.2..3.6);
        let end = start + out * len;
        let r0 = radius * rng.random_range(0.3..0.45);
        opaque.add_cylinder(start, end, r0, r0 * 0.4, 6, layer::BARK);
        capsules.push(Capsule { a: start, b: end, radius: r0 * 0.4 * 0.86, outer_radius: r0 });
        tips.push(end);
    }

    // Leaves cluster around branch tips and fill an ellipsoidal crown around the top.
    let crown_centre = top + Vec3::new(-row * 0.8, 0.2, 0.0);
    for i in 0..leaves {
        let centre = if i % 3 == 0 { crown_centre } else { tips[rng.random_range(0..tips.len())] };
        let spread = if i % 3 == 0 { Vec3::new(3.4, 2.0, 3.4) } else { Vec3::splat(1.4) };
        let offset = random_in_ball(rng) * spread;
        add_leaf(rng, centre + offset, foliage);
    }
}

fn random_in_ball(rng: &mut Pcg32) -> Vec3 {
    loop {
        let p = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if p.length_squared() <= 1.0 {
            return p;
        }
    }
}

fn add_leaf(rng: &mut Pcg32, centre: Vec3, foliage: &mut Mesh) {
    let size = rng.random_range(0.22..0.34);
    let n = random_in_ball(rng).normalize_or(Vec3::Y);
    // Leaves tend to face up toward the sky.
    let n = (n + Vec3::Y * 0.6).normalize();
    let helper = if n.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
    let u = n.cross(helper).normalize() * size;
    let v = u.cross(n).normalize() * size;
    let o = centre - 0.5 * (u + v);
    // The stem end (v = 0) stays put, the tip sways most.
    foliage.add_quad_with(o, u, v, n, Vec2::ONE, layer::LEAF, [0.2, 0.2, 1.0, 1.0]);
}
