//! Light-shaft techniques as plug-ins.
//!
//! A technique reads the shaded frame's linear depth and the sun's shadow map, and says
//! what it adds: an in-scattered radiance image L_in at whatever resolution it works in,
//! and the transmittance T of the air in front of each pixel. One resolve pass
//! ([`crate::passes::resolve`]) then writes L = L₀·T + L_in and tonemaps, so no technique
//! needs a full-resolution composite of its own.
//!
//! Every technique is one module implementing [`ShaftTechnique`], plus one line in
//! [`registry::REGISTRY`]; the renderer, the CLI, the viewer, `bench` and `compare` all
//! take their list from there. Every algorithm also exists once in plain f64 CPU code
//! ([`mod@reference`], [`crate::atmosphere`]) that the GPU output is tested against.

pub mod epipolar;
pub mod froxel;
pub mod noise;
pub mod none;
pub mod radial;
pub mod reference;
pub mod registry;
pub mod volumetric;

use crate::frame::FrameInfo;
use crate::gpu::GpuProfiler;
use crate::settings::Settings;
use glam::Vec3;

/// What a technique is built with: the device and the frame-uniform layout (group 0).
pub struct TechniqueGpu<'a> {
    /// The device.
    pub device: &'a wgpu::Device,
    /// Its queue, for initial uploads (noise textures).
    pub queue: &'a wgpu::Queue,
    /// The layout of bind group 0, the frame uniforms.
    pub frame_layout: &'a wgpu::BindGroupLayout,
}

/// How the shadow map stores depth: which comparison means "lit".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ShadowDepth {
    /// 0 nearest the sun (Komorebi's own shadow pass).
    #[default]
    Standard,
    /// 1 nearest the sun.
    Reversed,
}

impl ShadowDepth {
    /// The comparison that is true where a sample at the reference depth is lit.
    pub fn lit_compare(self) -> wgpu::CompareFunction {
        match self {
            ShadowDepth::Standard => wgpu::CompareFunction::LessEqual,
            ShadowDepth::Reversed => wgpu::CompareFunction::GreaterEqual,
        }
    }

    /// +1 or −1: the direction of "toward the sun" in stored depth, for biases.
    pub fn toward_sun(self) -> f32 {
        match self {
            ShadowDepth::Standard => -1.0,
            ShadowDepth::Reversed => 1.0,
        }
    }
}

/// Bilinear comparison samplers for a shadow map in either depth convention, made once
/// per technique: the frame picks the one whose comparison means "lit".
pub struct ShadowSamplers([wgpu::Sampler; 2]);

impl ShadowSamplers {
    /// Both samplers (`LessEqual` and `GreaterEqual`), labelled `label`.
    pub fn new(device: &wgpu::Device, label: &str) -> Self {
        let make = |compare| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare: Some(compare),
                ..Default::default()
            })
        };
        ShadowSamplers([make(wgpu::CompareFunction::LessEqual), make(wgpu::CompareFunction::GreaterEqual)])
    }

    /// The sampler for `compare` ([`ShadowDepth::lit_compare`]).
    pub fn get(&self, compare: wgpu::CompareFunction) -> &wgpu::Sampler {
        &self.0[(compare == wgpu::CompareFunction::GreaterEqual) as usize]
    }
}

/// The shaded frame's buffers that techniques read.
pub struct FrameInputs<'a> {
    /// The frame's size in pixels.
    pub size: (u32, u32),
    /// Linear view depth (R32Uint holding f32 bits, metres, sky at the far plane).
    pub linear_depth: &'a wgpu::TextureView,
    /// The sun's shadow map (a depth texture array, a layer per cascade).
    pub shadow_map: &'a wgpu::TextureView,
    /// The cascades the map holds (its first layers), 1 to [`crate::frame::MAX_CASCADES`].
    pub shadow_cascades: u32,
    /// Which comparison means "lit" in it.
    pub shadow_depth: ShadowDepth,
    /// Increments whenever the shadow map texture is replaced.
    pub shadow_generation: u64,
    /// Increments whenever `linear_depth` is replaced.
    pub target_generation: u64,
    /// Whether the frame's intermediate buffers are kept for dumps and tests.
    pub capture: bool,
    /// Whether slow set-up may finish in a later frame ([`crate::render::Renderer::interactive`]).
    pub interactive: bool,
}

/// How the resolve pass brings a technique's in-scatter image to full resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Upsample {
    /// Bilinear filtering (smooth images such as the radial blur's).
    Bilinear,
    /// The four nearest texels weighted by bilinear weight × depth similarity, falling
    /// back to the nearest in depth: the image's alpha holds each texel's linear depth.
    /// `tolerance` is relative to the pixel's depth.
    DepthAware {
        /// Relative depth difference over which a texel's weight falls by 1/e.
        tolerance: f32,
    },
    /// Already at full resolution: one load per pixel.
    Full,
}

