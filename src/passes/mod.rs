//! One module per pass. Each names its inputs and outputs in its doc comment and owns
//! its pipelines; the techniques ([`crate::shafts`]) and the frame
//! ([`crate::render::Renderer`], [`crate::LightShafts`]) run them in order.

pub mod bilateral;
pub mod compute;
pub mod depth_copy;
pub mod epipolar;
pub mod forward;
pub mod fullscreen;
pub mod gauss5;
pub mod linear_depth;
pub mod occlusion;
pub mod radial_blur;
pub mod resolve;
pub mod shadow;
pub mod targets;
pub mod temporal;
pub mod volumetric;

/// Bind group 0, shared by every pass: the frame uniforms, in a read-only storage buffer
/// for the reason given on [`targets::Params`].
pub struct FrameBindings {
    /// The layout every pipeline's group 0 uses.
    pub layout: wgpu::BindGroupLayout,
    /// The bind group of `buffer`.
    pub group: wgpu::BindGroup,
    /// The frame's uniforms ([`crate::frame::FrameUniforms`]), rewritten each frame.
    pub buffer: wgpu::Buffer,
}

impl FrameBindings {
    /// The buffer, its layout and its bind group.
    pub fn new(device: &wgpu::Device) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: std::mem::size_of::<crate::frame::FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() }],
        });
        FrameBindings { layout, group, buffer }
    }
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
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D2,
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
