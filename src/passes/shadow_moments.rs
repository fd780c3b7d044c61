//! The sun's shadow map prefiltered for a volume (`froxel.shadow = prefiltered`): a
//! downsampled copy holding, per texel, exponentially warped depth moments that a
//! cell reads once, instead of taking many comparisons of the full map.
//!
//! In: the sun's shadow map (a depth texture) and its depth mapping. Out: `map`, an
//! Rgba32Float texture of ⌈resolution / `froxel.shadow_downsample`⌉² texels holding
//! (z₀, m₁, m₂, z₁): over the texel's footprint of `downsample`² map texels, z₀ and z₁ are
//! the depths nearest and farthest from the sun (metres along the sun's rays from the
//! map's near plane) and mⱼ = mean(e^(−j·k·(z − z₀))) for j = 1, 2, with
//! k = `froxel.shadow_exponent` per metre.
//!
//! **Why these moments.** Under the canopy a footprint's depths are a two-point
//! mixture: leaves above the air, and the ground seen through the gaps, far below it.
//! Chebyshev's bound on moments of the warp X = −e^(−k·z) is exact for such a mixture
//! once the receiver is a few 1/k behind the leaves, because the warp puts the receiver
//! next to the gaps' value: it returns the gap fraction. A footprint with one depth (a
//! wall) has no variance and returns 0 behind it, whatever the distance: the
//! thin-wall leak of ESM, e^(−c·d) just behind an occluder, does not arise. The positive
//! warp of EVSM would mostly duplicate this bound here, at twice the storage, and plain
//! ESM saturates to "lit" at any gap when the ground lies far below. The moments are
//! stored relative to z₀, so k can be metres-scale without overflowing f32 over a map
//! that spans hundreds of metres. A lookup evaluates its four nearest texels each about
//! its own z₀ and filters their lit fractions bilinearly.
//!
//! **Why the depth range too.** A surface the sun grazes (a roof, the ground) spreads a
//! footprint's depths over tens of centimetres, and that spread is variance: alone,
//! Chebyshev's bound would light the air metres below a roof by a fifth. Behind the
//! farthest depth of a texel's footprint (z₁) every map texel in it occludes, so the
//! texel gives 0 there, and in front of the nearest (z₀) it gives 1, exactly as the
//! epipolar march's min/max trees decide; only between the two does the bound apply.
//!
//! [`prefilter`] and [`lit_fraction`] are the CPU references of the two shaders
//! (shaders/shadow_moments.wgsl, and `prefiltered_visible` in shaders/froxel_inject.wgsl).

use super::compute::ComputePass;
use super::entry;
use super::targets::{params_entry, ColorTarget, Params};
use crate::frame::{CascadeUniform, MAX_CASCADES};
use crate::gpu::GpuProfiler;
use crate::passes::work::PassWork;

/// The moments' texture format.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The variance below which a footprint counts as a single depth, in the warp's units
/// (X lies in −1..0): keeps Chebyshev's bound finite on flat footprints.
pub const MIN_VARIANCE: f64 = 1e-6;

/// One texel of the prefiltered map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    /// Depth nearest the sun over the footprint, metres.
    pub z0: f64,
    /// mean(e^(−k·(z − z₀))).
    pub m1: f64,
    /// mean(e^(−2k·(z − z₀))).
    pub m2: f64,
    /// Depth farthest from the sun over the footprint, metres.
    pub z1: f64,
}

/// CPU reference of the prefilter: `depth_m` is a `resolution`² map of depths in metres
/// (row-major), averaged over `factor`² footprints (clamped at the map's edge, as the
/// shader clamps its loads).
pub fn prefilter(depth_m: &[f64], resolution: u32, factor: u32, k: f64) -> Vec<Moments> {
    let out = resolution.div_ceil(factor);
    let mut texels = Vec::with_capacity((out * out) as usize);
    for oy in 0..out {
        for ox in 0..out {
            let at = |dx: u32, dy: u32| {
                let (x, y) = ((ox * factor + dx).min(resolution - 1), (oy * factor + dy).min(resolution - 1));
                depth_m[(y * resolution + x) as usize]
            };
            let footprint = || (0..factor).flat_map(move |dy| (0..factor).map(move |dx| (dx, dy)));
            let z0 = footprint().map(|(dx, dy)| at(dx, dy)).fold(f64::INFINITY, f64::min);
            let z1 = footprint().map(|(dx, dy)| at(dx, dy)).fold(f64::NEG_INFINITY, f64::max);
            let n = (factor * factor) as f64;
            let mean = |j: f64| footprint().map(|(dx, dy)| (-j * k * (at(dx, dy) - z0)).exp()).sum::<f64>() / n;
            texels.push(Moments { z0, m1: mean(1.0), m2: mean(2.0), z1 });
        }
    }
    texels
}

