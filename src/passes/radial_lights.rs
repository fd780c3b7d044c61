//! Radial blur of the local lights (step 2b, #18). In: `linear_depth`, frame uniforms,
//! one [`LightGlow`] per local light on screen. Out: added onto `radial_blur`: Mitchell's
//! loop toward each light over its own glow, behind nothing nearer than the light.
//! CPU reference: [`crate::shafts::reference::light_streaks`].

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, Params};

/// Mirrors `LightGlow` in shaders/radial_lights.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightGlow {
    /// xy: screen position (0..1, y down); z: view depth (m); w: angular radius (rad).
    pub place: [f32; 4],
    /// xyz: unit direction from the eye; w: a bound on the glow's radius anywhere on
    /// screen, in texels of the pass's target.
    pub dir: [f32; 4],
    /// rgb: the glow's radiance (HDR units); w: one texel's angular size (rad).
    pub radiance: [f32; 4],
}

/// Mirrors `RadialLightsParams` in shaders/radial_lights.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RadialLightsParams {
    /// Fraction of the way to the light the loop reaches.
    pub density: f32,
    /// Weight of each sample.
    pub weight: f32,
    /// Per-step decay of the weight.
    pub decay: f32,
    /// Final scale of the sum.
    pub exposure: f32,
    /// Steps of the loop.
    pub samples: u32,
    /// Glows in use.
    pub count: u32,
    /// The target's size in texels.
    pub size: [f32; 2],
    /// The glows.
    pub lights: [LightGlow; crate::settings::MAX_LIGHTS],
}

/// The lights' loop, blended additively onto the sun's.
pub struct RadialLightsPass {
    pass: FullscreenPass,
    /// This frame's parameters.
    pub params: Params<RadialLightsParams>,
}

impl RadialLightsPass {
    /// The pipeline, adding into `format`.
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout, format: wgpu::TextureFormat) -> Self {
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let target = wgpu::ColorTargetState {
            format,
            blend: Some(wgpu::BlendState { color: add, alpha: add }),
            write_mask: wgpu::ColorWrites::ALL,
        };
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "radial lights",
                module: "radial_lights",
                entries: &[entry::linear_depth(0), params_entry(1)],
                targets: &[Some(target)],
                frame: Some(frame),
                fragment: "fs_main",
            },
        );
        RadialLightsPass { pass, params: Params::new(device, "radial lights params") }
    }

    /// Binds the frame's linear depth.
    pub fn bind(&mut self, device: &wgpu::Device, linear_depth: &wgpu::TextureView) {
        let resources = [wgpu::BindingResource::TextureView(linear_depth), self.params.buffer.as_entire_binding()];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass, frame: &wgpu::BindGroup) {
        self.pass.draw(pass, Some(frame));
    }
}
