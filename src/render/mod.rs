//! The frame as a short sequence of passes: shadow → forward → tonemap.
//!
//! The renderer owns the scene's GPU copy, the frame targets and the passes. Light-shaft
//! techniques slot in between forward and tonemap, reading `hdr`, `depth` and the
//! shadow map, and adding into `hdr`.

pub mod frame;
pub mod scene_gpu;

pub use frame::{FrameInfo, FrameUniforms};

use crate::gpu::{GpuContext, GpuError, GpuProfiler};
use crate::passes::{forward, shadow::ShadowPass, tonemap::TonemapPass, FrameBindings};
use crate::scene::Scene;
use crate::settings::{DebugView, Settings, Technique};
use crate::shafts::radial::{RadialFrame, RadialShafts};
use crate::shafts::volumetric::{VolumetricFrame, VolumetricShafts};
use crate::shafts::FrameInputs;
use scene_gpu::SceneGpu;

/// Textures sized to the output.
pub struct FrameTargets {
    pub hdr: wgpu::Texture,
    pub hdr_view: wgpu::TextureView,
    pub depth: wgpu::Texture,
    pub depth_view: wgpu::TextureView,
    /// Linear view depth in metres (paper eq (3), exact from the forward pass), sky at
    /// the far plane. Techniques read this instead of `depth`: GLSL (the GL backend)
    /// cannot load from depth textures, and one convention serves every caller.
    pub linear_depth: wgpu::Texture,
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

    pub fn size(&self) -> (u32, u32) {
        (self.hdr.width(), self.hdr.height())
    }
}

pub struct Renderer {
    pub settings: Settings,
    pub scene: Scene,
    scene_gpu: SceneGpu,
    frame: FrameBindings,
    pub shadow: ShadowPass,
    forward: forward::ForwardPass,
    tonemap: TonemapPass,
    pub radial: RadialShafts,
    /// What the radial blur used last frame (when it ran).
    pub last_radial: Option<RadialFrame>,
    pub volumetric: VolumetricShafts,
    pub last_volumetric: Option<VolumetricFrame>,
    /// Bumped whenever the shadow map texture is replaced, so techniques rebind it.
    shadow_generation: u64,
    /// Bumped whenever the frame targets are replaced.
    target_generation: u64,
    pub targets: FrameTargets,
    pub profiler: GpuProfiler,
    /// Seconds of animation time and wind strength (0 = still), set by the viewer.
    pub time_s: f32,
    pub wind: f32,
    /// Fill the intermediate buffers that only dumps and tests read (costs a little).
    pub capture_buffers: bool,
}

/// A second technique shown right of a vertical divider at `x` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Split {
    pub right: Technique,
    pub x: u32,
}

impl Renderer {
    pub fn new(
        ctx: &GpuContext,
        settings: &Settings,
        width: u32,
        height: u32,
        output: wgpu::TextureFormat,
    ) -> Result<Self, GpuError> {
        check_sizes(ctx, settings, width, height)?;
        let device = &ctx.device;
        let scene = Scene::build(&settings.scene);
        let (scene_gpu, frame) = ctx.creating("scene buffers", || {
            let materials = scene_gpu::upload_materials(device, &ctx.queue);
            (SceneGpu::new(device, &scene, materials), FrameBindings::new(device))
        })?;
        let shadow = ctx.creating("shadow pass", || {
            ShadowPass::new(device, &frame, &scene_gpu, settings.shadow.resolution, settings.shadow.slope_bias)
        })?;
        let forward = ctx.creating("forward pass", || {
            let mut forward = forward::ForwardPass::new(device, &frame);
            forward.bind(device, &scene_gpu, &shadow.view);
            forward
        })?;
        let targets = ctx.creating("frame targets", || FrameTargets::new(device, width, height))?;
        let tonemap = ctx.creating("tonemap pass", || TonemapPass::new(device, &frame, output))?;
        let radial =
            ctx.creating("radial-blur technique", || RadialShafts::new(device, &frame.layout, forward::HDR_FORMAT))?;
        let volumetric =
            ctx.creating("volumetric technique", || VolumetricShafts::new(device, &ctx.queue, &frame.layout))?;
        let mut r = Renderer {
            settings: settings.clone(),
            scene,
            scene_gpu,
            frame,
            shadow,
            forward,
            tonemap,
            radial,
            last_radial: None,
            volumetric,
            last_volumetric: None,
            shadow_generation: 0,
            target_generation: 0,
            targets,
            profiler: GpuProfiler::new(device, &ctx.queue, ctx.caps.timestamps),
            time_s: 0.0,
            wind: 0.0,
            capture_buffers: false,
        };
        ctx.creating("technique buffers", || r.configure_techniques(device, true))?;
        Ok(r)
    }

