//! Vertex format and mesh builders shared by all scenes.

use glam::{Vec2, Vec3};

/// One mesh vertex, laid out as the shaders' vertex input (see [`Vertex::ATTRIBUTES`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// World-space position, metres.
    pub position: [f32; 3],
    /// Unit surface normal, world space.
    pub normal: [f32; 3],
    /// Texture coordinates; the materials repeat, so values beyond 0..1 tile.
    pub uv: [f32; 2],
    /// Texture-array layer (see [`super::layer`]) in the low 24 bits; above them the
    /// texture's wrap modes ([`wrap`]): bits 24–25 along u, 26–27 along v.
    pub layer: u32,
    /// 0 on rigid geometry, up to 1 on leaf tips: how much wind may move this vertex.
    pub sway: f32,
    /// Fraction of the sky this surface sees, scaling its ambient light: 1 outdoors,
    /// near 0 inside the closed room.
    pub sky_view: f32,
    /// Emitted radiance, linear RGB, HDR units (kcd/m²): 0 but for an imported file's
    /// `emissiveFactor`.
    pub emissive: [f32; 3],
}

/// Texture wrap modes packed above a vertex's layer (glTF's sampler `wrapS`/`wrapT`).
pub mod wrap {
    /// Tile (the built-in materials, glTF's default).
    pub const REPEAT: u32 = 0;
    /// Hold the edge texel.
    pub const CLAMP: u32 = 1;
    /// Tile, every other copy mirrored.
    pub const MIRROR: u32 = 2;

    /// `layer` with wrap modes `u` and `v`.
    pub const fn pack(layer: u32, u: u32, v: u32) -> u32 {
        layer | (u << 24) | (v << 26)
    }
}

impl Vertex {
    /// Shader locations 0 to 6: position, normal, uv, layer, sway, sky_view, emissive.
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 7] = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Uint32, 4 => Float32, 5 => Float32, 6 => Float32x3];

    /// The vertex buffer layout: [`Vertex::ATTRIBUTES`], one vertex per step.
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &Self::ATTRIBUTES,
        }
    }
}

/// An axis-aligned bounding box, world space, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The smallest corner.
    pub min: Vec3,
    /// The largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box that contains nothing: min at +∞, max at -∞, so any union or growth replaces it.
    pub const EMPTY: Aabb = Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    /// The smallest box containing both boxes.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    /// The smallest box containing this one and the point `p`.
    pub fn grow(&self, p: Vec3) -> Aabb {
        Aabb { min: self.min.min(p), max: self.max.max(p) }
    }

    /// Whether the box is empty, as [`Aabb::EMPTY`] is (min above max; only x is checked).
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// The eight corners, x changing fastest, then y, then z.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
}

/// A cylinder with spherical caps from `a` to `b`: the CPU stand-in for a trunk or branch.
#[derive(Clone, Copy, Debug)]
pub struct Capsule {
    /// One end of the segment, metres.
    pub a: Vec3,
    /// The other end of the segment, metres.
    pub b: Vec3,
    /// Inscribed in the (tapered) mesh everywhere: a ray within it surely hits.
    pub radius: f32,
    /// Encloses the mesh everywhere: a ray beyond it surely misses.
    pub outer_radius: f32,
}

impl Capsule {
    /// Whether the ray `p + t*dir` (t > 0, `dir` unit) passes within `radius` of the segment.
    pub fn ray_hits(&self, p: Vec3, dir: Vec3) -> bool {
        self.ray_passes_within(p, dir, self.radius)
    }

    /// Whether the ray passes within `radius` of the segment.
    pub fn ray_passes_within(&self, p: Vec3, dir: Vec3, radius: f32) -> bool {
        // Closest approach between the ray and the segment, by sampling the segment
        // parameter densely: exact enough for a test oracle and free of special cases.
        let steps = 64;
        (0..=steps).any(|i| {
            let q = self.a.lerp(self.b, i as f32 / steps as f32);
            let t = (q - p).dot(dir);
            t > 0.0 && (p + dir * t - q).length() < radius
        })
    }
}

/// A triangle mesh that the builders below append to.
#[derive(Clone)]
pub struct Mesh {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle-list indices into `vertices`, three per triangle, counter-clockwise seen
    /// from the front.
    pub indices: Vec<u32>,
    /// The `sky_view` given to vertices added from now on.
    pub sky_view: f32,
}

impl Default for Mesh {
    fn default() -> Self {
        Mesh { vertices: Vec::new(), indices: Vec::new(), sky_view: 1.0 }
    }
}

impl Mesh {
    /// The box around all vertices ([`Aabb::EMPTY`] when there are none).
    pub fn bounds(&self) -> Aabb {
        self.vertices.iter().fold(Aabb::EMPTY, |b, v| b.grow(Vec3::from(v.position)))
    }

    fn push(&mut self, p: Vec3, n: Vec3, uv: Vec2, layer: u32, sway: f32) -> u32 {
        let sky_view = self.sky_view;
        self.vertices.push(Vertex {
            position: p.to_array(),
            normal: n.to_array(),
            uv: uv.to_array(),
            layer,
            sway,
            sky_view,
            emissive: [0.0; 3],
        });
        self.vertices.len() as u32 - 1
    }

