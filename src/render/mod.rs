//! The frame as a short sequence of passes:
//! shadow → forward → the technique's passes → resolve.
//!
//! The renderer owns the scene's GPU copy, the frame targets, the passes, and one slot
//! per registered technique ([`crate::shafts::registry`]), filled the first time that
//! technique runs. Each technique reads the frame's linear depth and shadow map and says
//! what it adds; the resolve pass writes L = L₀·T + L_in and tonemaps.

pub mod forward_cache;
pub mod shadow_cache;

use crate::frame::{FrameHistory, FrameInfo, MAX_CASCADES};
use crate::gpu::{GpuContext, GpuError, GpuProfiler};
use crate::passes::resolve::{CaptureTargets, ResolveBinding, ResolvePass, ResolveTarget, CAPTURE_FORMAT};
use crate::passes::targets::ColorTarget;
use crate::passes::work::{pixels, PassWork};
use crate::passes::{forward, light_shadow::LightShadowPass, shadow::ShadowPass, FrameBindings};
use crate::scene::gpu::{self as scene_gpu, SceneGpu};
use crate::scene::Scene;
use crate::settings::{DebugView, Settings};
use crate::shafts::registry::{self, REGISTRY};
use crate::shafts::{FrameInputs, ShadowDepth, ShaftTechnique, TechniqueGpu, Transmittance};
use forward_cache::ForwardCache;
use shadow_cache::ShadowCache;

/// Textures sized to the output.
pub struct FrameTargets {
    /// The shaded frame L₀ (Rgba16Float, HDR units).
    pub hdr: wgpu::Texture,
    /// A view of `hdr`.
    pub hdr_view: wgpu::TextureView,
    /// The depth buffer (Depth32Float, reversed Z).
    pub depth: wgpu::Texture,
    /// A view of `depth`.
    pub depth_view: wgpu::TextureView,
    /// Linear view depth in metres (paper eq (3), exact from the forward pass), sky at
    /// the far plane, as f32 bits. Techniques read this instead of `depth`: GLSL (the GL
    /// backend) cannot load from depth textures, and one convention serves every caller.
    pub linear_depth: wgpu::Texture,
    /// A view of `linear_depth`.
    pub linear_depth_view: wgpu::TextureView,
}

impl FrameTargets {
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let make = |label, format| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        let hdr = make("hdr", forward::HDR_FORMAT);
        let depth = make("depth", forward::DEPTH_FORMAT);
        let linear_depth = make("linear depth", forward::LINEAR_DEPTH_FORMAT);
        FrameTargets {
            hdr_view: hdr.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            linear_depth_view: linear_depth.create_view(&Default::default()),
            hdr,
            depth,
            linear_depth,
        }
    }

    /// Width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.hdr.width(), self.hdr.height())
    }
}

/// Full-resolution copies the resolve writes when buffers are captured: the frame before
/// the tonemap, the light added, and the transmittance.
pub struct Captured {
    /// L = L₀·T + L_in.
    pub color: ColorTarget,
    /// L_in as added.
    pub added: ColorTarget,
    /// T.
    pub transmittance: ColorTarget,
}

impl Captured {
    fn new(device: &wgpu::Device, (w, h): (u32, u32)) -> Self {
        let make = |label| ColorTarget::new(device, label, w, h, CAPTURE_FORMAT);
        Captured {
            color: make("captured color"),
            added: make("captured in-scatter"),
            transmittance: make("captured T"),
        }
    }
}

/// Counts of [`Renderer::cached_pipelines`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CachedPipelines {
    /// Render and compute pipelines.
    pub pipelines: usize,
    /// Shader modules built for them.
    pub shader_modules: usize,
}

