//! Radial-blur light shafts (Mitchell 2007), as the paper built them:
//! occlusion → radial blur → 5×5 Gaussian → additive composite.
//!
//! The effect fades with the angle between the view direction and the sun and is
//! exactly zero once the sun is behind the camera. The occlusion image fades to black
//! over a thin border, so the loop's clamp-to-edge samples past the screen edge read
//! zero: a sun just off screen leaves no streaks along the border.

use crate::passes::composite_add::{CompositeAddPass, CompositeParams};
use crate::passes::gauss5::Gauss5Pass;
use crate::passes::occlusion::{OcclusionParams, OcclusionPass};
use crate::passes::radial_blur::{RadialBlurPass, RadialParams};
use crate::passes::targets::{color_pass, linear_clamp_sampler, ColorTarget};
use crate::render::FrameInfo;
use crate::settings::Settings;
use glam::Vec2;

pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

pub struct RadialShafts {
    occlusion_pass: OcclusionPass,
    blur_pass: RadialBlurPass,
    gauss_pass: Gauss5Pass,
    composite: CompositeAddPass,
    sampler: wgpu::Sampler,
    pub occlusion: ColorTarget,
    pub radial: ColorTarget,
    pub blurred: ColorTarget,
    /// Full resolution: exactly what is added to the frame, and the frame with it.
    pub shafts: ColorTarget,
    pub composited: ColorTarget,
    /// Which low-resolution image the composite reads (the Gaussian's or the loop's).
    composite_reads_gauss: bool,
    scale: f32,
    /// The frame targets these bindings were made for.
    depth_generation: Option<u64>,
}

/// Parameters derived for one frame, reported in `frame.json`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct RadialFrame {
    pub sun_uv: [f32; 2],
    pub fade: f32,
    pub occlusion_size: [u32; 2],
}

/// Size of the occlusion buffer for a frame size and scale.
pub fn low_res_size(width: u32, height: u32, scale: f32) -> (u32, u32) {
    let s = |v: u32| ((v as f32 * scale).round() as u32).max(1);
    (s(width), s(height))
}

/// 1 while the sun is near the view direction, easing to 0 at `fade_end_deg`, and 0
/// whenever the sun is behind the camera.
pub fn view_fade(info: &FrameInfo, s: &crate::settings::RadialSettings) -> f32 {
    let c = info.camera.forward().dot(info.sun_direction).clamp(-1.0, 1.0);
    if c <= 0.0 {
        return 0.0;
    }
    let angle = c.acos().to_degrees();
    let t = ((angle - s.fade_start_deg) / (s.fade_end_deg - s.fade_start_deg)).clamp(0.0, 1.0);
    1.0 - t * t * (3.0 - 2.0 * t)
}

