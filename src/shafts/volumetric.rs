//! Volumetric light shafts (Tóth & Umenhoffer 2009), the paper's main method:
//! ray march through the shadow map → separable (bilateral) blur → depth-aware
//! upsampling and the composite L = L_surface·F_ex + L_in.

use super::noise;
use crate::atmosphere::Coefficients;
use crate::passes::bilateral::{BlurAxisPass, BlurParams};
use crate::passes::composite_volumetric::{VolumetricCompositeParams, VolumetricCompositePass};
use crate::passes::targets::{color_pass, ColorTarget};
use crate::passes::volumetric::{MarchPass, VolumetricParams};
use crate::render::FrameInfo;
use crate::settings::{Blur, Jitter, Settings};

pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// What a frame used, reported in `frame.json`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct VolumetricFrame {
    pub coefficients: Coefficients,
    pub march_size: [u32; 2],
}

/// The bindings' inputs; when any changes, the bind groups are rebuilt.
#[derive(Clone, Copy, PartialEq, Debug)]
struct BindKey {
    size: (u32, u32),
    scale: f32,
    blur: Blur,
    shadow_generation: u64,
    target_generation: u64,
}

pub struct VolumetricShafts {
    march: MarchPass,
    blur_h: BlurAxisPass,
    blur_v: BlurAxisPass,
    composite: VolumetricCompositePass,
    noise: wgpu::TextureView,
    shadow_sampler: wgpu::Sampler,
    /// March resolution: before and after the blur (and the blur's intermediate).
    pub raw: ColorTarget,
    tmp: ColorTarget,
    pub blurred: ColorTarget,
    /// Full resolution: the composited frame, what was added, and F_ex.
    pub composited: ColorTarget,
    pub inscatter: ColorTarget,
    pub transmittance: ColorTarget,
    key: Option<BindKey>,
}

