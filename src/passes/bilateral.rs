//! Separable blur pass, one axis per instance. In: `inscatter` (a = linear depth).
//! Out: the same, blurred along one axis; Gaussian or bilateral by depth.

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, uniform_params_entry, Params};

/// Mirrors `BlurParams` in shaders/bilateral.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BlurParams {
    /// Step (1,0) or (0,1), sigma in texels, relative depth sigma.
    pub axis_sigma: [f32; 4],
    /// Radius in texels, 1 for bilateral.
    pub mode: [u32; 4],
}

/// One axis of the separable blur.
pub struct BlurAxisPass {
    pass: FullscreenPass,
    /// This axis's parameters.
    pub params: Params<BlurParams>,
}

impl BlurAxisPass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "volumetric blur",
                module: "bilateral",
                entries: &[
                    entry::texture(
                        0,
                        wgpu::TextureSampleType::Float { filterable: false },
                        wgpu::TextureViewDimension::D2,
                    ),
                    // Values as a uniform, the loop bound as storage: `targets::Params`.
                    uniform_params_entry(1),
                    params_entry(2),
                ],
                targets: &[Some(format.into())],
                frame: None,
                fragment: "fs_main",
            },
        );
        BlurAxisPass { pass, params: Params::new(device, "blur params") }
    }

    /// Binds the image to blur.
    pub fn bind(&mut self, device: &wgpu::Device, source: &wgpu::TextureView) {
        let params = self.params.buffer.as_entire_binding();
        let resources = [wgpu::BindingResource::TextureView(source), params.clone(), params];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass) {
        self.pass.draw(pass, None);
    }
}
