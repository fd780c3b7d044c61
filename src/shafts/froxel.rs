//! Froxel volumetric fog (Wronski 2014, Hillaire 2015), as engines ship it: a
//! view-aligned grid of cells (`froxel.grid`) over `froxel.max_distance`, with Unreal's
//! exponential depth slices. Three passes:
//! 1. **injection** (compute, one thread per column of cells, front to back): in each cell
//!    the sun's visibility, averaged over `froxel.shadow_taps` comparisons spread through
//!    it or read once from the prefiltered map ([`crate::passes::shadow_moments`], remade
//!    only when the sun's map is redrawn), blended with the cell's reprojected history,
//!    and the in-scattering source S = β(θ)·E_sun·V;
//! 2. **integration** (compute, one thread per column): front to back with Hillaire's
//!    analytic step, writing in-scatter and transmittance at every slice boundary;
//! 3. **apply** (full screen): each pixel reads both volumes at its own depth,
//!    trilinearly, into full-resolution images the resolve composites.
//!
//! The physics is the volumetric march's: the same coefficients, phase functions and
//! shadow contrast. [`slice_depth`] and [`integrate_column`] are the CPU references.

use super::registry::TechniqueEntry;
use super::{
    DerivedBuffer, FrameInputs, NamedBuffer, ShadowSamplers, ShaftOutput, ShaftTechnique, Transmittance, Upsample,
};
use crate::frame::FrameInfo;
use crate::gpu::readback::{try_read_layer, Image};
use crate::gpu::GpuProfiler;
use crate::passes::compute::ComputePass;
use crate::passes::entry;
use crate::passes::fullscreen::{FullscreenDesc, FullscreenPass};
use crate::passes::shadow_moments::{self, DepthToMetres, MomentsKey, ShadowMomentsPass};
use crate::passes::targets::{linear_clamp_sampler, params_entry, uniform_params_entry, ColorTarget, Params};
use crate::passes::work::{pixels, PassWork};
use crate::settings::{FroxelIntegration, FroxelShadow, Settings};
use glam::DVec3;

/// The format of every froxel volume and output image.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The registry's entry.
pub const ENTRY: TechniqueEntry = TechniqueEntry {
    name: "froxel",
    summary: "froxel volumetric fog: in-scattering injected into a view-aligned grid, integrated per column (Wronski 2014, Hillaire 2015)",
    create: |gpu| Box::new(FroxelShafts::new(gpu.device, gpu.frame_layout)),
    ladder: |quick| {
        let grids: &[&str] =
            if quick { &["[160, 90, 64]", "[160, 90, 128]"] } else { &["[80, 45, 32]", "[160, 90, 64]", "[160, 90, 128]", "[320, 180, 128]"] };
        let shadows = ["taps", "prefiltered"];
        grids
            .iter()
            .flat_map(|g| shadows.map(|s| vec![("froxel.grid", g.to_string()), ("froxel.shadow", s.to_string())]))
            .collect()
    },
    library: true,
    brute_force: None,
};

/// Mirrors `FroxelParams` in shaders/froxel_common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FroxelParams {
    /// Rayleigh β (1/m).
    pub beta_rayleigh: [f32; 4],
    /// Mie β (1/m); w: g.
    pub beta_mie: [f32; 4],
    /// Reach, near, distribution scale, shadow contrast.
    pub grid: [f32; 4],
    /// O, B, history weight, shadow bias.
    pub mapping: [f32; 4],
    /// Jitter in the cell; w: clamp the history.
    pub jitter: [f32; 4],
    /// The previous world-to-clip matrix.
    pub previous_view_proj: [[f32; 4]; 4],
    /// The previous eye position.
    pub previous_pos: [f32; 4],
    /// The previous view direction.
    pub previous_fwd: [f32; 4],
    /// Grid size and shadow taps.
    pub size: [u32; 4],
    /// x: integration (0 analytic, 1 naive).
    pub modes: [u32; 4],
    /// The prefiltered map's depth mapping z = x·d + y metres, its exponent k (1/m) and
    /// the moments' least variance.
    pub moments: [f32; 4],
}

