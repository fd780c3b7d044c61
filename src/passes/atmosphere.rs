//! The physical atmosphere's tables (Hillaire 2020), four compute passes.
//! In: the atmosphere, the eye's altitude, the sun and the camera ([`AtmosphereParams`]).
//! Out, all Rgba16Float: `transmittance` 256×64 and `multiple` scattering 32×32 (read by
//! the next two), `sky_view` 192×108 and `aerial` perspective 32³, which the frame's
//! group 0 binds for the sky, the radial blur's occlusion image and the forward pass.
//!
//! A table is rebuilt only when what it depends on changes: the first two with the
//! atmosphere, the sky view with the sun's height or the eye's too, the aerial
//! perspective with the camera or the sun's azimuth too. A still frame pays for none.
//! The pipelines are built on the first physical frame: Preetham's frames bind the
//! (unwritten) tables and never build them.

use crate::atmosphere::physical::luts::gpu;
use crate::atmosphere::physical::PhysicalSky;
use crate::frame::FrameInfo;
use crate::gpu::profiler::GpuProfiler;
use crate::scene::Camera;
use glam::Vec3;

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Mirrors `AtmosphereParams` in shaders/atmosphere_luts.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct AtmosphereParams {
    /// Ground and top radii, Rayleigh and Mie scale heights, km.
    pub shell: [f32; 4],
    /// Rayleigh scattering at the ground, km⁻¹; w: Mie g.
    pub rayleigh: [f32; 4],
    /// Mie scattering at the ground, km⁻¹; w: the sun's illuminance above the air, klx.
    pub mie_scattering: [f32; 4],
    /// Mie extinction at the ground, km⁻¹.
    pub mie_extinction: [f32; 4],
    /// Ozone absorption at its peak, km⁻¹.
    pub ozone: [f32; 4],
    /// The ozone tent's altitudes, km.
    pub ozone_tent: [f32; 4],
    /// Ground albedo.
    pub ground_albedo: [f32; 4],
    /// x: the eye's altitude, km; y: the sun's zenith cosine; z: the aerial
    /// perspective's range, km.
    pub eye: [f32; 4],
    /// The camera's clip to world.
    pub inv_view_proj: [[f32; 4]; 4],
    /// The camera's position, m.
    pub camera_pos: [f32; 4],
    /// Toward the sun, world space.
    pub sun_dir: [f32; 4],
}

/// The aerial-perspective volume's range: the camera's far plane, km (at least 100 m).
pub fn aerial_range_km(camera: &Camera) -> f32 {
    (camera.far / 1000.0).max(0.1)
}

impl AtmosphereParams {
    /// The tables' inputs for a frame of `sky` seen through `camera`, the sun along `to_sun`.
    pub fn new(sky: &PhysicalSky, camera: &Camera, to_sun: Vec3) -> Self {
        let a = &sky.atm;
        let v = |d: glam::DVec3, w: f64| [d.x as f32, d.y as f32, d.z as f32, w as f32];
        let [lo, peak, hi] = a.ozone_tent_km;
        AtmosphereParams {
            shell: [a.bottom_km as f32, a.top_km as f32, a.rayleigh_height_km as f32, a.mie_height_km as f32],
            rayleigh: v(a.rayleigh_scattering, a.mie_g),
            mie_scattering: v(a.mie_scattering, sky.sun_intensity),
            mie_extinction: v(a.mie_extinction, 0.0),
            ozone: v(a.ozone_absorption, 0.0),
            ozone_tent: [lo as f32, peak as f32, hi as f32, 0.0],
            ground_albedo: v(a.ground_albedo, 0.0),
            eye: [sky.eye_km as f32, to_sun.y.clamp(-1.0, 1.0), aerial_range_km(camera), 0.0],
            inv_view_proj: camera.view_proj().inverse().to_cols_array_2d(),
            camera_pos: camera.position.extend(0.0).to_array(),
            sun_dir: to_sun.extend(0.0).to_array(),
        }
    }

    /// Whether the transmittance and multiple-scattering tables differ.
    fn air_differs(&self, o: &Self) -> bool {
        // Mie's w is the sun's illuminance, which only the sky view and aerial perspective hold.
        let mie = |p: &Self| [p.mie_scattering[0], p.mie_scattering[1], p.mie_scattering[2]];
        let air = |p: &Self| (p.shell, p.rayleigh, mie(p), p.mie_extinction, p.ozone, p.ozone_tent, p.ground_albedo);
        air(self) != air(o)
    }

