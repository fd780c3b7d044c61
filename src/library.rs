//! Light shafts in an application's own wgpu renderer.
//!
//! [`LightShafts`] takes the application's frame as it is: its HDR colour, its depth
//! buffer (reversed or standard Z), its camera matrices, its directional shadow map and
//! the sun. It needs no Komorebi scene, settings file or shadow pass. Per frame it
//! records three steps into the application's encoder: linear depth from the
//! application's depth buffer, the technique's passes, and the resolve
//! L = L₀·T + L_in into an HDR target the application then tonemaps.
//!
//! ```no_run
//! # fn frame(device: &wgpu::Device, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder,
//! #          color: &wgpu::TextureView, depth: &wgpu::TextureView, shadow: &wgpu::TextureView,
//! #          out: &wgpu::TextureView, view: glam::Mat4, proj: glam::Mat4, light: glam::Mat4)
//! # -> Result<(), komorebi::LibraryError> {
//! use komorebi::{AppFrame, CameraInput, Cascades, DepthConvention, LightShafts, ShadowInput, ShaftOptions, SunInput};
//! let mut shafts = LightShafts::new(device, queue, &ShaftOptions::default(), wgpu::TextureFormat::Rgba16Float)?;
//! shafts.render(device, queue, encoder, &AppFrame {
//!     color, depth,
//!     camera: CameraInput { view, projection: proj, near: 0.1, far: 200.0, depth: DepthConvention::Standard },
//!     shadow: ShadowInput { map: shadow, light_view_proj: light, depth: DepthConvention::Standard, cascades: Cascades::NONE },
//!     sun: SunInput { direction: glam::Vec3::new(0.3, 0.8, -0.5), illuminance: glam::Vec3::splat(100.0) },
//!     output: out,
//! })?;
//! # Ok(()) }
//! ```

use crate::atmosphere::Coefficients;
use crate::frame::{FrameHistory, FrameInfo, ShadowCascades, ShadowFrustum, MAX_CASCADES};
use crate::gpu::{GpuError, GpuProfiler};
use crate::passes::linear_depth::LinearDepthPass;
use crate::passes::resolve::{ResolveBinding, ResolvePass, ResolveTarget};
use crate::passes::{forward, FrameBindings};
use crate::scene::{Camera, DepthConvention, Sun};
use crate::settings::{EpipolarSettings, FroxelSettings, RadialSettings, Settings, SettingsError, VolumetricSettings};
use crate::shafts::registry::{self, REGISTRY};
use crate::shafts::{FrameInputs, ShadowDepth, ShaftTechnique, TechniqueGpu};
use glam::{DVec3, Mat4, Vec3};