    /// Lets each technique reallocate and rebind for the current targets and settings,
    /// and points the tonemap at their outputs.
    fn configure_techniques(&mut self, device: &wgpu::Device, force_tonemap: bool) {
        let inputs = frame_inputs(&self.targets, &self.shadow, self.shadow_generation, self.target_generation);
        let radial = self.radial.configure(device, &self.settings, &inputs);
        let volumetric = self.volumetric.configure(device, &self.settings, &inputs);
        if force_tonemap || radial || volumetric {
            let sources = [&self.targets.hdr_view, &self.radial.composited.view, &self.volumetric.composited.view];
            self.tonemap.bind(device, sources);
        }
    }

    /// Applies new settings, rebuilding only what they invalidate.
    pub fn set_settings(&mut self, ctx: &GpuContext, settings: &Settings) -> Result<(), GpuError> {
        let (w, h) = self.targets.size();
        check_sizes(ctx, settings, w, h)?;
        let device = &ctx.device;
        let scene_changed = settings.scene != self.settings.scene;
        if scene_changed {
            self.scene = Scene::build(&settings.scene);
            let materials = std::mem::replace(&mut self.scene_gpu.materials, placeholder_view(device));
            self.scene_gpu = SceneGpu::new(device, &self.scene, materials);
        }
        if scene_changed || !self.shadow.matches(settings.shadow.resolution, settings.shadow.slope_bias) {
            let (resolution, slope) = (settings.shadow.resolution, settings.shadow.slope_bias);
            self.shadow = ctx
                .creating("shadow map", || ShadowPass::new(device, &self.frame, &self.scene_gpu, resolution, slope))?;
            self.forward.bind(device, &self.scene_gpu, &self.shadow.view);
            self.shadow_generation += 1;
        }
        self.settings = settings.clone();
        ctx.creating("technique buffers", || self.configure_techniques(device, false))
    }

    pub fn resize(&mut self, ctx: &GpuContext, width: u32, height: u32) -> Result<(), GpuError> {
        check_sizes(ctx, &self.settings, width, height)?;
        if self.targets.size() != (width, height) {
            self.targets = ctx.creating("frame targets", || FrameTargets::new(&ctx.device, width, height))?;
            self.target_generation += 1;
            ctx.creating("technique buffers", || self.configure_techniques(&ctx.device, true))?;
        }
        Ok(())
    }

    pub fn frame_info(&self) -> FrameInfo {
        let (w, h) = self.targets.size();
        FrameInfo::new(&self.settings, w, h, &self.scene.bounds, &self.scene.casters)
    }

    /// The technique that runs: diagnostic views show the forward pass's raw output.
    pub fn active_technique(&self) -> Technique {
        match self.settings.shading.debug_view {
            DebugView::None => self.settings.technique,
            _ => Technique::None,
        }
    }

    /// The HDR image the tonemap shows for the active technique: the shaded frame with
    /// the technique's light added.
    pub fn frame_hdr(&self) -> &wgpu::Texture {
        match self.active_technique() {
            Technique::None => &self.targets.hdr,
            Technique::RadialBlur => &self.radial.composited.texture,
            Technique::Volumetric => &self.volumetric.composited.texture,
        }
    }

