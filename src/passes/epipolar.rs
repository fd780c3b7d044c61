//! The epipolar technique's passes (Yusov 2013), in frame order. In: `linear_depth`, the
//! shadow map (compared, and read as depth for the trees), the frame uniforms and
//! [`EpipolarParams`]. Out, per slice (N) and sample (M):
//! - endpoints: N×1 Rgba32Uint, entry.xy and exit.xy (NDC, f32 bits);
//! - slice lines: N×1 Rgba32Uint, the shadow-map origin and step of each slice;
//! - coordinates: M×N Rgba32Uint, each sample's NDC position, linear depth, validity;
//! - coarse: M×N Rgba16Float, the unshadowed in-scattering in closed form;
//! - sources: two M×N Rg16Uint ping-pong textures, the two ray-marched samples each
//!   sample interpolates (refined in rounds, each round's new samples marched);
//! - trees: the fine and the coarse level, each (its width)×N Rg32Uint, min/max depth;
//! - marched: M×N Rgba32Float, the march at ray-marched samples (texel-exact, or with
//!   `epipolar.march = stochastic` a few jittered lookups, `epipolar.samples`);
//! - interpolated: M×N Rgba16Float, every sample's lit fraction (a = depth);
//! - unwarped: full resolution Rgba16Float, what the resolve adds (a = depth); the
//!   stochastic march accumulates it over frames with the volumetric march's temporal
//!   pass (`passes::temporal`).

use super::compute::ComputePass;
use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, uniform_params_entry, Params};

/// Mirrors `EpipolarParams` in shaders/epipolar_common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EpipolarParams {
    /// Slices, samples per slice, initial step, 1 if the min/max tree is on.
    pub counts: [u32; 4],
    /// Refinement threshold, max distance (m), shadow contrast, signed shadow bias.
    pub values: [f32; 4],
    /// The epipole (NDC), 1 if the sun is in front of the camera.
    pub epipole: [f32; 4],
    /// Shadow-map resolution, most steps per ray, the trees' coarse level, fallback steps.
    pub march: [u32; 4],
    /// Rayleigh β (1/m) and, in w, the Mie g.
    pub beta_rayleigh: [f32; 4],
    /// Mie β (1/m).
    pub beta_mie: [f32; 4],
    /// Screen width and height (pixels); z: the stochastic march's jitter offset this
    /// frame (mod 1, 0 on a frame with no history); w unused.
    pub screen: [f32; 4],
    /// The stochastic march: samples per ray, jitter mode (0 none, 1 white, 2 blue,
    /// 3 interleaved: the layers of the volumetric march's noise), 1 to keep the sun's
    /// in-scatter signed for the accumulation, unused.
    pub stochastic: [u32; 4],
}

/// Every epipolar pipeline.
pub struct EpipolarPasses {
    /// Slice endpoints and shadow-map lines.
    pub endpoints: FullscreenPass,
    /// Sample coordinates and depths.
    pub coords: FullscreenPass,
    /// The coarse in-scattering estimate.
    pub coarse: FullscreenPass,
    /// Ray-marched samples and interpolation sources.
    pub refine: FullscreenPass,
    /// One round of the shadow-aware refinement, from the marched samples.
    pub split: FullscreenPass,
    /// The trees' fine level, from the shadow map.
    pub tree_fine: FullscreenPass,
    /// The trees' coarse level, from the fine one.
    pub tree_coarse: FullscreenPass,
    /// The ray-marched samples into one list.
    pub compact: ComputePass,
    /// The march's indirect dispatch size.
    pub args: ComputePass,
    /// The march at ray-marched samples (compute, over the list): variant 0 exact,
    /// 1 exact with soft shadows, 2 stochastic, 3 stochastic with soft shadows
    /// ([`march_variant`]).
    pub march: ComputePass,
    /// Interpolation along slices.
    pub interpolate: FullscreenPass,
    /// Back to the screen.
    pub unwarp: FullscreenPass,
    /// Back to the screen, also writing the weights and fallbacks.
    pub unwarp_capture: FullscreenPass,
    /// The parameters every pass reads.
    pub params: Params<EpipolarParams>,
}

/// Invocations per workgroup of the compaction and the march (`MARCH_GROUP` in
/// shaders/epipolar_common.wgsl).
pub const MARCH_GROUP: u32 = 64;

/// Workgroups per row when a 1D job over the samples is dispatched (`MARCH_ROW` in
/// shaders/epipolar_common.wgsl): WebGPU allows at most 65535 along each axis.
pub const MARCH_ROW: u32 = 65535;

/// The workgroup grid of a 1D job over `invocations` samples: rows of [`MARCH_ROW`]
/// groups, as the shaders' `flat_index` reads them.
pub fn march_grid(invocations: u32) -> (u32, u32) {
    let groups = invocations.div_ceil(MARCH_GROUP).max(1);
    (groups.min(MARCH_ROW), groups.div_ceil(MARCH_ROW))
}

/// The march pipeline for soft shadows on or off, the stochastic march or the exact one,
/// and one sun cascade or several (`EpipolarPasses::march`'s variants).
pub fn march_variant(soft: bool, stochastic: bool, cascades: bool) -> usize {
    soft as usize + 2 * stochastic as usize + 4 * cascades as usize
}

/// Formats of the epipolar buffers.
pub mod formats {
    /// Precise per-slice and per-sample values, as f32 bits.
    pub const PRECISE: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
    /// In-scattering (rgb) and depth (a).
    pub const LIGHT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
    /// The march's output: in-scattering (rgb) and depth (a), in full precision so
    /// that the tree on and off compare beyond f16 rounding.
    pub const RAYS: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
    /// Two sample indices.
    pub const SOURCES: wgpu::TextureFormat = wgpu::TextureFormat::Rg16Uint;
    /// Min and max depth, as f32 bits.
    pub const TREE: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;
}

