//! Radial-blur light shafts (Mitchell 2007), as the paper built them:
//! occlusion → radial blur → 5×5 Gaussian, added to the frame by the resolve pass.
//!
//! The effect fades with the angle between the view direction and the sun and is
//! exactly zero once the sun is behind the camera. Local lights on screen (#18) streak
//! too, each toward its own screen position over its own glow
//! ([`crate::passes::radial_lights`]), added onto the sun's blur before the Gaussian. The occlusion image fades to black
//! over a thin border, so the loop's clamp-to-edge samples past the screen edge read
//! zero: a sun just off screen leaves no streaks along the border.

use super::registry::TechniqueEntry;
use super::{scaled_size, FrameInputs, NamedBuffer, ShaftOutput, ShaftTechnique, Transmittance, Upsample};
use crate::frame::FrameInfo;
use crate::gpu::GpuProfiler;
use crate::passes::gauss5::Gauss5Pass;
use crate::passes::occlusion::{OcclusionParams, OcclusionPass};
use crate::passes::radial_blur::{HierarchicalPass, RadialBlurPass, RadialParams, HIERARCHICAL_PASSES};
use crate::passes::radial_lights::{LightGlow, RadialLightsParams, RadialLightsPass};
use crate::passes::targets::{color_pass, linear_clamp_sampler, ColorTarget};
use crate::passes::work::{pixels, PassWork};
use crate::settings::{RadialMode, Settings};
use glam::Vec2;

/// The format of every radial-blur buffer.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The hierarchical blur's passes, as the profiler and the work counts name them.
const PASS_NAMES: [&str; HIERARCHICAL_PASSES] = ["radial pass 1", "radial pass 2", "radial pass 3"];

/// The registry's entry.
pub const ENTRY: TechniqueEntry = TechniqueEntry {
    name: "radial-blur",
    summary:
        "screen-space radial blur of an occlusion image toward the sun (Mitchell, GPU Gems 3 ch. 13; by default in three hierarchical passes fitted to his loop, Sousa 2008) and the paper's 5x5 Gaussian",
    create: |gpu| Box::new(RadialShafts::new(gpu.device, gpu.frame_layout)),
    ladder: |quick| {
        let samples: &[u32] = if quick { &[32] } else { &[32, 64, 128] };
        let modes: &[&str] = &["mitchell", "hierarchical"];
        let mut rungs: Vec<_> = modes
            .iter()
            .flat_map(|m| {
                samples.iter().map(move |n| vec![("radial.mode", m.to_string()), ("radial.samples", n.to_string())])
            })
            .collect();
        // The fast mode at quarter resolution: what it takes to stay within 10% of the frame.
        rungs.push(vec![("radial.mode", "hierarchical".into()), ("radial.resolution_scale", "0.25".into())]);
        rungs
    },
    library: true,
    brute_force: None,
};

/// The radial blur's passes and buffers.
pub struct RadialShafts {
    occlusion_pass: OcclusionPass,
    blur_pass: RadialBlurPass,
    hierarchical: HierarchicalPass,
    lights_pass: RadialLightsPass,
    gauss_pass: Gauss5Pass,
    sampler: wgpu::Sampler,
    /// The occlusion image (scene black, sky in its colour, the sun a disk).
    pub occlusion: ColorTarget,
    /// Mitchell's loop over the occlusion image (or the hierarchical blur's last pass).
    pub radial: ColorTarget,
    /// The hierarchical blur's first two passes.
    passes: [ColorTarget; 2],
    /// The paper's 5×5 Gaussian of the loop's result.
    pub blurred: ColorTarget,
    /// What the last configure bound: the frame size, scale and depth target.
    key: Option<((u32, u32), f32, u64)>,
    generation: u64,
    gauss: bool,
    last: Option<RadialFrame>,
    /// Local lights streaking this frame.
    light_count: u32,
    /// Full-resolution depth taps per axis of an occlusion texel's footprint: the
    /// upsampling ratio, 1 to 4.
    occlusion_taps: u32,
}

/// Parameters derived for one frame, reported in `frame.json`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct RadialFrame {
    /// The sun position the loop blurred toward (0..1, y down; pulled in if far off screen).
    pub sun_uv: [f32; 2],
    /// The view-angle fade, 0..1.
    pub fade: f32,
    /// The occlusion image's size in texels.
    pub occlusion_size: [u32; 2],
    /// Local lights on screen that streak.
    pub lights: u32,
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