    /// Records and submits one frame into `output` (a view of `output_format`).
    pub fn render(&mut self, ctx: &GpuContext, output: &wgpu::TextureView) -> FrameInfo {
        self.render_split(ctx, output, None)
    }

    /// One frame, optionally with a second technique right of a divider. The shadow and
    /// forward passes run once; each technique writes its own target, so both halves
    /// share every other input.
    pub fn render_split(&mut self, ctx: &GpuContext, output: &wgpu::TextureView, split: Option<Split>) -> FrameInfo {
        let info = self.frame_info();
        // Forward aerial perspective starts where the volumetric march stops, whichever
        // technique runs, so both halves of a split agree on the shading.
        let aerial_start = self.settings.volumetric.max_distance;
        let uniforms = info.uniforms(&self.settings, self.time_s, self.wind, aerial_start);
        ctx.queue.write_buffer(&self.frame.buffer, 0, bytemuck::bytes_of(&uniforms));
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        self.scene_gpu.sort_foliage_for_sun(&ctx.queue, &self.scene, info.sun_direction);
        self.profiler.begin_frame();
        self.shadow.record(&mut enc, &self.frame, &self.scene_gpu, self.profiler.render_pass("shadow"));
        let ts = self.profiler.render_pass("forward");
        self.forward.record(&mut enc, &self.frame, &self.scene_gpu, &self.targets, info.camera.far, ts);
        let left = self.active_technique();
        let right = split.map(|s| if self.settings.shading.debug_view == DebugView::None { s.right } else { left });
        self.last_radial = None;
        self.last_volumetric = None;
        for t in [Some(left), right.filter(|r| *r != left)].into_iter().flatten() {
            self.record_technique(ctx, &mut enc, t, &info);
        }
        let width = self.targets.size().0;
        let divider = split.map_or(width, |s| s.x.min(width));
        let ts = self.profiler.render_pass("tonemap");
        self.tonemap.record(&mut enc, &self.frame, output, tonemap_source(left), 0..divider, ts);
        if let Some(r) = right.filter(|_| divider < width) {
            self.tonemap.record(&mut enc, &self.frame, output, tonemap_source(r), divider..width, None);
        }
        self.profiler.resolve(&mut enc);
        ctx.queue.submit([enc.finish()]);
        info
    }

    fn record_technique(&mut self, ctx: &GpuContext, enc: &mut wgpu::CommandEncoder, t: Technique, info: &FrameInfo) {
        match t {
            Technique::None => {}
            Technique::RadialBlur => {
                self.last_radial = Some(self.radial.prepare(&ctx.queue, &self.settings, info));
                self.radial.record(enc, &self.frame.group, &self.settings, &mut self.profiler);
            }
            Technique::Volumetric => {
                self.last_volumetric = Some(self.volumetric.prepare(&ctx.queue, &self.settings, info));
                let capture = self.capture_buffers;
                self.volumetric.record(enc, &self.frame.group, &self.settings, capture, &mut self.profiler);
            }
        }
    }
}

/// Which of the tonemap's sources (see [`Renderer::configure_techniques`]) shows `t`.
fn tonemap_source(t: Technique) -> usize {
    match t {
        Technique::None => 0,
        Technique::RadialBlur => 1,
        Technique::Volumetric => 2,
    }
}

fn frame_inputs<'a>(
    targets: &'a FrameTargets,
    shadow: &'a ShadowPass,
    shadow_generation: u64,
    target_generation: u64,
) -> FrameInputs<'a> {
    FrameInputs {
        size: targets.size(),
        hdr: &targets.hdr_view,
        linear_depth: &targets.linear_depth_view,
        shadow_map: &shadow.view,
        shadow_generation,
        target_generation,
    }
}

fn placeholder_view(device: &wgpu::Device) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("placeholder"),
            size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

fn check_sizes(ctx: &GpuContext, settings: &Settings, width: u32, height: u32) -> Result<(), GpuError> {
    ctx.check_texture_size("--width", width)?;
    ctx.check_texture_size("--height", height)?;
    ctx.check_texture_size("shadow.resolution", settings.shadow.resolution)
}