impl EpipolarPasses {
    /// Builds every pipeline.
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout) -> Self {
        use wgpu::TextureSampleType as T;
        let d2 = wgpu::TextureViewDimension::D2;
        let uint = |b| entry::texture(b, T::Uint, d2);
        let float = |b| entry::texture(b, T::Float { filterable: false }, d2);
        let depth = entry::shadow_map;
        let texels = entry::shadow_texels;
        let compare = |b| entry::sampler(b, wgpu::SamplerBindingType::Comparison);
        let nearest = |b| entry::sampler(b, wgpu::SamplerBindingType::NonFiltering);
        let pass =
            |label, module, entries: &[wgpu::BindGroupLayoutEntry], fragment, targets: &[wgpu::TextureFormat]| {
                let targets: Vec<Option<wgpu::ColorTargetState>> = targets.iter().map(|f| Some((*f).into())).collect();
                FullscreenPass::new(
                    device,
                    &FullscreenDesc { label, module, entries, targets: &targets, fragment, frame: Some(frame) },
                )
            };
        // The unwarp's fallback march, hard and with `volumetric.soft_shadows`.
        let unwarp = |fragment, targets: &[wgpu::TextureFormat]| {
            let targets: Vec<Option<wgpu::ColorTargetState>> = targets.iter().map(|f| Some((*f).into())).collect();
            // The parameters as a uniform (0) and, for the fallback's loop bound, as
            // storage (8): see `targets::Params`.
            let entries = [
                uniform_params_entry(0),
                uint(1),
                float(2),
                uint(3),
                depth(4),
                compare(5),
                params_entry(6),
                texels(7),
                params_entry(8),
            ];
            let desc = FullscreenDesc {
                label: "epi unwarp",
                module: "epipolar_unwarp",
                entries: &entries,
                targets: &targets,
                fragment,
                frame: Some(frame),
            };
            FullscreenPass::new(device, &desc).with_variant(device, &desc, &[("SOFT_SHADOWS", 1.0)])
        };
        use formats::*;
        let p = params_entry(0);
        let compact = [p, uint(1), entry::storage(2, false), entry::storage(3, false), uint(4)];
        let tree = [p, uint(1), texels(2), uint(3), nearest(4)];
        let march = ComputePass::new(
            device,
            "epi march",
            "epipolar_march",
            "cs_march",
            frame,
            &[
                p,
                uint(1),
                entry::storage(2, true),
                uint(3),
                uint(4),
                uint(5),
                depth(6),
                compare(7),
                entry::storage_texture(8, RAYS),
                texels(9),
                entry::storage(10, false),
                entry::texture(11, T::Float { filterable: false }, wgpu::TextureViewDimension::D2Array),
            ],
        );
        // Variant bits as [`march_variant`] numbers them.
        let march = (1..8u32).fold(march, |pass, bits| {
            let names = [("SOFT_SHADOWS", 1), ("STOCHASTIC", 2), ("CASCADES", 4)];
            let constants: Vec<(&str, f64)> =
                names.into_iter().filter(|(_, bit)| bits & bit != 0).map(|(n, _)| (n, 1.0)).collect();
            pass.with_variant(device, &constants)
        });
        EpipolarPasses {
            endpoints: pass("epi endpoints", "epipolar_endpoints", &[p], "fs_main", &[PRECISE, PRECISE]),
            coords: pass("epi coords", "epipolar_coords", &[p, uint(1), uint(2)], "fs_main", &[PRECISE]),
            coarse: pass("epi coarse", "epipolar_coarse", &[p, uint(1)], "fs_main", &[LIGHT]),
            refine: pass("epi refine", "epipolar_refine", &[p, uint(1), float(2), uint(3)], "fs_main", &[SOURCES]),
            split: pass("epi refine", "epipolar_split", &[p, uint(1), float(2), float(3)], "fs_main", &[SOURCES]),
            tree_fine: pass("epi tree", "epipolar_minmax", &tree, "fs_fine", &[TREE]),
            tree_coarse: pass("epi tree", "epipolar_minmax", &tree, "fs_coarse", &[TREE]),
            compact: ComputePass::new(device, "epi compact", "epipolar_compact", "cs_compact", frame, &compact),
            args: ComputePass::new(device, "epi args", "epipolar_compact", "cs_args", frame, &compact),
            march,
            interpolate: pass(
                "epi interpolate",
                "epipolar_interpolate",
                &[p, uint(1), uint(2), float(3), float(4)],
                "fs_main",
                &[LIGHT],
            ),
            unwarp: unwarp("fs_main", &[LIGHT]),
            unwarp_capture: unwarp("fs_capture", &[LIGHT, LIGHT]),
            params: Params::new(device, "epipolar params"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_march_grid_covers_every_sample_within_webgpus_limit() {
        for n in [1, 63, 64, 65, MARCH_GROUP * MARCH_ROW, MARCH_GROUP * MARCH_ROW + 1, 4096 * 4096] {
            let (x, y) = march_grid(n);
            assert!(x <= 65535 && y <= 65535, "{n}: {x}×{y}");
            let covered = x as u64 * y as u64 * MARCH_GROUP as u64;
            // Every sample has an invocation, and whole rows are full but the last.
            assert!(covered >= n as u64 && (y == 1 || x == MARCH_ROW), "{n}: {x}×{y}");
            assert!(covered - (n as u64) < (MARCH_GROUP as u64) * (MARCH_ROW as u64), "{n}: {x}×{y}");
        }
    }
}