/// What can be wrong with a [`LightShafts`] call; each message says what to change.
#[allow(missing_docs)] // The fields are the message's parts.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    /// A technique that is not registered, or that the library does not offer.
    #[error("unknown technique `{name}`; LightShafts offers: {offered}")]
    UnknownTechnique { name: String, offered: String },
    /// A texture in a format the technique cannot read or write.
    #[error("the {input} has format {format:?}; it must be {expected}")]
    Format { input: &'static str, format: wgpu::TextureFormat, expected: &'static str },
    /// The depth or output texture differs in size from the colour texture.
    #[error("the {input} is {got:?} but the colour texture is {expected:?}; give the colour, depth and output textures one size")]
    Size { input: &'static str, got: (u32, u32), expected: (u32, u32) },
    /// A multisampled texture: the passes load single texels.
    #[error("the {input} is multisampled ({samples} samples); Komorebi reads single-sampled textures: resolve it first, or render without MSAA (in Bevy, put `Msaa::Off` on the camera)")]
    Multisampled { input: &'static str, samples: u32 },
    /// A shadow map declared with an infinite far plane.
    #[error("the shadow map's depth is ReversedInfinite; a directional map is orthographic with a finite range: pass DepthConvention::Reversed or Standard")]
    InfiniteShadowDepth,
    /// A texture lacks a usage the library needs.
    #[error("the {input} was created without wgpu::TextureUsages::{usage}; add it to the texture's usage")]
    Usage { input: &'static str, usage: &'static str },
    /// A cascade's shadow projection is not orthographic.
    #[error("cascade {cascade}'s light_view_proj is not an orthographic projection; pass the directional shadow map's orthographic view-projection")]
    ShadowProjection { cascade: usize },
    /// More cascades than Komorebi reads.
    #[error("{count} shadow cascades were given; pass at most {max}")]
    CascadeCount { count: usize, max: usize },
    /// Fewer map layers than cascades.
    #[error("the shadow map's texture has {layers} layers for {cascades} cascades; give it one layer per cascade")]
    CascadeLayers { cascades: usize, layers: u32 },
    /// A cascade that looks along another light direction than the first.
    #[error("cascade {cascade}'s light_view_proj looks along another direction than cascade 0's; each cascade must be an orthographic window of one light view")]
    CascadeDirection { cascade: usize },
    /// Far bounds that do not rise, or a bad overlap.
    #[error("cascade far bounds {bounds:?} with overlap {overlap}: the bounds before the last must be positive, finite and rising, the overlap 0 to 0.5")]
    CascadeBounds { bounds: Vec<f32>, overlap: f32 },
    /// Near and far planes out of order, zero or not finite.
    #[error("camera planes near = {near}, far = {far}: they must be finite with 0 < near < far")]
    Planes { near: f32, far: f32 },
    /// A matrix or vector holds NaN or infinity.
    #[error("{what} is not finite; pass finite matrices and vectors")]
    NotFinite { what: &'static str },
    /// A parameter out of its range (the same ranges as Komorebi's settings).
    #[error("invalid option: {0}")]
    Options(#[from] SettingsError),
    /// The device could not build or allocate something.
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// The medium the shafts are made of, as scattering coefficients (m⁻¹, linear RGB).
#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// Rayleigh scattering β_R; Komorebi's clear air is (5.80, 13.56, 33.1)·10⁻⁶.
    pub beta_rayleigh: Vec3,
    /// Mie scattering β_M (haze, mist), grey in most scenes.
    pub beta_mie: Vec3,
    /// Henyey–Greenstein asymmetry of the Mie term, −0.99..0.99.
    pub mie_g: f32,
    /// Haze that varies in space, on top of `beta_mie`: a height falloff, drifting
    /// noise and local fog volumes. `None` (the default) keeps the medium homogeneous.
    pub haze: Option<Haze>,
}

/// A grey haze with a height profile, noise and fog volumes: the same model and ranges
/// as the `atmosphere` settings of the same names ([`AtmosphereSettings`]).
///
/// [`AtmosphereSettings`]: crate::settings::AtmosphereSettings
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Haze {
    /// Density at and below `base_m`, m⁻¹ (`atmosphere.haze`), 0 to 0.5.
    pub density: f32,
    /// Scale height H, metres (`atmosphere.haze_height_m`); 0: no falloff.
    pub height_m: f32,
    /// Base height, metres (`atmosphere.haze_base_m`).
    pub base_m: f32,
    /// Noise amplitude 0..1 (`atmosphere.noise`); 0: none.
    pub noise: f32,
    /// The noise's tile size, metres (`atmosphere.noise_scale_m`); 0 takes the default 24.
    pub noise_scale_m: f32,
    /// How far the noise has drifted along +x, metres: advance it by the wind's speed
    /// times the frame time to make the mist drift.
    pub drift_m: f32,
    /// Local fog volumes (`atmosphere.volumes`), up to [`crate::settings::MAX_FOG_VOLUMES`].
    pub volumes: Vec<crate::settings::FogVolume>,
}

impl Default for Medium {
    /// Komorebi's default: clear air and a light morning mist (6·10⁻³ m⁻¹).
    fn default() -> Self {
        let c = Coefficients::from_settings(&Settings::default().atmosphere);
        Medium {
            beta_rayleigh: c.beta_rayleigh.as_vec3(),
            beta_mie: c.beta_mie.as_vec3(),
            mie_g: c.mie_g as f32,
            haze: None,
        }
    }
}

/// The technique and its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct ShaftOptions {
    /// A registered technique the library offers: `volumetric` (default), `epipolar`,
    /// `froxel` or `radial-blur`.
    pub technique: String,
    /// The ray march's parameters (units and ranges on [`VolumetricSettings`]); epipolar
    /// sampling shares its physics (`max_distance`, `shadow_contrast`).
    pub volumetric: VolumetricSettings,
    /// Epipolar sampling's parameters (units and ranges on [`EpipolarSettings`]).
    pub epipolar: EpipolarSettings,
    /// The radial blur's parameters (units and ranges on [`RadialSettings`]).
    pub radial: RadialSettings,
    /// The froxel grid's parameters (units and ranges on [`FroxelSettings`]).
    pub froxel: FroxelSettings,
    /// What the air scatters.
    pub medium: Medium,
    /// The sun disk's angular diameter, degrees (radial blur's disk).
    pub sun_angular_diameter_deg: f32,
}

impl Default for ShaftOptions {
    fn default() -> Self {
        ShaftOptions {
            technique: "volumetric".into(),
            volumetric: VolumetricSettings::default(),
            epipolar: EpipolarSettings::default(),
            radial: RadialSettings::default(),
            froxel: FroxelSettings::default(),
            medium: Medium::default(),
            sun_angular_diameter_deg: 0.53,
        }
    }
}

/// The application's camera: right-handed view and a projection with clip depth 0..1
/// (wgpu's), in either convention.
#[derive(Clone, Copy, Debug)]
pub struct CameraInput {
    /// World to view (right-handed, looking down −z).
    pub view: Mat4,
    /// View to clip, perspective.
    pub projection: Mat4,
    /// Near plane distance, metres.
    pub near: f32,
    /// Far plane distance, metres; sky pixels are taken to lie here. With
    /// [`DepthConvention::ReversedInfinite`] the projection has no far plane: `far` is
    /// then only where the sky and anything farther are taken to lie.
    pub far: f32,
    /// Which way the depth buffer runs.
    pub depth: DepthConvention,
}

/// The application's directional shadow map, in either depth convention: one map over
/// the whole view, or cascades in the form Bevy hands them over in (its `Cascades` and
/// `CascadeShadowConfig`): one depth texture array with a layer per cascade, a matrix per
/// cascade, the view depths where they end and their overlap.
#[derive(Clone, Copy, Debug)]
pub struct ShadowInput<'a> {
    /// The shadow map (Depth16Unorm, Depth24Plus or Depth32Float, TEXTURE_BINDING): its
    /// texture's layer i holds cascade i (a single map's texture has one layer).
    pub map: &'a wgpu::TextureView,
    /// World to the map's clip space, orthographic: the single map's, or the nearest
    /// cascade's (layer 0).
    pub light_view_proj: Mat4,
    /// `Standard`: 0 nearest the sun; `Reversed`: 1 nearest the sun (Bevy's maps).
    /// `ReversedInfinite` is an error: an orthographic map has a finite range.
    pub depth: DepthConvention,
    /// The cascades after the first; [`Cascades::NONE`] for a single map.
    pub cascades: Cascades<'a>,
}

/// The cascades of a cascaded sun shadow map after its first (whose matrix is
/// [`ShadowInput::light_view_proj`]). Every cascade must look along one light direction,
/// each an orthographic window of it, as Bevy's and Komorebi's own do; at most
/// [`crate::frame::MAX_CASCADES`] in all.
#[derive(Clone, Copy, Debug)]
pub struct Cascades<'a> {
    /// Layers 1, 2, … of the map, nearest first: each one's matrix and where it ends.
    pub rest: &'a [CascadeInput],
    /// The view depth, metres along the camera's forward axis, where cascade 0 ends
    /// (Bevy's `CascadeShadowConfig::bounds[0]`).
    pub first_far_bound: f32,
    /// The fraction of each cascade's span, at its end, that the next one covers too
    /// (Bevy's `overlap_proportion`), 0 to 0.5: readers crossfade across it; 0 switches
    /// at the bound.
    pub overlap: f32,
}

