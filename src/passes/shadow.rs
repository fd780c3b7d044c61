//! Shadow pass. In: scene meshes, frame uniforms (the sun's fitted frustum).
//! Out: `shadow_map`, a Depth32Float texture of `shadow.resolution`².
//!
//! Casters get slope-scaled depth bias from the rasterizer; receivers add normal
//! offset and a constant bias in the forward pass. Leaves are alpha-tested here too,
//! so the canopy's gaps let light through.

use super::{entry, pipeline_layout, FrameBindings};
use crate::scene::gpu::SceneGpu;
use crate::scene::Vertex;

/// The shadow map's format (standard depth: 0 nearest the sun).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The shadow pass's pipelines and its map.
pub struct ShadowPass {
    opaque: wgpu::RenderPipeline,
    foliage: wgpu::RenderPipeline,
    materials: wgpu::BindGroup,
    /// The shadow map.
    pub map: wgpu::Texture,
    /// A view of `map`.
    pub view: wgpu::TextureView,
    slope_bias: f32,
}

impl ShadowPass {
    /// A shadow map of `resolution`² with the pipelines for a slope-scaled bias.
    pub fn new(
        device: &wgpu::Device,
        frame: &FrameBindings,
        scene: &SceneGpu,
        resolution: u32,
        slope_bias: f32,
    ) -> Self {
        let (layout, materials) = materials_group(device, scene);
        let pl = pipeline_layout(device, "shadow", &[&frame.layout, &layout]);
        let module = crate::shaders::create(device, "shadow");
        let bias = wgpu::DepthBiasState { constant: 0, slope_scale: slope_bias, clamp: 0.0 };
        let make = |label, fragment| {
            let less = wgpu::CompareFunction::Less;
            caster_pipeline(device, &pl, &module, label, "vs_main", fragment, less, bias, scene.wrap_modes)
        };
        let opaque = make("shadow opaque", None);
        let foliage = make("shadow foliage", Some("fs_alpha_test"));
        let map = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d { width: resolution, height: resolution, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = map.create_view(&Default::default());
        ShadowPass { opaque, foliage, materials, map, view, slope_bias }
    }

    /// Whether this pass was built for these settings (else rebuild it).
    pub fn matches(&self, resolution: u32, slope_bias: f32) -> bool {
        self.map.width() == resolution && self.slope_bias == slope_bias
    }

    /// Records the pass into the shadow map: opaque casters, then alpha-tested leaves nearest the sun first.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &FrameBindings,
        scene: &SceneGpu,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &frame.group, &[]);
        pass.set_bind_group(1, &self.materials, &[]);
        if let Some(m) = &scene.opaque {
            pass.set_pipeline(&self.opaque);
            m.draw(&mut pass);
        }
        if let (Some(m), Some(order)) = (&scene.foliage, &scene.foliage_shadow_order) {
            pass.set_pipeline(&self.foliage);
            m.draw_with(&mut pass, order);
        }
    }
}

/// The leaves' material textures as the casters' group 1: their alpha test.
pub fn materials_group(device: &wgpu::Device, scene: &SceneGpu) -> (wgpu::BindGroupLayout, wgpu::BindGroup) {
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("shadow materials"),
        entries: &[
            entry::texture(0, wgpu::TextureSampleType::Float { filterable: true }, wgpu::TextureViewDimension::D2Array),
            entry::sampler(1, wgpu::SamplerBindingType::Filtering),
        ],
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("shadow materials"),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&scene.materials) },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&scene.material_sampler) },
        ],
    });
    (layout, group)
}

/// A depth-only caster pipeline: the vertex entry point `vs`, an optional alpha-test
/// fragment stage, both faces drawn (thin walls and leaf cards must block light whichever
/// side faces it), and the depth test and bias of the map's convention. `wrap_modes`:
/// the scene's [`SceneGpu::wrap_modes`], the alpha test's `WRAP_MODES` constant.
#[allow(clippy::too_many_arguments)]
pub fn caster_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    label: &str,
    vs: &str,
    fragment: Option<&str>,
    compare: wgpu::CompareFunction,
    bias: wgpu::DepthBiasState,
    wrap_modes: bool,
) -> wgpu::RenderPipeline {
    let constants = [("WRAP_MODES", wrap_modes as u32 as f64)];
    let fragment_options = wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            buffers: &[Some(Vertex::layout())],
            compilation_options: Default::default(),
        },
        primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias,
        }),
        multisample: Default::default(),
        fragment: fragment.map(|f| wgpu::FragmentState {
            module,
            entry_point: Some(f),
            targets: &[],
            compilation_options: fragment_options,
        }),
        multiview_mask: None,
        cache: None,
    })
}
