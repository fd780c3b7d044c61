//! Radial blur pass (step 2). In: `occlusion`. Out: `radial_blur`, same size:
//! Mitchell's loop toward `sun_uv`, times exposure. CPU reference:
//! [`crate::shafts::reference::radial_blur`].

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
pub use super::radial_kernel::{
    hierarchical_kernel, hierarchical_taps, HierarchicalKernel, HIERARCHICAL_PASSES, MAX_TAPS,
};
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
    /// Taps of this pass, at most [`MAX_TAPS`].
    pub taps: u32,
    /// 1: samples outside the image read 0.
    pub outside_zero: u32,
    /// 0 gives 0 (the fade removed the effect).
    pub enabled: u32,
    /// 1 in the last pass, which adds `centre`·O(uv).
    pub last: u32,
    /// The centre's weight in the last pass: Mitchell's exposure.
    pub centre: f32,
    /// Padding.
    pub _pad: f32,
    /// Per tap: x the scale of (uv − sun) it reads at, y its weight; z, w unused.
    pub tap: [[f32; 4]; MAX_TAPS],
}

/// The three passes' parameters: `kernel`'s tables, Mitchell's weight and exposure
/// folded into the last pass's weights, its exposure on the centre.
pub fn hierarchical_params(p: &RadialParams, kernel: &HierarchicalKernel) -> [HierarchicalParams; HIERARCHICAL_PASSES] {
    std::array::from_fn(|pass| {
        let last = pass == HIERARCHICAL_PASSES - 1;
        let gain = if last { (p.weight * p.exposure) as f64 } else { 1.0 };
        let mut tap = [[0.0; 4]; MAX_TAPS];
        for (out, t) in tap.iter_mut().zip(&kernel.passes[pass][..kernel.taps]) {
            *out = [t[0] as f32, (t[1] * gain) as f32, 0.0, 0.0];
        }
        HierarchicalParams {
            sun_uv: p.sun_uv,
            taps: kernel.taps as u32,
            outside_zero: (pass > 0) as u32,
            enabled: (p.enabled != 0.0) as u32,
            last: last as u32,
            centre: if last { p.exposure } else { 0.0 },
            _pad: 0.0,
            tap,
        }
    })
}

/// The hierarchical blur's passes: one pipeline, one bind group and parameter buffer per pass.
pub struct HierarchicalPass {
    pass: FullscreenPass,
    /// The target format, for the pipelines built later.
    format: wgpu::TextureFormat,
    /// Per tap count, its pipeline's variant ([`HierarchicalPass::ensure_pipeline`]).
    taps_variant: [Option<usize>; MAX_TAPS + 1],
    groups: Vec<wgpu::BindGroup>,
    /// Each pass's parameters.
    pub params: [Params<HierarchicalParams>; HIERARCHICAL_PASSES],
    /// The kernel and the (density, samples, decay) bits it was built for.
    kernel: Option<(KernelKey, HierarchicalKernel)>,
    /// A kernel being fitted off the render thread, and what for.
    pending: Option<(KernelKey, std::thread::JoinHandle<HierarchicalKernel>)>,
    /// Refit in the background and draw with the last kernel until the fit lands
    /// (interactive frames; [`crate::render::Renderer::interactive`]).
    pub background_fit: bool,
}

/// The (density, samples, decay) bits a kernel is fitted for.
type KernelKey = (u32, u32, u32);