impl Cascades<'_> {
    /// A single map: no cascades after the first.
    pub const NONE: Cascades<'static> = Cascades { rest: &[], first_far_bound: f32::INFINITY, overlap: 0.0 };
}

/// A cascade after the first of an application's sun shadow map.
#[derive(Clone, Copy, Debug)]
pub struct CascadeInput {
    /// World to the cascade's clip space, orthographic (Bevy's `Cascade::clip_from_world`).
    pub light_view_proj: Mat4,
    /// The view depth, metres along the camera's forward axis, where the cascade ends
    /// (Bevy's `CascadeShadowConfig::bounds`); the last cascade's is ignored: it reaches
    /// as far as its map does.
    pub far_bound: f32,
}

/// The sun: a unit vector toward it, and its illuminance reaching the scene in the
/// application's radiance units times π (a white diffuse surface facing it shows
/// `illuminance / π`).
#[derive(Clone, Copy, Debug)]
pub struct SunInput {
    /// Unit vector from the scene toward the sun.
    pub direction: Vec3,
    /// Linear RGB illuminance (the application's radiance units × π).
    pub illuminance: Vec3,
}

/// One frame of the application.
pub struct AppFrame<'a> {
    /// The shaded HDR frame (a float format, TEXTURE_BINDING).
    pub color: &'a wgpu::TextureView,
    /// Its depth buffer (Depth16Unorm, Depth24Plus or Depth32Float, TEXTURE_BINDING).
    pub depth: &'a wgpu::TextureView,
    /// The camera the colour and depth were rendered with.
    pub camera: CameraInput,
    /// The sun's shadow map.
    pub shadow: ShadowInput<'a>,
    /// The sun.
    pub sun: SunInput,
    /// Where L = L₀·T + L_in goes: the output format given to [`LightShafts::new`],
    /// RENDER_ATTACHMENT, the colour's size.
    pub output: &'a wgpu::TextureView,
}

