//! Procedural scenes, the camera and the sun: everything the passes render, as plain
//! CPU data. Scenes are pure functions of [`SceneSettings`], so the same seed gives
//! bit-identical geometry.

pub mod camera;
pub mod gpu;
pub mod mesh;
pub mod sun;
pub mod sunfleck;
pub mod textures;

mod avenue;
pub mod gltf_export;
pub mod gltf_file;
mod open;
pub mod pinhole;
pub mod window_room;

pub use camera::{Camera, DepthConvention};
pub use mesh::{Aabb, Capsule, Mesh, Vertex};
pub use sun::Sun;

use crate::settings::{SceneKind, SceneSettings};

/// What can cast a shadow in an imported scene: everything but the upward-facing
/// triangles at the lowest level any upward-facing triangle has (its ground), which can only shade what lies beneath
/// them. Fitting the sun's map to the casters rather than to a large ground keeps its
/// texels small, as the built-in scenes' ground layers do.
fn file_casters(scene: &Scene) -> Aabb {
    let up = |v: &Vertex| v.normal[1] > 0.9;
    let lowest = [&scene.opaque, &scene.foliage]
        .iter()
        .flat_map(|m| m.vertices.iter())
        .filter(|v| up(v))
        .fold(f32::INFINITY, |y, v| y.min(v.position[1]));
    let floor = lowest + 0.02;
    let mut b = Aabb::EMPTY;
    for mesh in [&scene.opaque, &scene.foliage] {
        for t in mesh.indices.chunks_exact(3) {
            let v = |i: usize| &mesh.vertices[t[i] as usize];
            let ground = (0..3).all(|i| v(i).position[1] <= floor && up(v(i)));
            if !ground {
                for i in 0..3 {
                    b = b.grow(glam::Vec3::from(v(i).position));
                }
            }
        }
    }
    if b.is_empty() {
        scene.bounds
    } else {
        b
    }
}

/// Texture-array layers; the vertex carries its layer so one draw covers all materials.
pub mod layer {
    /// Trunks and branches.
    pub const BARK: u32 = 0;
    /// The ground's grass.
    pub const GRASS: u32 = 1;
    /// Leaf cards, alpha-tested.
    pub const LEAF: u32 = 2;
    /// The avenue's path.
    pub const PATH: u32 = 3;
    /// The window room's walls, floor and ceiling.
    pub const WALL: u32 = 4;
    /// Number of layers.
    pub const COUNT: u32 = 5;
}

/// A built scene: solid geometry, alpha-tested foliage, and the analytic shapes the
/// tests use as ground truth for shadows.
pub struct Scene {
    /// Which scene this is.
    pub kind: SceneKind,
    /// Solid, back-face culled, never alpha-tested.
    pub opaque: Mesh,
    /// Double-sided leaf cards, alpha-tested against the leaf texture.
    pub foliage: Mesh,
    /// Trunks and branches as capsules, for CPU shadow rays.
    pub capsules: Vec<Capsule>,
    /// Bounds of all geometry, the ground included.
    pub bounds: Aabb,
    /// Bounds of what can cast a shadow (everything but the ground); empty on `open`.
    pub casters: Aabb,
    /// Texture layers after the built-in ones (an imported file's materials), base level,
    /// [`textures::SIZE`]² sRGB.
    pub material_layers: Vec<Vec<[u8; 4]>>,
}

impl Scene {
    /// Builds the scene `settings` asks for, with its bounds and its shadow casters' bounds.
    /// Only a glTF file (`scene.kind = gltf`) can fail; its limits are WebGPU's defaults.
    pub fn build(settings: &SceneSettings) -> Result<Scene, gltf_file::SceneFileError> {
        Self::build_within(settings, &gltf_file::FileLimits::default()).map(|(s, _)| s)
    }

    /// [`Scene::build`] within a device's limits, with what was read from a file.
    pub fn build_within(
        settings: &SceneSettings,
        limits: &gltf_file::FileLimits,
    ) -> Result<(Scene, Option<gltf_file::FileInfo>), gltf_file::SceneFileError> {
        let mut info = None;
        let mut scene = match settings.kind {
            SceneKind::Avenue => avenue::build(settings),
            SceneKind::Window => window_room::build(),
            SceneKind::Open => open::build(),
            SceneKind::Pinhole => pinhole::build(settings),
            SceneKind::Gltf => {
                let (scene, file) = gltf_file::load(std::path::Path::new(&settings.path), limits)?;
                info = Some(file);
                scene
            }
        };
        scene.bounds = scene.opaque.bounds().union(&scene.foliage.bounds());
        let solid = scene
            .opaque
            .vertices
            .iter()
            .filter(|v| v.layer != layer::GRASS && v.layer != layer::PATH)
            .fold(Aabb::EMPTY, |b, v| b.grow(glam::Vec3::from(v.position)));
        scene.casters = solid.union(&scene.foliage.bounds());
        if scene.kind == SceneKind::Gltf {
            scene.casters = file_casters(&scene);
        }
        Ok((scene, info))
    }

    /// Foliage indices ordered nearest-to-the-sun first. Drawn in this order, the shadow
    /// pass's depth test rejects hidden leaf fragments before their alpha test runs.
    /// Triangles, not quads: an imported scene's foliage need not come in pairs.
    pub fn foliage_indices_toward(&self, to_sun: glam::Vec3) -> Vec<u32> {
        let triangles = self.foliage.indices.chunks_exact(3);
        let mut keyed: Vec<(f32, &[u32])> = triangles
            .map(|q| (glam::Vec3::from(self.foliage.vertices[q[0] as usize].position).dot(to_sun), q))
            .collect();
        keyed.sort_by(|a, b| b.0.total_cmp(&a.0));
        keyed.into_iter().flat_map(|(_, q)| q.iter().copied()).collect()
    }

    /// Number of leaf cards (each a quad).
    pub fn leaf_cards(&self) -> usize {
        self.foliage.indices.len() / 6
    }

    /// True if a ray from `p` toward the sun hits a trunk or branch (ignores leaves).
    pub fn capsule_shadowed(&self, p: glam::Vec3, to_sun: glam::Vec3) -> bool {
        self.capsules.iter().any(|c| c.ray_hits(p, to_sun))
    }

    /// True if the ray comes within `margin` metres of any trunk or branch surface: a
    /// conservative "might be shadowed", since the capsules sit inside the meshes.
    pub fn near_capsule_shadow(&self, p: glam::Vec3, to_sun: glam::Vec3, margin: f32) -> bool {
        self.capsules.iter().any(|c| c.ray_passes_within(p, to_sun, c.outer_radius + margin))
    }
}