    /// Whether the sky view differs.
    fn sky_differs(&self, o: &Self) -> bool {
        self.air_differs(o) || self.eye[..2] != o.eye[..2] || self.mie_scattering[3] != o.mie_scattering[3]
    }
}

/// Which tables a frame rebuilt.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rebuilt {
    /// Transmittance and multiple scattering.
    pub air: bool,
    /// The sky view.
    pub sky_view: bool,
    /// The aerial perspective.
    pub aerial: bool,
}

/// One table: its texture and view.
pub struct Lut {
    /// The texture (its storage and sampled uses).
    pub texture: wgpu::Texture,
    /// A view of all of it.
    pub view: wgpu::TextureView,
}

impl Lut {
    fn new(device: &wgpu::Device, label: &str, (w, h, d): (u32, u32, u32), dim: wgpu::TextureDimension) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: d },
            mip_level_count: 1,
            sample_count: 1,
            dimension: dim,
            format: FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Lut { texture, view }
    }
}

/// The four tables, their pipelines once a physical frame asks, and what they hold.
pub struct AtmosphereLuts {
    /// Transmittance to the top of the atmosphere.
    pub transmittance: Lut,
    /// Hillaire's Ψ_ms.
    pub multiple: Lut,
    /// The sky's radiance around the eye.
    pub sky_view: Lut,
    /// In-scattering and transmittance through the camera's frustum.
    pub aerial: Lut,
    /// A 1×1 stand-in for the table the multiple-scattering pass writes.
    placeholder: Lut,
    /// Linear, clamped: how every table is read.
    pub sampler: wgpu::Sampler,
    params: wgpu::Buffer,
    pipelines: Option<Pipelines>,
    /// The inputs the tables hold, once built.
    built: Option<AtmosphereParams>,
    /// Which tables the last [`AtmosphereLuts::update`] rebuilt.
    pub rebuilt: Rebuilt,
}

/// One table a stage binds: its binding, whether the stage writes it, its dimension.
type Binding<'a> = (u32, bool, wgpu::TextureViewDimension, &'a wgpu::TextureView);

struct Pipelines {
    params: wgpu::BindGroup,
    stages: [(wgpu::ComputePipeline, wgpu::BindGroup); 4],
}

