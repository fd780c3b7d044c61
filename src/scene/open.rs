//! A ground plane and nothing else: with no occluders, in-scattering has a closed form.

use super::{avenue, Aabb, Mesh, Scene};
use crate::settings::SceneKind;

pub fn build() -> Scene {
    let mut opaque = Mesh::default();
    avenue::add_ground(&mut opaque);
    Scene {
        kind: SceneKind::Open,
        opaque,
        foliage: Mesh::default(),
        capsules: Vec::new(),
        bounds: Aabb::EMPTY,
        casters: Aabb::EMPTY,
        material_layers: Vec::new(),
    }
}
