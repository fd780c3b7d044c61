//! Occlusion pass (radial blur, step 1). In: `linear_depth`, frame uniforms.
//! Out: `occlusion`, Rgba16Float at `radial.resolution_scale` — geometry black, sky in
//! its colour, the sun a white disk of `sun_scale` times its size.

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, uniform_params_entry, Params};

/// Mirrors `OcclusionParams` in shaders/occlusion.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OcclusionParams {
    /// Angular radius of the enlarged sun disk, radians.
    pub disk_radius: f32,
    /// Angular size of one occlusion texel, radians.
    pub texel_angle: f32,
    /// Disk radiance, HDR units (already faded near the border).
    pub disk_brightness: f32,
    /// Border fade width, fraction of the image.
    pub edge_fade: f32,
    /// Full-resolution footprint taps per axis.
    pub taps: u32,
    /// Padding.
    pub _pad: u32,
    /// The occlusion target's size in texels.
    pub target: [u32; 2],
}

/// The radial blur's occlusion image.
pub struct OcclusionPass {
    pass: FullscreenPass,
    /// This frame's parameters.
    pub params: Params<OcclusionParams>,
}

impl OcclusionPass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout, format: wgpu::TextureFormat) -> Self {
        let desc = FullscreenDesc {
            label: "occlusion",
            module: "occlusion",
            // Values as a uniform, the loop bound as storage: `targets::Params`.
            entries: &[entry::linear_depth(0), uniform_params_entry(1), params_entry(2)],
            targets: &[Some(format.into())],
            frame: Some(frame),
            fragment: "fs_main",
        };
        // Variant 1: the sky in the physical atmosphere's colours (`sky.model = physical`).
        let pass = FullscreenPass::new(device, &desc).with_variant(device, &desc, &[("PHYSICAL_SKY", 1.0)]);
        OcclusionPass { pass, params: Params::new(device, "occlusion params") }
    }

    /// Which sky the image shows: Preetham's, or the physical atmosphere's.
    pub fn use_physical_sky(&mut self, physical: bool) {
        self.pass.variant = physical as usize;
    }

    /// Binds the frame's linear depth.
    pub fn bind(&mut self, device: &wgpu::Device, linear_depth: &wgpu::TextureView) {
        let resources = [
            wgpu::BindingResource::TextureView(linear_depth),
            self.params.buffer.as_entire_binding(),
            self.params.buffer.as_entire_binding(),
        ];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass, frame: &wgpu::BindGroup) {
        self.pass.draw(pass, Some(frame));
    }
}