/// Komorebi's own frame: its scene, shadow map, shading, techniques and resolve.
pub struct Renderer {
    /// The settings the frame uses; change them with [`Renderer::set_settings`].
    pub settings: Settings,
    /// The scene's CPU copy.
    pub scene: Scene,
    /// What was read from a glTF scene file (`scene.kind = gltf`).
    pub scene_file: Option<crate::scene::gltf_file::FileInfo>,
    scene_gpu: SceneGpu,
    frame: FrameBindings,
    /// The sun's shadow pass and its map.
    pub shadow: ShadowPass,
    /// The shadowed spot lights' pass and their maps.
    light_shadow: LightShadowPass,
    forward: forward::ForwardPass,
    resolve: ResolvePass,
    /// One slot per registered technique, filled on first use.
    techniques: Vec<Option<Box<dyn ShaftTechnique>>>,
    resolve_bindings: Vec<Option<ResolveBinding>>,
    /// Bumped whenever the shadow map texture is replaced, so techniques rebind it.
    shadow_generation: u64,
    /// Bumped whenever the frame targets are replaced.
    target_generation: u64,
    /// The frame's own targets.
    pub targets: FrameTargets,
    captured: Option<Captured>,
    /// GPU time per pass of the last frame.
    pub profiler: GpuProfiler,
    /// Seconds of animation time, set by the viewer.
    pub time_s: f32,
    /// Wind strength (0 = still, 1 = the viewer's breeze).
    pub wind: f32,
    /// The haze noise's drift: the animation time it was last advanced at, and how far
    /// it has drifted along +x (m), at the wind's strength in m/s.
    haze_drift: (f32, f32),
    /// Fill the full-resolution copies that only dumps and tests read (costs a little).
    pub capture_buffers: bool,
    /// Frames are shown as they come (the viewer): work that would stall one, such as
    /// refitting the radial blur's kernel, runs off the render thread and lands in a
    /// later frame. Off, every frame is exactly what its settings say.
    pub interactive: bool,
    /// The techniques the last frame ran, as registry indices (left, then right).
    last_ran: Vec<usize>,
    /// What the next frame may reuse from this one (see [`Renderer::cut_history`]).
    history: FrameHistory,
    /// What the shadow map holds, for reuse while nothing it depends on changes.
    shadow_cache: Option<ShadowCache>,
    /// Whether the last frame reused the shadow map instead of redrawing it.
    pub shadow_cached: bool,
    /// Which cascades the last frame redrew (the rest kept their layer).
    pub shadow_redraw: [bool; MAX_CASCADES],
    /// Shadow-map draws so far ([`FrameInfo::shadow_version`]).
    shadow_draws: u64,
    /// Whether the last frame reused the shadowed spots' maps (same as `shadow_cached`,
    /// for [`LightShadowPass`]).
    pub light_shadows_cached: bool,
    /// What the forward pass's targets hold, for reuse by a still view.
    forward_cache: Option<ForwardCache>,
    /// Whether the last frame kept the forward pass's targets instead of drawing them:
    /// with `shadow.cache`, every shadow map reused and nothing the pass reads changed.
    pub forward_cached: bool,
}

/// A second technique shown right of a vertical divider at `x` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Split {
    /// The technique right of the divider.
    pub right: &'static str,
    /// The divider's column in pixels.
    pub x: u32,
}

impl Renderer {
    /// A renderer for `settings` at a size, drawing into targets of `output` format.
    pub fn new(
        ctx: &GpuContext,
        settings: &Settings,
        width: u32,
        height: u32,
        output: wgpu::TextureFormat,
    ) -> Result<Self, GpuError> {
        check_sizes(ctx, settings, width, height)?;
        let device = &ctx.device;
        let (scene, scene_file) = Scene::build_within(&settings.scene, &file_limits(ctx))?;
        warn_about(scene_file.as_ref());
        let mut settings = settings.clone();
        place_file_camera(&mut settings, &scene, scene_file.as_ref());
        let settings = &settings;
        let (scene_gpu, mut frame) = ctx.creating("scene buffers", || {
            let materials = scene_gpu::upload_materials(device, &ctx.queue, &scene.material_layers);
            (SceneGpu::new(device, &scene, materials), FrameBindings::new(device, &ctx.queue))
        })?;
        let shadow = ctx.creating("shadow pass", || {
            let sh = &settings.shadow;
            ShadowPass::new(device, &frame, &scene_gpu, sh.resolution, sh.cascades, sh.slope_bias)
        })?;
        let light_shadow =
            ctx.creating("light shadow maps", || light_shadow_pass(device, &frame, &scene_gpu, settings))?;
        frame.bind_light_maps(device, &light_shadow.array_view);
        let forward = ctx.creating("forward pass", || {
            let mut forward = forward::ForwardPass::new(device, &frame);
            forward.bind(device, &scene_gpu, &shadow.view);
            forward
        })?;
        let targets = ctx.creating("frame targets", || FrameTargets::new(device, width, height))?;
        let target = ResolveTarget::Display { format: output, capture: true };
        let resolve = ctx.creating("resolve pass", || ResolvePass::new(device, &ctx.queue, &frame, target))?;
        let mut r = Renderer {
            settings: settings.clone(),
            scene,
            scene_file,
            scene_gpu,
            frame,
            shadow,
            light_shadow,
            forward,
            resolve,
            techniques: REGISTRY.iter().map(|_| None).collect(),
            resolve_bindings: REGISTRY.iter().map(|_| None).collect(),
            shadow_generation: 0,
            target_generation: 0,
            targets,
            captured: None,
            profiler: GpuProfiler::new(device, &ctx.queue, ctx.caps.timestamps),
            time_s: settings.animation.time_s,
            haze_drift: (settings.animation.time_s, 0.0),
            wind: settings.animation.wind,
            capture_buffers: false,
            interactive: false,
            last_ran: Vec::new(),
            history: FrameHistory::NONE,
            shadow_cache: None,
            shadow_cached: false,
            shadow_redraw: [false; MAX_CASCADES],
            shadow_draws: 0,
            light_shadows_cached: false,
            forward_cache: None,
            forward_cached: false,
        };
        r.ensure_technique(ctx, r.active_technique())?;
        Ok(r)
    }