/// The glows of the local lights the radial blur streaks, and how many: each light in
/// front of the eye whose screen position is on screen, faded near the border as the
/// sun's disk is (`radial.disk_fade`). A glow is a disk of `radial.light_radius_deg` with
/// the radiance of the light's illuminance at the eye spread over it, E/Ω, E being
/// I·cone·window/d² through the medium's extinction, times `radial.light_gain`. So a spot streaks only while the eye
/// is inside its cone, where its source is seen: a beam seen from the side has no source
/// on screen to streak from, and streaks from its lamp would point the wrong way.
///
/// Each glow also carries a bound on its radius in texels of the `target` (w, h): the
/// disk's rim, with its one-texel ramp, projected where the projection stretches it most
/// (radially, f·(tan(θ + r) − tan θ) at θ from the view axis), so that the loop skips the
/// samples that cannot reach it.
pub fn light_glows(
    settings: &Settings,
    info: &FrameInfo,
    target: (u32, u32),
) -> ([LightGlow; crate::settings::MAX_LIGHTS], u32) {
    use crate::atmosphere::local_light::LocalLight;
    let mut out = [LightGlow::default(); crate::settings::MAX_LIGHTS];
    let eye = info.camera.position;
    let radius = settings.radial.light_radius_deg.to_radians();
    let texel_angle = info.camera.fov_y_rad / target.1.max(1) as f32;
    let focal = 0.5 * target.1.max(1) as f32 / (0.5 * info.camera.fov_y_rad).tan();
    let diagonal = Vec2::new(target.0 as f32, target.1 as f32).length();
    let solid_angle = std::f32::consts::TAU * (1.0 - radius.cos());
    let extinction = crate::atmosphere::Coefficients::from_settings(&settings.atmosphere).extinction();
    let mut n = 0;
    for l in &settings.lights {
        let position = glam::Vec3::from(l.position);
        let depth = (position - eye).dot(info.camera.forward());
        if depth <= info.camera.near {
            continue;
        }
        let clip = info.camera.view_proj() * position.extend(1.0);
        let uv = Vec2::new(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5);
        let fade = if uv.cmpge(Vec2::ZERO).all() && uv.cmple(Vec2::ONE).all() {
            disk_screen_fade(uv, settings.radial.disk_fade)
        } else {
            0.0
        };
        let d = (position - eye).length() as f64;
        let e = LocalLight::from_settings(l).illuminance_at(eye.as_dvec3()) * (-extinction * d).exp();
        let radiance = (e * (fade * settings.radial.light_gain / solid_angle) as f64).as_vec3();
        if !radiance.is_finite() || radiance.max_element() <= 0.0 {
            continue;
        }
        let dir = (position - eye).normalize();
        let off_axis = dir.dot(info.camera.forward()).clamp(-1.0, 1.0).acos();
        let rim = (off_axis + radius + texel_angle).min(89.9f32.to_radians());
        let bound = (focal * (rim.tan() - off_axis.tan()) + 2.0).min(diagonal);
        out[n] = LightGlow {
            place: [uv.x, uv.y, depth, radius],
            dir: dir.extend(bound).to_array(),
            radiance: radiance.extend(texel_angle.max(1e-6)).to_array(),
        };
        n += 1;
    }
    (out, n as u32)
}

impl RadialShafts {
    /// The passes; buffers are allocated at the first configure.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let tiny = |label| ColorTarget::new(device, label, 1, 1, FORMAT);
        RadialShafts {
            occlusion_pass: OcclusionPass::new(device, frame_layout, FORMAT),
            blur_pass: RadialBlurPass::new(device, FORMAT),
            hierarchical: HierarchicalPass::new(device, FORMAT),
            lights_pass: RadialLightsPass::new(device, frame_layout, FORMAT),
            gauss_pass: Gauss5Pass::new(device, FORMAT),
            sampler: linear_clamp_sampler(device),
            occlusion: tiny("occlusion"),
            radial: tiny("radial blur"),
            passes: [tiny("radial pass 1"), tiny("radial pass 2")],
            blurred: tiny("radial gauss"),
            key: None,
            generation: 0,
            gauss: true,
            last: None,
            light_count: 0,
            occlusion_taps: 1,
        }
    }
}

