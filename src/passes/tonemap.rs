//! Tonemap pass. In: `hdr`, frame uniforms (exposure). Out: the display target
//! (an sRGB format: a PNG's texture, or the window's surface).

use super::{entry, fullscreen_pipeline, pipeline_layout, FrameBindings};

pub struct TonemapPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    group: Option<wgpu::BindGroup>,
    pub format: wgpu::TextureFormat,
}

impl TonemapPass {
    pub fn new(device: &wgpu::Device, frame: &FrameBindings, format: wgpu::TextureFormat) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tonemap"),
            entries: &[entry::float_texture(0)],
        });
        let pl = pipeline_layout(device, "tonemap", &[&frame.layout, &layout]);
        let module = crate::shaders::create(device, "tonemap");
        let pipeline = fullscreen_pipeline(device, "tonemap", &module, &pl, "fs_main", format, None);
        TonemapPass { pipeline, layout, group: None, format }
    }

    pub fn bind(&mut self, device: &wgpu::Device, hdr: &wgpu::TextureView) {
        self.group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(hdr) }],
        }));
    }

    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &FrameBindings,
        target: &wgpu::TextureView,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("tonemap"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &frame.group, &[]);
        pass.set_bind_group(1, self.group.as_ref().expect("TonemapPass::bind first"), &[]);
        pass.draw(0..3, 0..1);
    }
}