    /// Creates a technique the first time it runs, and lets it (re)configure.
    fn ensure_technique(&mut self, ctx: &GpuContext, index: usize) -> Result<(), GpuError> {
        let entry = &REGISTRY[index];
        if self.techniques[index].is_none() {
            let gpu = TechniqueGpu { device: &ctx.device, queue: &ctx.queue, frame_layout: &self.frame.layout };
            let created = ctx.creating(&format!("{} technique", entry.name), || (entry.create)(&gpu))?;
            self.techniques[index] = Some(created);
        }
        self.configure_technique(ctx, index)
    }

    fn configure_technique(&mut self, ctx: &GpuContext, index: usize) -> Result<(), GpuError> {
        let inputs = FrameInputs {
            size: self.targets.size(),
            linear_depth: &self.targets.linear_depth_view,
            shadow_map: &self.shadow.view,
            shadow_cascades: self.shadow.cascades() as u32,
            shadow_depth: ShadowDepth::Standard,
            shadow_generation: self.shadow_generation,
            target_generation: self.target_generation,
            capture: self.capture_buffers,
            interactive: self.interactive,
        };
        let Some(t) = self.techniques[index].as_mut() else { return Ok(()) };
        let settings = &self.settings;
        ctx.creating(&format!("{} buffers", REGISTRY[index].name), || t.configure(&ctx.device, settings, &inputs))
    }

    /// Lets every technique created so far reallocate for the current targets and settings.
    fn configure_techniques(&mut self, ctx: &GpuContext) -> Result<(), GpuError> {
        for i in 0..self.techniques.len() {
            self.configure_technique(ctx, i)?;
        }
        self.ensure_technique(ctx, self.active_technique())
    }