/// Chebyshev's upper bound on P(X ≥ t) for a variable of mean −`m1` and second moment
/// `m2`: the lit fraction of a footprint whose warped depths have these moments.
pub fn chebyshev(m1: f64, m2: f64, t: f64) -> f64 {
    let mean = -m1;
    if t <= mean {
        return 1.0;
    }
    let variance = (m2 - m1 * m1).max(MIN_VARIANCE);
    variance / (variance + (t - mean) * (t - mean))
}

/// The lit fraction at depth `z` (metres) of one texel's footprint: 1 in front of its
/// nearest depth, 0 behind its farthest, Chebyshev's bound on its moments between.
pub fn texel_lit_fraction(m: &Moments, z: f64, k: f64) -> f64 {
    if z <= m.z0 {
        1.0
    } else if z > m.z1 {
        0.0
    } else {
        chebyshev(m.m1, m.m2, -(-k * (z - m.z0)).exp())
    }
}

/// CPU reference of a lookup: each texel's lit fraction at depth `z`, mixed by their
/// weights (the bilinear weights, summing to 1). Filtering the fractions rather than
/// the moments keeps each texel's bound to its own footprint: mixing two footprints'
/// moments would add the variance between them, and light.
pub fn lit_fraction(texels: &[(f64, Moments)], z: f64, k: f64) -> f64 {
    texels.iter().map(|(w, m)| w * texel_lit_fraction(m, z, k)).sum()
}

/// Mirrors `MomentsParams` in shaders/shadow_moments.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct MomentsParams {
    /// z: k (1/m); xyw: unused.
    affine: [f32; 4],
    /// x: footprint side in map texels; y, z: the output's size.
    size: [u32; 4],
    /// Per cascade: z = x·d + y metres for depth d stored in its layer.
    layers: [[f32; 4]; MAX_CASCADES],
}

/// The depth mapping from the sun's map to metres along its rays: z = `scale`·d + `offset`,
/// which grows away from the sun in either depth convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthToMetres {
    /// Metres per unit of stored depth (negative for a reversed map).
    pub scale: f32,
    /// Metres at stored depth 0.
    pub offset: f32,
}

impl DepthToMetres {
    /// For a map of `depth_range` metres whose depth grows toward the sun when
    /// `toward_sun` is +1 (reversed) and away from it when −1.
    pub fn new(depth_range: f32, toward_sun: f32) -> Self {
        if toward_sun > 0.0 {
            DepthToMetres { scale: -depth_range, offset: depth_range }
        } else {
            DepthToMetres { scale: depth_range, offset: 0.0 }
        }
    }
}

/// What the map was last made from; while it stays the same the map is reused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MomentsKey {
    /// The renderer's count of shadow-map draws ([`crate::frame::FrameInfo::shadow_version`]);
    /// `None` for a caller's map of unknown age, which is prefiltered every frame.
    /// It changes with every redraw, so it covers the sun's frustum and depth mapping;
    /// a new map texture goes through [`ShadowMomentsPass::configure`], which forgets.
    pub shadow_version: Option<u64>,
    /// Footprint side.
    pub factor: u32,
    /// k, 1/m (bits, for equality).
    pub exponent_bits: u32,
    /// The cascades (layers) prefiltered.
    pub layers: u32,
}

/// The prefilter pass and its map.
pub struct ShadowMomentsPass {
    pass: ComputePass,
    params: Params<MomentsParams>,
    /// The map; the lookup binds its view.
    pub map: Option<ColorTarget>,
    group: Option<wgpu::BindGroup>,
    /// The key of what the map holds; `None` until made, or after its texture changed.
    made: Option<MomentsKey>,
    /// Set by [`ShadowMomentsPass::prepare`] when the next record must redo the map.
    due: Option<MomentsKey>,
    /// Whether the last record remade the map (for `frame.json` and tests).
    pub remade: bool,
}

