//! Epipolar sampling with 1D min/max shadow trees (Engelhardt & Dachsbacher 2010, Chen et
//! al. 2011, Yusov 2013): the paper's outlook. The volumetric march's integral, evaluated
//! only at samples along lines through the sun's screen position (where in-scattering
//! varies slowly), ray-marched only where the light or depth breaks between them,
//! skipping whole lit or shadowed runs of each ray with a per-slice min/max tree, and
//! interpolated back to pixels. The same physics as `volumetric`: the same integrand,
//! coefficients, phase functions, `volumetric.max_distance` and `shadow_contrast`.
//!
//! The frame, pass by pass (shaders/epipolar_*.wgsl): endpoints → coordinates →
//! coarse (closed form, depth) → refine (grid and depth breaks) → trees → march →
//! rounds of split + march (until the lit fraction no longer breaks between marched
//! neighbours) → interpolate → unwarp. Two choices depart from Yusov: interpolation
//! carries the march's result divided by the unshadowed closed form (exact where
//! nothing is shadowed, so refinement needs no closed-form criterion), and refinement
//! also splits on the marched light itself, which sees shadows; the closed form does not.
//!
//! `epipolar.march = stochastic` replaces the texel-exact march (one lookup per shadow
//! texel, about a thousand under the canopy) with `epipolar.samples` jittered lookups per
//! ray, the volumetric march's, and accumulates the unwarped image over frames with the
//! volumetric march's temporal pass: a history per screen pixel, reprojected from depth.
//! Not per slice sample: the epipole and every slice move whenever the camera does, so a
//! slice sample's history would hold only while the view stands perfectly still, where
//! the screen-space one holds in both (a still view reads its own texel back and
//! converges as the running mean, n/(n+1)).

pub mod geometry;

use super::registry::TechniqueEntry;
use super::{
    DerivedBuffer, FrameInputs, NamedBuffer, ShadowSamplers, ShaftOutput, ShaftTechnique, Transmittance, Upsample,
};
use crate::frame::FrameInfo;
use crate::gpu::readback::{read_texture, Image};
use crate::gpu::GpuProfiler;
use crate::passes::epipolar::{formats, march_grid, march_variant, EpipolarParams, EpipolarPasses};
use crate::passes::targets::{ColorTarget, Params};
use crate::passes::temporal::{TemporalBindings, TemporalPass};
use crate::passes::work::PassWork;
use crate::settings::{EpipolarMarch, Jitter, Settings};

/// The registry's entry.
pub const ENTRY: TechniqueEntry = TechniqueEntry {
    name: "epipolar",
    summary: "epipolar sampling with 1D min/max shadow trees (Engelhardt & Dachsbacher 2010, Yusov 2013)",
    create: |gpu| Box::new(EpipolarShafts::new(gpu.device, gpu.queue, gpu.frame_layout)),
    ladder: |quick| {
        let grids: &[(u32, u32)] = if quick { &[(512, 256)] } else { &[(256, 128), (512, 256), (1024, 512)] };
        let mut rungs = Vec::new();
        for &(slices, samples) in grids {
            for tree in [true, false] {
                rungs.push(vec![
                    ("epipolar.slices", slices.to_string()),
                    ("epipolar.samples_per_slice", samples.to_string()),
                    ("epipolar.min_max", tree.to_string()),
                ]);
            }
        }
        // The stochastic march: (slices, samples per slice, lookups per ray). Its rays are
        // cheap, so it starts from every 4th sample: two split rounds instead of four,
        // which cost more than the rays they save (at 320×180, 256 × 128 and 8 lookups,
        // 41 → 34 ms in one run, same-shadow FLIP 0.0213 → 0.0201).
        let stochastic: &[(u32, u32, u32)] = if quick {
            &[(256, 128, 16)]
        } else {
            &[(256, 128, 8), (256, 128, 16), (256, 128, 32), (512, 256, 8), (512, 256, 16), (512, 256, 32)]
        };
        for &(slices, samples, lookups) in stochastic {
            rungs.push(vec![
                ("epipolar.slices", slices.to_string()),
                ("epipolar.samples_per_slice", samples.to_string()),
                ("epipolar.march", "stochastic".to_string()),
                ("epipolar.samples", lookups.to_string()),
                ("epipolar.initial_step", "4".to_string()),
            ]);
        }
        rungs
    },
    library: true,
    brute_force: Some(brute_force),
};

