//! The scene's GPU copy: vertex and index buffers and the material texture array.

use crate::scene::{textures, Mesh, Scene};
use wgpu::util::DeviceExt;

pub struct MeshBuffers {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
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

    pub fn draw<'a>(&'a self, pass: &mut wgpu::RenderPass<'a>) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}

pub struct SceneGpu {
    pub opaque: Option<MeshBuffers>,
    pub foliage: Option<MeshBuffers>,
    pub materials: wgpu::TextureView,
    pub material_sampler: wgpu::Sampler,
}

impl SceneGpu {
    pub fn new(device: &wgpu::Device, scene: &Scene, materials: wgpu::TextureView) -> Self {
        SceneGpu {
            opaque: MeshBuffers::new(device, &scene.opaque, "opaque"),
            foliage: MeshBuffers::new(device, &scene.foliage, "foliage"),
            materials,
            material_sampler: material_sampler(device),
        }
    }
}

fn material_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("materials"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        anisotropy_clamp: 1,
        ..Default::default()
    })
}

/// Uploads the generated material layers with their full mip chains.
pub fn upload_materials(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::TextureView {
    let set = textures::generate();
    let layers = set.layers.len() as u32;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("materials"),
        size: wgpu::Extent3d {
            width: set.size,
            height: set.size,
            depth_or_array_layers: layers,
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
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: 0,
                        z: layer as u32,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(texels),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(size * 4),
                    rows_per_image: Some(size),
                },
                wgpu::Extent3d {
                    width: size,
                    height: size,
                    depth_or_array_layers: 1,
                },
            );
        }
    }
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}
