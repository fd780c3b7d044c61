//! Ray-march pass. In: `linear_depth`, `shadow_map`, the jitter noise, the medium's
//! coefficients. Out: `inscatter_raw` at `volumetric.resolution_scale`: rgb = L_in,
//! a = linear view depth of the texel it marched.

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, uniform_params_entry, Params};

/// Mirrors `VolumetricParams` in shaders/volumetric.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VolumetricParams {
    /// Rayleigh β, m⁻¹ (rgb).
    pub beta_rayleigh: [f32; 4],
    /// Mie β, m⁻¹ (rgb).
    pub beta_mie: [f32; 4],
    /// mie g, max distance, shadow contrast, shadow bias (signed: toward the sun).
    pub medium: [f32; 4],
    /// samples, jitter mode, march target width and height.
    pub march: [u32; 4],
    /// x: this frame's jitter offset, added (mod 1) to every pixel's start offset; 0
    /// when not accumulating over frames. y: 1 when accumulating: the sun's in-scatter is
    /// then written with its sign (`shadow_contrast` can make it negative) and clamped
    /// after the accumulation, since the mean of clamped noisy frames is biased; not
    /// with local lights, whose light the negative sum would cancel.
    pub temporal: [f32; 4],
    /// x: equiangular samples per local light.
    pub lights: [u32; 4],
}

/// The ray march.
pub struct MarchPass {
    pass: FullscreenPass,
    /// This frame's parameters.
    pub params: Params<VolumetricParams>,
}

impl MarchPass {
    /// The pipeline, writing `format`.
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout, format: wgpu::TextureFormat) -> Self {
        let desc = FullscreenDesc {
            label: "volumetric march",
            module: "volumetric",
            entries: &[
                entry::linear_depth(0),
                entry::shadow_map(1),
                entry::sampler(2, wgpu::SamplerBindingType::Comparison),
                entry::texture(
                    3,
                    wgpu::TextureSampleType::Float { filterable: false },
                    wgpu::TextureViewDimension::D2Array,
                ),
                // The parameters as a uniform (4) and, for the loop bounds, as storage
                // (6): see `targets::Params`.
                uniform_params_entry(4),
                // The shadow map read as depths, for `volumetric.soft_shadows`.
                entry::shadow_texels(5),
                params_entry(6),
            ],
            targets: &[Some(format.into())],
            frame: Some(frame),
            fragment: "fs_main",
        };
        // Specialised by hard or soft (`volumetric.soft_shadows`) visibility, a
        // homogeneous or varying medium, and local lights or none: lavapipe pays for
        // code a branch skips (the disk's loops slowed the hard march 3.5×; the varying
        // medium's and the lights' code, untaken, 1.5× at full resolution).
        let mut pass = FullscreenPass::new(device, &desc);
        for variant in 1..16 {
            let on = |bit: usize| if variant & bit != 0 { 1.0 } else { 0.0 };
            let constants = [("SOFT_SHADOWS", on(1)), ("MEDIUM_VARIES", on(2)), ("LIGHTS", on(4)), ("CASCADES", on(8))];
            pass = pass.with_variant(device, &desc, &constants);
        }
        MarchPass { pass, params: Params::new(device, "volumetric params") }
    }

    /// Binds the linear depth, the shadow map, its comparison sampler and the jitter noise.
    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        linear_depth: &wgpu::TextureView,
        shadow_map: &wgpu::TextureView,
        shadow_sampler: &wgpu::Sampler,
        noise: &wgpu::TextureView,
    ) {
        let resources = [
            wgpu::BindingResource::TextureView(linear_depth),
            wgpu::BindingResource::TextureView(shadow_map),
            wgpu::BindingResource::Sampler(shadow_sampler),
            wgpu::BindingResource::TextureView(noise),
            self.params.buffer.as_entire_binding(),
            wgpu::BindingResource::TextureView(shadow_map),
            self.params.buffer.as_entire_binding(),
        ];
        self.pass.bind(device, &resources);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass, frame: &wgpu::BindGroup) {
        self.pass.draw(pass, Some(frame));
    }

    /// Picks the specialisation: the sun's disk (`volumetric.soft_shadows`) or hard
    /// comparisons; a medium that varies in space ([`crate::atmosphere::medium_varies`])
    /// or not; local lights in the medium or none; one sun cascade or several.
    pub fn specialise(&mut self, soft_shadows: bool, medium_varies: bool, lights: bool, cascades: bool) {
        self.pass.variant =
            soft_shadows as usize | (medium_varies as usize) << 1 | (lights as usize) << 2 | (cascades as usize) << 3;
    }
}