    /// Applies new settings, rebuilding only what they invalidate.
    pub fn set_settings(&mut self, ctx: &GpuContext, settings: &Settings) -> Result<(), GpuError> {
        let (w, h) = self.targets.size();
        check_sizes(ctx, settings, w, h)?;
        let device = &ctx.device;
        let scene_changed = settings.scene != self.settings.scene;
        let mut settings = settings.clone();
        if scene_changed {
            let (scene, file) = Scene::build_within(&settings.scene, &file_limits(ctx))?;
            let materials = if scene.material_layers.is_empty() && self.scene.material_layers.is_empty() {
                std::mem::replace(&mut self.scene_gpu.materials, placeholder_view(device))
            } else {
                ctx.creating("scene materials", || {
                    scene_gpu::upload_materials(device, &ctx.queue, &scene.material_layers)
                })?
            };
            warn_about(file.as_ref());
            // Should a later step fail, the spots' maps must not pass for the new scene's.
            self.light_shadow.forget();
            (self.scene, self.scene_file) = (scene, file);
            self.scene_gpu = ctx.creating("scene buffers", || SceneGpu::new(device, &self.scene, materials))?;
        }
        place_file_camera(&mut settings, &self.scene, self.scene_file.as_ref());
        let settings = &settings;
        let sh = &settings.shadow;
        if scene_changed || !self.shadow.matches(sh.resolution, sh.cascades, sh.slope_bias) {
            let (resolution, cascades, slope) = (sh.resolution, sh.cascades, sh.slope_bias);
            self.shadow = ctx.creating("shadow map", || {
                ShadowPass::new(device, &self.frame, &self.scene_gpu, resolution, cascades, slope)
            })?;
            self.forward.bind(device, &self.scene_gpu, &self.shadow.view);
            self.shadow_generation += 1;
        }
        let sh = &settings.shadow;
        if scene_changed || !self.light_shadow.matches(sh.light_resolution, shadowed_lights(settings), sh.slope_bias) {
            self.light_shadow = ctx
                .creating("light shadow maps", || light_shadow_pass(device, &self.frame, &self.scene_gpu, settings))?;
            self.frame.bind_light_maps(device, &self.light_shadow.array_view);
        }
        let mut without_camera = settings.clone();
        without_camera.camera = self.settings.camera.clone();
        without_camera.animation = self.settings.animation.clone();
        if without_camera != self.settings {
            self.cut_history();
        }
        if settings.animation != self.settings.animation {
            self.time_s = settings.animation.time_s;
            self.wind = settings.animation.wind;
        }
        self.settings = settings.clone();
        self.configure_techniques(ctx)
    }

    /// Drops every temporal technique's history: the next frame is rendered as if it
    /// were the first. The viewer calls it on bookmark jumps; a teleport (see
    /// [`FrameHistory::is_cut`]), a resize and a settings change do it on their own.
    pub fn cut_history(&mut self) {
        self.history = FrameHistory::NONE;
    }

    /// Reallocates the frame targets (and what techniques made from them) for a new size.
    pub fn resize(&mut self, ctx: &GpuContext, width: u32, height: u32) -> Result<(), GpuError> {
        check_sizes(ctx, &self.settings, width, height)?;
        if self.targets.size() != (width, height) {
            self.targets = ctx.creating("frame targets", || FrameTargets::new(&ctx.device, width, height))?;
            self.captured = None;
            self.target_generation += 1;
            self.cut_history();
            self.configure_techniques(ctx)?;
        }
        Ok(())
    }

    /// The per-frame inputs the next frame would use.
    pub fn frame_info(&self) -> FrameInfo {
        let (w, h) = self.targets.size();
        FrameInfo::new(&self.settings, w, h, &self.scene.bounds, &self.scene.casters)
    }

    /// The registry index of the technique that runs: diagnostic views show the
    /// forward pass's raw output, whatever the setting.
    pub fn active_technique(&self) -> usize {
        let name = match self.settings.shading.debug_view {
            DebugView::None => self.settings.technique.as_str(),
            _ => "none",
        };
        registry::index_of(name).unwrap_or(0)
    }

    /// Records and submits one frame into `output` (a view of the output format).
    pub fn render(&mut self, ctx: &GpuContext, output: &wgpu::TextureView) -> Result<FrameInfo, GpuError> {
        self.render_split(ctx, output, None)
    }