/// The transmittance T of the air between the camera and each pixel.
#[derive(Clone, Copy, Debug)]
pub enum Transmittance<'a> {
    /// T = 1: the technique only adds light.
    None,
    /// A homogeneous medium up to `max_distance`: T = exp(−β_ext·min(s, max_distance)),
    /// evaluated per pixel from its own depth, so it is exact at full resolution.
    Homogeneous {
        /// Extinction β_ext, m⁻¹, linear RGB.
        beta_ext: Vec3,
        /// The medium's reach, metres.
        max_distance: f32,
    },
    /// A per-pixel image, sampled like the in-scatter.
    Image(&'a wgpu::TextureView),
}

/// What a technique adds to the frame.
pub struct ShaftOutput<'a> {
    /// rgb: in-scattered radiance (HDR units); alpha: linear depth for depth-aware
    /// upsampling. Rgba16Float, filterable.
    pub inscatter: &'a wgpu::TextureView,
    /// How the resolve brings it to full resolution.
    pub upsample: Upsample,
    /// A factor on the in-scatter (the radial blur's view-angle fade); 1 for most.
    pub scale: f32,
    /// The air's transmittance in front of each pixel.
    pub transmittance: Transmittance<'a>,
    /// The `--dump-buffers` name of the full-resolution light added (`shafts`, `inscatter`).
    pub added_name: &'static str,
    /// Changes whenever the views above are replaced, so the resolve rebinds.
    pub generation: u64,
}

/// A technique's own intermediate buffer, for `--dump-buffers` and tests.
pub struct NamedBuffer<'a> {
    /// The file stem `--dump-buffers` writes it under.
    pub name: &'static str,
    /// The buffer.
    pub texture: &'a wgpu::Texture,
}

/// A buffer a technique computes on the CPU from its own, for `--dump-buffers`.
pub struct DerivedBuffer {
    /// The file stem.
    pub name: &'static str,
    /// The image.
    pub image: crate::gpu::readback::Image,
    /// Written as a PNG only (a mask), not as an EXR with a preview.
    pub png_only: bool,
}

/// One light-shaft technique. The renderer calls, per frame: [`configure`] (cheap when
/// nothing changed), [`prepare`], [`record`]; then resolves [`output`].
///
/// [`configure`]: ShaftTechnique::configure
/// [`prepare`]: ShaftTechnique::prepare
/// [`record`]: ShaftTechnique::record
/// [`output`]: ShaftTechnique::output
///
/// `Send + Sync`: an engine keeps the library's [`crate::LightShafts`], and with it a
/// technique, in its render world's resources and components (Bevy's do).
pub trait ShaftTechnique: Send + Sync {
    /// (Re)allocates and rebinds for new frame inputs or settings.
    fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &FrameInputs);
    /// Uploads this frame's parameters.
    fn prepare(&mut self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo);
    /// Records the technique's passes.
    fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        settings: &Settings,
        profiler: &mut GpuProfiler,
    );
    /// What the technique adds; `None` for the plain frame.
    fn output(&self) -> Option<ShaftOutput<'_>>;
    /// What its passes did in the last frame, recorded with `settings`, one entry per
    /// profiled pass name in the order [`record`] first records it
    /// ([`crate::passes::work`]); a pass whose work depends on the scene may read its
    /// counters back.
    ///
    /// [`record`]: ShaftTechnique::record
    fn work(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &Settings,
    ) -> Vec<crate::passes::work::PassWork>;
    /// Its own buffers, named as `--dump-buffers` writes them.
    fn buffers(&self) -> Vec<NamedBuffer<'_>>;
    /// Its top-level entries in `frame.json` (usually one, under its settings' key),
    /// from the last frame (reading its buffers back where it needs to).
    fn report(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &Settings,
    ) -> serde_json::Map<String, serde_json::Value>;
    /// Buffers it derives on the CPU from its own, for `--dump-buffers`.
    fn derived(&self, _device: &wgpu::Device, _queue: &wgpu::Queue) -> Vec<DerivedBuffer> {
        Vec::new()
    }
    /// Pipelines built on first use and kept, each with its own shader module (a
    /// specialisation a setting first asked for): a bounded cache filling up, which a
    /// leak check must tell from a leak.
    fn cached_pipelines(&self) -> usize {
        0
    }
}

/// Size of a technique's buffer for a frame size and scale.
pub fn scaled_size(width: u32, height: u32, scale: f32) -> (u32, u32) {
    let s = |v: u32| ((v as f32 * scale).round() as u32).max(1);
    (s(width), s(height))
}