    /// A quad from corner `o` spanned by `u` and `v`; its normal is u × v.
    pub fn add_quad(&mut self, o: Vec3, u: Vec3, v: Vec3, uv_scale: Vec2, layer: u32) {
        let n = u.cross(v).normalize();
        self.add_quad_with(o, u, v, n, uv_scale, layer, [0.0; 4]);
    }

    /// [`Mesh::add_quad`] with an explicit normal `n` and each corner's `sway`, in the order
    /// `o`, `o + u`, `o + u + v`, `o + v`.
    #[allow(clippy::too_many_arguments)]
    pub fn add_quad_with(&mut self, o: Vec3, u: Vec3, v: Vec3, n: Vec3, uv_scale: Vec2, layer: u32, sway: [f32; 4]) {
        let base = self.push(o, n, Vec2::ZERO, layer, sway[0]);
        self.push(o + u, n, Vec2::new(uv_scale.x, 0.0), layer, sway[1]);
        self.push(o + u + v, n, uv_scale, layer, sway[2]);
        self.push(o + v, n, Vec2::new(0.0, uv_scale.y), layer, sway[3]);
        self.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// An axis-aligned box with outward faces, textured in metres / `tile`.
    pub fn add_box(&mut self, min: Vec3, max: Vec3, tile: f32, layer: u32) {
        let d = max - min;
        let (x, y, z) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
        let s = |a: f32, b: f32| Vec2::new(a / tile, b / tile);
        self.add_quad(min, y, x, s(d.y, d.x), layer); // -z
        self.add_quad(min + z, x, y, s(d.x, d.y), layer); // +z
        self.add_quad(min, z, y, s(d.z, d.y), layer); // -x
        self.add_quad(min + x, y, z, s(d.y, d.z), layer); // +x
        self.add_quad(min, x, z, s(d.x, d.z), layer); // -y
        self.add_quad(min + y, z, x, s(d.z, d.x), layer); // +y
    }

    /// A tapered open cylinder from `a` (radius `ra`) to `b` (radius `rb`), plus a cap at `b`.
    pub fn add_cylinder(&mut self, a: Vec3, b: Vec3, ra: f32, rb: f32, sides: u32, layer: u32) {
        let axis = (b - a).normalize();
        let helper = if axis.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
        let t = axis.cross(helper).normalize();
        let bt = axis.cross(t);
        let len = (b - a).length();
        let base = self.vertices.len() as u32;
        for i in 0..=sides {
            let phi = i as f32 / sides as f32 * std::f32::consts::TAU;
            let radial = t * phi.cos() + bt * phi.sin();
            // Tilt the normal for the taper so lighting follows the cone's surface.
            let n = (radial + axis * ((ra - rb) / len)).normalize();
            let u = i as f32 / sides as f32 * 2.0;
            self.push(a + radial * ra, n, Vec2::new(u, 0.0), layer, 0.0);
            self.push(b + radial * rb, n, Vec2::new(u, len / 1.5), layer, 0.0);
        }
        for i in 0..sides {
            let k = base + i * 2;
            self.indices.extend_from_slice(&[k, k + 2, k + 1, k + 1, k + 2, k + 3]);
        }
        let centre = self.push(b, axis, Vec2::ZERO, layer, 0.0);
        for i in 0..sides {
            let k = base + i * 2 + 1;
            self.indices.extend_from_slice(&[k, k + 2, centre]);
        }
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_winding_faces_outward() {
        let mut m = Mesh::default();
        m.add_cylinder(Vec3::ZERO, Vec3::Y * 2.0, 0.5, 0.4, 8, 0);
        for tri in m.indices.chunks(3) {
            let p: Vec<Vec3> = tri.iter().map(|&i| Vec3::from(m.vertices[i as usize].position)).collect();
            let face_n = (p[1] - p[0]).cross(p[2] - p[0]);
            let vn = Vec3::from(m.vertices[tri[0] as usize].normal);
            assert!(face_n.dot(vn) > 0.0, "inward triangle {tri:?}");
        }
    }

    #[test]
    fn box_faces_point_outward() {
        let mut m = Mesh::default();
        m.add_box(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), 1.0, 0);
        let centre = Vec3::new(0.5, 1.0, 1.5);
        for tri in m.indices.chunks(3) {
            let p: Vec<Vec3> = tri.iter().map(|&i| Vec3::from(m.vertices[i as usize].position)).collect();
            let face_n = (p[1] - p[0]).cross(p[2] - p[0]);
            assert!(face_n.dot(p[0] - centre) > 0.0);
        }
    }

    #[test]
    fn capsule_ray_test() {
        let c = Capsule { a: Vec3::ZERO, b: Vec3::Y * 5.0, radius: 0.3, outer_radius: 0.3 };
        assert!(c.ray_hits(Vec3::new(-3.0, 0.1, 0.0), Vec3::new(1.0, 0.2, 0.0).normalize()));
        assert!(!c.ray_hits(Vec3::new(-3.0, 0.1, 2.0), Vec3::new(1.0, 0.2, 0.0).normalize()));
        assert!(!c.ray_hits(Vec3::new(3.0, 0.1, 0.0), Vec3::new(1.0, 0.2, 0.0).normalize()));
    }
}
