//! Small helpers for the intermediate textures and samplers the passes share.

/// An intermediate colour buffer that passes render into and sample from.
pub struct ColorTarget {
    /// The texture.
    pub texture: wgpu::Texture,
    /// A view of `texture`.
    pub view: wgpu::TextureView,
}

impl ColorTarget {
    /// A renderable, sampleable, copyable target (at least 1×1).
    pub fn new(device: &wgpu::Device, label: &str, width: u32, height: u32, format: wgpu::TextureFormat) -> Self {
        Self::with_usage(device, label, (width, height), format, wgpu::TextureUsages::RENDER_ATTACHMENT)
    }

    /// A target compute passes write as storage (and others sample and copy), at least
    /// 1×1. Not renderable: Rgba32Float is not, on every backend.
    pub fn storage(device: &wgpu::Device, label: &str, width: u32, height: u32, format: wgpu::TextureFormat) -> Self {
        Self::with_usage(device, label, (width, height), format, wgpu::TextureUsages::STORAGE_BINDING)
    }

    /// The same with `layers` layers (a spare where [`crate::gpu::array_layers`] needs
    /// one), viewed as one array.
    pub fn storage_layers(
        device: &wgpu::Device,
        label: &str,
        side: u32,
        layers: u32,
        format: wgpu::TextureFormat,
    ) -> Self {
        let side = side.max(1);
        let layers = crate::gpu::array_layers(side, side, layers);
        let mut t = Self::layered(device, label, (side, side, layers), format, wgpu::TextureUsages::STORAGE_BINDING);
        t.view = t.texture.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        t
    }

    fn with_usage(
        device: &wgpu::Device,
        label: &str,
        (width, height): (u32, u32),
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> Self {
        Self::layered(device, label, (width, height, 1), format, usage)
    }

    fn layered(
        device: &wgpu::Device,
        label: &str,
        (width, height, layers): (u32, u32, u32),
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: width.max(1), height: height.max(1), depth_or_array_layers: layers },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: usage
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        ColorTarget { texture, view }
    }

    /// Width and height in texels.
    pub fn size(&self) -> (u32, u32) {
        (self.texture.width(), self.texture.height())
    }

    /// An Rgba16Float target filled from RGBA f32 values, rows top to bottom: how a
    /// caller hands its own image (an occlusion mask, an in-scatter buffer) to a pass.
    pub fn from_rgba(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        label: &str,
        width: u32,
        height: u32,
        rgba: &[f32],
    ) -> Self {
        assert_eq!(
            rgba.len(),
            (width * height * 4) as usize,
            "from_rgba: {width}x{height} needs that many RGBA texels"
        );
        let t = ColorTarget::new(device, label, width, height, wgpu::TextureFormat::Rgba16Float);
        let bytes: Vec<u8> = rgba.iter().flat_map(|v| half::f16::from_f32(*v).to_le_bytes()).collect();
        queue.write_texture(
            t.texture.as_image_copy(),
            &bytes,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(width * 8), rows_per_image: Some(height) },
            t.texture.size(),
        );
        t
    }
}

/// Bilinear filtering with clamp-to-edge addressing.
pub fn linear_clamp_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("linear clamp"),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}

/// One `T` of per-pass parameters, rewritten each frame, in a small buffer that can be
/// bound as a read-only storage buffer ([`params_entry`]) or a uniform buffer
/// ([`uniform_params_entry`]).
///
/// Why storage by default: lavapipe (Mesa 22.3, the CI's and many headless users'
/// driver) "inlines" uniform-buffer values that reach a loop bound or a branch: at every
/// draw it recompiles the fragment shader with the current values as constants and never
/// frees the old one. The volumetric march (its sample count is a loop bound) leaked a
/// new JIT-compiled shader, about 1.3 MB, per frame. Storage-buffer loads are never
/// inlined, but lavapipe loads them per pixel and lane in fragment shaders, where a
/// uniform is loaded once. So a pass whose shader branches on none of its parameters
/// binds them as a uniform; `tests/shaders.rs` finds any condition that depends on
/// uniforms alone.
pub struct Params<T> {
    /// The storage buffer.
    pub buffer: wgpu::Buffer,
    _marker: std::marker::PhantomData<T>,
}

impl<T: bytemuck::Pod> Params<T> {
    /// A buffer the size of one `T`.
    pub fn new(device: &wgpu::Device, label: &str) -> Self {
        Params {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: std::mem::size_of::<T>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            _marker: std::marker::PhantomData,
        }
    }

    /// Queues a write of `value`.
    pub fn write(&self, queue: &wgpu::Queue, value: &T) {
        queue.write_buffer(&self.buffer, 0, bytemuck::bytes_of(value));
    }
}

/// Begins a render pass that clears (or loads) one colour attachment.
pub fn color_pass<'a>(
    enc: &'a mut wgpu::CommandEncoder,
    label: &str,
    target: &'a wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
    ts: Option<wgpu::RenderPassTimestampWrites<'a>>,
) -> wgpu::RenderPass<'a> {
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: ts,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// The layout entry of a [`Params`] buffer read as a read-only storage buffer.
pub fn params_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    params_entry_of(binding, wgpu::BufferBindingType::Storage { read_only: true })
}

/// The layout entry of a [`Params`] buffer read as a uniform buffer, for a shader with
/// no condition on the parameters alone.
pub fn uniform_params_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    params_entry_of(binding, wgpu::BufferBindingType::Uniform)
}

fn params_entry_of(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
        count: None,
    }
}