impl ShadowMomentsPass {
    /// The pipeline; the map is allocated by [`ShadowMomentsPass::configure`].
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let pass = ComputePass::new(
            device,
            "shadow moments",
            "shadow_moments",
            "cs_main",
            frame_layout,
            &[
                params_entry(0),
                entry::shadow_texels(1),
                entry::storage_texture_of(2, FORMAT, wgpu::TextureViewDimension::D2Array),
            ],
        );
        ShadowMomentsPass {
            pass,
            params: Params::new(device, "shadow moments params"),
            map: None,
            group: None,
            made: None,
            due: None,
            remade: false,
        }
    }

    /// The map's side for a `resolution`² sun map and footprint side `factor`.
    pub fn side(resolution: u32, factor: u32) -> u32 {
        resolution.div_ceil(factor.max(1))
    }

    /// (Re)allocates a `side`² map, a layer per layer of `shadow_map`, and rebinds; what
    /// it held is dropped. Fewer cascades make a smaller map too, so the map follows the
    /// settings and never keeps the most layers a session asked for.
    pub fn configure(&mut self, device: &wgpu::Device, shadow_map: &wgpu::TextureView, side: u32) {
        let layers = shadow_map.texture().depth_or_array_layers();
        let stale = |m: &ColorTarget| m.texture.width() != side || m.texture.depth_or_array_layers() != layers;
        if self.map.as_ref().is_none_or(stale) {
            self.map = Some(ColorTarget::storage_layers(device, "shadow moments", side, layers, FORMAT));
        }
        let view = &self.map.as_ref().expect("made above").view;
        self.group = Some(self.pass.make_group(
            device,
            &[
                self.params.buffer.as_entire_binding(),
                wgpu::BindingResource::TextureView(shadow_map),
                wgpu::BindingResource::TextureView(view),
            ],
        ));
        self.made = None;
    }

    /// Schedules the map to be remade at the next record unless it already holds `key`:
    /// the first `cascades.len()` layers, each read with its cascade's depth mapping
    /// (`mapping` is cascade 0's; a cascade's depth d maps to cascade 0's as
    /// (d − offset)/scale).
    pub fn prepare(
        &mut self,
        queue: &wgpu::Queue,
        key: MomentsKey,
        mapping: DepthToMetres,
        k: f32,
        cascades: &[CascadeUniform],
    ) {
        if key.shadow_version.is_some() && self.made == Some(key) {
            self.due = None;
            return;
        }
        let side = self.map.as_ref().map_or(0, |m| m.texture.width());
        let mut layers = [[0.0; 4]; MAX_CASCADES];
        for (l, c) in layers.iter_mut().zip(cascades) {
            let (s, o) = (c.scale[2], c.offset[2]);
            *l = [mapping.scale / s, mapping.offset - mapping.scale * o / s, 0.0, 0.0];
        }
        let size = [key.factor, side, side, cascades.len() as u32];
        self.params.write(queue, &MomentsParams { affine: [0.0, 0.0, k, 0.0], size, layers });
        self.due = Some(key);
    }

    /// Remakes the map if [`ShadowMomentsPass::prepare`] found it stale.
    pub fn record(&mut self, enc: &mut wgpu::CommandEncoder, frame: &wgpu::BindGroup, profiler: &mut GpuProfiler) {
        self.remade = false;
        let (Some(due), Some(group), Some(map)) = (self.due.take(), &self.group, &self.map) else {
            return;
        };
        self.remade = true;
        let ts = profiler.compute_pass(enc, "shadow moments");
        let mut p = enc
            .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("shadow moments"), timestamp_writes: ts });
        self.pass.bind(&mut p, frame, group);
        let side = map.texture.width();
        p.dispatch_workgroups(side.div_ceil(8), side.div_ceil(8), due.layers);
        self.made = Some(due);
    }

    /// The pass's work when it runs: each output texel loads its footprint once, 2×2 texels
    /// a step, and writes once.
    pub fn work(resolution: u32, factor: u32) -> PassWork {
        let side = Self::side(resolution, factor) as u64;
        let up = |n: u64| n.div_ceil(8) * 8;
        PassWork::threads("shadow moments", up(side) * up(side))
            .taps(side * side * 4 * (factor as u64).div_ceil(2).pow(2))
            .writes(side * side)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: f64 = 4.0;

    fn flat(z: f64) -> Moments {
        Moments { z0: z, m1: 1.0, m2: 1.0, z1: z }
    }

    #[test]
    fn below_a_roof_the_sun_grazes_nothing_leaks() {
        // Depths spread evenly over 0.43 m across the footprint (a 20 cm footprint of a
        // roof 25° from the sun's rays): variance the bound alone would read as gaps.
        let depths: Vec<f64> = (0..16).map(|i| 10.0 + 0.43 * (i % 4) as f64 / 3.0).collect();
        let m = prefilter(&depths, 4, 4, K)[0];
        assert!(chebyshev(m.m1, m.m2, -(-K * 3.0).exp()) > 0.1, "the bound alone leaks");
        assert_eq!(lit_fraction(&[(1.0, m)], 13.0, K), 0.0);
        // Within the spread, between 0 and 1.
        let v = lit_fraction(&[(1.0, m)], 10.2, K);
        assert!(v > 0.0 && v < 1.0, "{v}");
    }

    #[test]
    fn behind_a_wall_nothing_leaks_at_any_distance() {
        let wall = flat(10.0);
        for d in [0.05, 0.25, 1.0, 10.0, 300.0] {
            let v = lit_fraction(&[(1.0, wall)], 10.0 + d, K);
            assert!(v < 2e-3, "{d} m behind the wall: {v}");
        }
        // In front of it, lit.
        assert_eq!(lit_fraction(&[(1.0, wall)], 9.0, K), 1.0);
    }

    #[test]
    fn under_leaves_with_gaps_the_bound_is_the_gap_fraction() {
        // A footprint of leaves at 10 m and ground at 40 m through a fraction p of it.
        for p in [0.05, 0.3, 0.7] {
            let depths: Vec<f64> = (0..100).map(|i| if (i as f64) < p * 100.0 { 40.0 } else { 10.0 }).collect();
            let m = prefilter(&depths, 10, 10, K)[0];
            assert_eq!(m.z0, 10.0);
            // Two metres below the leaves and far above the ground: the gap fraction.
            let v = lit_fraction(&[(1.0, m)], 12.0, K);
            assert!((v - p).abs() < 0.01, "gaps {p}: {v}");
            // Right under the leaves, within 1/k, the bound overestimates but stays a bound.
            let near = lit_fraction(&[(1.0, m)], 10.1, K);
            assert!(near >= p - 1e-12 && near <= 1.0, "{near}");
        }
    }

    #[test]
    fn texels_far_apart_in_depth_mix_without_overflow() {
        // A wall texel beside one that sees 300 m further: their moments rescale to the
        // nearer z0 without overflowing, and a receiver between them is lit in the far
        // texel's share.
        let (wall, floor) = (flat(5.0), flat(305.0));
        let v = lit_fraction(&[(0.25, wall), (0.75, floor)], 50.0, 50.0);
        assert!(v.is_finite() && (v - 0.75).abs() < 0.01, "{v}");
        // Beyond both, dark.
        assert!(lit_fraction(&[(0.25, wall), (0.75, floor)], 306.0, 50.0) < 1e-3);
    }

    #[test]
    fn the_prefilter_clamps_at_the_edge_and_keeps_moments_in_range() {
        let res = 5;
        let depths: Vec<f64> = (0..res * res).map(|i| (i % 7) as f64 * 3.0).collect();
        let texels = prefilter(&depths, res, 2, K);
        assert_eq!(texels.len(), 9);
        for m in &texels {
            assert!(m.m1 > 0.0 && m.m1 <= 1.0 && m.m2 > 0.0 && m.m2 <= m.m1, "{m:?}");
        }
        // The last column's footprint repeats the map's last column.
        assert_eq!(texels[2].z0, depths[4].min(depths[9]));
    }
}