impl VolumetricShafts {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let tiny = |label| ColorTarget::new(device, label, 1, 1, FORMAT);
        VolumetricShafts {
            march: MarchPass::new(device, frame_layout, FORMAT),
            blur_h: BlurAxisPass::new(device, FORMAT),
            blur_v: BlurAxisPass::new(device, FORMAT),
            composite: VolumetricCompositePass::new(device, frame_layout, FORMAT),
            noise: upload_noise(device, queue),
            shadow_sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("volume shadow compare"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare: Some(wgpu::CompareFunction::LessEqual),
                ..Default::default()
            }),
            raw: tiny("inscatter raw"),
            tmp: tiny("inscatter blur tmp"),
            blurred: tiny("inscatter blurred"),
            composited: tiny("volumetric composited"),
            inscatter: tiny("inscatter"),
            transmittance: tiny("transmittance"),
            key: None,
        }
    }

    /// (Re)allocates buffers and rebinds when the frame size, the scale, the blur mode or
    /// the shadow map changed; otherwise does nothing. Returns whether the full-resolution
    /// outputs were reallocated (whoever reads them must rebind).
    pub fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &super::FrameInputs) -> bool {
        let v = &settings.volumetric;
        let key = BindKey {
            size: inputs.size,
            scale: v.resolution_scale,
            blur: v.blur,
            shadow_generation: inputs.shadow_generation,
            target_generation: inputs.target_generation,
        };
        if self.key == Some(key) {
            return false;
        }
        let (w, h) = inputs.size;
        let low = super::radial::low_res_size(w, h, v.resolution_scale);
        let reallocate = self.key.is_none_or(|k| k.size != key.size || k.scale != key.scale);
        if reallocate {
            self.raw = ColorTarget::new(device, "inscatter raw", low.0, low.1, FORMAT);
            self.tmp = ColorTarget::new(device, "inscatter blur tmp", low.0, low.1, FORMAT);
            self.blurred = ColorTarget::new(device, "inscatter blurred", low.0, low.1, FORMAT);
            self.composited = ColorTarget::new(device, "volumetric composited", w, h, FORMAT);
            self.inscatter = ColorTarget::new(device, "inscatter", w, h, FORMAT);
            self.transmittance = ColorTarget::new(device, "transmittance", w, h, FORMAT);
        }
        self.march.bind(device, inputs.linear_depth, inputs.shadow_map, &self.shadow_sampler, &self.noise);
        self.blur_h.bind(device, &self.raw.view);
        self.blur_v.bind(device, &self.tmp.view);
        let source = if v.blur == Blur::None { &self.raw.view } else { &self.blurred.view };
        self.composite.bind(device, inputs.hdr, inputs.linear_depth, source);
        self.key = Some(key);
        reallocate
    }

    pub fn prepare(&self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo) -> VolumetricFrame {
        let v = &settings.volumetric;
        let c = Coefficients::from_settings(&settings.atmosphere);
        let rgb = |d: glam::DVec3| [d.x as f32, d.y as f32, d.z as f32, 0.0];
        let jitter = match v.jitter {
            Jitter::None => 0,
            Jitter::White => 1,
            Jitter::Blue => 2,
            Jitter::Interleaved => 3,
        };
        let bias = 2.0 * info.shadow.texel_size / info.shadow.depth_range;
        let (low_w, low_h) = self.raw.size();
        self.march.params.write(
            queue,
            &VolumetricParams {
                beta_rayleigh: rgb(c.beta_rayleigh),
                beta_mie: rgb(c.beta_mie),
                medium: [c.mie_g as f32, v.max_distance, v.shadow_contrast, bias],
                march: [v.samples, jitter, low_w, low_h],
            },
        );
        self.write_blur_params(queue, v);
        self.composite.params.write(
            queue,
            &VolumetricCompositeParams {
                beta_ext: rgb(c.extinction()),
                misc: [v.max_distance, v.depth_sigma, 0.0, 0.0],
            },
        );
        let (w, h) = self.raw.size();
        VolumetricFrame { coefficients: c, march_size: [w, h] }
    }

    /// Gaussian sigma is half the radius, so the kernel's tails reach about 2σ.
    fn write_blur_params(&self, queue: &wgpu::Queue, v: &crate::settings::VolumetricSettings) {
        let sigma = (v.blur_radius as f32 * 0.5).max(0.5);
        let bilateral = (v.blur == Blur::Bilateral) as u32;
        let axis = |x: f32, y: f32| BlurParams {
            axis_sigma: [x, y, sigma, v.depth_sigma],
            mode: [v.blur_radius, bilateral, 0, 0],
        };
        self.blur_h.params.write(queue, &axis(1.0, 0.0));
        self.blur_v.params.write(queue, &axis(0.0, 1.0));
    }

    /// Records the passes; `capture` also fills `inscatter` and `transmittance`.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        settings: &Settings,
        capture: bool,
        profiler: &mut crate::gpu::GpuProfiler,
    ) {
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        {
            let mut p = color_pass(enc, "volumetric march", &self.raw.view, clear, profiler.render_pass("march"));
            self.march.draw(&mut p, frame);
        }
        if settings.volumetric.blur != Blur::None {
            {
                let mut p = color_pass(enc, "blur h", &self.tmp.view, clear, profiler.render_pass("blur h"));
                self.blur_h.draw(&mut p);
            }
            let mut p = color_pass(enc, "blur v", &self.blurred.view, clear, profiler.render_pass("blur v"));
            self.blur_v.draw(&mut p);
        }
        let outputs = [&self.composited.view, &self.inscatter.view, &self.transmittance.view];
        self.composite.record(enc, frame, outputs, capture, profiler.render_pass("vol composite"));
    }

    /// Runs only the two blur passes on a given march-resolution image (rgb, a = depth),
    /// for tests and for callers that bring their own in-scattering.
    pub fn blur_image(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        source: &ColorTarget,
        settings: &Settings,
    ) -> ColorTarget {
        let (w, h) = source.size();
        let tmp = ColorTarget::new(device, "blur tmp", w, h, FORMAT);
        let out = ColorTarget::new(device, "blur out", w, h, FORMAT);
        self.blur_h.bind(device, &source.view);
        self.blur_v.bind(device, &tmp.view);
        self.key = None;
        self.write_blur_params(queue, &settings.volumetric);
        let mut enc = device.create_command_encoder(&Default::default());
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        {
            let mut p = color_pass(&mut enc, "blur h", &tmp.view, clear, None);
            self.blur_h.draw(&mut p);
        }
        {
            let mut p = color_pass(&mut enc, "blur v", &out.view, clear, None);
            self.blur_v.draw(&mut p);
        }
        queue.submit([enc.finish()]);
        out
    }
}

fn upload_noise(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::TextureView {
    let n = noise::SIZE as u32;
    let layers = [noise::white(), noise::blue(), noise::interleaved()];
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("jitter noise"),
        size: wgpu::Extent3d { width: n, height: n, depth_or_array_layers: layers.len() as u32 },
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
