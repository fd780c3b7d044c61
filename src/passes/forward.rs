//! Forward pass. In: scene meshes, materials, `shadow_map`, frame uniforms.
//! Out: `hdr` (Rgba16Float, linear radiance), `depth` (Depth32Float, reversed Z: 1 near,
//! 0 far) and `linear_depth` (R32Float, view depth in metres, the far plane for sky).
//!
//! A depth pre-pass first: opaque geometry's depth, then the alpha-tested foliage's where
//! its texels are solid. Then the shading, tested for equal depth, so each pixel is shaded
//! once: under the canopy a pixel lies behind several leaves, and the sun disk's filter
//! costs tens of taps a fragment. Then the sky as one full-screen triangle at the far
//! plane, so the sky is only shaded where nothing covers it.

use super::{entry, pipeline_layout, FrameBindings};
use crate::scene::gpu::SceneGpu;
use crate::scene::Vertex;

/// The shaded frame's format: linear radiance in HDR units (kcd/m²).
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The depth buffer's format (reversed Z).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Linear depth is stored as the bits of an f32 in an integer target: R32Uint is
/// renderable on every backend (GLES 3.0 has no R32Float colour attachments without
/// EXT_color_buffer_float), is exact, and passes only ever load it texel by texel.
pub const LINEAR_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const TARGETS: [Option<wgpu::ColorTargetState>; 2] = [
    Some(wgpu::ColorTargetState { format: HDR_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL }),
    Some(wgpu::ColorTargetState { format: LINEAR_DEPTH_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL }),
];

/// The pre-pass's targets: the pass's two, neither written.
const NO_COLOUR: [Option<wgpu::ColorTargetState>; 2] = [
    Some(wgpu::ColorTargetState { format: HDR_FORMAT, blend: None, write_mask: wgpu::ColorWrites::empty() }),
    Some(wgpu::ColorTargetState { format: LINEAR_DEPTH_FORMAT, blend: None, write_mask: wgpu::ColorWrites::empty() }),
];

/// Where the forward pass draws.
#[derive(Clone, Copy)]
pub struct ForwardTargets<'a> {
    /// The shaded frame.
    pub hdr: &'a wgpu::TextureView,
    /// The depth buffer.
    pub depth: &'a wgpu::TextureView,
    /// Linear view depth (f32 bits).
    pub linear_depth: &'a wgpu::TextureView,
}

/// What a frame's surfaces need of the forward shader, each a pipeline constant, so that
/// a frame pays for none of what it does not use (lavapipe runs a fragment shader's
/// untaken code all the same).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SurfaceFeatures {
    /// `shadow.softness = sun_disk` (else the hard tent).
    pub sun_disk: bool,
    /// Local lights light the surfaces.
    pub lights: bool,
    /// A height profile or fog volumes dim the sunlight on them
    /// ([`crate::atmosphere::medium_varies`]).
    pub medium: bool,
    /// A material clamps or mirrors ([`SceneGpu::wrap_modes`]).
    pub wrap_modes: bool,
    /// `shadow.shared_search`: the sun disk's blocker search is shared by each 2×2 quad
    /// (quad_shared.wgsl). [`ForwardPass::use_features`] clears it where the device has
    /// no subgroup operations, and where `sun_disk` is off.
    pub shared_search: bool,
    /// More than one sun cascade (`shadow.cascades`): the cascade pick and the blend
    /// across a split's band. Off, the single map's lookup carries none of it.
    pub cascades: bool,
    /// `sky.model = physical`: aerial perspective from the atmosphere's volume.
    pub physical_sky: bool,
}

impl SurfaceFeatures {
    /// The default frame's: the sun's disk, nothing else.
    pub const DEFAULT: Self = SurfaceFeatures {
        sun_disk: true,
        lights: false,
        medium: false,
        wrap_modes: false,
        shared_search: true,
        cascades: false,
        physical_sky: false,
    };

