//! Volumetric light shafts (Tóth & Umenhoffer 2009), the paper's main method: a ray
//! march through the shadow map at `volumetric.resolution_scale`, then a separable
//! (bilateral) blur. The resolve pass upsamples it depth-aware and applies
//! L = L_surface·F_ex + L_in with the homogeneous medium's F_ex per pixel.

use super::noise;
use super::registry::TechniqueEntry;
use super::{
    scaled_size, FrameInputs, NamedBuffer, ShadowSamplers, ShaftOutput, ShaftTechnique, Transmittance, Upsample,
};
use crate::atmosphere::Coefficients;
use crate::frame::FrameInfo;
use crate::gpu::GpuProfiler;
use crate::passes::bilateral::{BlurAxisPass, BlurParams};
use crate::passes::targets::{color_pass, ColorTarget};
use crate::passes::temporal::{TemporalBindings, TemporalPass};
use crate::passes::volumetric::{MarchPass, VolumetricParams};
use crate::passes::work::{pixels, PassWork};
use crate::settings::{Blur, Jitter, Settings};

/// The format of every march buffer (rgb L_in, alpha linear depth).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The temporal accumulation's format: f32, because a running mean over hundreds of
/// frames adds increments below f16's resolution (2⁻¹¹ relative), which would stall it.
pub const HISTORY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The registry's entry.
pub const ENTRY: TechniqueEntry = TechniqueEntry {
    name: "volumetric",
    summary: "per-pixel ray march through the shadow map with Rayleigh + Mie in-scattering (Tóth & Umenhoffer 2009)",
    create: |gpu| Box::new(VolumetricShafts::new(gpu.device, gpu.queue, gpu.frame_layout)),
    ladder: |quick| {
        // (samples, resolution scale, temporal, blur). At full resolution an accumulation
        // needs no blur (it would only smear the leaves' shadows): #12's cheapest setting
        // within FLIP 0.02 of the brute force is (4, 1, temporal, none).
        let rungs: &[(u32, f32, bool, &str)] = if quick {
            &[(8, 0.5, false, "bilateral"), (32, 0.5, false, "bilateral"), (8, 0.5, true, "bilateral")]
        } else {
            &[
                (8, 0.5, false, "bilateral"),
                (16, 0.5, false, "bilateral"),
                (32, 0.5, false, "bilateral"),
                (64, 0.5, false, "bilateral"),
                (8, 1.0, false, "bilateral"),
                (16, 1.0, false, "bilateral"),
                (32, 1.0, false, "bilateral"),
                (64, 1.0, false, "bilateral"),
                (4, 0.5, true, "bilateral"),
                (8, 0.5, true, "bilateral"),
                (32, 0.5, true, "bilateral"),
                (4, 1.0, true, "none"),
                (8, 1.0, true, "none"),
                (16, 1.0, true, "none"),
            ]
        };
        rungs
            .iter()
            .map(|&(n, s, temporal, blur)| {
                vec![
                    ("volumetric.samples", n.to_string()),
                    ("volumetric.resolution_scale", s.to_string()),
                    ("volumetric.temporal", temporal.to_string()),
                    ("volumetric.blur", blur.to_string()),
                ]
            })
            .collect()
    },
    library: true,
    brute_force: None,
};

/// The golden ratio's fractional part: frame n's jitter offset is frac(n·φ), so any N
/// consecutive frames spread their offsets evenly over 0..1 (a Weyl sequence).
const GOLDEN_RATIO_FRACTION: f64 = 0.618_033_988_749_894_9;

/// Frame `index`'s jitter offset, frac(index·φ), 0..1: the temporal marches' (this one and
/// the stochastic epipolar march) per-frame shift of their samples.
pub(crate) fn jitter_offset(index: u32) -> f32 {
    (index as f64 * GOLDEN_RATIO_FRACTION).fract() as f32
}

/// What a frame used, reported in `frame.json`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct VolumetricFrame {
    /// The medium's coefficients.
    pub coefficients: Coefficients,
    /// The march buffer's size in texels.
    pub march_size: [u32; 2],
}

/// The bindings' inputs; when any changes, the bind groups are rebuilt.
#[derive(Clone, Copy, PartialEq, Debug)]
struct BindKey {
    size: (u32, u32),
    scale: f32,
    shadow_generation: u64,
    target_generation: u64,
    shadow_compare: wgpu::CompareFunction,
    temporal: bool,
}