impl ShaftTechnique for RadialShafts {
    fn configure(&mut self, device: &wgpu::Device, settings: &Settings, inputs: &FrameInputs) {
        let s = &settings.radial;
        self.gauss = s.gauss;
        if s.mode == RadialMode::Hierarchical {
            self.hierarchical.ensure_pipeline(device, s.samples);
        }
        self.hierarchical.background_fit = inputs.interactive;
        let key = (inputs.size, s.resolution_scale, inputs.target_generation);
        if self.key == Some(key) {
            return;
        }
        let low = scaled_size(inputs.size.0, inputs.size.1, s.resolution_scale);
        self.occlusion_taps = (inputs.size.0 as f32 / low.0 as f32).ceil().clamp(1.0, 4.0) as u32;
        self.occlusion = ColorTarget::new(device, "occlusion", low.0, low.1, FORMAT);
        self.radial = ColorTarget::new(device, "radial blur", low.0, low.1, FORMAT);
        self.blurred = ColorTarget::new(device, "radial gauss", low.0, low.1, FORMAT);
        self.occlusion_pass.bind(device, inputs.linear_depth);
        self.lights_pass.bind(device, inputs.linear_depth);
        self.passes = ["radial pass 1", "radial pass 2"].map(|l| ColorTarget::new(device, l, low.0, low.1, FORMAT));
        self.blur_pass.bind(device, &self.occlusion.view, &self.sampler);
        let sources = [&self.occlusion.view, &self.passes[0].view, &self.passes[1].view];
        self.hierarchical.bind(device, sources, &self.occlusion.view, &self.sampler);
        self.gauss_pass.bind(device, &self.radial.view, &self.sampler);
        self.key = Some(key);
        self.generation += 1;
    }

