//! Tonemap pass. In: one of several HDR sources (the plain frame or a technique's
//! output), frame uniforms (exposure). Out: the display target (an sRGB format: a PNG's
//! texture, or the window's surface), optionally only a column range of it.

use super::{entry, fullscreen_pipeline, pipeline_layout, FrameBindings};

pub struct TonemapPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    groups: Vec<wgpu::BindGroup>,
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
        TonemapPass { pipeline, layout, groups: Vec::new(), format }
    }

    /// One bind group per HDR source; `record` picks one by index.
    pub fn bind<const N: usize>(&mut self, device: &wgpu::Device, sources: [&wgpu::TextureView; N]) {
        self.groups = sources
            .iter()
            .map(|view| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("tonemap"),
                    layout: &self.layout,
                    entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(view) }],
                })
            })
            .collect();
    }

    /// Draws `source` into the columns `columns` of `target`.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &FrameBindings,
        target: &wgpu::TextureView,
        source: usize,
        columns: std::ops::Range<u32>,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        // The leftmost range clears the target; ranges right of it draw over what is there.
        let load = if columns.start == 0 { wgpu::LoadOp::Clear(wgpu::Color::BLACK) } else { wgpu::LoadOp::Load };
        let mut pass = super::targets::color_pass(enc, "tonemap", target, load, ts);
        if columns.is_empty() {
            return;
        }
        let height = target.texture().height();
        pass.set_scissor_rect(columns.start, 0, columns.end - columns.start, height);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &frame.group, &[]);
        pass.set_bind_group(1, &self.groups[source], &[]);
        pass.draw(0..3, 0..1);
    }
}