/// Brute force, as Yusov compares: the per-pixel `volumetric` march at full resolution
/// with as many steps as the epipolar march takes at most (one per shadow-map texel
/// unless `max_samples_on_ray` caps it), no jitter and no blur.
fn brute_force(s: &Settings) -> super::registry::Rung {
    let e = &s.epipolar;
    let steps = if e.max_samples_on_ray == 0 { s.shadow.resolution } else { e.max_samples_on_ray };
    vec![
        ("technique", "volumetric".to_string()),
        ("volumetric.samples", steps.to_string()),
        ("volumetric.resolution_scale", "1".to_string()),
        ("volumetric.jitter", "none".to_string()),
        ("volumetric.blur", "none".to_string()),
    ]
}

/// A texture and its view.
struct Target {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

impl Target {
    fn new(device: &wgpu::Device, label: &str, size: (u32, u32), format: wgpu::TextureFormat) -> Self {
        Self::with_usage(device, label, size, format, wgpu::TextureUsages::RENDER_ATTACHMENT)
    }

    fn with_usage(
        device: &wgpu::Device,
        label: &str,
        (w, h): (u32, u32),
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: w.max(1), height: h.max(1), depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: usage | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Target { texture, view }
    }
}

/// Everything sized by the frame, the slice grid and the shadow map.
struct Buffers {
    ends: Target,
    slice_uv: Target,
    coords: Target,
    coarse: Target,
    /// Ping-pong: the refinement writes [0], each split round the other one.
    sources: [Target; 2],
    /// The march's output at ray-marched samples.
    marched: Target,
    /// The trees' fine and coarse levels.
    trees: [Target; 2],
    interpolated: Target,
    unwarped: Target,
    info: Target,
    /// The ray-marched samples' list (a count, then j | i << 16 each).
    list: wgpu::Buffer,
    /// The march's indirect dispatch size.
    dispatch: wgpu::Buffer,
    /// The march's shadow lookups (a 64-bit count in two words) and rays this frame.
    work_counts: wgpu::Buffer,
    /// The stochastic march's accumulation (full resolution; 1×1 for the exact march):
    /// this frame's at f32, its copy the next frame reads, and the image the resolve reads.
    accumulated: ColorTarget,
    history: ColorTarget,
    temporal_image: ColorTarget,
    /// One bind group per pass, in frame order; the tree levels' after.
    groups: Groups,
}

struct Groups {
    endpoints: wgpu::BindGroup,
    coords: wgpu::BindGroup,
    coarse: wgpu::BindGroup,
    refine: wgpu::BindGroup,
    /// Split rounds reading sources [0] and [1].
    split: [wgpu::BindGroup; 2],
    /// The fine and the coarse level's passes.
    trees: [wgpu::BindGroup; 2],
    /// Compaction of sources [0] and [1].
    compact: [wgpu::BindGroup; 2],
    march: wgpu::BindGroup,
    interpolate: wgpu::BindGroup,
    unwarp: wgpu::BindGroup,
}

/// What the buffers were made for.
#[derive(Clone, Copy, PartialEq, Debug)]
struct Key {
    size: (u32, u32),
    slices: u32,
    samples: u32,
    levels: u32,
    /// Split rounds: until runs are one sample long.
    rounds: u32,
    shadow_resolution: u32,
    /// The sun's cascades: a tree row per slice and cascade.
    cascades: u32,
    shadow_generation: u64,
    target_generation: u64,
    compare: wgpu::CompareFunction,
    /// `epipolar.march = stochastic`: the accumulation's buffers are allocated.
    stochastic: bool,
}

/// The epipolar technique's passes, buffers and last frame's parameters.
pub struct EpipolarShafts {
    passes: EpipolarPasses,
    unwarp_params: Params<[f32; 4]>,
    samplers: ShadowSamplers,
    nearest: wgpu::Sampler,
    buffers: Option<Buffers>,
    key: Option<Key>,
    generation: u64,
    capture: bool,
    toward_sun: f32,
    last: Option<EpipolarParams>,
    /// Whether the march is sized by the compacted list's indirect arguments. Not on GL:
    /// there (wgpu 30 on Mesa 22.3) the dispatch sometimes read a stale count written by
    /// the pass before, leaving listed samples unmarched from frame to frame; the march
    /// then dispatches the list's capacity, and invocations past its count exit.
    indirect: bool,
    /// The height fog's density at the eye, added to the march's Mie term (m⁻¹; 0 when
    /// the haze is homogeneous).
    eye_haze: f32,
    /// The stochastic march's accumulation over frames.
    temporal: TemporalPass,
    /// The volumetric march's jitter noise.
    noise: wgpu::TextureView,
    /// The history index of the frame the accumulation's history holds, if it holds one.
    history_index: Option<u32>,
    /// This frame's, when it accumulates: whether it uses the history, its index.
    accumulate: Option<(bool, u32)>,
}

/// log2 of the sections per leaf (`FINE_LEVEL` in shaders/epipolar_common.wgsl).
const FINE_LEVEL: u32 = 4;

/// The widths of the trees' fine and coarse levels: there are up to twice the shadow
/// map's resolution sections along a line.
fn level_widths(shadow_resolution: u32, levels: u32) -> [u32; 2] {
    let sections = 2 * shadow_resolution;
    [sections.div_ceil(1 << FINE_LEVEL.min(levels)), sections.div_ceil(1 << levels)]
}

/// Rounds of the shadow-aware refinement: each halves the runs it splits, from the
/// initial step down to single samples.
fn split_rounds(s: &Settings) -> u32 {
    s.epipolar.initial_step.max(1).next_power_of_two().trailing_zeros()
}

fn tree_levels(s: &Settings) -> u32 {
    s.epipolar.max_tree_step.max(2).trailing_zeros().min(10)
}

impl EpipolarShafts {
    /// The pipelines and the jitter noise; buffers are allocated at the first configure.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, frame_layout: &wgpu::BindGroupLayout) -> Self {
        EpipolarShafts {
            passes: EpipolarPasses::new(device, frame_layout),
            unwarp_params: Params::new(device, "epipolar unwarp params"),
            samplers: ShadowSamplers::new(device, "epipolar shadow compare"),
            nearest: device
                .create_sampler(&wgpu::SamplerDescriptor { label: Some("epipolar nearest"), ..Default::default() }),
            buffers: None,
            key: None,
            generation: 0,
            capture: false,
            toward_sun: -1.0,
            last: None,
            indirect: device.adapter_info().backend != wgpu::Backend::Gl,
            eye_haze: 0.0,
            temporal: TemporalPass::new(device, frame_layout),
            noise: super::volumetric::upload_noise(device, queue),
            history_index: None,
            accumulate: None,
        }
    }

