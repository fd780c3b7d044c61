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