    /// One frame, optionally with a second technique right of a divider. The shadow and
    /// forward passes run once; each technique records its own passes, and the resolve
    /// draws each side's columns.
    pub fn render_split(
        &mut self,
        ctx: &GpuContext,
        output: &wgpu::TextureView,
        split: Option<Split>,
    ) -> Result<FrameInfo, GpuError> {
        ctx.begin_frame()?;
        let left = self.active_technique();
        let right = match split {
            Some(s) if self.settings.shading.debug_view == DebugView::None => registry::index_of(s.right),
            Some(_) => Some(left),
            None => None,
        };
        let sides: Vec<usize> = [Some(left), right.filter(|r| *r != left)].into_iter().flatten().collect();
        for &t in &sides {
            self.ensure_technique(ctx, t)?;
        }
        if self.capture_buffers && self.captured.is_none() {
            let size = self.targets.size();
            self.captured = Some(ctx.creating("capture buffers", || Captured::new(&ctx.device, size))?);
        }
        let mut info = self.frame_info();
        if self.history.previous.is_some_and(|p| FrameHistory::is_cut(&p, &info.camera)) {
            self.cut_history();
        }
        self.history = self.history.with_stillness(&info.camera, self.wind != 0.0);
        info.history = self.history;
        self.history = self.history.next(info.camera);
        let kept = self.shadow_cache.filter(|_| self.settings.shadow.cache).map_or([None; MAX_CASCADES], |c| {
            let res = self.settings.shadow.resolution;
            c.reusable(&info.shadow, self.shadow_generation, self.time_s, self.wind, &self.scene.bounds, res)
        });
        for (frustum, kept) in info.shadow.frusta.iter_mut().zip(kept) {
            *frustum = kept.unwrap_or(*frustum);
        }
        self.shadow_redraw = std::array::from_fn(|c| c < info.shadow.count && kept[c].is_none());
        self.shadow_cached = !self.shadow_redraw.contains(&true);
        self.shadow_draws += !self.shadow_cached as u64;
        info.shadow_version = Some(self.shadow_draws);
        // Forward aerial perspective starts where the volumetric march stops, whichever
        // technique runs, so both halves of a split agree on the shading.
        let aerial_start = self.settings.volumetric.max_distance;
        // The haze's noise drifts with the wind, integrated so that changing the wind
        // never makes the mist jump.
        let dt = self.time_s - self.haze_drift.0;
        if (0.0..1.0).contains(&dt) {
            self.haze_drift.1 += self.wind * dt;
        }
        self.haze_drift.0 = self.time_s;
        let uniforms = info.uniforms(&self.settings, self.time_s, self.wind, aerial_start, self.haze_drift.1);
        ctx.queue.write_buffer(&self.frame.buffer, 0, bytemuck::bytes_of(&uniforms));
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        self.scene_gpu.sort_foliage_for_sun(&ctx.queue, &self.scene, info.sun_direction);
        self.profiler.begin_frame();
        let (gpu, cache) = ((&ctx.device, &ctx.queue), self.settings.shadow.cache);
        self.frame.atmosphere.update(gpu, &mut enc, &info, &mut self.profiler, cache);
        if !self.shadow_cached {
            let layers = (&info.shadow.frusta[..], &self.shadow_redraw[..]);
            let order = &self.scene_gpu.foliage_order;
            self.shadow.cull(&ctx.queue, &self.scene.foliage.vertices, order, layers);
            let ts = self.profiler.render_pass("shadow");
            self.shadow.record(&mut enc, &ctx.queue, &self.frame, &self.scene_gpu, layers, ts);
            self.shadow_cache = Some(ShadowCache::new(&info.shadow, self.shadow_generation, self.time_s, self.wind));
        }
        let spots = shadowed_lights(&self.settings);
        let swaying_at = crate::frame::swaying_leaves(self.time_s, self.wind);
        let layers = || crate::frame::spot_shadow_layers(&self.settings);
        self.light_shadows_cached = self.settings.shadow.cache && self.light_shadow.holds(layers(), swaying_at);
        if spots > 0 && !self.light_shadows_cached {
            self.light_shadow.prepare(&ctx.queue, layers(), swaying_at);
            let ts = self.profiler.render_pass("light shadows");
            self.light_shadow.record(&mut enc, &self.scene_gpu, spots, ts);
        }
        self.record_forward(ctx, &mut enc, &uniforms, spots, info.camera.far);
        for &t in &sides {
            let technique = self.techniques[t].as_mut().expect("ensured above");
            technique.prepare(&ctx.queue, &self.settings, &info);
            technique.record(&mut enc, &self.frame.group, &self.settings, &mut self.profiler);
        }
        let width = self.targets.size().0;
        let divider = split.map_or(width, |s| s.x.min(width));
        let columns = [0..divider, divider..width];
        for (i, &t) in [left, right.unwrap_or(left)].iter().enumerate() {
            if i == 1 && (split.is_none() || divider >= width) {
                break;
            }
            self.record_resolve(ctx, &mut enc, t, output, columns[i].clone(), i == 0);
        }
        self.profiler.resolve(&mut enc);
        ctx.queue.submit([enc.finish()]);
        self.last_ran = sides;
        Ok(info)
    }

