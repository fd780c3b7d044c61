//! A closed dark room with one window in the north wall and a gap for a door in the
//! east wall: the classic light-shaft setup. The room spans z = 4..22 so that the
//! default camera (z = 18, looking north) stands inside it facing the window.

use super::{avenue, layer, Aabb, Mesh, Scene};
use crate::settings::SceneKind;
use glam::Vec3;

/// The room's inside, smallest corner, metres: the floor at y = 0, the north wall's inner
/// face at z = 4.
pub const ROOM_MIN: Vec3 = Vec3::new(-5.0, 0.0, 4.0);
/// The room's inside, largest corner, metres: the ceiling at y = 4.5, the south wall's
/// inner face at z = 22.
pub const ROOM_MAX: Vec3 = Vec3::new(5.0, 4.5, 22.0);
/// The walls' thickness, metres (outward from the inside faces).
pub const WALL: f32 = 0.3;
/// The window's opening in the north wall: its x range, metres.
pub const WINDOW_X: (f32, f32) = (-1.25, 1.25);
/// The window's opening: its y range, sill to lintel, metres.
pub const WINDOW_Y: (f32, f32) = (1.6, 3.4);
/// The door gap in the east wall: its z range, metres.
pub const DOOR_Z: (f32, f32) = (13.0, 14.2);
/// The door gap: its y range, floor to lintel, metres.
pub const DOOR_Y: (f32, f32) = (0.0, 2.2);

/// The window room on the shared ground: no foliage and no capsules; [`Scene::build`]
/// fills in the bounds.
pub fn build() -> Scene {
    let mut m = Mesh::default();
    avenue::add_ground(&mut m);
    let (a, b) = (ROOM_MIN, ROOM_MAX);
    let t = 1.0;
    let wall = layer::WALL;
    // Inside the closed room almost no sky is seen: ambient light only through the openings.
    m.sky_view = 0.08;
    // Floor slab just above the ground and the ceiling.
    m.add_box(Vec3::new(a.x, -0.01, a.z), Vec3::new(b.x, 0.01, b.z), t, wall);
    m.add_box(Vec3::new(a.x - WALL, b.y, a.z - WALL), Vec3::new(b.x + WALL, b.y + WALL, b.z + WALL), t, wall);
    // South and west walls are solid.
    m.add_box(Vec3::new(a.x - WALL, 0.0, b.z), Vec3::new(b.x + WALL, b.y, b.z + WALL), t, wall);
    m.add_box(Vec3::new(a.x - WALL, 0.0, a.z), Vec3::new(a.x, b.y, b.z), t, wall);
    // North wall: four boxes around the window opening.
    let (z0, z1) = (a.z - WALL, a.z);
    m.add_box(Vec3::new(a.x - WALL, 0.0, z0), Vec3::new(WINDOW_X.0, b.y, z1), t, wall);
    m.add_box(Vec3::new(WINDOW_X.1, 0.0, z0), Vec3::new(b.x + WALL, b.y, z1), t, wall);
    m.add_box(Vec3::new(WINDOW_X.0, 0.0, z0), Vec3::new(WINDOW_X.1, WINDOW_Y.0, z1), t, wall);
    m.add_box(Vec3::new(WINDOW_X.0, WINDOW_Y.1, z0), Vec3::new(WINDOW_X.1, b.y, z1), t, wall);
    // East wall with the door gap.
    let (x0, x1) = (b.x, b.x + WALL);
    m.add_box(Vec3::new(x0, 0.0, a.z), Vec3::new(x1, b.y, DOOR_Z.0), t, wall);
    m.add_box(Vec3::new(x0, 0.0, DOOR_Z.1), Vec3::new(x1, b.y, b.z), t, wall);
    m.add_box(Vec3::new(x0, DOOR_Y.1, DOOR_Z.0), Vec3::new(x1, b.y, DOOR_Z.1), t, wall);
    Scene {
        kind: SceneKind::Window,
        opaque: m,
        foliage: Mesh::default(),
        capsules: Vec::new(),
        bounds: Aabb::EMPTY,
        casters: Aabb::EMPTY,
        material_layers: Vec::new(),
    }
}
