//! Linear-depth pass (the library's first). In: an application's depth texture, its
//! convention, near and far (frame uniforms). Out: `linear_depth` (R32Uint holding f32
//! view depth in metres, the far plane for sky), the input every technique reads.

use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, Params};
use super::{entry, FrameBindings};
use crate::scene::DepthConvention;

/// An application's depth buffer to linear depth.
pub struct LinearDepthPass {
    pass: FullscreenPass,
    params: Params<[u32; 4]>,
}

impl LinearDepthPass {
    /// The pipeline.
    pub fn new(device: &wgpu::Device, frame: &FrameBindings) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "linear depth",
                module: "linear_depth",
                entries: &[
                    // Depth formats bind as unfilterable float too, which GLSL can load from.
                    entry::texture(
                        0,
                        wgpu::TextureSampleType::Float { filterable: false },
                        wgpu::TextureViewDimension::D2,
                    ),
                    params_entry(1),
                ],
                targets: &[Some(super::forward::LINEAR_DEPTH_FORMAT.into())],
                frame: Some(&frame.layout),
                fragment: "fs_main",
            },
        );
        LinearDepthPass { pass, params: Params::new(device, "linear depth params") }
    }

    /// Binds the application's depth texture.
    pub fn bind(&mut self, device: &wgpu::Device, depth: &wgpu::TextureView) {
        let resources = [wgpu::BindingResource::TextureView(depth), self.params.buffer.as_entire_binding()];
        self.pass.bind(device, &resources);
    }

    /// Writes which way the depth buffer runs.
    pub fn prepare(&self, queue: &wgpu::Queue, convention: DepthConvention) {
        let code = match convention {
            DepthConvention::Standard => 0,
            DepthConvention::Reversed => 1,
            DepthConvention::ReversedInfinite => 2,
        };
        self.params.write(queue, &[code, 0, 0, 0]);
    }

    /// Records the pass into `target` (an R32Uint linear-depth texture).
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &FrameBindings,
        target: &wgpu::TextureView,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let mut pass =
            super::targets::color_pass(enc, "linear depth", target, wgpu::LoadOp::Clear(wgpu::Color::BLACK), ts);
        self.pass.draw(&mut pass, Some(&frame.group));
    }
}