    fn prepare(&mut self, queue: &wgpu::Queue, settings: &Settings, info: &FrameInfo) {
        let s = &settings.radial;
        let fade = view_fade(info, s);
        let sun_uv = loop_sun_uv(info);
        let (low_w, low_h) = self.occlusion.size();
        let radius = (info.sun.angular_diameter_deg * 0.5 * s.sun_scale).min(89.0).to_radians();
        self.occlusion_pass.use_physical_sky(info.physical.is_some());
        self.occlusion_pass.params.write(
            queue,
            &OcclusionParams {
                disk_radius: radius,
                texel_angle: info.camera.fov_y_rad / low_h as f32,
                disk_brightness: s.sun_brightness * disk_screen_fade(info.sun_uv, s.disk_fade),
                edge_fade: s.edge_fade,
                taps: self.occlusion_taps,
                _pad: 0,
                target: [low_w, low_h],
            },
        );
        // The view fade scales the sun's loop alone, so that lights still streak with the
        // sun behind the camera.
        let params = RadialParams {
            sun_uv: sun_uv.to_array(),
            density: s.density,
            weight: s.weight,
            decay: s.decay,
            exposure: s.exposure * fade,
            samples: s.samples,
            enabled: if fade > 0.0 { 1.0 } else { 0.0 },
        };
        match s.mode {
            RadialMode::Mitchell => self.blur_pass.params.write(queue, &params),
            RadialMode::Hierarchical => self.hierarchical.write(queue, &params),
        }
        let (lights, count) = light_glows(settings, info, (low_w, low_h));
        self.light_count = count;
        if count > 0 {
            let p = RadialLightsParams {
                density: s.density,
                weight: s.weight,
                decay: s.decay,
                exposure: s.exposure,
                samples: s.samples,
                count,
                size: [low_w as f32, low_h as f32],
                lights,
            };
            self.lights_pass.params.write(queue, &p);
        }
        let occlusion_size = [low_w, low_h];
        self.last = Some(RadialFrame { sun_uv: sun_uv.to_array(), fade, occlusion_size, lights: count });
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
            let mut p = color_pass(enc, "occlusion", &self.occlusion.view, clear, profiler.render_pass("occlusion"));
            self.occlusion_pass.draw(&mut p, frame);
        }
        match settings.radial.mode {
            RadialMode::Mitchell => {
                let ts = profiler.render_pass("radial blur");
                let mut p = color_pass(enc, "radial blur", &self.radial.view, clear, ts);
                self.blur_pass.draw(&mut p);
            }
            RadialMode::Hierarchical => {
                let targets = [&self.passes[0].view, &self.passes[1].view, &self.radial.view];
                for (i, target) in targets.into_iter().enumerate() {
                    let mut p = color_pass(enc, PASS_NAMES[i], target, clear, profiler.render_pass(PASS_NAMES[i]));
                    self.hierarchical.draw(&mut p, i);
                }
            }
        }
        if self.light_count > 0 {
            let load = wgpu::LoadOp::Load;
            let mut p =
                color_pass(enc, "radial lights", &self.radial.view, load, profiler.render_pass("radial lights"));
            self.lights_pass.draw(&mut p, frame);
        }
        if settings.radial.gauss {
            let mut p = color_pass(enc, "gauss 5x5", &self.blurred.view, clear, profiler.render_pass("gauss 5x5"));
            self.gauss_pass.draw(&mut p);
        }
    }

    fn work(&self, _: &wgpu::Device, _: &wgpu::Queue, settings: &Settings) -> Vec<PassWork> {
        let s = &settings.radial;
        let low = pixels((self.radial.texture.width(), self.radial.texture.height()));
        // Each occlusion texel tests n² full-resolution depths for sky (n the upsampling
        // ratio, 1 to 4), as `prepare` uploads it.
        let n = (self.occlusion_taps as u64).pow(2);
        let mut out = vec![PassWork::threads("occlusion", low).reads(low * n).writes(low)];
        match s.mode {
            RadialMode::Mitchell => {
                out.push(PassWork::threads("radial blur", low).reads(low * s.samples.max(1) as u64).writes(low))
            }
            RadialMode::Hierarchical => {
                let m = crate::passes::radial_kernel::hierarchical_taps(s.samples) as u64;
                for (i, name) in PASS_NAMES.into_iter().enumerate() {
                    // The last pass adds the centre's own occlusion.
                    let reads = low * (m + (i == 2) as u64);
                    out.push(PassWork::threads(name, low).reads(reads).writes(low));
                }
            }
        }
        if self.light_count > 0 {
            // Per light, only the samples that can land on its glow: at most all of them.
            let reads = low * (1 + self.light_count as u64 * s.samples.max(1) as u64);
            out.push(PassWork::threads("radial lights", low).reads(reads).writes(low).bounded());
        }
        if s.gauss {
            out.push(PassWork::threads("gauss 5x5", low).reads(low * 9).writes(low));
        }
        out
    }

    fn output(&self) -> Option<ShaftOutput<'_>> {
        let image = if self.gauss { &self.blurred } else { &self.radial };
        Some(ShaftOutput {
            inscatter: &image.view,
            upsample: Upsample::Bilinear,
            scale: 1.0,
            transmittance: Transmittance::None,
            added_name: "shafts",
            generation: self.generation * 2 + self.gauss as u64,
        })
    }

    fn buffers(&self) -> Vec<NamedBuffer<'_>> {
        vec![
            NamedBuffer { name: "occlusion", texture: &self.occlusion.texture },
            NamedBuffer { name: "radial_blur", texture: &self.radial.texture },
        ]
    }

    fn cached_pipelines(&self) -> usize {
        self.hierarchical.cached_pipelines()
    }

    fn report(
        &self,
        _: &wgpu::Device,
        _: &wgpu::Queue,
        settings: &Settings,
    ) -> serde_json::Map<String, serde_json::Value> {
        let s = &settings.radial;
        let Some(r) = self.last else { return Default::default() };
        let entry = serde_json::json!({
            "mode": s.mode,
            "taps_per_pass": crate::passes::radial_blur::hierarchical_taps(s.samples),
            // The viewer refits in the background: until a fit lands, the kernel drawn
            // is the one for earlier settings.
            "kernel_fitted_for": self.hierarchical.kernel_fitted_for().map(|(density, samples, decay)| {
                serde_json::json!({ "density": density, "samples": samples, "decay": decay })
            }),
            "kernel_fit_in_flight": self.hierarchical.fit_in_flight().map(|((density, samples, decay), finished)| {
                serde_json::json!({ "density": density, "samples": samples, "decay": decay, "finished": finished })
            }),
            "samples": s.samples,
            "density": s.density,
            "weight": s.weight,
            "decay": s.decay,
            "exposure": s.exposure,
            "gauss": s.gauss,
            "sun_scale": s.sun_scale,
            "sun_brightness": s.sun_brightness,
            "resolution_scale": s.resolution_scale,
            "occlusion_size": r.occlusion_size,
            "loop_sun_uv": r.sun_uv,
            "fade": r.fade,
            "lights": r.lights,
            "light_radius_deg": s.light_radius_deg,
            "light_gain": s.light_gain,
        });
        serde_json::Map::from_iter([("radial".to_string(), entry)])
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
    gauss.bind(device, &radial.view, &sampler);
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

/// Runs the hierarchical blur's three passes alone on a given occlusion image, for
/// tests against the CPU reference ([`super::reference::radial_hierarchical`]).
pub fn hierarchical_image(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    occlusion: &ColorTarget,
    params: &RadialParams,
) -> ColorTarget {
    let (w, h) = occlusion.size();
    let sampler = linear_clamp_sampler(device);
    let mut pass = HierarchicalPass::new(device, FORMAT);
    pass.ensure_pipeline(device, params.samples);
    let targets = ["pass 1", "pass 2", "pass 3"].map(|l| ColorTarget::new(device, l, w, h, FORMAT));
    pass.bind(device, [&occlusion.view, &targets[0].view, &targets[1].view], &occlusion.view, &sampler);
    pass.write(queue, params);
    let mut enc = device.create_command_encoder(&Default::default());
    for (i, t) in targets.iter().enumerate() {
        let mut p = color_pass(&mut enc, "radial hierarchical", &t.view, wgpu::LoadOp::Clear(wgpu::Color::BLACK), None);
        pass.draw(&mut p, i);
    }
    queue.submit([enc.finish()]);
    let [_, _, last] = targets;
    last
}