    fn constants(&self) -> [(&'static str, f64); 7] {
        let c = |b: bool| b as u32 as f64;
        [
            ("SUN_DISK", c(self.sun_disk)),
            ("LIGHTS", c(self.lights)),
            ("MEDIUM", c(self.medium)),
            ("WRAP_MODES", c(self.wrap_modes)),
            ("ALPHA_TEST", 0.0),
            ("CASCADES", c(self.cascades)),
            ("PHYSICAL_SKY", c(self.physical_sky)),
        ]
    }
}

/// The pipelines for one set of [`SurfaceFeatures`]: the depth pre-pass's and the
/// shading's, opaque and foliage.
struct Variant {
    features: SurfaceFeatures,
    opaque_depth: wgpu::RenderPipeline,
    foliage_depth: wgpu::RenderPipeline,
    opaque: wgpu::RenderPipeline,
    foliage: wgpu::RenderPipeline,
}

/// The forward pass's pipelines (depth pre-pass, opaque, foliage, sky) and its material
/// and shadow bindings.
pub struct ForwardPass {
    /// Built on first use, one per feature set a frame asks for (at most 96): the
    /// default frame's up front, the rest by [`ForwardPass::build_every_variant`] or
    /// when first asked for.
    variants: Vec<Variant>,
    /// The variant [`ForwardPass::record`] draws with.
    active: usize,
    module: wgpu::ShaderModule,
    /// `forward_quad`, where the device has subgroup operations.
    quad_module: Option<wgpu::ShaderModule>,
    pipeline_layout: wgpu::PipelineLayout,
    /// The sky: Preetham's, and the physical atmosphere's.
    sky: [wgpu::RenderPipeline; 2],
    layout: wgpu::BindGroupLayout,
    shadow_sampler: wgpu::Sampler,
    group: Option<wgpu::BindGroup>,
}

impl ForwardPass {
    /// The pipelines; bind the scene and shadow map with [`ForwardPass::bind`].
    pub fn new(device: &wgpu::Device, frame: &FrameBindings) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("forward"),
            entries: &[
                entry::texture(
                    0,
                    wgpu::TextureSampleType::Float { filterable: true },
                    wgpu::TextureViewDimension::D2Array,
                ),
                entry::sampler(1, wgpu::SamplerBindingType::Filtering),
                entry::shadow_map(2),
                entry::sampler(3, wgpu::SamplerBindingType::Comparison),
                // The same map read as depths, for the sun disk's blocker search.
                entry::shadow_texels(4),
            ],
        });
        let sky_layout = pipeline_layout(device, "sky", &[&frame.layout]);
        let surfaces_layout = pipeline_layout(device, "forward", &[&frame.layout, &layout]);
        let module = crate::shaders::create(device, "forward");
        let quad_module = device
            .features()
            .contains(wgpu::Features::SUBGROUP)
            .then(|| crate::shaders::create(device, "forward_quad"));
        let sky_module = crate::shaders::create(device, "sky");
        // Preetham's sky and the physical atmosphere's, each its own pipeline.
        let sky_of = |physical: f64| {
            let constants = [("PHYSICAL_SKY", physical)];
            let options = wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("sky"),
                layout: Some(&sky_layout),
                vertex: wgpu::VertexState {
                    module: &sky_module,
                    entry_point: Some("vs_main"),
                    buffers: &[],
                    compilation_options: options.clone(),
                },
                primitive: Default::default(),
                depth_stencil: Some(depth_state(false, wgpu::CompareFunction::GreaterEqual)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &sky_module,
                    entry_point: Some("fs_main"),
                    targets: &TARGETS,
                    compilation_options: options,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let sky = [sky_of(0.0), sky_of(1.0)];
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let mut pass = ForwardPass {
            variants: Vec::new(),
            active: 0,
            module,
            quad_module,
            pipeline_layout: surfaces_layout,
            sky,
            layout,
            shadow_sampler,
            group: None,
        };
        pass.use_features(device, SurfaceFeatures::DEFAULT);
        pass
    }

    /// Makes `features`' pipelines the ones [`ForwardPass::record`] draws with, building
    /// them the first time. Specialised, not branched: the sun disk's loops inside the
    /// hard shader's code cost it a quarter of its time on lavapipe even when never taken.
    pub fn use_features(&mut self, device: &wgpu::Device, features: SurfaceFeatures) {
        let features = SurfaceFeatures {
            shared_search: features.shared_search && features.sun_disk && self.quad_module.is_some(),
            ..features
        };
        if let Some(i) = self.variants.iter().position(|v| v.features == features) {
            self.active = i;
            return;
        }
        let constants = features.constants();
        let module = match &self.quad_module {
            Some(quad) if features.shared_search => quad,
            _ => &self.module,
        };
        // `depth`: the pre-pass (depth written, no colour) or the shading (depth equal).
        let surface = |label, fragment, cull, depth: bool| {
            let options = wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
            let (targets, test) = if depth {
                (&NO_COLOUR, depth_state(true, wgpu::CompareFunction::Greater))
            } else {
                (&TARGETS, depth_state(false, wgpu::CompareFunction::Equal))
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&self.pipeline_layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    buffers: &[Some(Vertex::layout())],
                    compilation_options: options.clone(),
                },
                primitive: wgpu::PrimitiveState { cull_mode: cull, ..Default::default() },
                depth_stencil: Some(test),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fragment),
                    targets,
                    compilation_options: options,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let back = Some(wgpu::Face::Back);
        let variant = Variant {
            features,
            opaque_depth: surface("forward opaque depth", "fs_opaque_depth", back, true),
            foliage_depth: surface("forward foliage depth", "fs_foliage_depth", None, true),
            opaque: surface("forward opaque", "fs_opaque", back, false),
            foliage: surface("forward foliage", "fs_foliage", None, false),
        };
        self.variants.push(variant);
        self.active = self.variants.len() - 1;
    }

    /// Builds every feature set's pipelines now, leaving the active one as it was: what a
    /// caller does who would rather pay for all of them (96 where the device has subgroup
    /// operations, else 64) once than for each on first use.
    pub fn build_every_variant(&mut self, device: &wgpu::Device) {
        let active = self.variants[self.active].features;
        for bits in 0..128u32 {
            let on = |b: u32| bits & (1 << b) != 0;
            let features = SurfaceFeatures {
                sun_disk: on(0),
                lights: on(1),
                medium: on(2),
                wrap_modes: on(3),
                shared_search: on(4),
                cascades: on(5),
                physical_sky: on(6),
            };
            self.use_features(device, features);
        }
        self.use_features(device, active);
    }

    /// The pipelines [`ForwardPass::use_features`] built beyond the default frame's,
    /// four per feature set, of the two shader modules built up front (see
    /// [`crate::render::Renderer::cached_pipelines`]).
    pub fn cached_pipelines(&self) -> usize {
        4 * (self.variants.len() - 1)
    }

    /// Binds the materials and the current shadow map; call again when either changes.
    pub fn bind(&mut self, device: &wgpu::Device, scene: &SceneGpu, shadow_map: &wgpu::TextureView) {
        self.group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("forward"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&scene.materials) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&scene.material_sampler) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(shadow_map) },
                wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(&self.shadow_sampler) },
                wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(shadow_map) },
            ],
        }));
    }

    /// Records the pass: the depth pre-pass, the shading of what it left visible, then
    /// the sky where nothing covers it.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &FrameBindings,
        scene: &SceneGpu,
        targets: ForwardTargets,
        far: f32,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let color = |view, clear| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(clear), store: wgpu::StoreOp::Store },
            })
        };
        let far = wgpu::Color { r: far.to_bits() as f64, g: 0.0, b: 0.0, a: 0.0 };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("forward"),
            color_attachments: &[color(targets.hdr, wgpu::Color::BLACK), color(targets.linear_depth, far)],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0), // reversed Z: 0 is the far plane
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &frame.group, &[]);
        pass.set_bind_group(1, self.group.as_ref().expect("ForwardPass::bind first"), &[]);
        let v = &self.variants[self.active];
        let draws = [
            (&scene.opaque, &v.opaque_depth),
            (&scene.foliage, &v.foliage_depth),
            (&scene.opaque, &v.opaque),
            (&scene.foliage, &v.foliage),
        ];
        for (mesh, pipeline) in draws {
            if let Some(m) = mesh {
                pass.set_pipeline(pipeline);
                m.draw(&mut pass);
            }
        }
        pass.set_pipeline(&self.sky[v.features.physical_sky as usize]);
        pass.draw(0..3, 0..1);
    }
}

fn depth_state(write: bool, compare: wgpu::CompareFunction) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    }
}