    /// Lists the samples to march that are not marched yet, and marches them.
    fn march_new(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        compact: &wgpu::BindGroup,
        samples: u32,
        profiler: &mut GpuProfiler,
    ) {
        let (Some(b), p) = (&self.buffers, &self.passes) else { return };
        enc.clear_buffer(&b.list, 0, Some(4));
        {
            let ts = profiler.compute_pass(enc, "epi compact");
            let mut c = enc
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("epi compact"), timestamp_writes: ts });
            p.compact.bind(&mut c, frame, compact);
            let (x, y) = march_grid(samples);
            c.dispatch_workgroups(x, y, 1);
        }
        {
            let mut c = enc
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("epi args"), timestamp_writes: None });
            p.args.bind(&mut c, frame, compact);
            c.dispatch_workgroups(1, 1, 1);
        }
        let ts = profiler.compute_pass(enc, "epi march");
        let mut c =
            enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("epi march"), timestamp_writes: ts });
        p.march.bind(&mut c, frame, &b.groups.march);
        if self.indirect {
            c.dispatch_workgroups_indirect(&b.dispatch, 0);
        } else {
            let (x, y) = march_grid(samples);
            c.dispatch_workgroups(x, y, 1);
        }
    }

    /// The sources after the last split round.
    fn final_sources(&self) -> Option<&Target> {
        Some(&self.buffers.as_ref()?.sources[(self.key?.rounds % 2) as usize])
    }

    fn allocate(&mut self, device: &wgpu::Device, key: Key, inputs: &FrameInputs) -> Buffers {
        use formats::*;
        let (n, m) = (key.slices, key.samples);
        let widths = level_widths(key.shadow_resolution, key.levels);
        let grid = (m, n);
        let t = |label, size, format| Target::new(device, label, size, format);
        let ends = t("epipolar ends", (n, 1), PRECISE);
        let slice_uv = t("epipolar slice lines", (n, 1), PRECISE);
        let coords = t("epipolar coords", grid, PRECISE);
        let coarse = t("epipolar coarse", grid, LIGHT);
        let sources = [t("epipolar sources", grid, SOURCES), t("epipolar sources split", grid, SOURCES)];
        // A row per slice and cascade.
        let rows = n * key.cascades;
        let trees =
            [t("epipolar tree fine", (widths[0], rows), TREE), t("epipolar tree coarse", (widths[1], rows), TREE)];
        let marched = Target::with_usage(device, "epipolar marched", grid, RAYS, wgpu::TextureUsages::STORAGE_BINDING);
        let buffer = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        let list = buffer(
            "epipolar march list",
            4 + 4 * (m as u64 * n as u64),
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );
        let dispatch =
            buffer("epipolar march dispatch", 12, wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT);
        let counts = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
        let work_counts = buffer("epipolar march work", 16, counts);
        let interpolated = t("epipolar inscatter", grid, LIGHT);
        let unwarped = t("epipolar unwarped", inputs.size, LIGHT);
        let (w, h) = if key.stochastic { inputs.size } else { (1, 1) };
        let history_format = super::volumetric::HISTORY_FORMAT;
        let accumulated = ColorTarget::storage(device, "epipolar accumulated", w, h, history_format);
        let history = ColorTarget::storage(device, "epipolar history", w, h, history_format);
        let temporal_image = ColorTarget::storage(device, "epipolar temporal", w, h, LIGHT);
        let bindings = TemporalBindings {
            current: &unwarped.view,
            history: &history.view,
            linear_depth: inputs.linear_depth,
            accumulated: &accumulated.view,
            image: &temporal_image.view,
        };
        self.temporal.bind(device, &bindings, (w, h));
        self.history_index = None;
        let info = t("epipolar unwarp info", inputs.size, LIGHT);
        let final_sources = &sources[(key.rounds % 2) as usize];
        let sampler = self.samplers.get(key.compare);
        let p = &self.passes;
        let params = p.params.buffer.as_entire_binding();
        use wgpu::BindingResource::{Sampler, TextureView as V};
        let groups = Groups {
            endpoints: p.endpoints.make_group(device, std::slice::from_ref(&params)),
            coords: p.coords.make_group(device, &[params.clone(), V(&ends.view), V(inputs.linear_depth)]),
            coarse: p.coarse.make_group(device, &[params.clone(), V(&coords.view)]),
            refine: p.refine.make_group(device, &[params.clone(), V(&coords.view), V(&coarse.view), V(&ends.view)]),
            split: [0, 1].map(|k| {
                p.split.make_group(device, &[params.clone(), V(&sources[k].view), V(&marched.view), V(&coarse.view)])
            }),
            trees: [0, 1].map(|k| {
                // The coarse level reads the fine one; the fine pass does not read that
                // slot, and takes the texture it does not draw into.
                let finer = V(&trees[1 - k].view);
                let resources =
                    [params.clone(), V(&slice_uv.view), V(inputs.shadow_map), finer, Sampler(&self.nearest)];
                let pass = if k == 0 { &p.tree_fine } else { &p.tree_coarse };
                pass.make_group(device, &resources)
            }),
            compact: [0, 1].map(|k| {
                let previous = V(&sources[1 - k].view);
                let resources = [
                    params.clone(),
                    V(&sources[k].view),
                    list.as_entire_binding(),
                    dispatch.as_entire_binding(),
                    previous,
                ];
                p.compact.make_group(device, &resources)
            }),
            march: p.march.make_group(
                device,
                &[
                    params.clone(),
                    V(&coords.view),
                    list.as_entire_binding(),
                    V(&slice_uv.view),
                    V(&trees[0].view),
                    V(&trees[1].view),
                    V(inputs.shadow_map),
                    Sampler(sampler),
                    V(&marched.view),
                    V(inputs.shadow_map),
                    work_counts.as_entire_binding(),
                    V(&self.noise),
                ],
            ),
            interpolate: p.interpolate.make_group(
                device,
                &[params.clone(), V(&coords.view), V(&final_sources.view), V(&marched.view), V(&coarse.view)],
            ),
            unwarp: p.unwarp.make_group(
                device,
                &[
                    params.clone(),
                    V(&ends.view),
                    V(&interpolated.view),
                    V(inputs.linear_depth),
                    V(inputs.shadow_map),
                    Sampler(sampler),
                    self.unwarp_params.buffer.as_entire_binding(),
                    V(inputs.shadow_map),
                    params,
                ],
            ),
        };
        Buffers {
            ends,
            slice_uv,
            coords,
            coarse,
            sources,
            marched,
            trees,
            interpolated,
            unwarped,
            info,
            list,
            dispatch,
            work_counts,
            accumulated,
            history,
            temporal_image,
            groups,
        }
    }
}