/// 1 while the sun is well inside the screen, easing to 0 as it reaches the border:
/// the disk is the brightest thing in the occlusion image, and letting the border cut
/// it off would make the shafts pop.
pub fn disk_screen_fade(sun_uv: Vec2, band: f32) -> f32 {
    if band <= 0.0 {
        return 1.0;
    }
    let inside = sun_uv.min(Vec2::ONE - sun_uv).min_element();
    let t = (inside / band).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The sun's screen position, pulled in along its direction from the screen centre if
/// it is very far off screen, so the loop's step stays small and finite.
pub fn loop_sun_uv(info: &FrameInfo) -> Vec2 {
    let v = info.sun_uv - Vec2::splat(0.5);
    let m = v.abs().max_element();
    let limit = 4.0;
    Vec2::splat(0.5) + if m > limit { v * (limit / m) } else { v }
}

impl RadialShafts {
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout, hdr_format: wgpu::TextureFormat) -> Self {
        let tiny = |label| ColorTarget::new(device, label, 1, 1, FORMAT);
        RadialShafts {
            occlusion_pass: OcclusionPass::new(device, frame_layout, FORMAT),
            blur_pass: RadialBlurPass::new(device, FORMAT),
            gauss_pass: Gauss5Pass::new(device, FORMAT),
            composite: CompositeAddPass::new(device, hdr_format, FORMAT),
            sampler: linear_clamp_sampler(device),
            occlusion: tiny("occlusion"),
            radial: tiny("radial blur"),
            blurred: tiny("radial gauss"),
            shafts: tiny("shafts"),
            composited: tiny("radial composited"),
            composite_reads_gauss: false,
            scale: 0.0,
            depth_generation: None,
        }
    }

    /// (Re)allocates the buffers for a frame size and rebinds; cheap when nothing changed.
    /// Returns whether `composited` was reallocated (whoever reads it must rebind).
    pub fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &super::FrameInputs) -> bool {
        let (s, size) = (&settings.radial, inputs.size);
        let low = low_res_size(size.0, size.1, s.resolution_scale);
        let resized = self.occlusion.size() != low
            || self.shafts.size() != size
            || self.scale != s.resolution_scale
            || self.depth_generation != Some(inputs.target_generation);
        if resized {
            self.occlusion = ColorTarget::new(device, "occlusion", low.0, low.1, FORMAT);
            self.radial = ColorTarget::new(device, "radial blur", low.0, low.1, FORMAT);
            self.blurred = ColorTarget::new(device, "radial gauss", low.0, low.1, FORMAT);
            self.shafts = ColorTarget::new(device, "shafts", size.0, size.1, FORMAT);
            self.composited = ColorTarget::new(device, "radial composited", size.0, size.1, FORMAT);
            self.scale = s.resolution_scale;
            self.depth_generation = Some(inputs.target_generation);
            self.occlusion_pass.bind(device, inputs.linear_depth);
            self.blur_pass.bind(device, &self.occlusion.view, &self.sampler);
            self.gauss_pass.bind(device, &self.radial.view);
        }
        if resized || self.composite_reads_gauss != s.gauss {
            let source = if s.gauss { &self.blurred.view } else { &self.radial.view };
            self.composite.bind(device, source, &self.sampler, inputs.hdr);
            self.composite_reads_gauss = s.gauss;
        }
        resized
    }

    /// Writes this frame's parameters.
    pub fn prepare(&self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo) -> RadialFrame {
        let s = &settings.radial;
        let fade = view_fade(info, s);
        let sun_uv = loop_sun_uv(info);
        let (full_w, _) = self.shafts.size();
        let (low_w, low_h) = self.occlusion.size();
        let radius = (info.sun.angular_diameter_deg * 0.5 * s.sun_scale).min(89.0).to_radians();
        self.occlusion_pass.params.write(
            queue,
            &OcclusionParams {
                disk_radius: radius,
                texel_angle: info.camera.fov_y_rad / low_h as f32,
                disk_brightness: s.sun_brightness * disk_screen_fade(info.sun_uv, s.disk_fade),
                edge_fade: s.edge_fade,
                taps: (full_w as f32 / low_w as f32).ceil().clamp(1.0, 4.0) as u32,
                target: [low_w, low_h],
                _pad: 0,
            },
        );
        self.blur_pass.params.write(
            queue,
            &RadialParams {
                sun_uv: sun_uv.to_array(),
                density: s.density,
                weight: s.weight,
                decay: s.decay,
                exposure: s.exposure,
                samples: s.samples,
                enabled: if fade > 0.0 { 1.0 } else { 0.0 },
            },
        );
        self.composite.params.write(queue, &CompositeParams { scale: fade, _pad: [0.0; 3] });
        RadialFrame { sun_uv: sun_uv.to_array(), fade, occlusion_size: [low_w, low_h] }
    }

    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        settings: &Settings,
        profiler: &mut crate::gpu::GpuProfiler,
    ) {
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        {
            let mut p = color_pass(enc, "occlusion", &self.occlusion.view, clear, profiler.render_pass("occlusion"));
            self.occlusion_pass.draw(&mut p, frame);
        }
        {
            let mut p = color_pass(enc, "radial blur", &self.radial.view, clear, profiler.render_pass("radial blur"));
            self.blur_pass.draw(&mut p);
        }
        if settings.radial.gauss {
            let mut p = color_pass(enc, "gauss 5x5", &self.blurred.view, clear, profiler.render_pass("gauss 5x5"));
            self.gauss_pass.draw(&mut p);
        }
        self.composite.record(enc, &self.composited.view, &self.shafts.view, profiler.render_pass("radial composite"));
    }
}

/// Runs the loop and the Gaussian alone on a given occlusion image, for tests against
/// the CPU reference and for callers that bring their own occlusion.
pub fn blur_image(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    occlusion: &ColorTarget,
    params: &RadialParams,
) -> (ColorTarget, ColorTarget) {
    let (w, h) = occlusion.size();
    let sampler = linear_clamp_sampler(device);
    let mut blur = RadialBlurPass::new(device, FORMAT);
    let mut gauss = Gauss5Pass::new(device, FORMAT);
    let radial = ColorTarget::new(device, "radial blur", w, h, FORMAT);
    let blurred = ColorTarget::new(device, "radial gauss", w, h, FORMAT);
    blur.bind(device, &occlusion.view, &sampler);
    gauss.bind(device, &radial.view);
    blur.params.write(queue, params);
    let mut enc = device.create_command_encoder(&Default::default());
    let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
    {
        let mut p = color_pass(&mut enc, "radial blur", &radial.view, clear, None);
        blur.draw(&mut p);
    }
    {
        let mut p = color_pass(&mut enc, "gauss 5x5", &blurred.view, clear, None);
        gauss.draw(&mut p);
    }
    queue.submit([enc.finish()]);
    (radial, blurred)
}
