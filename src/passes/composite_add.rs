//! Additive composite. In: `hdr`, low-resolution shafts, a scale (the view-angle fade).
//! Out: `hdr` + shafts (before the tonemap) into the technique's own target, so `hdr`
//! stays untouched for other techniques (split screen), and the full-resolution
//! `shafts` buffer.

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, Params};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CompositeParams {
    pub scale: f32,
    pub _pad: [f32; 3],
}

pub struct CompositeAddPass {
    pass: FullscreenPass,
    pub params: Params<CompositeParams>,
}

impl CompositeAddPass {
    pub fn new(device: &wgpu::Device, hdr: wgpu::TextureFormat, shafts: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "composite add",
                module: "composite_add",
                entries: &[
                    entry::float_texture(0),
                    entry::sampler(1, wgpu::SamplerBindingType::Filtering),
                    params_entry(2),
                    entry::texture(
                        3,
                        wgpu::TextureSampleType::Float { filterable: false },
                        wgpu::TextureViewDimension::D2,
                    ),
                ],
                targets: &[Some(hdr.into()), Some(shafts.into())],
                frame: None,
                fragment: "fs_main",
            },
        );
        CompositeAddPass { pass, params: Params::new(device, "composite params") }
    }

    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        source: &wgpu::TextureView,
        linear_clamp: &wgpu::Sampler,
        hdr: &wgpu::TextureView,
    ) {
        let resources = [
            wgpu::BindingResource::TextureView(source),
            wgpu::BindingResource::Sampler(linear_clamp),
            self.params.buffer.as_entire_binding(),
            wgpu::BindingResource::TextureView(hdr),
        ];
        self.pass.bind(device, &resources);
    }

    /// Records the pass: writes `composited` = hdr + shafts, and `shafts`.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        composited: &wgpu::TextureView,
        shafts: &wgpu::TextureView,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let attachment = |view, load| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
            })
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("composite add"),
            color_attachments: &[
                attachment(composited, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)),
                attachment(shafts, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)),
            ],
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.pass.draw(&mut pass, None);
    }
}
