//! Occlusion pass (radial blur, step 1). In: `linear_depth`, frame uniforms.
//! Out: `occlusion`, Rgba16Float at `radial.resolution_scale` — geometry black, sky in
//! its colour, the sun a white disk of `sun_scale` times its size.

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, Params};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OcclusionParams {
    pub disk_radius: f32,
    pub texel_angle: f32,
    pub disk_brightness: f32,
    pub edge_fade: f32,
    pub taps: u32,
    pub _pad: u32,
    /// The occlusion target's size in texels.
    pub target: [u32; 2],
}

pub struct OcclusionPass {
    pass: FullscreenPass,
    pub params: Params<OcclusionParams>,
}

impl OcclusionPass {
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout, format: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "occlusion",
                module: "occlusion",
                entries: &[entry::linear_depth(0), params_entry(1)],
                targets: &[Some(format.into())],
                frame: Some(frame),
                fragment: "fs_main",
            },
        );
        OcclusionPass { pass, params: Params::new(device, "occlusion params") }
    }

    pub fn bind(&mut self, device: &wgpu::Device, linear_depth: &wgpu::TextureView) {
        let resources = [wgpu::BindingResource::TextureView(linear_depth), self.params.buffer.as_entire_binding()];
        self.pass.bind(device, &resources);
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass, frame: &wgpu::BindGroup) {
        self.pass.draw(pass, Some(frame));
    }
}