/// The views the current bindings were made for, to notice when the application swaps
/// one, and the shadow map as its readers bind it. The colour is not among them: only the
/// resolve reads it ([`ColourBindings`]).
struct Bound {
    depth: wgpu::TextureView,
    shadow: wgpu::TextureView,
    /// Every layer of the shadow map's texture as one array, or of `gl_copy`.
    shadow_array: wgpu::TextureView,
    /// On GL, a single-layer map drawn into two layers ([`crate::gpu::array_layers`]):
    /// GL fixes a one-layer texture as `TEXTURE_2D`, which an array binding cannot read.
    gl_copy: Option<crate::passes::depth_copy::DepthToArray>,
}

impl Bound {
    /// The shadow map as an array: the application's texture itself, or on GL a copy of a
    /// single-layer one.
    fn shadow_array(
        device: &wgpu::Device,
        map: &wgpu::TextureView,
    ) -> (wgpu::TextureView, Option<crate::passes::depth_copy::DepthToArray>) {
        let texture = map.texture();
        let array = wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            aspect: wgpu::TextureAspect::DepthOnly,
            ..Default::default()
        };
        let gl = device.adapter_info().backend == wgpu::Backend::Gl;
        if !gl || texture.depth_or_array_layers() > 1 {
            return (texture.create_view(&array), None);
        }
        let copy = crate::passes::depth_copy::DepthToArray::new(device, texture);
        (copy.array.create_view(&array), Some(copy))
    }

    /// Records the copy of a single-layer map on GL (nothing elsewhere).
    fn copy_shadow(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some(copy) = &self.gl_copy {
            copy.record(encoder);
        }
    }
}

/// The resolve's bindings for the last two colour views. Bevy's post-process targets
/// ping-pong, so the colour alternates between two textures from frame to frame: each
/// keeps its binding, and alternating allocates nothing.
#[derive(Default)]
struct ColourBindings {
    slots: [Option<(wgpu::TextureView, ResolveBinding)>; 2],
    /// The slot the last frame used.
    last: usize,
}

impl ColourBindings {
    /// Takes the binding made for `color`, if one is kept, and the slot it goes back to:
    /// its own, or the one the last frame did not use.
    fn take(&mut self, color: &wgpu::TextureView) -> (usize, Option<ResolveBinding>) {
        let own = self.slots.iter().position(|s| s.as_ref().is_some_and(|(c, _)| c == color));
        let slot = own.unwrap_or(1 - self.last);
        let binding = own.and_then(|i| self.slots[i].take()).map(|(_, b)| b);
        (slot, binding)
    }

