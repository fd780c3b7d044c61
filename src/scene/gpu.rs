//! The scene's GPU copy: vertex and index buffers and the material texture array.

use super::{textures, Mesh, Scene};
use wgpu::util::DeviceExt;

/// One mesh on the GPU: its vertex and index buffers.
pub struct MeshBuffers {
    /// The mesh's [`super::Vertex`] array.
    pub vertices: wgpu::Buffer,
    /// Its triangle-list indices, u32.
    pub indices: wgpu::Buffer,
    /// Number of indices in `indices`.
    pub index_count: u32,
}

impl MeshBuffers {
    fn new(device: &wgpu::Device, mesh: &Mesh, label: &str) -> Option<Self> {
        if mesh.indices.is_empty() {
            return None;
        }
        Some(MeshBuffers {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(&mesh.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: mesh.indices.len() as u32,
        })
    }

    /// Binds the buffers and draws the whole mesh, one instance.
    pub fn draw<'a>(&'a self, pass: &mut wgpu::RenderPass<'a>) {
        self.draw_with(pass, &self.indices);
    }

    /// Draws with another ordering of the same indices.
    pub fn draw_with<'a>(&'a self, pass: &mut wgpu::RenderPass<'a>, indices: &'a wgpu::Buffer) {
        self.draw_first(pass, indices, self.index_count);
    }

    /// Draws the first `count` of another list of this mesh's indices (a subset).
    pub fn draw_first<'a>(&'a self, pass: &mut wgpu::RenderPass<'a>, indices: &'a wgpu::Buffer, count: u32) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..count, 0, 0..1);
    }
}

/// A scene's GPU copy: its meshes, the foliage's order for the shadow pass, and the
/// material textures.
pub struct SceneGpu {
    /// The solid geometry; `None` when the scene has none.
    pub opaque: Option<MeshBuffers>,
    /// The alpha-tested leaf cards; `None` when the scene has none.
    pub foliage: Option<MeshBuffers>,
    /// Foliage indices sorted nearest-to-the-sun first, for the shadow pass.
    pub foliage_shadow_order: Option<wgpu::Buffer>,
    /// The same order on the CPU, which cascades cull their share of ([`crate::passes::shadow`]).
    pub foliage_order: Vec<u32>,
    /// The sun direction that order was made for.
    sorted_for: glam::Vec3,
    /// The material texture array, one layer per [`super::layer`] constant.
    pub materials: wgpu::TextureView,
    /// Repeating, trilinear sampler for `materials`.
    pub material_sampler: wgpu::Sampler,
    /// The same, taking the nearest mip level and texel: the casters' alpha test
    /// (shaders/shadow.wgsl `caster_alpha`).
    pub caster_sampler: wgpu::Sampler,
    /// Whether any vertex asks for a wrap mode other than repeat (glTF's clamp or
    /// mirror): only then do the shaders pay for `material_texel`'s wrapping.
    pub wrap_modes: bool,
}

impl SceneGpu {
    /// Uploads `scene`'s meshes; `materials` comes from [`upload_materials`].
    pub fn new(device: &wgpu::Device, scene: &Scene, materials: wgpu::TextureView) -> Self {
        SceneGpu {
            opaque: MeshBuffers::new(device, &scene.opaque, "opaque"),
            foliage: MeshBuffers::new(device, &scene.foliage, "foliage"),
            foliage_shadow_order: (!scene.foliage.indices.is_empty()).then(|| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("foliage shadow order"),
                    size: (scene.foliage.indices.len() * 4) as u64,
                    usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            }),
            foliage_order: Vec::new(),
            sorted_for: glam::Vec3::ZERO,
            materials,
            material_sampler: material_sampler(
                device,
                "materials",
                wgpu::FilterMode::Linear,
                wgpu::MipmapFilterMode::Linear,
            ),
            caster_sampler: material_sampler(
                device,
                "caster alpha",
                wgpu::FilterMode::Nearest,
                wgpu::MipmapFilterMode::Nearest,
            ),
            wrap_modes: [&scene.opaque, &scene.foliage].iter().flat_map(|m| &m.vertices).any(|v| v.layer >> 24 != 0),
        }
    }
}

impl SceneGpu {
    /// Re-sorts the shadow pass's leaf order when the sun has moved by more than a few
    /// degrees since the last sort; the order only steers early depth rejection, so it
    /// need not be exact.
    pub fn sort_foliage_for_sun(&mut self, queue: &wgpu::Queue, scene: &Scene, to_sun: glam::Vec3) {
        let Some(buffer) = &self.foliage_shadow_order else {
            return;
        };
        if self.sorted_for.dot(to_sun) > 3f32.to_radians().cos() {
            return;
        }
        self.foliage_order = scene.foliage_indices_toward(to_sun);
        queue.write_buffer(buffer, 0, bytemuck::cast_slice(&self.foliage_order));
        self.sorted_for = to_sun;
    }
}

fn material_sampler(
    device: &wgpu::Device,
    label: &str,
    filter: wgpu::FilterMode,
    mipmap_filter: wgpu::MipmapFilterMode,
) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: filter,
        min_filter: filter,
        mipmap_filter,
        anisotropy_clamp: 1,
        ..Default::default()
    })
}

/// Uploads the generated material layers, then a scene's own (`extra`, base levels),
/// with their full mip chains.
pub fn upload_materials(device: &wgpu::Device, queue: &wgpu::Queue, extra: &[Vec<[u8; 4]>]) -> wgpu::TextureView {
    let set = textures::generate_with(extra);
    let layers = set.layers.len() as u32;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("materials"),
        size: wgpu::Extent3d {
            width: set.size,
            height: set.size,
            depth_or_array_layers: crate::gpu::array_layers(set.size, set.size, layers),
        },
        mip_level_count: set.mip_count(),
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (layer, chain) in set.layers.iter().enumerate() {
        for (mip, texels) in chain.iter().enumerate() {
            let size = (set.size >> mip).max(1);
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: mip as u32,
                    origin: wgpu::Origin3d { x: 0, y: 0, z: layer as u32 },
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(texels),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(size * 4), rows_per_image: Some(size) },
                wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
            );
        }
    }
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}
