//! The paper's 5×5 Gaussian (step 3). In: any Rgba16Float image. Out: its blur, same
//! size. Kernel: [`KERNEL_273`] over 273; CPU reference [`crate::shafts::reference::gauss5`].

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};

/// The paper's kernel, integers; divide by 273. Must match shaders/gauss5.wgsl.
pub const KERNEL_273: [[u32; 5]; 5] =
    [[1, 4, 7, 4, 1], [4, 16, 26, 16, 4], [7, 26, 41, 26, 7], [4, 16, 26, 16, 4], [1, 4, 7, 4, 1]];

/// The paper's 5×5 Gaussian.
pub struct Gauss5Pass {
    pass: FullscreenPass,
}

impl Gauss5Pass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "gauss 5x5",
                module: "gauss5",
                entries: &[entry::float_texture(0)],
                targets: &[Some(format.into())],
                frame: None,
                fragment: "fs_main",
            },
        );
        Gauss5Pass { pass }
    }

    /// Binds the image to blur.
    pub fn bind(&mut self, device: &wgpu::Device, source: &wgpu::TextureView) {
        self.pass.bind(device, &[wgpu::BindingResource::TextureView(source)]);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass) {
        self.pass.draw(pass, None);
    }
}