    fn put(&mut self, slot: usize, color: &wgpu::TextureView, binding: ResolveBinding) {
        self.slots[slot] = Some((color.clone(), binding));
        self.last = slot;
    }
}

/// Komorebi's light shafts for an application's own frame. See the module docs.
///
/// `Send + Sync`, so that an engine (Bevy) can keep one in a resource or component of its
/// render world.
pub struct LightShafts {
    settings: Settings,
    medium: Coefficients,
    /// [`Haze::drift_m`].
    haze_drift_m: f32,
    frame: FrameBindings,
    linear_depth_pass: LinearDepthPass,
    technique: Box<dyn ShaftTechnique>,
    resolve: ResolvePass,
    bindings: ColourBindings,
    linear_depth: Option<(wgpu::Texture, wgpu::TextureView)>,
    bound: Option<Bound>,
    generation: u64,
    output_format: wgpu::TextureFormat,
    profiler: GpuProfiler,
    history: FrameHistory,
}

const DEPTH_FORMATS: &str = "Depth16Unorm, Depth24Plus or Depth32Float";

/// The application's cascades as the frame's, each checked: orthographic, along cascade
/// 0's light direction, the bounds rising. The last ends at the camera's `far`.
fn cascades_of(input: &ShadowInput, far: f32) -> Result<ShadowCascades, LibraryError> {
    let more = input.cascades.rest;
    let count = 1 + more.len();
    if count > MAX_CASCADES {
        return Err(LibraryError::CascadeCount { count, max: MAX_CASCADES });
    }
    let map = input.map.texture();
    let layers = map.depth_or_array_layers();
    if (layers as usize) < count {
        return Err(LibraryError::CascadeLayers { cascades: count, layers });
    }
    let matrices = std::iter::once(input.light_view_proj).chain(more.iter().map(|c| c.light_view_proj));
    let ends = std::iter::once(input.cascades.first_far_bound).chain(more.iter().map(|c| c.far_bound));
    let bounds: Vec<f32> = ends.take(count - 1).collect();
    let overlap = input.cascades.overlap;
    let rising = bounds.iter().all(|b| b.is_finite() && *b > 0.0) && bounds.windows(2).all(|w| w[0] < w[1]);
    if !rising || !(0.0..=0.5).contains(&overlap) {
        return Err(LibraryError::CascadeBounds { bounds, overlap });
    }
    let resolution = map.width().max(map.height());
    let mut cascades: Option<ShadowCascades> = None;
    for (i, m) in matrices.enumerate() {
        let f = ShadowFrustum::from_light_matrix(m, resolution).ok_or(LibraryError::ShadowProjection { cascade: i })?;
        let f = match input.depth {
            DepthConvention::Standard => f,
            DepthConvention::Reversed => f.reversed(),
            DepthConvention::ReversedInfinite => return Err(LibraryError::InfiniteShadowDepth),
        };
        let c = cascades.get_or_insert_with(|| ShadowCascades::single(f, far));
        c.frusta[i..].fill(f);
        c.far[i..].fill(bounds.get(i).map_or(far, |b| b.min(far)));
    }
    let mut cascades = cascades.expect("one cascade at least");
    cascades.count = count;
    cascades.blend = overlap;
    match (1..count).find(|&i| !cascades.shares_rotation(i)) {
        Some(cascade) => Err(LibraryError::CascadeDirection { cascade }),
        None => Ok(cascades),
    }
}