impl AtmosphereLuts {
    /// The tables, unbuilt, and their placeholders.
    pub fn new(device: &wgpu::Device) -> Self {
        use wgpu::TextureDimension::{D2, D3};
        let (tw, th) = gpu::TRANSMITTANCE;
        let (mw, mh) = gpu::MULTIPLE;
        let (sw, sh) = gpu::SKY_VIEW;
        let a = gpu::AERIAL;
        AtmosphereLuts {
            transmittance: Lut::new(device, "transmittance lut", (tw, th, 1), D2),
            multiple: Lut::new(device, "multiple scattering lut", (mw, mh, 1), D2),
            sky_view: Lut::new(device, "sky view lut", (sw, sh, 1), D2),
            aerial: Lut::new(device, "aerial perspective lut", (a, a, a), D3),
            placeholder: Lut::new(device, "multiple scattering placeholder", (1, 1, 1), D2),
            sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("atmosphere luts"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            }),
            params: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("atmosphere params"),
                size: std::mem::size_of::<AtmosphereParams>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            pipelines: None,
            built: None,
            rebuilt: Rebuilt::default(),
        }
    }

    /// A frame's tables: with `sky.model = physical` ([`FrameInfo::physical`]), records
    /// the rebuild of whatever its inputs changed since the tables were built, or of every
    /// table with `cache` false (as `shadow.cache = false` redraws every map: what `bench
    /// --single` times as the moving frame). Preetham's frames record nothing.
    pub fn update(
        &mut self,
        (device, queue): (&wgpu::Device, &wgpu::Queue),
        enc: &mut wgpu::CommandEncoder,
        info: &FrameInfo,
        profiler: &mut GpuProfiler,
        cache: bool,
    ) {
        let Some(sky) = &info.physical else { return };
        let params = &AtmosphereParams::new(sky, &info.camera, info.sun_direction);
        let built = self.built.as_ref().filter(|_| cache);
        let air = built.is_none_or(|b| b.air_differs(params));
        let sky_view = air || built.is_some_and(|b| b.sky_differs(params));
        let aerial = sky_view || built != Some(params);
        self.rebuilt = Rebuilt { air, sky_view, aerial };
        if !aerial {
            return;
        }
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
        if self.pipelines.is_none() {
            self.pipelines = Some(self.build_pipelines(device));
        }
        let p = self.pipelines.as_ref().expect("built above");
        let sizes = [
            (gpu::TRANSMITTANCE.0, gpu::TRANSMITTANCE.1),
            (gpu::MULTIPLE.0, gpu::MULTIPLE.1),
            (gpu::SKY_VIEW.0, gpu::SKY_VIEW.1),
            (gpu::AERIAL, gpu::AERIAL),
        ];
        let names = ["atmosphere transmittance", "atmosphere multiple", "atmosphere sky view", "atmosphere aerial"];
        let run = [air, air, sky_view, aerial];
        for (i, (pipeline, group)) in p.stages.iter().enumerate() {
            if !run[i] {
                continue;
            }
            let ts = profiler.compute_pass(enc, names[i]);
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(names[i]), timestamp_writes: ts });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &p.params, &[]);
            pass.set_bind_group(1, group, &[]);
            pass.dispatch_workgroups(sizes[i].0.div_ceil(8), sizes[i].1.div_ceil(8), 1);
        }
        self.built = Some(*params);
    }

    fn build_pipelines(&self, device: &wgpu::Device) -> Pipelines {
        use wgpu::BindingResource as R;
        let module = crate::shaders::create(device, "atmosphere_luts");
        let cs = wgpu::ShaderStages::COMPUTE;
        let layout_of = |entries: &[wgpu::BindGroupLayoutEntry]| {
            device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("atmosphere luts"), entries })
        };
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry { binding, visibility: cs, ty, count: None };
        let sampled = |binding, dim| {
            entry(
                binding,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: dim,
                    multisampled: false,
                },
            )
        };
        let storage = |binding, dim| {
            entry(
                binding,
                wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: FORMAT,
                    view_dimension: dim,
                },
            )
        };
        let params_layout = layout_of(&[
            entry(
                0,
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
            ),
            entry(1, wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)),
        ]);
        let params = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("atmosphere params"),
            layout: &params_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: self.params.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: R::Sampler(&self.sampler) },
            ],
        });
        use wgpu::TextureViewDimension::{D2, D3};
        // The multiple-scattering table's march names the table it writes (its isotropic
        // first order never reads it): a placeholder stands in.
        let stages: [(&str, Vec<Binding>); 4] = [
            ("transmittance_main", vec![(0, true, D2, &self.transmittance.view)]),
            (
                "multiple_main",
                vec![
                    (1, false, D2, &self.transmittance.view),
                    (2, true, D2, &self.multiple.view),
                    (3, false, D2, &self.placeholder.view),
                ],
            ),
            (
                "sky_view_main",
                vec![
                    (1, false, D2, &self.transmittance.view),
                    (3, false, D2, &self.multiple.view),
                    (4, true, D2, &self.sky_view.view),
                ],
            ),
            (
                "aerial_main",
                vec![
                    (1, false, D2, &self.transmittance.view),
                    (3, false, D2, &self.multiple.view),
                    (5, true, D3, &self.aerial.view),
                ],
            ),
        ];
        let stages = stages.map(|(entry_point, bindings)| {
            let entries: Vec<_> =
                bindings.iter().map(|&(b, out, dim, _)| if out { storage(b, dim) } else { sampled(b, dim) }).collect();
            let layout = layout_of(&entries);
            let pl = super::pipeline_layout(device, entry_point, &[&params_layout, &layout]);
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry_point),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(entry_point),
                compilation_options: Default::default(),
                cache: None,
            });
            let group_entries: Vec<_> = bindings
                .iter()
                .map(|&(b, _, _, view)| wgpu::BindGroupEntry { binding: b, resource: R::TextureView(view) })
                .collect();
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(entry_point),
                layout: &layout,
                entries: &group_entries,
            });
            (pipeline, group)
        });
        Pipelines { params, stages }
    }
}
