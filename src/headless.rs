//! Rendering without a window: to PNG, with optional float buffer dumps, and the
//! entry point the tests use.

use crate::frame::FrameInfo;
use crate::gpu::readback::{read_rgba8, read_texture, try_read_texture, Image};
use crate::gpu::{GpuContext, GpuError};
use crate::output::{self, OutputError};
use crate::render::Renderer;
use crate::settings::Settings;
use std::path::Path;

/// The display format headless frames are tonemapped into.
pub const OUTPUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A renderer with its own device and an offscreen output, for files, tests and benchmarks.
pub struct Headless {
    /// The device it renders on.
    pub ctx: GpuContext,
    /// The renderer; its intermediate buffers are captured for dumps.
    pub renderer: Renderer,
    output: wgpu::Texture,
    output_view: wgpu::TextureView,
    /// What the last frame used.
    pub last: Option<FrameInfo>,
}

impl Headless {
    /// A headless renderer on a new device (`WGPU_BACKEND` picks the backend).
    pub fn new(settings: &Settings, width: u32, height: u32) -> Result<Self, GpuError> {
        let ctx = GpuContext::headless()?;
        Self::with_context(ctx, settings, width, height)
    }

    /// A headless renderer on a given device.
    pub fn with_context(ctx: GpuContext, settings: &Settings, width: u32, height: u32) -> Result<Self, GpuError> {
        let mut renderer = Renderer::new(&ctx, settings, width, height, OUTPUT_FORMAT)?;
        // Headless frames are inspected: keep every intermediate buffer filled.
        renderer.capture_buffers = true;
        let (output, output_view) = output_texture(&ctx.device, width, height);
        Ok(Headless { ctx, renderer, output, output_view, last: None })
    }

    /// Applies new settings, rebuilding only what they invalidate.
    pub fn set_settings(&mut self, settings: &Settings) -> Result<(), GpuError> {
        self.renderer.set_settings(&self.ctx, settings)
    }

    /// Renders one frame and waits for it. Any error the GPU reported while recording
    /// or running it is returned, not swallowed.
    pub fn render(&mut self) -> Result<&FrameInfo, GpuError> {
        let info = self.renderer.render(&self.ctx, &self.output_view)?;
        self.finish(info)
    }

    /// Submits one frame and returns at once, as a window's frame loop does: the GPU may
    /// still be running it.
    pub fn submit(&mut self) -> Result<(), GpuError> {
        self.renderer.render(&self.ctx, &self.output_view).map(|_| ())
    }

    /// Renders `frames` frames of the same view and waits for the last: animation time
    /// starts at `animation.time_s` and advances by 1/`animation.frame_rate` per frame,
    /// with `animation.wind`, so temporal techniques accumulate as they would live.
    /// Buffers read afterwards come from the last frame.
    pub fn render_frames(&mut self, frames: u32) -> Result<&FrameInfo, GpuError> {
        let anim = self.renderer.settings.animation.clone();
        let frames = frames.max(1);
        for i in 0..frames {
            self.renderer.time_s = anim.time_s + i as f32 / anim.frame_rate;
            self.renderer.wind = anim.wind;
            let info = self.renderer.render(&self.ctx, &self.output_view)?;
            self.finish(info)?;
        }
        Ok(self.last.as_ref().expect("at least one frame was rendered"))
    }

    /// Renders one frame with a second technique right of a divider, and waits for it.
    pub fn render_split(&mut self, split: crate::render::Split) -> Result<&FrameInfo, GpuError> {
        let info = self.renderer.render_split(&self.ctx, &self.output_view, Some(split))?;
        self.finish(info)
    }

    fn finish(&mut self, info: FrameInfo) -> Result<&FrameInfo, GpuError> {
        let polled = self.ctx.device.poll(wgpu::PollType::wait_indefinitely());
        self.ctx.check("a frame")?;
        polled.map_err(|e| GpuError::Device { what: "a frame".into(), message: e.to_string() })?;
        Ok(self.last.insert(info))
    }

    /// The tonemapped frame, sRGB-encoded, 0..1.
    pub fn read_ldr(&self) -> Image {
        read_texture(&self.ctx.device, &self.ctx.queue, &self.output)
    }

    /// Linear HDR radiance before the tonemap, light shafts included.
    pub fn read_hdr(&self) -> Image {
        read_texture(&self.ctx.device, &self.ctx.queue, self.renderer.frame_hdr())
    }

    /// Linear view depth in metres (paper eq (3)'s z, the `linear_depth` target every
    /// technique reads); sky pixels hold the far-plane distance.
    pub fn read_linear_depth(&self) -> Image {
        read_texture(&self.ctx.device, &self.ctx.queue, &self.renderer.targets.linear_depth)
    }

    /// The depth buffer (reversed Z) linearised on the CPU with paper eq (3); sky pixels
    /// hold the far plane. Equals [`Headless::read_linear_depth`] to f32 precision.
    pub fn read_depth_buffer_linearized(&self) -> Image {
        let mut img = read_texture(&self.ctx.device, &self.ctx.queue, &self.renderer.targets.depth);
        let cam = self.renderer.frame_info().camera;
        for d in img.data.iter_mut() {
            *d = if *d <= 0.0 { cam.far } else { cam.linear_depth(*d) };
        }
        img
    }

