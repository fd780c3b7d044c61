//! One module per pass. Each names its inputs and outputs in its doc comment and owns
//! its pipelines; the techniques ([`crate::shafts`]) and the frame
//! ([`crate::render::Renderer`], [`crate::LightShafts`]) run them in order.

pub mod atmosphere;
pub mod bilateral;
pub mod compute;
pub mod depth_copy;
pub mod epipolar;
pub mod forward;
pub mod fullscreen;
pub mod gauss5;
pub mod light_shadow;
pub mod linear_depth;
pub mod occlusion;
pub mod radial_blur;
pub mod radial_kernel;
pub mod radial_lights;
pub mod resolve;
pub mod shadow;
pub mod shadow_moments;
pub mod targets;
pub mod temporal;
pub mod volumetric;
pub mod work;

/// Bind group 0, shared by every pass: the frame uniforms, bound twice (below), the
/// haze's tiling noise volume
/// ([`crate::atmosphere::noise`]) with its repeating sampler, and the spot lights' shadow
/// maps ([`light_shadow`]) with their comparison sampler. The maps live here, not in each
/// pass's group, because the forward pass and every medium read them alike.
///
/// The frame buffer is bound as a uniform buffer (binding 0, `frame` in the shaders) and
/// as a read-only storage buffer (binding 5, `frame_branch`). lavapipe loads a uniform
/// once per draw but a storage value once per pixel and lane, which made every
/// full-screen pass several times slower; yet it recompiles, and leaks, any shader with a
/// branch or loop bound that depends on uniforms alone (see [`targets::Params`]). So the
/// shaders read their values from `frame` and their conditions from `frame_branch`, and
/// `tests/shaders.rs` finds any condition that would be inlined.
pub struct FrameBindings {
    /// The layout every pipeline's group 0 uses.
    pub layout: wgpu::BindGroupLayout,
    /// The bind group of `buffer`, the noise and the light maps.
    pub group: wgpu::BindGroup,
    /// The frame's uniforms ([`crate::frame::FrameUniforms`]), rewritten each frame.
    pub buffer: wgpu::Buffer,
    /// The haze's noise volume, made once.
    pub noise: wgpu::Texture,
    noise_view: wgpu::TextureView,
    noise_sampler: wgpu::Sampler,
    light_sampler: wgpu::Sampler,
    /// The physical atmosphere's tables; the group binds the sky view and the aerial
    /// perspective.
    pub atmosphere: atmosphere::AtmosphereLuts,
}

impl FrameBindings {
    /// The buffer, the noise volume (uploaded through `queue`), their layout and group.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: std::mem::size_of::<crate::frame::FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let all = wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE;
        let float_texture = |binding, view_dimension| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: all,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension,
                multisampled: false,
            },
            count: None,
        };
        let frame_entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: all,
            ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[
                frame_entry(0, wgpu::BufferBindingType::Uniform),
                frame_entry(5, wgpu::BufferBindingType::Storage { read_only: true }),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: all,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D3,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: all,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: all,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: all,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                float_texture(6, wgpu::TextureViewDimension::D2),
                float_texture(7, wgpu::TextureViewDimension::D3),
                wgpu::BindGroupLayoutEntry {
                    binding: 8,
                    visibility: all,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let noise = noise_volume(device, queue);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("haze noise"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        // Reversed Z: a receiver is lit where its depth is at least the nearest caster's.
        let light_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("light shadows"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::GreaterEqual),
            ..Default::default()
        });
        let noise_view = noise.create_view(&Default::default());
        let placeholder = light_shadow::placeholder_maps(device);
        let atmosphere = atmosphere::AtmosphereLuts::new(device);
        let group =
            frame_group(device, &layout, &buffer, (&noise_view, &sampler), (&placeholder, &light_sampler), &atmosphere);
        FrameBindings { layout, group, buffer, noise, noise_view, noise_sampler: sampler, light_sampler, atmosphere }
    }

    /// Rebinds group 0 with a new array of light shadow maps (all layers, D2Array).
    pub fn bind_light_maps(&mut self, device: &wgpu::Device, maps: &wgpu::TextureView) {
        let noise = (&self.noise_view, &self.noise_sampler);
        self.group =
            frame_group(device, &self.layout, &self.buffer, noise, (maps, &self.light_sampler), &self.atmosphere);
    }
}