impl LightShafts {
    /// Builds the technique's pipelines for an HDR `output_format`.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        options: &ShaftOptions,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, LibraryError> {
        let entry = registry::entry(&options.technique).filter(|e| e.library).ok_or_else(|| {
            let offered: Vec<&str> = REGISTRY.iter().filter(|e| e.library).map(|e| e.name).collect();
            LibraryError::UnknownTechnique { name: options.technique.clone(), offered: offered.join(", ") }
        })?;
        if !output_format.is_depth_stencil_format() && output_format.sample_type(None, None).is_none() {
            return Err(LibraryError::Format { input: "output", format: output_format, expected: "a colour format" });
        }
        let settings = settings_of(options)?;
        let medium = medium_of(&options.medium, &settings)?;
        let what = format!("{} shafts", entry.name);
        let backend = "the application's device";
        let (frame, linear_depth_pass, resolve, technique) =
            crate::gpu::context::creating(device, &what, backend, || {
                let frame = FrameBindings::new(device, queue);
                let linear_depth_pass = LinearDepthPass::new(device, &frame);
                let resolve = ResolvePass::new(device, queue, &frame, ResolveTarget::Hdr { format: output_format });
                let technique = (entry.create)(&TechniqueGpu { device, queue, frame_layout: &frame.layout });
                (frame, linear_depth_pass, resolve, technique)
            })?;
        Ok(LightShafts {
            medium,
            haze_drift_m: drift_of(&options.medium)?,
            settings,
            frame,
            linear_depth_pass,
            technique,
            resolve,
            bindings: ColourBindings::default(),
            linear_depth: None,
            bound: None,
            generation: 0,
            output_format,
            profiler: GpuProfiler::new(device, queue, false),
            history: FrameHistory::NONE,
        })
    }

    /// Changes the parameters (not the technique); takes effect next frame.
    pub fn set_options(&mut self, options: &ShaftOptions) -> Result<(), LibraryError> {
        if options.technique != self.settings.technique {
            return Err(LibraryError::UnknownTechnique {
                name: options.technique.clone(),
                offered: format!("{} (make a new LightShafts to change technique)", self.settings.technique),
            });
        }
        let settings = settings_of(options)?;
        self.medium = medium_of(&options.medium, &settings)?;
        self.haze_drift_m = drift_of(&options.medium)?;
        self.settings = settings;
        self.cut_history();
        Ok(())
    }

    /// Records the shafts for one frame into `encoder`: linear depth, the technique,
    /// and L = L₀·T + L_in into `frame.output`.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &AppFrame,
    ) -> Result<(), LibraryError> {
        let size = self.check(frame)?;
        let mut info = self.frame_info(frame, size)?;
        if self.history.previous.is_some_and(|p| FrameHistory::is_cut(&p, &info.camera)) {
            self.cut_history();
        }
        // An application's scene may move while its camera stands still: never treat a
        // frame as still (which would average frames without bound).
        self.history = self.history.with_stillness(&info.camera, true);
        info.history = self.history;
        self.history = self.history.next(info.camera);
        self.bind(device, frame, size)?;
        let uniforms =
            info.uniforms(&self.settings, 0.0, 0.0, self.settings.volumetric.max_distance, self.haze_drift_m);
        queue.write_buffer(&self.frame.buffer, 0, bytemuck::bytes_of(&uniforms));
        // `sky.model = physical`: the radial blur's occlusion image reads its sky view. The
        // sunlight stays the application's (already through its atmosphere).
        let cache = self.settings.shadow.cache;
        self.frame.atmosphere.update((device, queue), encoder, &info, &mut self.profiler, cache);
        self.linear_depth_pass.prepare(queue, frame.camera.depth);
        self.bound.as_ref().expect("bound above").copy_shadow(encoder);
        let (_, linear_view) = self.linear_depth.as_ref().expect("bound above");
        self.linear_depth_pass.record(encoder, &self.frame, linear_view, None);
        self.technique.prepare(queue, &self.settings, &info);
        self.technique.record(encoder, &self.frame.group, &self.settings, &mut self.profiler);
        let out = self.technique.output();
        let (slot, previous) = self.bindings.take(frame.color);
        let fog = crate::atmosphere::medium_varies(&self.settings.atmosphere);
        let binding = self.resolve.bind(device, frame.color, linear_view, out.as_ref(), fog, self.generation, previous);
        self.resolve.prepare(queue, &binding, out.as_ref());
        self.resolve.record(encoder, &self.frame, &binding, frame.output, None, 0..size.0, None);
        self.bindings.put(slot, frame.color, binding);
        Ok(())
    }

    /// The output format given to [`LightShafts::new`].
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.output_format
    }

    /// Drops the temporal history (call it on a camera cut); a jump of the camera by more
    /// than 5 m or 30° in one frame, a resize and new options do it on their own.
    pub fn cut_history(&mut self) {
        self.history = FrameHistory::NONE;
    }

    /// Checks formats, usages and sizes; returns the frame size.
    fn check(&self, frame: &AppFrame) -> Result<(u32, u32), LibraryError> {
        let tex = |v: &wgpu::TextureView| v.texture().clone();
        let (color, depth, shadow, output) =
            (tex(frame.color), tex(frame.depth), tex(frame.shadow.map), tex(frame.output));
        let size = (color.width(), color.height());
        if !matches!(color.format().sample_type(None, None), Some(wgpu::TextureSampleType::Float { .. })) {
            let expected = "a float or normalised colour format, e.g. Rgba16Float";
            return Err(LibraryError::Format { input: "colour texture", format: color.format(), expected });
        }
        let depth_format = |f| {
            matches!(
                f,
                wgpu::TextureFormat::Depth16Unorm
                    | wgpu::TextureFormat::Depth24Plus
                    | wgpu::TextureFormat::Depth32Float
            )
        };
        for (input, t) in [("depth texture", &depth), ("shadow map", &shadow)] {
            if !depth_format(t.format()) {
                return Err(LibraryError::Format { input, format: t.format(), expected: DEPTH_FORMATS });
            }
        }
        if output.format() != self.output_format {
            return Err(LibraryError::Format {
                input: "output",
                format: output.format(),
                expected: "the output format given to LightShafts::new",
            });
        }
        for (input, t) in [("colour texture", &color), ("depth texture", &depth), ("shadow map", &shadow)] {
            if !t.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
                return Err(LibraryError::Usage { input, usage: "TEXTURE_BINDING" });
            }
        }
        for (input, t) in
            [("colour texture", &color), ("depth texture", &depth), ("shadow map", &shadow), ("output", &output)]
        {
            if t.sample_count() > 1 {
                return Err(LibraryError::Multisampled { input, samples: t.sample_count() });
            }
        }
        if !output.usage().contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
            return Err(LibraryError::Usage { input: "output", usage: "RENDER_ATTACHMENT" });
        }
        for (input, t) in [("depth texture", &depth), ("output", &output)] {
            if (t.width(), t.height()) != size {
                return Err(LibraryError::Size { input, got: (t.width(), t.height()), expected: size });
            }
        }
        Ok(size)
    }

    fn frame_info(&self, frame: &AppFrame, size: (u32, u32)) -> Result<FrameInfo, LibraryError> {
        let c = &frame.camera;
        if !(c.near.is_finite() && c.far.is_finite() && c.near > 0.0 && c.far > c.near) {
            return Err(LibraryError::Planes { near: c.near, far: c.far });
        }
        for (what, ok) in [
            ("the camera's view or projection", c.view.is_finite() && c.projection.is_finite()),
            (
                "the sun's direction or illuminance",
                frame.sun.direction.is_finite() && frame.sun.illuminance.is_finite(),
            ),
        ] {
            if !ok {
                return Err(LibraryError::NotFinite { what });
            }
        }
        let camera = Camera::from_matrices(c.view, c.projection, c.near, c.far, c.depth);
        let shadow = cascades_of(&frame.shadow, c.far)?;
        let sun = Sun::from_direction(frame.sun.direction, self.settings.sun.angular_diameter_deg);
        Ok(FrameInfo::from_parts(&self.settings, size, camera, sun, frame.sun.illuminance, shadow, self.medium))
    }

    /// (Re)allocates the linear-depth target and rebinds when the size or any of the
    /// application's textures changed.
    fn bind(&mut self, device: &wgpu::Device, frame: &AppFrame, size: (u32, u32)) -> Result<(), LibraryError> {
        let same = self.bound.as_ref().is_some_and(|b| b.depth == *frame.depth && b.shadow == *frame.shadow.map)
            && self.linear_depth.as_ref().is_some_and(|(t, _)| (t.width(), t.height()) == size);
        let depth_convention = match frame.shadow.depth {
            DepthConvention::Standard => ShadowDepth::Standard,
            DepthConvention::Reversed => ShadowDepth::Reversed,
            DepthConvention::ReversedInfinite => return Err(LibraryError::InfiniteShadowDepth),
        };
        if !same {
            let linear =
                crate::gpu::context::creating(device, "linear depth target", "the application's device", || {
                    let t = device.create_texture(&wgpu::TextureDescriptor {
                        label: Some("linear depth"),
                        size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format: forward::LINEAR_DEPTH_FORMAT,
                        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                        view_formats: &[],
                    });
                    let v = t.create_view(&Default::default());
                    (t, v)
                })?;
            self.linear_depth_pass.bind(device, frame.depth);
            self.linear_depth = Some(linear);
            let (shadow_array, gl_copy) = Bound::shadow_array(device, frame.shadow.map);
            self.bound =
                Some(Bound { depth: frame.depth.clone(), shadow: frame.shadow.map.clone(), shadow_array, gl_copy });
            self.generation += 1;
        }
        let (_, linear_view) = self.linear_depth.as_ref().expect("allocated above");
        let bound = self.bound.as_ref().expect("bound above");
        let inputs = FrameInputs {
            size,
            linear_depth: linear_view,
            shadow_map: &bound.shadow_array,
            shadow_cascades: 1 + frame.shadow.cascades.rest.len() as u32,
            shadow_depth: depth_convention,
            shadow_generation: self.generation,
            target_generation: self.generation,
            capture: false,
            interactive: false,
        };
        let (technique, settings) = (&mut self.technique, &self.settings);
        crate::gpu::context::creating(device, "shaft buffers", "the application's device", || {
            technique.configure(device, settings, &inputs)
        })?;
        Ok(())
    }
}