/// Most shadow taps per cell (`froxel.shadow_taps`' range).
pub const MAX_TAPS: usize = 64;

/// The injection's tap points in a cell, 0..1 per axis: Halton points in bases 2, 3
/// and 5, one per tap (the shader shifts the whole set by each frame's jitter).
pub fn tap_points() -> [[f32; 4]; MAX_TAPS] {
    std::array::from_fn(|t| {
        let t = t as u32;
        [radical_inverse(t, 2), radical_inverse(t, 3), radical_inverse(t, 5), 0.0]
    })
}

/// Unreal's slice distribution between the near plane and the reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceMapping {
    /// O.
    pub offset: f64,
    /// B, 1/m.
    pub scale: f64,
    /// S.
    pub distribution: f64,
}

impl SliceMapping {
    /// The mapping that puts boundary 0 at `near` and boundary `slices` at `reach`.
    pub fn new(near: f64, reach: f64, slices: u32, distribution: f64) -> Self {
        let top = (slices as f64 / distribution).exp2();
        let offset = (reach - near * top) / (reach - near);
        SliceMapping { offset, scale: (1.0 - offset) / near, distribution }
    }

    /// View depth of slice boundary `b` (the shaders' `slice_depth`).
    pub fn depth(&self, b: f64) -> f64 {
        ((b / self.distribution).exp2() - self.offset) / self.scale
    }

    /// Continuous slice coordinate of view depth `z` (the shaders' `depth_slice`).
    pub fn slice(&self, z: f64) -> f64 {
        (z * self.scale + self.offset).max(1e-300).log2() * self.distribution
    }
}

/// View depth of slice boundary `b` of `settings`' grid for a camera's near plane.
pub fn slice_depth(settings: &Settings, near: f32, b: f64) -> f64 {
    let f = &settings.froxel;
    SliceMapping::new(near as f64, f.reach(&settings.volumetric) as f64, f.grid[2], f.depth_distribution as f64)
        .depth(b)
}

/// CPU reference of one column's integration: the light accumulated over slices with
/// ray-length boundaries `bounds` (metres, `bounds[0]` = 0) and constant sources
/// `source[k]` per slice, through extinction `sigma`. Returns (L, T) at the far end.
pub fn integrate_column(bounds: &[f64], source: &[DVec3], sigma: DVec3, mode: FroxelIntegration) -> (DVec3, DVec3) {
    let (mut accum, mut t_acc) = (DVec3::ZERO, DVec3::ONE);
    for (w, s) in bounds.windows(2).zip(source) {
        let d = (w[1] - w[0]).max(0.0);
        let t = (-sigma * d).exp();
        let step = match mode {
            FroxelIntegration::Analytic => *s * (DVec3::ONE - t) / sigma.max(DVec3::splat(1e-7)),
            FroxelIntegration::Naive => *s * d,
        };
        accum += t_acc * step;
        t_acc *= t;
    }
    (accum, t_acc)
}

/// A volume the compute passes write and later passes sample: a 2D array with one layer
/// per depth slice (wgpu's GL backend binds a 3D storage texture one slice at a time).
struct Volume {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// The grid's depth slices; the texture may hold a spare layer ([`crate::gpu::array_layers`]).
    slices: u32,
}

impl Volume {
    fn new(device: &wgpu::Device, label: &str, [w, h, d]: [u32; 3]) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: w.max(1),
                height: h.max(1),
                depth_or_array_layers: crate::gpu::array_layers(w.max(1), h.max(1), d.max(1)),
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        Volume { texture, view, slices: d.max(1) }
    }

    /// Every slice read back and tiled left to right, top to bottom, in a near-square grid.
    fn tiled(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Option<Image> {
        let (w, h, d) = (self.texture.width(), self.texture.height(), self.slices);
        let columns = (d as f64).sqrt().ceil() as u32;
        let rows = d.div_ceil(columns);
        let mut out = Image {
            width: w * columns,
            height: h * rows,
            channels: 4,
            data: vec![0.0; (w * columns * h * rows * 4) as usize],
        };
        for k in 0..d {
            let slice = try_read_layer(device, queue, &self.texture, k).ok()?;
            let (ox, oy) = ((k % columns) * w, (k / columns) * h);
            for y in 0..h {
                let dst = (((oy + y) * out.width + ox) * 4) as usize;
                let src = (y * w * 4) as usize;
                out.data[dst..dst + (w * 4) as usize].copy_from_slice(&slice.data[src..src + (w * 4) as usize]);
            }
        }
        Some(out)
    }
}

