//! The paper's 5×5 Gaussian (step 3). In: any Rgba16Float image. Out: its blur, same
//! size. Kernel: [`KERNEL_273`] over 273; CPU reference [`crate::shafts::reference::gauss5`].

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};

/// The paper's kernel, integers; divide by 273.
pub const KERNEL_273: [[u32; 5]; 5] =
    [[1, 4, 7, 4, 1], [4, 16, 26, 16, 4], [7, 26, 41, 26, 7], [4, 16, 26, 16, 4], [1, 4, 7, 4, 1]];

/// The shader's nine taps: (x, y) offset in texels from the centre and weight over 273.
/// Each reads a block of the kernel exactly with bilinear filtering (see
/// shaders/gauss5.wgsl, whose `CORNER` and `EDGE` are 1 + 1/5 and 1 + 7/33).
pub const BILINEAR_TAPS: [([f64; 2], f64); 9] = {
    const C: f64 = 1.0 + 1.0 / 5.0;
    const E: f64 = 1.0 + 7.0 / 33.0;
    [
        ([-C, -C], 25.0),
        ([C, -C], 25.0),
        ([-C, C], 25.0),
        ([C, C], 25.0),
        ([0.0, -E], 33.0),
        ([-E, 0.0], 33.0),
        ([E, 0.0], 33.0),
        ([0.0, E], 33.0),
        ([0.0, 0.0], 41.0),
    ]
};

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
                entries: &[entry::float_texture(0), entry::sampler(1, wgpu::SamplerBindingType::Filtering)],
                targets: &[Some(format.into())],
                frame: None,
                fragment: "fs_main",
            },
        );
        Gauss5Pass { pass }
    }

    /// Binds the image to blur and a linear clamp-to-edge sampler.
    pub fn bind(&mut self, device: &wgpu::Device, source: &wgpu::TextureView, linear_clamp: &wgpu::Sampler) {
        let resources = [wgpu::BindingResource::TextureView(source), wgpu::BindingResource::Sampler(linear_clamp)];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass) {
        self.pass.draw(pass, None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nine bilinear taps, expanded into the texels they read, are the paper's kernel.
    #[test]
    fn the_bilinear_taps_read_exactly_the_paper_kernel() {
        let mut grid = [[0.0f64; 5]; 5];
        for ([x, y], w) in BILINEAR_TAPS {
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
                for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
                    let (i, j) = ((x0 as i64 + dx + 2) as usize, (y0 as i64 + dy + 2) as usize);
                    if wx * wy > 0.0 {
                        grid[j][i] += w * wx * wy;
                    }
                }
            }
        }
        for (row, paper) in grid.iter().zip(KERNEL_273) {
            for (v, p) in row.iter().zip(paper) {
                assert!((v - p as f64).abs() < 1e-9, "{grid:?}");
            }
        }
        let shader = include_str!("../../shaders/gauss5.wgsl");
        let (c, e) = (BILINEAR_TAPS[3].0[0], BILINEAR_TAPS[6].0[0]);
        assert!(shader.contains(&format!("CORNER: f32 = {c};")) && shader.contains(&format!("EDGE: f32 = {e:.7};")));
    }
}