    /// The forward pass, unless a still view may keep what it drew last frame
    /// ([`ForwardCache`]).
    fn record_forward(
        &mut self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        uniforms: &crate::frame::FrameUniforms,
        spots: u32,
        far: f32,
    ) {
        let features = forward::SurfaceFeatures {
            sun_disk: self.settings.shadow.softness == crate::settings::ShadowSoftness::SunDisk,
            lights: !self.settings.lights.is_empty(),
            medium: crate::atmosphere::medium_varies(&self.settings.atmosphere),
            wrap_modes: self.scene_gpu.wrap_modes,
            shared_search: self.settings.shadow.shared_search,
            cascades: self.settings.shadow.cascades > 1,
            physical_sky: self.settings.sky.model == crate::settings::SkyModel::Physical,
        };
        let key = ForwardCache::new(uniforms, features, self.shadow_generation, self.target_generation);
        let maps_kept = self.settings.shadow.cache && self.shadow_cached && (spots == 0 || self.light_shadows_cached);
        // The sky and the aerial perspective read the physical atmosphere's tables, which
        // can change with no uniform (`sky.multiple_scattering`).
        let r = self.frame.atmosphere.rebuilt;
        let tables_kept = !features.physical_sky || !(r.sky_view || r.aerial);
        self.forward_cached = maps_kept && tables_kept && self.forward_cache.is_some_and(|c| c.reusable(&key));
        if self.forward_cached {
            return;
        }
        let ts = self.profiler.render_pass("forward");
        let t = &self.targets;
        let targets =
            forward::ForwardTargets { hdr: &t.hdr_view, depth: &t.depth_view, linear_depth: &t.linear_depth_view };
        self.forward.use_features(&ctx.device, features);
        self.forward.record(enc, &self.frame, &self.scene_gpu, targets, far, ts);
        self.forward_cache = Some(key);
    }

    fn record_resolve(
        &mut self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        t: usize,
        output: &wgpu::TextureView,
        columns: std::ops::Range<u32>,
        timed: bool,
    ) {
        let out = self.techniques[t].as_ref().and_then(|x| x.output());
        let previous = self.resolve_bindings[t].take();
        let (hdr, depth) = (&self.targets.hdr_view, &self.targets.linear_depth_view);
        let fog = crate::atmosphere::medium_varies(&self.settings.atmosphere);
        let gen = self.target_generation;
        let binding = self.resolve.bind(&ctx.device, hdr, depth, out.as_ref(), fog, gen, previous);
        self.resolve.prepare(&ctx.queue, &binding, out.as_ref());
        let capture = self.captured.as_ref().filter(|_| self.capture_buffers).map(|c| CaptureTargets {
            color: &c.color.view,
            added: &c.added.view,
            transmittance: &c.transmittance.view,
        });
        let ts = if timed { self.profiler.render_pass("resolve") } else { None };
        self.resolve.record(enc, &self.frame, &binding, output, capture.as_ref(), columns, ts);
        self.resolve_bindings[t] = Some(binding);
    }

    /// The HDR image the display shows, light shafts included (L = L₀·T + L_in): the
    /// resolve's capture when buffers are captured, else the shaded frame alone.
    pub fn frame_hdr(&self) -> &wgpu::Texture {
        match &self.captured {
            Some(c) if self.capture_buffers => &c.color.texture,
            _ => &self.targets.hdr,
        }
    }

    /// Builds the forward pass's pipelines for every feature set now (up to 384 pipelines
    /// of its two shader modules), instead of each the first time a frame asks for it. The
    /// chaos soak does this before its first report: each pipeline holds about 2 MB of
    /// lavapipe's compiled code, and the feature sets built as the random events
    /// first ask for them would grow the heap the soak judges, with no leak.
    pub fn build_every_surface_variant(&mut self, ctx: &GpuContext) {
        self.forward.build_every_variant(&ctx.device);
    }

    /// Pipelines built on first use and kept, and the shader modules built with them: the
    /// forward pass's feature sets (four pipelines each, of modules built up front), the resolve's mode
    /// combinations and every technique's specialisations (a module each). Bounded caches
    /// that fill as settings first ask for a variant: the viewer's soak counts them apart
    /// from wgpu's live objects, so a cache filling up is not taken for a leak.
    pub fn cached_pipelines(&self) -> CachedPipelines {
        let own = self.resolve.cached_pipelines()
            + self.techniques.iter().flatten().map(|t| t.cached_pipelines()).sum::<usize>();
        CachedPipelines { pipelines: self.forward.cached_pipelines() + own, shader_modules: own }
    }