/// The ray march's passes and buffers.
pub struct VolumetricShafts {
    march: MarchPass,
    blur_h: BlurAxisPass,
    blur_v: BlurAxisPass,
    temporal: TemporalPass,
    noise: wgpu::TextureView,
    shadow_samplers: ShadowSamplers,
    /// March resolution: before and after the blur (and the blur's intermediate).
    pub raw: ColorTarget,
    tmp: ColorTarget,
    /// After the separable blur.
    pub blurred: ColorTarget,
    /// This frame's temporal accumulation at f32, its copy read by the next frame, and
    /// the accumulation as the passes after read it.
    accumulated: ColorTarget,
    history: ColorTarget,
    temporal_image: ColorTarget,
    /// The history index of the frame `history` holds, if it holds one.
    history_index: Option<u32>,
    /// This frame's: whether it accumulates, whether it uses the history, its index.
    accumulate: Option<(bool, u32)>,
    key: Option<BindKey>,
    generation: u64,
    blur: Blur,
    toward_sun: f32,
    last: Option<(VolumetricFrame, f32, f32)>,
}

impl VolumetricShafts {
    /// The passes and the jitter textures; buffers are allocated at the first configure.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let tiny = |label| ColorTarget::new(device, label, 1, 1, FORMAT);
        VolumetricShafts {
            march: MarchPass::new(device, frame_layout, FORMAT),
            blur_h: BlurAxisPass::new(device, FORMAT),
            blur_v: BlurAxisPass::new(device, FORMAT),
            temporal: TemporalPass::new(device, frame_layout),
            noise: upload_noise(device, queue),
            shadow_samplers: ShadowSamplers::new(device, "volume shadow compare"),
            raw: tiny("inscatter raw"),
            tmp: tiny("inscatter blur tmp"),
            blurred: tiny("inscatter blurred"),
            accumulated: tiny("inscatter accumulated"),
            history: tiny("inscatter history"),
            temporal_image: tiny("inscatter temporal"),
            history_index: None,
            accumulate: None,
            key: None,
            generation: 0,
            blur: Blur::Bilateral,
            toward_sun: -1.0,
            last: None,
        }
    }
}