    /// Per pixel, the fraction of the sun's disk visible from the surface (0..1, eclipse
    /// included; sky pixels 1): the forward pass writes it into its HDR target's alpha.
    pub fn read_sun_visibility(&self) -> Image {
        self.try_read_sun_visibility().unwrap_or_else(|e| panic!("sun visibility readback: {e}"))
    }

    /// [`Headless::read_sun_visibility`], or the error of reading it.
    pub fn try_read_sun_visibility(&self) -> Result<Image, GpuError> {
        let hdr = try_read_texture(&self.ctx.device, &self.ctx.queue, &self.renderer.targets.hdr)?;
        let n = hdr.channels as usize;
        let data = hdr.data.chunks_exact(n).map(|t| t[n - 1]).collect();
        Ok(Image { width: hdr.width, height: hdr.height, channels: 1, data })
    }

    /// The sun's shadow map, its nearest cascade (stored depth, 0 nearest the sun).
    pub fn read_shadow_map(&self) -> Image {
        self.read_shadow_cascade(0)
    }

    /// Cascade `c`'s layer of the sun's shadow map.
    pub fn read_shadow_cascade(&self, c: usize) -> Image {
        self.try_read_shadow_cascade(c).unwrap_or_else(|e| panic!("shadow map readback: {e}"))
    }

    /// The shadow map's nearest cascade, or the error of reading it.
    pub fn try_read_shadow_map(&self) -> Result<Image, GpuError> {
        self.try_read_shadow_cascade(0)
    }

    /// Cascade `c`'s layer, or the error of reading it.
    pub fn try_read_shadow_cascade(&self, c: usize) -> Result<Image, GpuError> {
        crate::passes::depth_copy::read_depth(&self.ctx, &self.renderer.shadow.map, c as u32)
    }

    /// Writes the frame as the format `path`'s extension names: the tonemapped image as
    /// PNG or JPEG, or the HDR radiance before the tonemap as EXR.
    pub fn save(&self, path: &Path) -> Result<(), OutputError> {
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        match output::ImageKind::of(path)? {
            output::ImageKind::Exr => {
                output::write_exr(path, &try_read_texture(device, queue, self.renderer.frame_hdr())?)
            }
            _ => output::write_ldr(
                path,
                self.output.width(),
                self.output.height(),
                &read_rgba8(device, queue, &self.output)?,
            ),
        }
    }