fn storage_3d(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format: FORMAT,
            view_dimension: wgpu::TextureViewDimension::D2Array,
        },
        count: None,
    }
}

fn volume_entry(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    entry::texture(binding, wgpu::TextureSampleType::Float { filterable }, wgpu::TextureViewDimension::D2Array)
}

/// The grid's volumes, sized by `froxel.grid`.
struct Volumes {
    grid: [u32; 3],
    injected: Volume,
    history: Volume,
    inscatter: Volume,
    transmittance: Volume,
}

/// The full-resolution images the resolve reads.
struct Applied {
    inscatter: ColorTarget,
    transmittance: ColorTarget,
}

/// The bindings' inputs; when any changes, the bind groups are rebuilt.
#[derive(Clone, Copy, PartialEq, Debug)]
struct BindKey {
    size: (u32, u32),
    grid: [u32; 3],
    shadow_generation: u64,
    target_generation: u64,
    shadow_compare: wgpu::CompareFunction,
    /// The prefiltered map's side (1 with `froxel.shadow = taps`).
    moments_side: u32,
}

/// What the last frame used, for `frame.json`.
#[derive(Clone, Copy, Debug)]
struct LastFrame {
    mapping: SliceMapping,
    reach: f32,
    history_weight: f32,
    index: u32,
}

/// The froxel technique's passes and volumes.
pub struct FroxelShafts {
    inject: ComputePass,
    moments: ShadowMomentsPass,
    integrate: ComputePass,
    apply: FullscreenPass,
    params: Params<FroxelParams>,
    /// The injection's tap points ([`tap_points`]), written once.
    tap_points: wgpu::Buffer,
    shadow_samplers: ShadowSamplers,
    linear: wgpu::Sampler,
    volumes: Option<Volumes>,
    applied: Option<Applied>,
    groups: Option<[wgpu::BindGroup; 2]>,
    key: Option<BindKey>,
    generation: u64,
    toward_sun: f32,
    /// The sun map's depth in metres, for the prefiltered map and its lookups.
    depth_to_metres: DepthToMetres,
    /// The sun map's side in texels.
    shadow_resolution: u32,
    history_index: Option<u32>,
    last: Option<LastFrame>,
}