impl ShaftTechnique for VolumetricShafts {
    /// (Re)allocates buffers and rebinds when the frame size, the scale or the shadow
    /// map changed; otherwise does nothing.
    fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &FrameInputs) {
        let v = &settings.volumetric;
        self.blur = v.blur;
        self.toward_sun = inputs.shadow_depth.toward_sun();
        let key = BindKey {
            size: inputs.size,
            scale: v.resolution_scale,
            shadow_generation: inputs.shadow_generation,
            target_generation: inputs.target_generation,
            shadow_compare: inputs.shadow_depth.lit_compare(),
            temporal: v.temporal,
        };
        if self.key == Some(key) {
            return;
        }
        let (w, h) = inputs.size;
        let low = scaled_size(w, h, v.resolution_scale);
        if self.key.is_none_or(|k| k.size != key.size || k.scale != key.scale) {
            self.raw = ColorTarget::new(device, "inscatter raw", low.0, low.1, FORMAT);
            self.tmp = ColorTarget::new(device, "inscatter blur tmp", low.0, low.1, FORMAT);
            self.blurred = ColorTarget::new(device, "inscatter blurred", low.0, low.1, FORMAT);
            self.accumulated = ColorTarget::storage(device, "inscatter accumulated", low.0, low.1, HISTORY_FORMAT);
            self.history = ColorTarget::storage(device, "inscatter history", low.0, low.1, HISTORY_FORMAT);
            self.temporal_image = ColorTarget::storage(device, "inscatter temporal", low.0, low.1, FORMAT);
            self.history_index = None;
        }
        let sampler = self.shadow_samplers.get(key.shadow_compare);
        self.march.bind(device, inputs.linear_depth, inputs.shadow_map, sampler, &self.noise);
        let bindings = TemporalBindings {
            current: &self.raw.view,
            history: &self.history.view,
            linear_depth: inputs.linear_depth,
            accumulated: &self.accumulated.view,
            image: &self.temporal_image.view,
        };
        self.temporal.bind(device, &bindings, low);
        let march_out = if v.temporal { &self.temporal_image } else { &self.raw };
        self.blur_h.bind(device, &march_out.view);
        self.blur_v.bind(device, &self.tmp.view);
        self.key = Some(key);
        self.generation += 1;
    }

    fn prepare(&mut self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo) {
        let v = &settings.volumetric;
        let c = info.medium;
        let rgb = |d: glam::DVec3| [d.x as f32, d.y as f32, d.z as f32, 0.0];
        let jitter = match v.jitter {
            Jitter::None => 0,
            Jitter::White => 1,
            Jitter::Blue => 2,
            Jitter::Interleaved => 3,
        };
        // Two shadow texels of depth, toward the sun.
        let bias = self.toward_sun * 2.0 * info.shadow.first().texel_size / info.shadow.first().depth_range;
        let (low_w, low_h) = self.raw.size();
        let tuning = (v.history_weight, v.disocclusion_tolerance);
        self.accumulate = self.temporal.begin_frame(queue, info, v.temporal, self.history_index, tuning);
        let varies = crate::atmosphere::medium_varies(&settings.atmosphere);
        self.march.specialise(v.soft_shadows, varies, !settings.lights.is_empty(), info.shadow.count > 1);
        let offset = if v.temporal { jitter_offset(info.history.index) } else { 0.0 };
        // The accumulation keeps the sun's in-scatter signed (passes::volumetric's
        // `temporal`), but one buffer holds the sun and the lights: a negative sun sum
        // would cancel the lights' light in shadowed air. With lights, each frame clamps
        // the sun's part as a single frame does.
        let signed = v.temporal && settings.lights.is_empty();
        self.march.params.write(
            queue,
            &VolumetricParams {
                beta_rayleigh: rgb(c.beta_rayleigh),
                beta_mie: rgb(c.beta_mie),
                medium: [c.mie_g as f32, v.max_distance, v.shadow_contrast, bias],
                march: [v.samples, jitter, low_w, low_h],
                temporal: [offset, signed as u32 as f32, 0.0, 0.0],
                lights: [v.light_samples, 0, 0, 0],
            },
        );
        write_blur_params(queue, &self.blur_h, &self.blur_v, v);
        let frame = VolumetricFrame { coefficients: c, march_size: [low_w, low_h] };
        self.last = Some((frame, v.max_distance, v.depth_sigma));
    }

    fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        settings: &Settings,
        profiler: &mut GpuProfiler,
    ) {
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        {
            let mut p = color_pass(enc, "volumetric march", &self.raw.view, clear, profiler.render_pass("march"));
            self.march.draw(&mut p, frame);
        }
        if let Some((_, index)) = self.accumulate {
            let ts = profiler.compute_pass(enc, "reprojection");
            self.temporal.record(enc, frame, ts, (&self.accumulated.texture, &self.history.texture));
            self.history_index = Some(index);
        } else {
            self.history_index = None;
        }
        if settings.volumetric.blur != Blur::None {
            {
                let mut p = color_pass(enc, "blur h", &self.tmp.view, clear, profiler.render_pass("blur h"));
                self.blur_h.draw(&mut p);
            }
            let mut p = color_pass(enc, "blur v", &self.blurred.view, clear, profiler.render_pass("blur v"));
            self.blur_v.draw(&mut p);
        }
    }

    fn output(&self) -> Option<ShaftOutput<'_>> {
        let (frame, max_distance, depth_sigma) = self.last?;
        let unblurred = if self.accumulate.is_some() { &self.temporal_image } else { &self.raw };
        let image = if self.blur == Blur::None { unblurred } else { &self.blurred };
        Some(ShaftOutput {
            inscatter: &image.view,
            upsample: Upsample::DepthAware { tolerance: depth_sigma },
            scale: 1.0,
            transmittance: Transmittance::Homogeneous {
                beta_ext: frame.coefficients.extinction().as_vec3(),
                max_distance,
            },
            added_name: "inscatter",
            generation: self.generation * 2 + (self.blur == Blur::None) as u64,
        })
    }

    fn work(&self, _: &wgpu::Device, _: &wgpu::Queue, settings: &Settings) -> Vec<PassWork> {
        let v = &settings.volumetric;
        let low = pixels((self.raw.texture.width(), self.raw.texture.height()));
        let samples = low * v.samples.max(1) as u64;
        // With soft shadows each sample's disk takes up to as many blocker reads as
        // comparisons; the search stops where its scouts find nothing above the sample.
        let per_sample = if v.soft_shadows { 2 * v.soft_shadow_taps as u64 } else { 1 };
        let jitter = (v.jitter != Jitter::None) as u64;
        let march = PassWork::threads("march", low).samples(samples).taps(samples * per_sample);
        let mut out = vec![march.reads(low * (1 + jitter)).writes(low)];
        if v.soft_shadows {
            out[0] = out[0].clone().bounded();
        }
        if v.temporal {
            // The texel, its 3×3 neighbourhood for the clamp (left out in a still view,
            // hence a bound), its depth, four history taps; the accumulation and the
            // image written, then the accumulation copied to the history.
            let reads = low * (1 + 9 + 1 + 4) + low;
            out.push(PassWork::threads("reprojection", low).reads(reads).writes(3 * low).bounded());
        }
        if v.blur != Blur::None {
            let taps = 2 * v.blur_radius as u64 + 2;
            out.push(PassWork::threads("blur h", low).reads(low * taps).writes(low));
            out.push(PassWork::threads("blur v", low).reads(low * taps).writes(low));
        }
        out
    }

    fn buffers(&self) -> Vec<NamedBuffer<'_>> {
        let mut out = vec![NamedBuffer { name: "inscatter_raw", texture: &self.raw.texture }];
        if self.accumulate.is_some() {
            out.push(NamedBuffer { name: "inscatter_accumulated", texture: &self.temporal_image.texture });
        }
        out
    }

    fn report(
        &self,
        _: &wgpu::Device,
        _: &wgpu::Queue,
        settings: &Settings,
    ) -> serde_json::Map<String, serde_json::Value> {
        let Some((v, _, _)) = self.last else { return Default::default() };
        let entry = serde_json::json!({
            "beta_rayleigh": v.coefficients.beta_rayleigh.to_array(),
            "beta_mie": v.coefficients.beta_mie.to_array(),
            "mie_g": v.coefficients.mie_g,
            "sun_intensity": settings.atmosphere.sun_intensity,
            "samples": settings.volumetric.samples,
            "march_size": v.march_size,
            "temporal": settings.volumetric.temporal,
            "history_used": self.accumulate.is_some_and(|(used, _)| used),
            "history_index": self.accumulate.map(|(_, i)| i),
        });
        serde_json::Map::from_iter([("volumetric".to_string(), entry)])
    }
}