impl HierarchicalPass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let pass = FullscreenPass::new(device, &Self::desc(&Self::entries(), &[Some(format.into())]));
        let params = std::array::from_fn(|_| Params::new(device, "radial hierarchical params"));
        HierarchicalPass {
            pass,
            format,
            taps_variant: [None; MAX_TAPS + 1],
            groups: Vec::new(),
            params,
            kernel: None,
            pending: None,
            background_fit: false,
        }
    }

    fn entries() -> [wgpu::BindGroupLayoutEntry; 5] {
        [
            entry::float_texture(0),
            entry::float_texture(1),
            entry::sampler(2, wgpu::SamplerBindingType::Filtering),
            uniform_params_entry(3),
            params_entry(4),
        ]
    }

    fn desc<'a>(
        entries: &'a [wgpu::BindGroupLayoutEntry],
        targets: &'a [Option<wgpu::ColorTargetState>],
    ) -> FullscreenDesc<'a> {
        FullscreenDesc {
            label: "radial hierarchical",
            module: "radial_hierarchical",
            entries,
            targets,
            frame: None,
            fragment: "fs_main",
        }
    }

    /// Builds, once, the pipeline whose tap count for `samples` is a constant (`TAPS`):
    /// lavapipe runs a pass 20% faster with a constant loop bound than with one from
    /// the storage view. Until it exists the general pipeline draws, with the same result.
    pub fn ensure_pipeline(&mut self, device: &wgpu::Device, samples: u32) {
        let m = hierarchical_taps(samples) as usize;
        if self.taps_variant[m].is_none() {
            let (entries, targets) = (Self::entries(), [Some(self.format.into())]);
            let index = self.pass.add_variant(device, &Self::desc(&entries, &targets), &[("TAPS", m as f64)]);
            self.taps_variant[m] = Some(index);
        }
    }

    /// How many tap-count pipelines [`HierarchicalPass::ensure_pipeline`] has built:
    /// at most one per tap count, `MAX_TAPS + 1` in all.
    pub fn cached_pipelines(&self) -> usize {
        self.taps_variant.iter().flatten().count()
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

    /// Writes the passes' parameters for Mitchell's; the kernel is rebuilt only when
    /// `density`, `samples` or `decay` change (in the background with `background_fit`).
    pub fn write(&mut self, queue: &wgpu::Queue, p: &RadialParams) {
        self.update_kernel(p);
        let Some((_, kernel)) = &self.kernel else { return };
        self.pass.variant = self.taps_variant[kernel.taps].unwrap_or(0);
        for (buffer, value) in self.params.iter().zip(hierarchical_params(p, kernel)) {
            buffer.write(queue, &value);
        }
    }

    /// Makes the kernel the one for `p`'s parameters, or with `background_fit` and a
    /// kernel to draw with meanwhile, lands a finished fit and starts the next one (one
    /// at a time: a dragged slider gets a fit for where it is when the last one lands).
    fn update_kernel(&mut self, p: &RadialParams) {
        let key = (p.density.to_bits(), p.samples, p.decay.to_bits());
        let current =
            |kernel: &Option<(KernelKey, HierarchicalKernel)>| kernel.as_ref().is_some_and(|(k, _)| *k == key);
        let mut failed = false;
        if self.pending.as_ref().is_some_and(|(_, job)| job.is_finished()) {
            let (fitted, job) = self.pending.take().expect("checked above");
            match job.join() {
                // Not over a kernel that is already right (the settings went back to it).
                Ok(kernel) if fitted == key || !current(&self.kernel) => self.kernel = Some((fitted, kernel)),
                Ok(_) => {}
                // A fit that panicked is redone below, on this thread.
                Err(_) => failed = true,
            }
        }
        if current(&self.kernel) {
            return;
        }
        if self.background_fit && self.kernel.is_some() && !failed {
            if self.pending.is_some() {
                return;
            }
            let (density, samples, decay) = (p.density, p.samples, p.decay);
            let fit = move || hierarchical_kernel(density, samples, decay);
            // With no thread to be had, the fit runs here instead.
            if let Ok(job) = std::thread::Builder::new().name("radial kernel fit".into()).spawn(fit) {
                self.pending = Some((key, job));
                return;
            }
        }
        self.kernel = Some((key, hierarchical_kernel(p.density, p.samples, p.decay)));
    }

    /// The (density, samples, decay) the kernel in use was fitted for: the settings', or
    /// a previous frame's while a background fit runs.
    pub fn kernel_fitted_for(&self) -> Option<(f32, u32, f32)> {
        self.kernel.as_ref().map(|((d, s, k), _)| (f32::from_bits(*d), *s, f32::from_bits(*k)))
    }

    /// The background fit in flight, if any: the (density, samples, decay) it fits for and
    /// whether it has finished (the next frame then lands it, or drops it where the
    /// settings went back). Tests wait on this, not on time.
    pub fn fit_in_flight(&self) -> Option<((f32, u32, f32), bool)> {
        self.pending.as_ref().map(|((d, s, k), job)| ((f32::from_bits(*d), *s, f32::from_bits(*k)), job.is_finished()))
    }

    /// Draws pass `i` into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass, i: usize) {
        pass.set_pipeline(self.pass.active());
        pass.set_bind_group(0, &self.groups[i], &[]);
        pass.draw(0..3, 0..1);
    }
}