    /// What the last frame's passes did ([`crate::passes::work`]), in the order they ran:
    /// the maps it redrew, the forward pass unless a still view kept it, each technique's
    /// passes, and the resolve.
    pub fn work(&self, ctx: &GpuContext) -> Vec<PassWork> {
        let full = pixels(self.targets.size());
        let shadow = &self.settings.shadow;
        let mut out = Vec::new();
        if !self.shadow_cached {
            // Each redrawn layer fetches a vertex per index it draws: every solid one, and
            // its cascade's share of the leaves.
            let redrawn = (0..MAX_CASCADES).filter(|&c| self.shadow_redraw[c]);
            let solid = self.scene_gpu.opaque.as_ref().map_or(0, |m| m.index_count as u64);
            let vertices: u64 = redrawn.clone().map(|c| solid + self.shadow.leaf_indices(&self.scene_gpu, c)).sum();
            let texels = redrawn.count() as u64 * (shadow.resolution as u64).pow(2);
            out.push(PassWork::geometry("shadow", texels).reads(vertices));
        }
        let spots = shadowed_lights(&self.settings) as u64;
        if spots > 0 && !self.light_shadows_cached {
            out.push(PassWork::geometry("light shadows", spots * (shadow.light_resolution as u64).pow(2)));
        }
        if !self.forward_cached {
            out.push(forward_work(&self.settings, full));
        }
        for &t in &self.last_ran {
            if let Some(technique) = &self.techniques[t] {
                out.extend(technique.work(&ctx.device, &ctx.queue, &self.settings));
            }
        }
        let upsample = self.technique().and_then(|t| t.output()).map(|o| o.upsample);
        out.push(resolve_work(upsample, full));
        out
    }

    /// The technique that ran on the left (or alone) in the last frame.
    pub fn technique(&self) -> Option<&dyn ShaftTechnique> {
        self.last_ran.first().and_then(|&t| self.techniques[t].as_deref())
    }

    /// The physical atmosphere's tables, as the last physical frame left them.
    pub fn atmosphere_luts(&self) -> &crate::passes::atmosphere::AtmosphereLuts {
        &self.frame.atmosphere
    }

    /// A named buffer of the last frame's technique, as `--dump-buffers` names it: its
    /// own intermediates, and, when buffers are captured, the full-resolution light it
    /// added (`shafts` or `inscatter`) and `transmittance`.
    pub fn buffer(&self, name: &str) -> Option<&wgpu::Texture> {
        self.buffers().into_iter().find(|(n, _)| *n == name).map(|(_, t)| t)
    }

