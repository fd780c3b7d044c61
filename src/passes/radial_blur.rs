//! Radial blur pass (step 2). In: `occlusion`. Out: `radial_blur`, same size:
//! Mitchell's loop toward `sun_uv`, times exposure. CPU reference:
//! [`crate::shafts::reference::radial_blur`].

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, Params};

/// Mirrors `RadialParams` in shaders/radial_blur.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RadialParams {
    /// The sun's screen position, 0..1, y down.
    pub sun_uv: [f32; 2],
    /// Fraction of the way to the sun the loop reaches.
    pub density: f32,
    /// Weight of each sample.
    pub weight: f32,
    /// Per-step decay of the weight.
    pub decay: f32,
    /// Final scale of the sum.
    pub exposure: f32,
    /// Steps of the loop.
    pub samples: u32,
    /// 0 skips the loop (the fade has removed the effect).
    pub enabled: f32,
}

/// Mitchell's loop.
pub struct RadialBlurPass {
    pass: FullscreenPass,
    /// This frame's parameters.
    pub params: Params<RadialParams>,
}

impl RadialBlurPass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "radial blur",
                module: "radial_blur",
                entries: &[
                    entry::float_texture(0),
                    entry::sampler(1, wgpu::SamplerBindingType::Filtering),
                    params_entry(2),
                ],
                targets: &[Some(format.into())],
                frame: None,
                fragment: "fs_main",
            },
        );
        RadialBlurPass { pass, params: Params::new(device, "radial params") }
    }

    /// Binds the occlusion image and its bilinear clamp-to-edge sampler.
    pub fn bind(&mut self, device: &wgpu::Device, occlusion: &wgpu::TextureView, linear_clamp: &wgpu::Sampler) {
        let resources = [
            wgpu::BindingResource::TextureView(occlusion),
            wgpu::BindingResource::Sampler(linear_clamp),
            self.params.buffer.as_entire_binding(),
        ];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass) {
        self.pass.draw(pass, None);
    }
}