impl FroxelShafts {
    /// The pipelines; volumes are allocated at the first configure.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let inject = ComputePass::new(
            device,
            "froxel injection",
            "froxel_inject",
            "cs_main",
            frame_layout,
            &[
                uniform_params_entry(0),
                entry::shadow_map(1),
                entry::sampler(2, wgpu::SamplerBindingType::Comparison),
                volume_entry(3, true),
                entry::sampler(4, wgpu::SamplerBindingType::Filtering),
                storage_3d(5),
                uniform_params_entry(6),
                params_entry(7),
                entry::texture(
                    8,
                    wgpu::TextureSampleType::Float { filterable: false },
                    wgpu::TextureViewDimension::D2Array,
                ),
            ],
        );
        // Variant bits 1 MEDIUM_VARIES, 2 LIGHTS, 4 PREFILTERED, 8 CASCADES (see `prepare`).
        let inject = (1..16).fold(inject, |pass, bits: u32| {
            let constants: Vec<(&str, f64)> =
                [("MEDIUM_VARIES", 1), ("LIGHTS", 2), ("PREFILTERED", 4), ("CASCADES", 8)]
                    .into_iter()
                    .filter(|(_, bit)| bits & bit != 0)
                    .map(|(name, _)| (name, 1.0))
                    .collect();
            pass.with_variant(device, &constants)
        });
        let integrate = ComputePass::new(
            device,
            "froxel integration",
            "froxel_integrate",
            "cs_main",
            frame_layout,
            &[uniform_params_entry(0), volume_entry(1, false), storage_3d(2), storage_3d(3), params_entry(4)],
        )
        .with_variant(device, &[("MEDIUM_VARIES", 1.0)]);
        let apply = FullscreenPass::new(
            device,
            &FullscreenDesc {
                label: "froxel apply",
                module: "froxel_apply",
                entries: &[
                    uniform_params_entry(0),
                    entry::linear_depth(1),
                    volume_entry(2, true),
                    volume_entry(3, true),
                    entry::sampler(4, wgpu::SamplerBindingType::Filtering),
                ],
                targets: &[Some(FORMAT.into()), Some(FORMAT.into())],
                frame: Some(frame_layout),
                fragment: "fs_main",
            },
        );
        FroxelShafts {
            inject,
            moments: ShadowMomentsPass::new(device, frame_layout),
            integrate,
            apply,
            params: Params::new(device, "froxel params"),
            tap_points: wgpu::util::DeviceExt::create_buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some("froxel tap points"),
                    contents: bytemuck::cast_slice(&tap_points()),
                    usage: wgpu::BufferUsages::UNIFORM,
                },
            ),
            shadow_samplers: ShadowSamplers::new(device, "froxel shadow compare"),
            linear: linear_clamp_sampler(device),
            volumes: None,
            applied: None,
            groups: None,
            key: None,
            generation: 0,
            toward_sun: -1.0,
            depth_to_metres: DepthToMetres::new(1.0, -1.0),
            shadow_resolution: 1,
            history_index: None,
            last: None,
        }
    }

    fn bind(&mut self, device: &wgpu::Device, inputs: &FrameInputs, compare: wgpu::CompareFunction) {
        let Some(v) = &self.volumes else { return };
        let shadow_sampler = self.shadow_samplers.get(compare);
        let tv = wgpu::BindingResource::TextureView;
        let params = self.params.buffer.as_entire_binding();
        let inject = self.inject.make_group(
            device,
            &[
                params.clone(),
                tv(inputs.shadow_map),
                wgpu::BindingResource::Sampler(shadow_sampler),
                tv(&v.history.view),
                wgpu::BindingResource::Sampler(&self.linear),
                tv(&v.injected.view),
                self.tap_points.as_entire_binding(),
                params.clone(),
                tv(&self.moments.map.as_ref().expect("configured before binding").view),
            ],
        );
        let integrate = self.integrate.make_group(
            device,
            &[params.clone(), tv(&v.injected.view), tv(&v.inscatter.view), tv(&v.transmittance.view), params.clone()],
        );
        self.apply.bind(
            device,
            &[
                params,
                tv(inputs.linear_depth),
                tv(&v.inscatter.view),
                tv(&v.transmittance.view),
                wgpu::BindingResource::Sampler(&self.linear),
            ],
        );
        self.groups = Some([inject, integrate]);
    }

    fn write_params(
        &self,
        queue: &wgpu::Queue,
        settings: &Settings,
        info: &FrameInfo,
        history_weight: f32,
    ) -> LastFrame {
        let f = &settings.froxel;
        let c = info.medium;
        let rgb = |d: DVec3, w: f32| [d.x as f32, d.y as f32, d.z as f32, w];
        let reach = f.reach(&settings.volumetric);
        let mapping = SliceMapping::new(info.camera.near as f64, reach as f64, f.grid[2], f.depth_distribution as f64);
        let index = info.history.index;
        let jitter = if f.temporal && index > 0 {
            [radical_inverse(index, 2), radical_inverse(index, 3), radical_inverse(index, 5)]
        } else {
            [0.0; 3]
        };
        let previous = info.history.previous.unwrap_or(info.camera);
        let bias = self.toward_sun * 2.0 * info.shadow.first().texel_size / info.shadow.first().depth_range;
        let clamp = (info.history.still_frames == 0) as u32 as f32;
        let integration = match f.integration {
            FroxelIntegration::Analytic => 0,
            FroxelIntegration::Naive => 1,
        };
        self.params.write(
            queue,
            &FroxelParams {
                beta_rayleigh: rgb(c.beta_rayleigh, 0.0),
                beta_mie: rgb(c.beta_mie, c.mie_g as f32),
                grid: [reach, info.camera.near, f.depth_distribution, settings.volumetric.shadow_contrast],
                mapping: [mapping.offset as f32, mapping.scale as f32, history_weight, bias],
                jitter: [jitter[0], jitter[1], jitter[2], clamp],
                previous_view_proj: previous.view_proj().to_cols_array_2d(),
                previous_pos: previous.position.extend(0.0).to_array(),
                previous_fwd: previous.forward().extend(0.0).to_array(),
                size: [f.grid[0], f.grid[1], f.grid[2], f.shadow_taps],
                modes: [integration, 0, 0, 0],
                moments: [
                    self.depth_to_metres.scale,
                    self.depth_to_metres.offset,
                    f.shadow_exponent,
                    shadow_moments::MIN_VARIANCE as f32,
                ],
            },
        );
        LastFrame { mapping, reach, history_weight, index }
    }
}

