//! The physical atmosphere's tables (Hillaire 2020), four compute passes.
//! In: the atmosphere, the eye's altitude, the sun and the camera ([`AtmosphereParams`]).
//! Out, all Rgba16Float: `transmittance` 256×64 and `multiple` scattering 32×32 (read by
//! the next two), `sky_view` 192×108 and `aerial` perspective 32³, which the frame's
//! group 0 binds for the sky, the radial blur's occlusion image and the forward pass.
//!
//! With `sky.multiple_scattering = orders`, a fifth pass iterates Bruneton's scattering
//! orders on the f64 reference's grid ([`OrderSizes::GPU`]) into storage buffers, and
//! the sky view and the aerial perspective read their sum instead of Ψ_ms. The grid
//! spans every sun, so it is iterated with the atmosphere only.
//!
//! A table is rebuilt only when what it depends on changes: the first two (and the
//! orders) with the atmosphere, the sky view with the sun's height or the eye's too, the aerial
//! perspective with the camera or the sun's azimuth too. A still frame pays for none.
//! The pipelines are built on the first physical frame: Preetham's frames bind the
//! (unwritten) tables and never build them.

use crate::atmosphere::physical::luts::gpu;
use crate::atmosphere::physical::orders::{phase_weights, OrderSizes};
use crate::atmosphere::physical::PhysicalSky;
use crate::frame::FrameInfo;
use crate::gpu::profiler::GpuProfiler;
use crate::scene::Camera;
use crate::settings::MultipleScattering;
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
    /// The iterated orders (`sky.multiple_scattering = orders`).
    pub orders: bool,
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
    /// Stand-ins for the iterated orders' buffer and table until a frame asks for them.
    placeholder_buffer: wgpu::Buffer,
    placeholder_volume: Lut,
    /// Linear, clamped: how every table is read.
    pub sampler: wgpu::Sampler,
    params: wgpu::Buffer,
    pipelines: Option<Pipelines>,
    /// The iterated orders' buffers, made on the first frame that asks for them.
    orders: Option<OrderBuffers>,
    /// The inputs the tables hold, once built, and whether the sky view and the aerial
    /// perspective hold the iterated orders.
    built: Option<(AtmosphereParams, bool)>,
    /// Which tables the last [`AtmosphereLuts::update`] rebuilt.
    pub rebuilt: Rebuilt,
}

/// The iterated orders on the grid ([`OrderSizes::GPU`]), f32 per ray or sun cosine.
struct OrderBuffers {
    /// L_n, the radiance of the order being iterated along each grid ray.
    field: wgpu::Buffer,
    /// Σ_{n≥2} J_n.
    sum: wgpu::Buffer,
    /// The ground's irradiance from L_n per sun cosine, then the sum over n.
    ground: wgpu::Buffer,
    /// The scattering step's phase weights per pair of grid directions.
    weights: wgpu::Buffer,
    /// J_{n+1}, the next order's source scattered from L_n, as a 3D table for the
    /// hardware filter: what the next order's march reads.
    order_volume: Lut,
    /// Σ_{n≥2} J_n as a 3D table: what the sky view and the aerial perspective read.
    sky_volume: Lut,
}

impl OrderBuffers {
    fn new(device: &wgpu::Device) -> Self {
        let sizes = OrderSizes::GPU;
        let rays = (sizes.points() * sizes.directions()) as u64 * 16;
        // Azimuths within each altitude, zenith cosines, sun cosines.
        let volume = ((sizes.altitudes * sizes.azimuths) as u32, sizes.zeniths as u32, sizes.suns as u32);
        let buffer = |label: &str, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        OrderBuffers {
            field: buffer("orders field", rays),
            sum: buffer("orders source sum", rays),
            ground: buffer("orders ground", 2 * sizes.suns as u64 * 16),
            weights: buffer("orders phase weights", (sizes.directions() * sizes.directions()) as u64 * 8),
            order_volume: Lut::new(device, "orders source volume", volume, wgpu::TextureDimension::D3),
            sky_volume: Lut::new(device, "orders sky volume", volume, wgpu::TextureDimension::D3),
        }
    }
}