    /// Every named buffer of the last frame's technique, in dump order.
    pub fn buffers(&self) -> Vec<(&'static str, &wgpu::Texture)> {
        let Some(t) = self.technique() else { return Vec::new() };
        let mut out: Vec<(&'static str, &wgpu::Texture)> =
            t.buffers().into_iter().map(|b| (b.name, b.texture)).collect();
        if let (Some(o), Some(c)) = (t.output(), self.captured.as_ref().filter(|_| self.capture_buffers)) {
            out.push((o.added_name, &c.added.texture));
            if !matches!(o.transmittance, Transmittance::None) {
                out.push(("transmittance", &c.transmittance.texture));
            }
        }
        out
    }
}

fn placeholder_view(device: &wgpu::Device) -> wgpu::TextureView {
    let usage = wgpu::TextureUsages::TEXTURE_BINDING;
    crate::gpu::one_texel_texture(device, "placeholder", wgpu::TextureFormat::Rgba8Unorm, usage)
        .create_view(&Default::default())
}

/// Says once, on loading, what a scene file is read as differently from what it asks.
fn warn_about(file: Option<&crate::scene::gltf_file::FileInfo>) {
    for w in file.iter().flat_map(|f| f.warnings.iter().map(move |w| (&f.path, w))) {
        log::warn!("{}: {}", w.0, w.1);
    }
}

/// What an imported scene may use of this device.
fn file_limits(ctx: &GpuContext) -> crate::scene::gltf_file::FileLimits {
    let l = ctx.device.limits();
    crate::scene::gltf_file::FileLimits { max_buffer_bytes: l.max_buffer_size, max_layers: l.max_texture_array_layers }
}

/// The forward pass's work over `full` pixels: geometry (its fragments not counted), at
/// most one shading per pixel after the depth pre-pass, and per shading at most the sun
/// filter's taps (the hard tent's (2r)², or the disk's blocker reads and comparisons).
fn forward_work(settings: &Settings, full: u64) -> PassWork {
    let s = &settings.shadow;
    let per_pixel = match s.softness {
        crate::settings::ShadowSoftness::Hard => (2 * s.pcf_radius as u64).max(1).pow(2),
        crate::settings::ShadowSoftness::SunDisk => (s.blocker_taps + s.sun_disk_taps) as u64,
    };
    // The shaded colour and the linear depth, and the depth buffer.
    PassWork::geometry("forward", 3 * full).taps(full * per_pixel).bounded()
}

/// The resolve's work over `full` pixels: each pixel's surface colour and depth, the
/// technique's in-scatter as it upsamples it, and one written colour.
fn resolve_work(upsample: Option<crate::shafts::Upsample>, full: u64) -> PassWork {
    let inscatter = match upsample {
        None => 0,
        Some(crate::shafts::Upsample::DepthAware { .. }) => 4,
        Some(crate::shafts::Upsample::Bilinear | crate::shafts::Upsample::Full) => 1,
    };
    PassWork::threads("resolve", full).reads(full * (2 + inscatter)).writes(full)
}

/// A glTF scene with the built-in default camera gets the file's first camera, or a
/// framing of its bounds from outside, looking toward the sun (so its shafts face the
/// viewer).
fn place_file_camera(settings: &mut Settings, scene: &Scene, file: Option<&crate::scene::gltf_file::FileInfo>) {
    let Some(file) = file else { return };
    if settings.camera != crate::settings::CameraSettings::default() || scene.bounds.is_empty() {
        return;
    }
    let clamp = |v: glam::Vec3| v.clamp(glam::Vec3::splat(-1000.0), glam::Vec3::splat(1000.0));
    let (position, target, fov) = match file.camera {
        Some(c) => (c.position, c.target, c.fov_deg),
        None => {
            let centre = (scene.bounds.min + scene.bounds.max) * 0.5;
            let radius = ((scene.bounds.max - scene.bounds.min).length() * 0.5).max(0.5);
            let to_sun = crate::scene::Sun::from_settings(&settings.sun).direction();
            let away = glam::Vec3::new(-to_sun.x, 0.0, -to_sun.z).normalize_or(glam::Vec3::Z);
            (centre + away * radius * 1.6 + glam::Vec3::Y * radius * 0.4, centre, settings.camera.fov_deg)
        }
    };
    let (position, target) = (clamp(position), clamp(target));
    if (target - position).length() > 1e-3 {
        settings.camera.position = position.to_array();
        settings.camera.target = target.to_array();
        settings.camera.fov_deg = fov;
        settings.camera.far = settings.camera.far.max((target - position).length() * 4.0).min(20000.0);
    }
}

fn check_sizes(ctx: &GpuContext, settings: &Settings, width: u32, height: u32) -> Result<(), GpuError> {
    ctx.check_texture_size("--width", width)?;
    ctx.check_texture_size("--height", height)?;
    ctx.check_texture_size("shadow.resolution", settings.shadow.resolution)?;
    ctx.check_texture_size("shadow.light_resolution", settings.shadow.light_resolution)
}

/// How many lights have a shadow map (layers of the light shadow pass's array).
fn shadowed_lights(settings: &Settings) -> u32 {
    settings.lights.iter().filter(|l| crate::frame::casts_shadow(l)).count() as u32
}

fn light_shadow_pass(
    device: &wgpu::Device,
    frame: &FrameBindings,
    scene: &SceneGpu,
    settings: &Settings,
) -> LightShadowPass {
    let sh = &settings.shadow;
    LightShadowPass::new(device, &frame.buffer, scene, sh.light_resolution, shadowed_lights(settings), sh.slope_bias)
}