/// The radical inverse of `i` in base `b`: the i-th Halton value.
fn radical_inverse(mut i: u32, b: u32) -> f32 {
    let (mut f, mut r) = (1.0f64, 0.0f64);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r as f32
}

impl ShaftTechnique for FroxelShafts {
    fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &FrameInputs) {
        self.toward_sun = inputs.shadow_depth.toward_sun();
        let f = &settings.froxel;
        let resolution = inputs.shadow_map.texture().width();
        self.shadow_resolution = resolution;
        let key = BindKey {
            size: inputs.size,
            grid: f.grid,
            shadow_generation: inputs.shadow_generation,
            target_generation: inputs.target_generation,
            shadow_compare: inputs.shadow_depth.lit_compare(),
            moments_side: match f.shadow {
                FroxelShadow::Taps => 1,
                FroxelShadow::Prefiltered => ShadowMomentsPass::side(resolution, f.shadow_downsample),
            },
        };
        if self.key == Some(key) {
            return;
        }
        if self.volumes.as_ref().is_none_or(|v| v.grid != key.grid) {
            let g = key.grid;
            self.volumes = Some(Volumes {
                grid: g,
                injected: Volume::new(device, "froxel injected", g),
                history: Volume::new(device, "froxel history", g),
                inscatter: Volume::new(device, "froxel in-scatter", g),
                transmittance: Volume::new(device, "froxel transmittance", g),
            });
            self.history_index = None;
        }
        if self.key.is_none_or(|k| k.size != key.size) || self.applied.is_none() {
            let (w, h) = inputs.size;
            self.applied = Some(Applied {
                inscatter: ColorTarget::new(device, "froxel applied in-scatter", w, h, FORMAT),
                transmittance: ColorTarget::new(device, "froxel applied T", w, h, FORMAT),
            });
        }
        // The moments' map, sized for the sun's map (1² when unused, so the layout binds).
        self.moments.configure(device, inputs.shadow_map, key.moments_side);
        self.bind(device, inputs, key.shadow_compare);
        self.key = Some(key);
        self.generation += 1;
    }

    fn prepare(&mut self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo) {
        let f = &settings.froxel;
        let index = info.history.index;
        let use_history = f.temporal && index > 0 && self.history_index == Some(index - 1);
        let weight = if use_history { info.history.blend_weight(f.history_weight) } else { 0.0 };
        let varies = crate::atmosphere::medium_varies(&settings.atmosphere);
        let prefiltered = f.shadow == FroxelShadow::Prefiltered;
        let cascades = info.shadow.count > 1;
        self.inject.variant = varies as usize
            | (!settings.lights.is_empty() as usize) << 1
            | (prefiltered as usize) << 2
            | (cascades as usize) << 3;
        self.depth_to_metres = DepthToMetres::new(info.shadow.first().depth_range, self.toward_sun);
        if prefiltered {
            let m = self.depth_to_metres;
            let key = MomentsKey {
                shadow_version: info.shadow_version,
                factor: f.shadow_downsample,
                exponent_bits: f.shadow_exponent.to_bits(),
                layers: info.shadow.count as u32,
            };
            let cascades = info.shadow.uniforms();
            self.moments.prepare(queue, key, m, f.shadow_exponent, &cascades[..info.shadow.count]);
        }
        self.integrate.variant = varies as usize;
        self.last = Some(self.write_params(queue, settings, info, weight));
    }

    fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        settings: &Settings,
        profiler: &mut GpuProfiler,
    ) {
        let (Some(v), Some(a), Some([inject, integrate])) = (&self.volumes, &self.applied, &self.groups) else {
            return;
        };
        let [gx, gy, _] = v.grid;
        self.moments.record(enc, frame, profiler);
        {
            let ts = profiler.compute_pass(enc, "injection");
            let mut p = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("froxel injection"),
                timestamp_writes: ts,
            });
            self.inject.bind(&mut p, frame, inject);
            p.dispatch_workgroups(gx.div_ceil(8), gy.div_ceil(8), 1);
        }
        if settings.froxel.temporal {
            enc.copy_texture_to_texture(
                v.injected.texture.as_image_copy(),
                v.history.texture.as_image_copy(),
                v.history.texture.size(),
            );
            self.history_index = self.last.map(|l| l.index);
        } else {
            self.history_index = None;
        }
        {
            let ts = profiler.compute_pass(enc, "integration");
            let mut p = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("froxel integration"),
                timestamp_writes: ts,
            });
            self.integrate.bind(&mut p, frame, integrate);
            p.dispatch_workgroups(gx.div_ceil(8), gy.div_ceil(8), 1);
        }
        let ts = profiler.render_pass("apply");
        let attachment = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })
        };
        let mut p = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("froxel apply"),
            color_attachments: &[attachment(&a.inscatter.view), attachment(&a.transmittance.view)],
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.apply.draw(&mut p, Some(frame));
    }

    fn work(&self, _: &wgpu::Device, _: &wgpu::Queue, settings: &Settings) -> Vec<PassWork> {
        let (Some(v), Some(a)) = (&self.volumes, &self.applied) else {
            return Vec::new();
        };
        let [gx, gy, gz] = v.grid.map(|n| n as u64);
        let cells = gx * gy * gz;
        let f = &settings.froxel;
        let prefiltered = f.shadow == FroxelShadow::Prefiltered;
        // A prefiltered cell reads the moments map once (four texels, filtered by hand).
        let (taps, moment_reads) = if prefiltered { (0, 4) } else { (f.shadow_taps.max(1) as u64, 0) };
        // The dispatches' threads: a thread a column, in workgroups of 8 × 8 columns.
        let up = |n: u64, k: u64| n.div_ceil(k) * k;
        // With history each cell reads it trilinearly where it was (two bilinear layers),
        // and the volume is copied to the history.
        let history = f.temporal as u64;
        let inject = PassWork::threads("injection", up(gx, 8) * up(gy, 8))
            .cells(cells)
            .taps(cells * taps)
            .reads(cells * 2 * history + cells * history + cells * moment_reads)
            .writes(cells + cells * history);
        // One thread a column, front to back: each cell's source read, its in-scatter and
        // transmittance written.
        let integrate = PassWork::threads("integration", up(gx, 8) * up(gy, 8)).reads(cells).writes(2 * cells);
        // Each pixel: its depth, both volumes trilinearly (two bilinear layers each); both
        // images written.
        let px = pixels((a.inscatter.texture.width(), a.inscatter.texture.height()));
        let apply = PassWork::threads("apply", px).reads(px * 5).writes(px * 2);
        let mut passes = vec![inject, integrate, apply];
        if prefiltered && self.moments.remade {
            // Counted in the frames that remade it: those that redrew the sun's map.
            passes.insert(0, ShadowMomentsPass::work(self.shadow_resolution, f.shadow_downsample));
        }
        passes
    }

    fn output(&self) -> Option<ShaftOutput<'_>> {
        self.last?;
        let a = self.applied.as_ref()?;
        Some(ShaftOutput {
            inscatter: &a.inscatter.view,
            upsample: Upsample::Full,
            scale: 1.0,
            transmittance: Transmittance::Image(&a.transmittance.view),
            added_name: "inscatter",
            generation: self.generation,
        })
    }

    fn buffers(&self) -> Vec<NamedBuffer<'_>> {
        Vec::new()
    }

    fn report(
        &self,
        _: &wgpu::Device,
        _: &wgpu::Queue,
        settings: &Settings,
    ) -> serde_json::Map<String, serde_json::Value> {
        let Some(l) = self.last else { return Default::default() };
        let f = &settings.froxel;
        let boundaries: Vec<f64> = (0..=f.grid[2]).map(|b| l.mapping.depth(b as f64)).collect();
        let entry = serde_json::json!({
            "grid": f.grid,
            "reach_m": l.reach,
            "depth_distribution": f.depth_distribution,
            "slice_boundaries_m": boundaries,
            "shadow_taps": f.shadow_taps,
            "shadow": f.shadow,
            "shadow_moments_remade": self.moments.remade,
            "integration": f.integration,
            "temporal": f.temporal,
            "history_weight_used": l.history_weight,
            "history_index": l.index,
        });
        serde_json::Map::from_iter([("froxel".to_string(), entry)])
    }

    fn derived(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Vec<DerivedBuffer> {
        let Some(v) = &self.volumes else { return Vec::new() };
        let mut out = Vec::new();
        for (name, volume) in [("froxel_inscatter", &v.inscatter), ("froxel_transmittance", &v.transmittance)] {
            if let Some(image) = volume.tiled(device, queue) {
                out.push(DerivedBuffer { name, image, png_only: false });
            }
        }
        let moments = self.moments.map.as_ref().map(|m| &m.texture).filter(|t| t.width() > 1);
        if let Some(image) = moments.and_then(|t| crate::gpu::readback::try_read_texture(device, queue, t).ok()) {
            out.push(DerivedBuffer { name: "froxel_shadow_moments", image, png_only: false });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_span_near_to_reach_and_invert() {
        let m = SliceMapping::new(0.1, 150.0, 64, 32.0);
        assert!((m.depth(0.0) - 0.1).abs() < 1e-9);
        assert!((m.depth(64.0) - 150.0).abs() < 1e-9);
        for b in [0.5, 7.0, 31.3, 63.9] {
            assert!((m.slice(m.depth(b)) - b).abs() < 1e-9);
        }
        // Exponential: every slice is thicker than the one before.
        let t: Vec<f64> = (0..64).map(|b| m.depth(b as f64 + 1.0) - m.depth(b as f64)).collect();
        assert!(t.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn analytic_step_is_exact_and_never_exceeds_the_closed_form() {
        let sigma = DVec3::new(0.02, 0.05, 0.5);
        let s = DVec3::splat(1.0);
        let closed = |d: f64| s * (DVec3::ONE - (-sigma * d).exp()) / sigma;
        for slices in [1usize, 4, 64] {
            let bounds: Vec<f64> = (0..=slices).map(|k| 100.0 * k as f64 / slices as f64).collect();
            let src = vec![s; slices];
            let (a, t) = integrate_column(&bounds, &src, sigma, FroxelIntegration::Analytic);
            assert!((a - closed(100.0)).abs().max_element() < 1e-9, "{a} vs {}", closed(100.0));
            assert!((t - (-sigma * 100.0).exp()).abs().max_element() < 1e-12);
            let (n, _) = integrate_column(&bounds, &src, sigma, FroxelIntegration::Naive);
            assert!(n.z > closed(100.0).z, "naive S·d overshoots where σt·d ≫ 1");
        }
    }

    #[test]
    fn halton_values_lie_in_the_unit_interval_and_start_at_a_half() {
        assert_eq!(radical_inverse(1, 2), 0.5);
        assert!((radical_inverse(1, 3) - 1.0 / 3.0).abs() < 1e-7);
        assert!((1..1000).all(|i| (0.0..1.0).contains(&radical_inverse(i, 5))));
    }
}