// An engine keeps LightShafts in its render world (Bevy's resources and components).
const _: () = {
    const fn send_sync<T: Send + Sync>() {}
    send_sync::<LightShafts>();
};

/// A full settings value carrying the options, validated like a preset.
fn settings_of(o: &ShaftOptions) -> Result<Settings, SettingsError> {
    let mut s = Settings { technique: o.technique.clone(), ..Settings::default() };
    s.volumetric = o.volumetric.clone();
    s.epipolar = o.epipolar.clone();
    s.radial = o.radial.clone();
    s.froxel = o.froxel.clone();
    s.sun.angular_diameter_deg = o.sun_angular_diameter_deg;
    s.atmosphere.mie_g = o.medium.mie_g;
    let a = &mut s.atmosphere;
    let haze = o.medium.haze.clone().unwrap_or_default();
    (a.haze, a.haze_height_m, a.haze_base_m, a.noise) = (haze.density, haze.height_m, haze.base_m, haze.noise);
    if haze.noise_scale_m != 0.0 {
        a.noise_scale_m = haze.noise_scale_m;
    }
    a.volumes = haze.volumes;
    s.validate()?;
    Ok(s)
}

/// The haze's share of the Mie coefficient: all of it when it has neither a height
/// profile nor noise (then it is homogeneous and the shaders carry it there), else none.
fn homogeneous_haze(s: &Settings) -> f32 {
    if crate::atmosphere::HeightFog::from_settings(&s.atmosphere).is_some() {
        0.0
    } else {
        s.atmosphere.haze
    }
}

fn drift_of(m: &Medium) -> Result<f32, LibraryError> {
    let drift = m.haze.as_ref().map_or(0.0, |h| h.drift_m);
    drift.is_finite().then_some(drift).ok_or(LibraryError::NotFinite { what: "medium.haze.drift_m" })
}

/// The medium's constant coefficients; `settings` (from [`settings_of`]) holds its haze.
fn medium_of(m: &Medium, settings: &Settings) -> Result<Coefficients, LibraryError> {
    let valid = |v: Vec3| v.is_finite() && v.min_element() >= 0.0;
    if !(valid(m.beta_rayleigh) && valid(m.beta_mie) && m.mie_g.abs() < 1.0) {
        return Err(LibraryError::Options(SettingsError::Invalid {
            key: "medium".into(),
            message: format!("coefficients must be finite and ≥ 0 and |mie_g| < 1, got {m:?}"),
        }));
    }
    let d = |v: Vec3| DVec3::new(v.x as f64, v.y as f64, v.z as f64);
    let beta_mie = d(m.beta_mie + Vec3::splat(homogeneous_haze(settings)));
    Ok(Coefficients { beta_rayleigh: d(m.beta_rayleigh), beta_mie, mie_g: m.mie_g as f64 })
}