/// Gaussian sigma is half the radius, so the kernel's tails reach about 2σ.
fn write_blur_params(queue: &wgpu::Queue, h: &BlurAxisPass, v: &BlurAxisPass, s: &crate::settings::VolumetricSettings) {
    let sigma = (s.blur_radius as f32 * 0.5).max(0.5);
    let bilateral = (s.blur == Blur::Bilateral) as u32;
    let axis = |x: f32, y: f32| BlurParams {
        axis_sigma: [x, y, sigma, s.depth_sigma],
        mode: [s.blur_radius, bilateral, 0, 0],
    };
    h.params.write(queue, &axis(1.0, 0.0));
    v.params.write(queue, &axis(0.0, 1.0));
}

/// Runs only the two blur passes on a given march-resolution image (rgb, a = depth),
/// for tests and for callers that bring their own in-scattering.
pub fn blur_image(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    source: &ColorTarget,
    settings: &Settings,
) -> ColorTarget {
    let (w, h) = source.size();
    let (mut blur_h, mut blur_v) = (BlurAxisPass::new(device, FORMAT), BlurAxisPass::new(device, FORMAT));
    let tmp = ColorTarget::new(device, "blur tmp", w, h, FORMAT);
    let out = ColorTarget::new(device, "blur out", w, h, FORMAT);
    blur_h.bind(device, &source.view);
    blur_v.bind(device, &tmp.view);
    write_blur_params(queue, &blur_h, &blur_v, &settings.volumetric);
    let mut enc = device.create_command_encoder(&Default::default());
    let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
    {
        let mut p = color_pass(&mut enc, "blur h", &tmp.view, clear, None);
        blur_h.draw(&mut p);
    }
    {
        let mut p = color_pass(&mut enc, "blur v", &out.view, clear, None);
        blur_v.draw(&mut p);
    }
    queue.submit([enc.finish()]);
    out
}

/// The jitter noise as a 2D array, one layer per `volumetric.jitter` mode after `none`:
/// white, blue, interleaved.
pub(crate) fn upload_noise(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::TextureView {
    let n = noise::SIZE as u32;
    let layers = [noise::white(), noise::blue(), noise::interleaved()];
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("jitter noise"),
        size: wgpu::Extent3d {
            width: n,
            height: n,
            depth_or_array_layers: crate::gpu::array_layers(n, n, layers.len() as u32),
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (i, layer) in layers.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: 0, z: i as u32 },
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(layer),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(n * 4), rows_per_image: Some(n) },
            wgpu::Extent3d { width: n, height: n, depth_or_array_layers: 1 },
        );
    }
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}