    /// `color.exr`, `depth.exr`, `sun_visibility.exr`, `shadow_map.exr` (and with cascades
    /// `shadow_cascade_N.exr` for each) with PNG previews, the technique's buffers, and
    /// `frame.json`.
    pub fn dump_buffers(&self, dir: &Path) -> Result<(), OutputError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| OutputError::Write { path: dir.to_path_buf(), message: e.to_string() })?;
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let color = try_read_texture(device, queue, self.renderer.frame_hdr())?;
        output::write_exr(&dir.join("color.exr"), &color)?;
        self.save(&dir.join("color.png"))?;
        let depth = try_read_texture(device, queue, &self.renderer.targets.linear_depth)?;
        output::write_exr(&dir.join("depth.exr"), &depth)?;
        let far = self.renderer.settings.camera.far;
        output::write_preview(&dir.join("depth.png"), &depth, |t| {
            [(t[0].max(1e-3).ln() / far.ln()).clamp(0.0, 1.0); 3]
        })?;
        let visibility = self.try_read_sun_visibility()?;
        output::write_exr(&dir.join("sun_visibility.exr"), &visibility)?;
        output::write_preview(&dir.join("sun_visibility.png"), &visibility, |t| [t[0]; 3])?;
        // The nearest cascade as `shadow_map`, and with cascades each as its own file.
        let cascades = self.renderer.shadow.cascades();
        let names = (0..cascades).map(|c| (c, format!("shadow_cascade_{c}"))).filter(|_| cascades > 1);
        for (c, name) in std::iter::once((0, "shadow_map".to_string())).chain(names) {
            let shadow = self.try_read_shadow_cascade(c)?;
            output::write_exr(&dir.join(format!("{name}.exr")), &shadow)?;
            let (lo, hi) = output::depth_range(&shadow);
            output::write_preview(&dir.join(format!("{name}.png")), &shadow, |t| {
                [((t[0] - lo) / (hi - lo).max(1e-9)).powf(2.2); 3]
            })?;
        }
        // The technique's own buffers and what it added, named by the technique.
        for (name, texture) in self.renderer.buffers() {
            let img = try_read_texture(device, queue, texture)?;
            write_buffer(dir, name, &img)?;
        }
        if let Some(t) = self.renderer.technique() {
            for d in t.derived(&self.ctx.device, &self.ctx.queue) {
                if d.png_only {
                    output::write_preview(&dir.join(format!("{}.png", d.name)), &d.image, |t| [t[0]; 3])?;
                } else {
                    write_buffer(dir, d.name, &d.image)?;
                }
            }
        }
        let json = self.frame_json();
        output::write_atomic(&dir.join("frame.json"), |tmp| {
            std::fs::write(tmp, serde_json::to_string_pretty(&json).unwrap()).map_err(|e| e.to_string())
        })
    }

    /// The frame's inputs, as written to `frame.json`.
    pub fn frame_json(&self) -> serde_json::Value {
        let info = self.last.clone().unwrap_or_else(|| self.renderer.frame_info());
        let cam = &info.camera;
        let s = &self.renderer.settings;
        let mut json = serde_json::json!({
            "width": info.width,
            "height": info.height,
            "camera": {
                "position": cam.position.to_array(),
                "target": s.camera.target,
                "fov_deg": s.camera.fov_deg,
                "near": cam.near,
                "far": cam.far,
            },
            "sun_direction": info.sun_direction.to_array(),
            "sun_uv": info.sun_uv.to_array(),
            "sun_in_front": info.sun_in_front,
            "sun_color": info.sun_color.to_array(),
            "sky": match &info.physical {
                None => serde_json::json!({
                    "model": "preetham-1999",
                    "turbidity": info.sky.turbidity,
                    "zenith_Yxy": info.sky.zenith,
                    "sun_color": info.sun_transmittance.to_array(),
                    "unit": "kcd/m^2 (1 HDR unit); sun illuminance in klx",
                }),
                Some(p) => serde_json::json!({
                    "model": "physical-hillaire-2020",
                    "turbidity": info.sky.turbidity,
                    "eye_altitude_km": p.eye_km,
                    "ground_albedo": p.atm.ground_albedo.x,
                    "mie_scattering_per_km": p.atm.mie_scattering.to_array(),
                    "sun_color": info.sun_transmittance.to_array(),
                    "tables_rebuilt": format!("{:?}", self.renderer.atmosphere_luts().rebuilt),
                    "unit": "kcd/m^2 (1 HDR unit); sun illuminance in klx",
                }),
            },
            "shadow": {
                "resolution": s.shadow.resolution,
                "texel_size_m": info.shadow.first().texel_size,
                "cascades": info.shadow.used().iter().zip(info.shadow.far).map(|(f, far)| serde_json::json!({
                    "texel_size_m": f.texel_size,
                    "ends_at_view_depth_m": far,
                })).collect::<Vec<_>>(),
                "softness": s.shadow.softness,
            },
            "sun_disk": {
                "angular_diameter_deg": info.sun.angular_diameter_deg,
                "eclipse": s.sun.eclipse,
                "eclipse_angle_deg": s.sun.eclipse_angle_deg,
                "visible_fraction": crate::scene::sun::Eclipse::from_settings(&s.sun).visible_fraction(),
            },
            "medium": {
                "coefficients_per_m": info.medium,
                "haze_per_m": s.atmosphere.haze,
                "haze_height_m": s.atmosphere.haze_height_m,
                "haze_base_m": s.atmosphere.haze_base_m,
                "noise": s.atmosphere.noise,
                "noise_scale_m": s.atmosphere.noise_scale_m,
                "volumes": s.atmosphere.volumes,
                "profile": if s.atmosphere.haze_height_m > 0.0 { "exponential above the base" } else { "homogeneous" },
            },
            "lights": s.lights,
            "adapter": {
                "name": self.ctx.caps.adapter.name,
                "backend": format!("{:?}", self.ctx.caps.adapter.backend),
            },
            "scene_file": self.renderer.scene_file.as_ref().map(|f| serde_json::json!({
                "path": f.path,
                "triangles": f.triangles,
                "materials": f.materials,
                "bounds": [self.renderer.scene.bounds.min.to_array(), self.renderer.scene.bounds.max.to_array()],
                "camera_from_file": f.camera.is_some(),
                "warnings": f.warnings,
            })),
            "technique": s.technique,
            "settings": serde_json::to_value(s).unwrap(),
        });
        // The technique's own entries, under the keys it chooses.
        if let (Some(t), Some(map)) = (self.renderer.technique(), json.as_object_mut()) {
            map.extend(t.report(&self.ctx.device, &self.ctx.queue, s));
        }
        json
    }
}

fn output_texture(device: &wgpu::Device, width: u32, height: u32) -> (wgpu::Texture, wgpu::TextureView) {
    let t = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("output"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: OUTPUT_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let v = t.create_view(&Default::default());
    (t, v)
}

/// `name.exr` and a `name.png` preview of its first three channels.
fn write_buffer(dir: &Path, name: &str, img: &Image) -> Result<(), OutputError> {
    output::write_exr(&dir.join(format!("{name}.exr")), img)?;
    output::write_preview(&dir.join(format!("{name}.png")), img, |t| {
        [t[0], t.get(1).copied().unwrap_or(t[0]), t.get(2).copied().unwrap_or(t[0])]
    })
}