/// One resource a stage binds.
enum Bind<'a> {
    /// A table it samples.
    Sampled(u32, wgpu::TextureViewDimension, &'a wgpu::TextureView),
    /// A table it writes.
    Writes(u32, wgpu::TextureViewDimension, &'a wgpu::TextureView),
    /// A storage buffer, read-only or not.
    Buffer(u32, bool, &'a wgpu::Buffer),
}

impl Bind<'_> {
    /// Its binding, its layout entry's type and its resource.
    fn parts(&self) -> (u32, wgpu::BindingType, wgpu::BindingResource<'_>) {
        use wgpu::BindingResource as R;
        match *self {
            Bind::Sampled(i, view_dimension, view) => {
                let sample_type = wgpu::TextureSampleType::Float { filterable: true };
                (
                    i,
                    wgpu::BindingType::Texture { sample_type, view_dimension, multisampled: false },
                    R::TextureView(view),
                )
            }
            Bind::Writes(i, view_dimension, view) => {
                let access = wgpu::StorageTextureAccess::WriteOnly;
                (i, wgpu::BindingType::StorageTexture { access, format: FORMAT, view_dimension }, R::TextureView(view))
            }
            Bind::Buffer(i, read_only, buffer) => {
                let ty = wgpu::BufferBindingType::Storage { read_only };
                let binding = wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
                (i, binding, buffer.as_entire_binding())
            }
        }
    }
}

type Stage = (wgpu::ComputePipeline, wgpu::BindGroup);

struct Pipelines {
    params: wgpu::BindGroup,
    tables: [Stage; 4],
    /// Single scattering, ground irradiance, scattering (into the next source's table),
    /// marching, the sky's table: with [`OrderBuffers`].
    orders: Option<[Stage; 5]>,
    /// Whether the sky view and the aerial perspective read the iterated orders.
    orders_sky: bool,
}

/// Workgroups of 64 for one thread per grid ray.
fn grid_workgroups() -> u32 {
    let s = OrderSizes::GPU;
    ((s.points() * s.directions()) as u32).div_ceil(64)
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
            placeholder_volume: Lut::new(device, "orders placeholder volume", (1, 1, 1), D3),
            placeholder_buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("orders placeholder"),
                size: 32,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            }),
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
            orders: None,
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
        let iterated = sky.multiple == MultipleScattering::Orders;
        let built = self.built.as_ref().filter(|_| cache);
        let air = built.is_none_or(|(b, i)| b.air_differs(params) || *i != iterated);
        let sky_view = air || built.is_some_and(|(b, _)| b.sky_differs(params));
        let aerial = sky_view || built.map(|(b, _)| b) != Some(params);
        let orders = air && iterated;
        self.rebuilt = Rebuilt { air, orders, sky_view, aerial };
        if !aerial {
            return;
        }
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
        if orders && self.orders.is_none() {
            self.orders = Some(OrderBuffers::new(device));
            self.pipelines = None;
        }
        // The sky's two readings are two pipelines (a constant, not a uniform branch):
        // built again when `sky.multiple_scattering` changes.
        if self.pipelines.as_ref().is_none_or(|p| p.orders_sky != iterated) {
            self.pipelines = Some(self.build_pipelines(device, iterated));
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
        for (i, (pipeline, group)) in p.tables.iter().enumerate() {
            if i == 2 && orders {
                let buffers = self.orders.as_ref().expect("made above");
                let weights = phase_weights(&sky.atm, OrderSizes::GPU);
                queue.write_buffer(&buffers.weights, 0, bytemuck::cast_slice(&weights));
                Self::iterate_orders(enc, profiler, p, buffers);
            }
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
        self.built = Some((*params, iterated));
    }

    /// Bruneton's orders, as `Orders::new` iterates them: L_1 on the grid, then for each
    /// order above it the ground lit by L_n, J_{n+1} scattered from L_n (both summed),
    /// and L_{n+1} marched from them, except after the last source. One compute pass:
    /// wgpu orders each dispatch's storage writes before the next reads them.
    fn iterate_orders(enc: &mut wgpu::CommandEncoder, profiler: &mut GpuProfiler, p: &Pipelines, o: &OrderBuffers) {
        let [single, ground, scatter, march, sky_volume] = p.orders.as_ref().expect("built with the order buffers");
        enc.clear_buffer(&o.sum, 0, None);
        enc.clear_buffer(&o.ground, 0, None);
        let ts = profiler.compute_pass(enc, "atmosphere orders");
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("atmosphere orders"),
            timestamp_writes: ts,
        });
        pass.set_bind_group(0, &p.params, &[]);
        let mut dispatch = |(pipeline, group): &Stage, groups: u32| {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, group, &[]);
            pass.dispatch_workgroups(groups, 1, 1);
        };
        let orders = OrderSizes::GPU.orders;
        dispatch(single, grid_workgroups());
        for n in 1..orders {
            dispatch(ground, 1);
            dispatch(scatter, grid_workgroups());
            if n + 1 < orders {
                dispatch(march, grid_workgroups());
            }
        }
        dispatch(sky_volume, grid_workgroups());
    }

    fn build_pipelines(&self, device: &wgpu::Device, orders_sky: bool) -> Pipelines {
        use wgpu::TextureViewDimension::{D2, D3};
        use Bind::{Buffer, Sampled, Writes};
        let module = crate::shaders::create(device, "atmosphere_luts");
        let cs = wgpu::ShaderStages::COMPUTE;
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry { binding, visibility: cs, ty, count: None };
        let params_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("atmosphere params"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(1, wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)),
            ],
        });
        let params = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("atmosphere params"),
            layout: &params_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: self.params.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
            ],
        });
        let constants = [("ORDERS_SKY", orders_sky as u32 as f64)];
        let stage = |entry_point: &str, bindings: &[Bind]| {
            Self::stage(device, (&module, &constants), &params_layout, entry_point, bindings)
        };
        // Every march names the orders' sum and ground (bindings 13 and 7), which only
        // `orders` reads: placeholders stand in until they exist.
        let (sky_orders, ground) = match &self.orders {
            Some(o) => (&o.sky_volume.view, &o.ground),
            None => (&self.placeholder_volume.view, &self.placeholder_buffer),
        };
        let (t, m) = (&self.transmittance.view, &self.multiple.view);
        // The multiple-scattering table's march names the table it writes (its isotropic
        // first order never reads it): a placeholder stands in.
        let sky_march = |entry_point, multiple, out| {
            stage(
                entry_point,
                &[
                    Sampled(1, D2, t),
                    Sampled(3, D2, multiple),
                    out,
                    Sampled(13, D3, sky_orders),
                    Buffer(7, true, ground),
                ],
            )
        };
        let tables = [
            stage("transmittance_main", &[Writes(0, D2, t)]),
            sky_march("multiple_main", &self.placeholder.view, Writes(2, D2, m)),
            sky_march("sky_view_main", m, Writes(4, D2, &self.sky_view.view)),
            sky_march("aerial_main", m, Writes(5, D3, &self.aerial.view)),
        ];
        let orders = self.orders.as_ref().map(|o| {
            let grid_march = |entry_point| {
                stage(
                    entry_point,
                    &[
                        Sampled(1, D2, t),
                        Sampled(3, D2, m),
                        Sampled(13, D3, &o.order_volume.view),
                        Buffer(7, true, &o.ground),
                        Buffer(8, false, &o.field),
                    ],
                )
            };
            [
                grid_march("orders_single_main"),
                stage("orders_ground_main", &[Buffer(8, false, &o.field), Buffer(12, false, &o.ground)]),
                stage(
                    "orders_scatter_main",
                    &[
                        Buffer(8, false, &o.field),
                        Buffer(9, true, &o.weights),
                        Writes(14, D3, &o.order_volume.view),
                        Buffer(11, false, &o.sum),
                    ],
                ),
                grid_march("orders_march_main"),
                stage("orders_volume_main", &[Buffer(6, true, &o.sum), Writes(14, D3, &o.sky_volume.view)]),
            ]
        });
        Pipelines { params, tables, orders, orders_sky }
    }

    /// One entry point's pipeline and its group 1 over `bindings`.
    fn stage(
        device: &wgpu::Device,
        (module, constants): (&wgpu::ShaderModule, &[(&str, f64)]),
        params_layout: &wgpu::BindGroupLayout,
        entry_point: &str,
        bindings: &[Bind],
    ) -> Stage {
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty,
            count: None,
        };
        let (entries, resources): (Vec<_>, Vec<_>) = bindings
            .iter()
            .map(|b| {
                let (i, ty, resource) = b.parts();
                (entry(i, ty), wgpu::BindGroupEntry { binding: i, resource })
            })
            .unzip();
        let layout = device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(entry_point), entries: &entries });
        let pl = super::pipeline_layout(device, entry_point, &[params_layout, &layout]);
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry_point),
            layout: Some(&pl),
            module,
            entry_point: Some(entry_point),
            compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
            cache: None,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(entry_point),
            layout: &layout,
            entries: &resources,
        });
        (pipeline, group)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shader's grid constants are the reference's grid, which the CPU iterates and
    /// the tests hold the GPU to.
    #[test]
    fn the_shaders_orders_grid_is_the_references() {
        let src = crate::shaders::source("atmosphere_luts");
        let s = OrderSizes::GPU;
        let grid = [
            ("ORDERS_ALTITUDES", s.altitudes),
            ("ORDERS_SUNS", s.suns),
            ("ORDERS_ZENITHS", s.zeniths),
            ("ORDERS_AZIMUTHS", s.azimuths),
            ("ORDERS_STEPS", s.steps),
        ];
        for (name, n) in grid {
            assert!(src.contains(&format!("const {name}: u32 = {n}u;")), "{name} is not {n}");
        }
        // The ground pass sums the upper half of the directions: zenith cosines above 0.
        assert_eq!(s.zeniths % 2, 0);
        assert!(grid_workgroups() <= 65535, "one dispatch dimension");
        // The 3D tables' axes within the downlevel limit.
        assert!(s.altitudes * s.azimuths <= 256 && s.zeniths <= 256 && s.suns <= 256);
    }
}
