//! Depth readback where the backend cannot copy a depth texture to a buffer (GL lacks
//! `DEPTH_TEXTURE_AND_BUFFER_COPIES`). In: a depth texture. Out: its values as f32 bits
//! in an R32Uint texture, which reads back everywhere.

use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::{entry, targets};
use crate::gpu::readback::{try_read_layer, try_read_texture, Image};
use crate::gpu::{GpuContext, GpuError};

/// Reads mip 0 of layer `layer` of a layered depth texture (made with
/// [`crate::gpu::array_layers`], as the shadow maps are) as f32 values: directly where
/// the backend can copy depth textures, through an R32Uint copy where it cannot.
pub fn read_depth(ctx: &GpuContext, texture: &wgpu::Texture, layer: u32) -> Result<Image, GpuError> {
    let flags = ctx.adapter.get_downlevel_capabilities().flags;
    if flags.contains(wgpu::DownlevelFlags::DEPTH_TEXTURE_AND_BUFFER_COPIES) {
        return try_read_layer(&ctx.device, &ctx.queue, texture, layer);
    }
    let device = &ctx.device;
    let desc = FullscreenDesc {
        label: "depth copy",
        module: "depth_copy",
        entries: &[entry::texture(
            0,
            wgpu::TextureSampleType::Float { filterable: false },
            wgpu::TextureViewDimension::D2Array,
        )],
        targets: &[Some(wgpu::TextureFormat::R32Uint.into())],
        fragment: "fs_main",
        frame: None,
    };
    let mut pass = FullscreenPass::new(device, &desc).with_variant(device, &desc, &[("LAYER", layer as f64)]);
    pass.variant = 1;
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        aspect: wgpu::TextureAspect::DepthOnly,
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    pass.bind(device, &[wgpu::BindingResource::TextureView(&view)]);
    let copy = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("depth copy"),
        size: wgpu::Extent3d { depth_or_array_layers: 1, ..texture.size() },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Uint,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let target = copy.create_view(&Default::default());
    let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("depth copy") });
    {
        let mut r = targets::color_pass(&mut enc, "depth copy", &target, wgpu::LoadOp::Clear(wgpu::Color::BLACK), None);
        pass.draw(&mut r, None);
    }
    ctx.queue.submit([enc.finish()]);
    try_read_texture(device, &ctx.queue, &copy)
}

/// Draws a single-layer depth texture into layer 0 of a two-layer Depth32Float array,
/// texel for texel: how the library hands an application's one shadow map to readers
/// that bind arrays, on GL, which fixes a one-layer texture as `TEXTURE_2D` and cannot
/// view it as an array (nor copy every depth format).
pub struct DepthToArray {
    pipeline: wgpu::RenderPipeline,
    group: wgpu::BindGroup,
    /// The array: layer 0 the copy, layer 1 a spare ([`crate::gpu::array_layers`]).
    pub array: wgpu::Texture,
    layer: wgpu::TextureView,
}

impl DepthToArray {
    /// The pipeline, the array for `source`'s size, and the bindings of `source`.
    pub fn new(device: &wgpu::Device, source: &wgpu::Texture) -> Self {
        let module = crate::shaders::create(device, "depth_copy");
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("depth to array"),
            entries: &[entry::texture(
                0,
                wgpu::TextureSampleType::Float { filterable: false },
                wgpu::TextureViewDimension::D2,
            )],
        });
        let pl = super::pipeline_layout(device, "depth to array", &[&layout]);
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("depth to array"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                buffers: &[],
                compilation_options: Default::default(),
            },
            primitive: Default::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: super::shadow::FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_to_layer"),
                targets: &[],
                compilation_options: Default::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        // The source's own size: its uv is the readers'.
        let layers = crate::gpu::array_layers(source.width(), source.height(), 1);
        let array = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map as an array"),
            size: wgpu::Extent3d { depth_or_array_layers: layers, ..source.size() },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: super::shadow::FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let layer = array.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2),
            array_layer_count: Some(1),
            ..Default::default()
        });
        let view = source
            .create_view(&wgpu::TextureViewDescriptor { aspect: wgpu::TextureAspect::DepthOnly, ..Default::default() });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("depth to array"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) }],
        });
        DepthToArray { pipeline, group, array, layer }
    }

    /// Records the draw of the source into layer 0.
    pub fn record(&self, enc: &mut wgpu::CommandEncoder) {
        let mut pass = super::shadow::depth_pass(enc, "depth to array", &self.layer, 1.0, None);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.draw(0..3, 0..1);
    }
}