/// Begins a pass into one target (or two), clearing it.
fn pass<'a, const N: usize>(
    enc: &'a mut wgpu::CommandEncoder,
    label: &str,
    targets: [&'a wgpu::TextureView; N],
    ts: Option<wgpu::RenderPassTimestampWrites<'a>>,
) -> wgpu::RenderPass<'a> {
    pass_with(enc, label, targets, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), ts)
}

/// Begins a pass that keeps what its targets hold outside what it draws: a clear would
/// wipe the whole texture, scissor or not, and the tree levels share two textures. The
/// attachments are an array of the targets' count, so a frame's dozen passes allocate
/// nothing here.
fn pass_with<'a, const N: usize>(
    enc: &'a mut wgpu::CommandEncoder,
    label: &str,
    targets: [&'a wgpu::TextureView; N],
    load: wgpu::LoadOp<wgpu::Color>,
    ts: Option<wgpu::RenderPassTimestampWrites<'a>>,
) -> wgpu::RenderPass<'a> {
    let attachments = targets.map(|view| {
        Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
        })
    });
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: None,
        timestamp_writes: ts,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

impl ShaftTechnique for EpipolarShafts {
    fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &FrameInputs) {
        let e = &settings.epipolar;
        self.capture = inputs.capture;
        self.toward_sun = inputs.shadow_depth.toward_sun();
        let key = Key {
            size: inputs.size,
            slices: e.slices,
            samples: e.samples_per_slice,
            levels: tree_levels(settings),
            rounds: split_rounds(settings),
            shadow_resolution: inputs.shadow_map.texture().width(),
            cascades: inputs.shadow_cascades,
            shadow_generation: inputs.shadow_generation,
            target_generation: inputs.target_generation,
            compare: inputs.shadow_depth.lit_compare(),
            stochastic: e.march == EpipolarMarch::Stochastic,
        };
        if self.key == Some(key) {
            return;
        }
        self.buffers = None;
        self.buffers = Some(self.allocate(device, key, inputs));
        self.key = Some(key);
        self.generation += 1;
    }

    fn prepare(&mut self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo) {
        let Some(key) = self.key else { return };
        let (e, v) = (&settings.epipolar, &settings.volumetric);
        let c = info.medium;
        let view_proj = info.camera.view_proj().as_dmat4();
        let (epipole, in_front) = geometry::epipole(view_proj, info.sun_direction.as_dvec3());
        let resolution = key.shadow_resolution;
        let most = e.max_samples_on_ray;
        // Height fog and fog volumes: the min/max tree's sections are integrated in
        // closed form for a constant extinction, so the march takes the medium at the
        // eye as homogeneous (a volume the eye is not in adds no light here); the
        // surfaces' transmittance (the resolve) stays exact.
        let eye = info.camera.position.as_dvec3();
        let fog = crate::atmosphere::HeightFog::from_settings(&settings.atmosphere).map_or(0.0, |f| f.density(eye.y));
        let local: f64 = settings
            .atmosphere
            .volumes
            .iter()
            .map(|v| crate::atmosphere::volumes::LocalVolume::from_settings(v).density_at(eye))
            .sum();
        let eye_haze = (fog + local) as f32;
        self.eye_haze = eye_haze;
        // The stochastic march accumulates as the volumetric one does (volumetric.rs's
        // `prepare`): the history when this technique's own holds the frame before, the
        // jitter advanced per frame, the sun's in-scatter kept signed until the mean.
        let stochastic = key.stochastic;
        let tuning = (v.history_weight, v.disocclusion_tolerance);
        self.accumulate = self.temporal.begin_frame(queue, info, stochastic, self.history_index, tuning);
        let jitter = match v.jitter {
            Jitter::None => 0,
            Jitter::White => 1,
            Jitter::Blue => 2,
            Jitter::Interleaved => 3,
        };
        let offset = if stochastic { super::volumetric::jitter_offset(info.history.index) } else { 0.0 };
        let params = EpipolarParams {
            counts: [e.slices, e.samples_per_slice, e.initial_step, e.min_max as u32],
            values: [
                e.refinement_threshold,
                v.max_distance,
                v.shadow_contrast,
                self.toward_sun * 2.0 * info.shadow.first().texel_size / info.shadow.first().depth_range,
            ],
            epipole: [
                epipole.x as f32,
                epipole.y as f32,
                in_front as u32 as f32,
                (self.toward_sun > 0.0) as u32 as f32,
            ],
            march: [resolution, most, key.levels, e.fallback_samples],
            beta_rayleigh: (c.beta_rayleigh.as_vec3()).extend(c.mie_g as f32).to_array(),
            beta_mie: (c.beta_mie.as_vec3() + glam::Vec3::splat(eye_haze)).extend(0.0).to_array(),
            screen: [key.size.0 as f32, key.size.1 as f32, offset, 0.0],
            stochastic: [e.samples.max(1), jitter, stochastic as u32, 0],
        };
        self.passes.params.write(queue, &params);
        let soft = v.soft_shadows as usize;
        (self.passes.march.variant, self.passes.unwarp.variant, self.passes.unwarp_capture.variant) =
            (march_variant(v.soft_shadows, stochastic, info.shadow.count > 1), soft, soft);
        self.unwarp_params.write(queue, &[v.depth_sigma.max(0.02) * 2.0, 0.0, 0.0, 0.0]);
        self.last = Some(params);
    }

    fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        settings: &Settings,
        profiler: &mut GpuProfiler,
    ) {
        let Some(b) = &self.buffers else { return };
        let p = &self.passes;
        let g = &b.groups;
        enc.clear_buffer(&b.work_counts, 0, None);
        {
            let mut r =
                pass(enc, "epi endpoints", [&b.ends.view, &b.slice_uv.view], profiler.render_pass("epi endpoints"));
            p.endpoints.draw_with(&mut r, frame, &g.endpoints);
        }
        {
            let mut r = pass(enc, "epi coords", [&b.coords.view], profiler.render_pass("epi coords"));
            p.coords.draw_with(&mut r, frame, &g.coords);
        }
        {
            let mut r = pass(enc, "epi coarse", [&b.coarse.view], profiler.render_pass("epi coarse"));
            p.coarse.draw_with(&mut r, frame, &g.coarse);
        }
        {
            let mut r = pass(enc, "epi refine", [&b.sources[0].view], profiler.render_pass("epi refine"));
            p.refine.draw_with(&mut r, frame, &g.refine);
        }
        // The trees serve only the exact march; the stochastic one reads none.
        if settings.epipolar.min_max && !self.key.is_some_and(|k| k.stochastic) {
            for (k, pipeline) in [&p.tree_fine, &p.tree_coarse].into_iter().enumerate() {
                let mut r = pass(enc, "epi tree", [&b.trees[k].view], profiler.render_pass("epi tree"));
                pipeline.draw_with(&mut r, frame, &g.trees[k]);
            }
        }
        {
            // The first round's "previous sources": nothing marked.
            let none = wgpu::LoadOp::Clear(wgpu::Color { r: 65535.0, g: 65535.0, b: 0.0, a: 0.0 });
            pass_with(enc, "epi sources clear", [&b.sources[1].view], none, None);
        }
        let samples = settings.epipolar.slices * settings.epipolar.samples_per_slice;
        let rounds = self.key.map_or(0, |k| k.rounds);
        for round in 0..=rounds {
            let current = (round % 2) as usize;
            if round > 0 {
                let mut r = pass(enc, "epi refine", [&b.sources[current].view], profiler.render_pass("epi refine"));
                p.split.draw_with(&mut r, frame, &g.split[1 - current]);
            }
            self.march_new(enc, frame, &g.compact[current], samples, profiler);
        }
        {
            let mut r = pass(enc, "epi interpolate", [&b.interpolated.view], profiler.render_pass("epi interpolate"));
            p.interpolate.draw_with(&mut r, frame, &g.interpolate);
        }
        let ts = profiler.render_pass("epi unwarp");
        if self.capture {
            let mut r = pass(enc, "epi unwarp", [&b.unwarped.view, &b.info.view], ts);
            p.unwarp_capture.draw_with(&mut r, frame, &g.unwarp);
        } else {
            let mut r = pass(enc, "epi unwarp", [&b.unwarped.view], ts);
            p.unwarp.draw_with(&mut r, frame, &g.unwarp);
        }
        if let Some((_, index)) = self.accumulate {
            let ts = profiler.compute_pass(enc, "epi reprojection");
            self.temporal.record(enc, frame, ts, (&b.accumulated.texture, &b.history.texture));
            self.history_index = Some(index);
        } else {
            self.history_index = None;
        }
    }

    fn output(&self) -> Option<ShaftOutput<'_>> {
        let (b, last) = (self.buffers.as_ref()?, self.last?);
        let beta = glam::Vec3::from_slice(&last.beta_rayleigh[..3]) + glam::Vec3::from_slice(&last.beta_mie[..3])
            - glam::Vec3::splat(self.eye_haze);
        let image = if self.accumulate.is_some() { &b.temporal_image.view } else { &b.unwarped.view };
        Some(ShaftOutput {
            inscatter: image,
            upsample: Upsample::Full,
            scale: 1.0,
            transmittance: Transmittance::Homogeneous { beta_ext: beta, max_distance: last.values[1] },
            added_name: "inscatter",
            generation: self.generation,
        })
    }

    fn work(&self, device: &wgpu::Device, queue: &wgpu::Queue, settings: &Settings) -> Vec<PassWork> {
        let (Some(b), Some(key)) = (&self.buffers, self.key) else {
            return Vec::new();
        };
        let e = &settings.epipolar;
        let grid = key.slices as u64 * key.samples as u64;
        let n = key.slices as u64;
        let rounds = key.rounds as u64;
        // The march counts its own lookups and rays on the GPU; the rest follows from
        // the sizes the passes draw and dispatch.
        let words = crate::gpu::readback::read_words(device, queue, &b.work_counts).unwrap_or_default();
        let word = |i: usize| words.get(i).copied().unwrap_or(0) as u64;
        let (lookups, rays) = (word(0) | word(1) << 32, word(2));
        let soft = settings.volumetric.soft_shadows;
        // A soft lookup is a blocker search and a filter of up to `soft_shadow_taps` each.
        let per_lookup = if soft { 2 * settings.volumetric.soft_shadow_taps as u64 } else { 1 };
        // The exact march takes a lookup a section it does not skip; the stochastic one
        // `samples` a ray (fewer where a step falls just outside the map).
        let samples = if key.stochastic { rays * e.samples.max(1) as u64 } else { lookups };
        let mut march = PassWork::threads("epi march", rays).samples(samples).taps(lookups * per_lookup);
        // The stochastic march also reads its jitter.
        march = march.reads(rays * (4 + key.stochastic as u64)).writes(rays);
        if soft {
            march = march.bounded();
        }
        let mut out = vec![
            PassWork::threads("epi endpoints", n).writes(2 * n),
            PassWork::threads("epi coords", grid).reads(2 * grid).writes(grid),
            PassWork::threads("epi coarse", grid).reads(grid).writes(grid),
            // The first refinement's scan runs up to the initial step's two coarse loads a
            // sample; each split round reads a sample's run ends.
            PassWork::threads("epi refine", grid * (1 + rounds))
                .reads(grid * (3 + 2 * e.initial_step.max(1) as u64) + rounds * grid * 6)
                .writes(grid * (1 + rounds))
                .bounded(),
        ];
        if e.min_max && !key.stochastic {
            let rows = n * key.cascades as u64;
            let [fine, coarse] = level_widths(key.shadow_resolution, key.levels).map(|w| w as u64 * rows);
            // Each fine node gathers the 2 × 2 texels around each of its sections' midpoints.
            let gathers = fine << FINE_LEVEL.min(key.levels);
            let coarse_reads = fine;
            out.push(
                PassWork::threads("epi tree", fine + coarse)
                    .taps(gathers)
                    .reads(coarse_reads + fine)
                    .writes(fine + coarse),
            );
        }
        let (x, y) = march_grid(key.slices * key.samples);
        let compact = 64 * x as u64 * y as u64 * (1 + rounds);
        out.push(PassWork::threads("epi compact", compact).reads(2 * grid * (1 + rounds)).writes(rays));
        out.push(march);
        out.push(PassWork::threads("epi interpolate", grid).reads(grid * 6).writes(grid).bounded());
        let px = crate::passes::work::pixels(key.size);
        // A pixel whose slices give it no weight marches `fallback_samples` itself.
        let fallback = px * e.fallback_samples.max(1) as u64 * per_lookup;
        out.push(PassWork::threads("epi unwarp", px).taps(fallback).reads(px * 7).writes(px).bounded());
        if self.accumulate.is_some() {
            // As the volumetric march's reprojection (volumetric.rs's `work`).
            let reads = px * (1 + 9 + 1 + 4) + px;
            out.push(PassWork::threads("epi reprojection", px).reads(reads).writes(3 * px).bounded());
        }
        out
    }

    fn buffers(&self) -> Vec<NamedBuffer<'_>> {
        let (Some(b), Some(sources)) = (&self.buffers, self.final_sources()) else { return Vec::new() };
        let mut out = vec![
            NamedBuffer { name: "epipolar_coords", texture: &b.coords.texture },
            NamedBuffer { name: "epipolar_lit_fraction", texture: &b.interpolated.texture },
            NamedBuffer { name: "epipolar_rays", texture: &b.marched.texture },
            NamedBuffer { name: "epipolar_ends", texture: &b.ends.texture },
            NamedBuffer { name: "epipolar_sources", texture: &sources.texture },
        ];
        if self.capture {
            out.push(NamedBuffer { name: "epipolar_unwarp", texture: &b.info.texture });
        }
        if self.accumulate.is_some() {
            // This frame's own unwarped stochastic march, before the accumulation.
            out.push(NamedBuffer { name: "epipolar_unwarped", texture: &b.unwarped.texture });
        }
        out
    }

    fn report(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &Settings,
    ) -> serde_json::Map<String, serde_json::Value> {
        let Some(b) = &self.buffers else { return Default::default() };
        let Some(sources) = self.final_sources() else { return Default::default() };
        let (marched, valid) = marched_counts(&read_texture(device, queue, &sources.texture));
        let ends = read_texture(device, queue, &b.ends.texture);
        let valid_slices = ends.texels().filter(|t| t[0] > -1e29).count();
        let e = &settings.epipolar;
        let entry = serde_json::json!({
            "slices": e.slices,
            "samples_per_slice": e.samples_per_slice,
            "min_max": e.min_max,
            "march": e.march,
            "samples": e.samples,
            "history_used": self.accumulate.is_some_and(|(used, _)| used),
            "valid_slices": valid_slices,
            "valid_samples": valid,
            "marched_fraction": marched as f64 / (e.slices as f64 * e.samples_per_slice as f64),
            "epipole": self.last.map(|p| [p.epipole[0], p.epipole[1]]),
            "sun_in_front": self.last.map(|p| p.epipole[2] > 0.0),
        });
        serde_json::Map::from_iter([("epipolar".to_string(), entry)])
    }

    fn derived(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Vec<DerivedBuffer> {
        let Some(b) = &self.buffers else { return Vec::new() };
        let Some(sources) = self.final_sources() else { return Vec::new() };
        let sources = read_texture(device, queue, &sources.texture);
        let mut mask = Image { width: sources.width, height: sources.height, channels: 1, data: Vec::new() };
        mask.data = (0..sources.height)
            .flat_map(|i| (0..sources.width).map(move |j| (i, j)))
            .map(|(i, j)| marched_at(sources.at(j, i), j) as u32 as f32)
            .collect();
        let mut inscatter = read_texture(device, queue, &b.interpolated.texture);
        let coarse = read_texture(device, queue, &b.coarse.texture);
        for (t, c) in inscatter.data.chunks_mut(4).zip(coarse.data.chunks(4)) {
            for k in 0..3 {
                t[k] *= c[k];
            }
        }
        let mut out = vec![
            DerivedBuffer { name: "epipolar_inscatter", image: inscatter, png_only: false },
            DerivedBuffer { name: "epipolar_marched", image: mask, png_only: true },
        ];
        // The stochastic march builds no trees.
        if self.key.is_some_and(|k| !k.stochastic) {
            out.push(DerivedBuffer { name: "min_max", image: tree_levels_image(device, queue, b), png_only: false });
        }
        out
    }
}