fn frame_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    buffer: &wgpu::Buffer,
    (noise, noise_sampler): (&wgpu::TextureView, &wgpu::Sampler),
    (light_maps, light_sampler): (&wgpu::TextureView, &wgpu::Sampler),
    atmosphere: &atmosphere::AtmosphereLuts,
) -> wgpu::BindGroup {
    use wgpu::BindingResource as R;
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("frame"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: R::TextureView(noise) },
            wgpu::BindGroupEntry { binding: 2, resource: R::Sampler(noise_sampler) },
            wgpu::BindGroupEntry { binding: 3, resource: R::TextureView(light_maps) },
            wgpu::BindGroupEntry { binding: 4, resource: R::Sampler(light_sampler) },
            wgpu::BindGroupEntry { binding: 5, resource: buffer.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 6, resource: R::TextureView(&atmosphere.sky_view.view) },
            wgpu::BindGroupEntry { binding: 7, resource: R::TextureView(&atmosphere.aerial.view) },
            wgpu::BindGroupEntry { binding: 8, resource: R::Sampler(&atmosphere.sampler) },
        ],
    })
}

/// The haze's noise volume ([`crate::atmosphere::noise::volume`]) as an R8 3D texture.
fn noise_volume(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::Texture {
    use crate::atmosphere::noise::{volume, SIZE};
    let side = SIZE as u32;
    let size = wgpu::Extent3d { width: side, height: side, depth_or_array_layers: side };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("haze noise"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::R8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let layout = wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(side), rows_per_image: Some(side) };
    queue.write_texture(texture.as_image_copy(), &volume(), layout, size);
    texture
}

/// Layout entry helpers: the passes only differ in which of these they list.
pub mod entry {
    /// A texture of a sample type and dimension, seen by fragment and compute stages.
    pub fn texture(
        binding: u32,
        sample_type: wgpu::TextureSampleType,
        dim: wgpu::TextureViewDimension,
    ) -> wgpu::BindGroupLayoutEntry {
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Texture { sample_type, view_dimension: dim, multisampled: false },
            count: None,
        }
    }

    /// The sun's shadow map, one layer per cascade, for comparisons.
    pub fn shadow_map(binding: u32) -> wgpu::BindGroupLayoutEntry {
        texture(binding, wgpu::TextureSampleType::Depth, wgpu::TextureViewDimension::D2Array)
    }

    /// The same map read as depths (`texture_2d_array<f32>`): GLSL cannot both load and
    /// compare through one binding.
    pub fn shadow_texels(binding: u32) -> wgpu::BindGroupLayoutEntry {
        texture(binding, wgpu::TextureSampleType::Float { filterable: false }, wgpu::TextureViewDimension::D2Array)
    }

    /// The `linear_depth` target (R32Uint holding f32 bits).
    pub fn linear_depth(binding: u32) -> wgpu::BindGroupLayoutEntry {
        texture(binding, wgpu::TextureSampleType::Uint, wgpu::TextureViewDimension::D2)
    }

    /// A storage buffer, read-only or read-write, seen by fragment and compute stages.
    pub fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }
    }

    /// A write-only 2D storage texture of `format`, seen by compute stages.
    pub fn storage_texture(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
        storage_texture_of(binding, format, wgpu::TextureViewDimension::D2)
    }

    /// A write-only storage texture of `format` and dimension `dim`, seen by compute stages.
    pub fn storage_texture_of(
        binding: u32,
        format: wgpu::TextureFormat,
        dim: wgpu::TextureViewDimension,
    ) -> wgpu::BindGroupLayoutEntry {
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: dim,
            },
            count: None,
        }
    }

    /// A filterable float 2D texture.
    pub fn float_texture(binding: u32) -> wgpu::BindGroupLayoutEntry {
        texture(binding, wgpu::TextureSampleType::Float { filterable: true }, wgpu::TextureViewDimension::D2)
    }

    /// A sampler of a binding type, seen by fragment and compute stages.
    pub fn sampler(binding: u32, ty: wgpu::SamplerBindingType) -> wgpu::BindGroupLayoutEntry {
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Sampler(ty),
            count: None,
        }
    }
}

/// A pipeline layout of the given groups, in order.
pub fn pipeline_layout(device: &wgpu::Device, label: &str, groups: &[&wgpu::BindGroupLayout]) -> wgpu::PipelineLayout {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().map(|g| Some(*g)).collect();
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &groups,
        immediate_size: 0,
    })
}
