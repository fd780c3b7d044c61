//! Radial blur pass (step 2). In: `occlusion`. Out: `radial_blur`, same size:
//! Mitchell's loop toward `sun_uv`, times exposure. CPU reference:
//! [`crate::shafts::reference::radial_blur`].

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, uniform_params_entry, Params};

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
                    // Values as a uniform, the loop bound as storage: `targets::Params`.
                    uniform_params_entry(2),
                    params_entry(3),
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
            self.params.buffer.as_entire_binding(),
        ];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass) {
        self.pass.draw(pass, None);
    }
}

/// Mirrors `HierarchicalParams` in shaders/radial_hierarchical.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct HierarchicalParams {
    /// The sun's screen position, 0..1, y down.
    pub sun_uv: [f32; 2],
    /// Exponent step between taps: tap k sits at sun + (uv − sun)·exp(−k·step).
    pub step: f32,
    /// Weight ratio between consecutive taps.
    pub decay: f32,
    /// Index of the first tap.
    pub first: f32,
    /// Taps of this pass.
    pub taps: u32,
    /// 1: samples outside the image read 0.
    pub outside_zero: u32,
    /// 0 gives 0 (the fade removed the effect).
    pub enabled: u32,
    /// x: 1 in the last pass; y: weight; z: exposure.
    pub last: [f32; 4],
}

/// Passes of the hierarchical blur (Sousa 2008 uses 3 of 8 taps).
pub const HIERARCHICAL_PASSES: usize = 3;

/// Taps per pass for `samples` of Mitchell's loop: the cube root, rounded up, at least
/// 2, so that the passes reach at least as many samples (taps³).
pub fn hierarchical_taps(samples: u32) -> u32 {
    let mut m = (samples as f64).cbrt().round().max(2.0) as u32;
    while m * m * m < samples {
        m += 1;
    }
    m
}

/// The exponent step of the hierarchical blur's geometric spacing for Mitchell's
/// `density`, `samples` and `decay`: the one that puts the weighted mean sample, index
/// t̄ = decay/(1 − decay), at Mitchell's position for it, 1 − t̄·density/samples (so
/// both sums weight the same stretch of the ray); Mitchell's own step density/samples
/// when t̄ is small. Capped where Mitchell's ray would reach past 95% of the way.
pub fn geometric_step(density: f32, samples: u32, decay: f32) -> f32 {
    let s = density / samples.max(1) as f32;
    let mean = (decay / (1.0 - decay).max(1e-6)).min(samples as f32);
    let reach = (mean * s).min(0.95);
    if mean < 1.0 || reach <= 0.0 {
        return s;
    }
    -(1.0 - reach).ln() / mean
}

/// The three passes' parameters for Mitchell's five: the same spacing near the pixel
/// (`density`/samples of the way to the sun), weight, per-sample decay and exposure,
/// over taps³ samples spaced geometrically (see shaders/radial_hierarchical.wgsl).
pub fn hierarchical_params(p: &RadialParams) -> [HierarchicalParams; HIERARCHICAL_PASSES] {
    let m = hierarchical_taps(p.samples);
    let fine = geometric_step(p.density, p.samples, p.decay);
    std::array::from_fn(|pass| {
        let span = m.pow(pass as u32);
        HierarchicalParams {
            sun_uv: p.sun_uv,
            step: fine * span as f32,
            decay: p.decay.powi(span as i32),
            first: if pass == 0 { 1.0 } else { 0.0 },
            taps: m,
            outside_zero: (pass > 0) as u32,
            enabled: (p.enabled != 0.0) as u32,
            last: [(pass == HIERARCHICAL_PASSES - 1) as u32 as f32, p.weight, p.exposure, 0.0],
        }
    })
}

/// The hierarchical blur's passes: one pipeline, one bind group and parameter buffer per pass.
pub struct HierarchicalPass {
    pass: FullscreenPass,
    groups: Vec<wgpu::BindGroup>,
    /// Each pass's parameters.
    pub params: [Params<HierarchicalParams>; HIERARCHICAL_PASSES],
}

impl HierarchicalPass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "radial hierarchical",
                module: "radial_hierarchical",
                entries: &[
                    entry::float_texture(0),
                    entry::float_texture(1),
                    entry::sampler(2, wgpu::SamplerBindingType::Filtering),
                    uniform_params_entry(3),
                    params_entry(4),
                ],
                targets: &[Some(format.into())],
                frame: None,
                fragment: "fs_main",
            },
        );
        let params = std::array::from_fn(|_| Params::new(device, "radial hierarchical params"));
        HierarchicalPass { pass, groups: Vec::new(), params }
    }

    /// Binds pass i's source (`sources[i]`: the occlusion, then each pass's output).
    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        sources: [&wgpu::TextureView; HIERARCHICAL_PASSES],
        occlusion: &wgpu::TextureView,
        linear_clamp: &wgpu::Sampler,
    ) {
        self.groups = (0..HIERARCHICAL_PASSES)
            .map(|i| {
                self.pass.make_group(
                    device,
                    &[
                        wgpu::BindingResource::TextureView(sources[i]),
                        wgpu::BindingResource::TextureView(occlusion),
                        wgpu::BindingResource::Sampler(linear_clamp),
                        self.params[i].buffer.as_entire_binding(),
                        self.params[i].buffer.as_entire_binding(),
                    ],
                )
            })
            .collect();
    }

    /// Writes the passes' parameters for Mitchell's.
    pub fn write(&self, queue: &wgpu::Queue, p: &RadialParams) {
        for (buffer, value) in self.params.iter().zip(hierarchical_params(p)) {
            buffer.write(queue, &value);
        }
    }

    /// Draws pass `i` into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass, i: usize) {
        pass.set_pipeline(&self.pass.pipeline);
        pass.set_bind_group(0, &self.groups[i], &[]);
        pass.draw(0..3, 0..1);
    }
}