/// A derived buffer of the last frame by its dump name (`epipolar_inscatter`,
/// `epipolar_marched`, `min_max`), for tests.
pub fn derived_image(h: &crate::headless::Headless, name: &str) -> Option<Image> {
    let t = h.renderer.technique()?;
    t.derived(&h.ctx.device, &h.ctx.queue).into_iter().find(|d| d.name == name).map(|d| d.image)
}

/// The sources of a sample that does not exist (`NO_SAMPLE` in the shaders).
const NO_SAMPLE: f32 = 65535.0;

/// Whether a sources texel (left, right) marks sample j as ray-marched: both its
/// sources are itself.
pub fn marched_at(sources: &[f32], j: u32) -> bool {
    sources[0] == j as f32 && sources[1] == j as f32
}

/// (ray-marched samples, valid samples) of a sources readback.
pub fn marched_counts(sources: &Image) -> (usize, usize) {
    let mut counts = (0, 0);
    for i in 0..sources.height {
        for j in 0..sources.width {
            let texel = sources.at(j, i);
            counts.0 += marched_at(texel, j) as usize;
            counts.1 += (texel[0] != NO_SAMPLE) as usize;
        }
    }
    counts
}

/// Both tree levels as one image, side by side: the fine level, then the coarse one.
fn tree_levels_image(device: &wgpu::Device, queue: &wgpu::Queue, b: &Buffers) -> Image {
    let [fine, coarse] = [0, 1].map(|k| read_texture(device, queue, &b.trees[k].texture));
    let width = fine.width + coarse.width;
    let mut data = Vec::with_capacity((width * fine.height * 2) as usize);
    for y in 0..fine.height {
        for img in [&fine, &coarse] {
            let row = (y * img.width * 2) as usize;
            data.extend_from_slice(&img.data[row..row + (img.width * 2) as usize]);
        }
    }
    Image { width, height: fine.height, channels: 2, data }
}
