//! Shadow pass. In: scene meshes, frame uniforms (for the leaves' sway), and one fitted
//! frustum per sun cascade ([`crate::frame::ShadowCascades`]). Out: `shadow_map`, a
//! Depth32Float array of `shadow.resolution`², one layer per cascade.
//!
//! Casters get slope-scaled depth bias from the rasterizer; receivers add normal
//! offset and a constant bias in the forward pass. Leaves are alpha-tested here too,
//! so the canopy's gaps let light through.

use super::{entry, pipeline_layout, FrameBindings};
use crate::frame::ShadowFrustum;
use crate::scene::gpu::SceneGpu;
use crate::scene::Vertex;

/// The shadow map's format (standard depth: 0 nearest the sun).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Bytes between two layers' view-projections in their buffer: the dynamic-offset
/// alignment every device supports (WebGPU's largest `min_storage_buffer_offset_alignment`).
pub const VIEW_STRIDE: u64 = 256;

/// The shadow pass's pipelines and its map.
pub struct ShadowPass {
    opaque: wgpu::RenderPipeline,
    foliage: wgpu::RenderPipeline,
    materials: wgpu::BindGroup,
    views: LayerViews,
    /// The shadow map, one layer per cascade (plus a spare where
    /// [`crate::gpu::array_layers`] needs one).
    pub map: wgpu::Texture,
    /// All layers as one array, as readers bind it.
    pub view: wgpu::TextureView,
    layer_views: Vec<wgpu::TextureView>,
    slope_bias: f32,
    /// With more than one cascade, each one's share of the leaves ([`ShadowPass::cull`]).
    culled: Vec<CulledLeaves>,
}

/// The leaf triangles whose light-space footprint meets one cascade's window, in the
/// sun-sorted order: a near cascade's window holds a few trees' leaves, and drawing every
/// leaf into each of four layers would cost the vertex work four times over.
struct CulledLeaves {
    indices: wgpu::Buffer,
    count: u32,
    /// Reused between frames (no allocation once it has grown).
    scratch: Vec<u32>,
}

/// How far a leaf may sway out of its place, metres: `wind_offset`'s largest reach
/// (shaders/mesh.wgsl: 0.06·1.2 m per unit of wind·sway, for wind up to 2) and a margin.
const SWAY_MARGIN_M: f32 = 0.2;

impl ShadowPass {
    /// A map of `cascades` layers of `resolution`² with the pipelines for a slope-scaled bias.
    pub fn new(
        device: &wgpu::Device,
        frame: &FrameBindings,
        scene: &SceneGpu,
        resolution: u32,
        cascades: u32,
        slope_bias: f32,
    ) -> Self {
        let (layout, materials) = materials_group(device, scene);
        let views = LayerViews::new(device, "sun cascade views", cascades);
        let pl = pipeline_layout(device, "shadow", &[&frame.layout, &layout, &views.layout]);
        let module = crate::shaders::create(device, "shadow");
        let bias = wgpu::DepthBiasState { constant: 0, slope_scale: slope_bias, clamp: 0.0 };
        let make = |label, fragment| {
            let less = wgpu::CompareFunction::Less;
            caster_pipeline(device, &pl, &module, label, "vs_layer", fragment, less, bias, scene.wrap_modes)
        };
        let opaque = make("shadow opaque", None);
        let foliage = make("shadow foliage", Some("fs_alpha_test"));
        let (map, view, layer_views) =
            layered_map(device, "shadow map", resolution, cascades, wgpu::TextureUsages::COPY_SRC);
        let leaves = scene.foliage.as_ref().map_or(0, |m| m.index_count as u64);
        let culled = (0..cascades)
            .filter(|_| cascades > 1 && leaves > 0)
            .map(|_| CulledLeaves {
                indices: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("cascade leaves"),
                    size: leaves * 4,
                    usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                count: 0,
                scratch: Vec::new(),
            })
            .collect();
        ShadowPass { opaque, foliage, materials, views, map, view, layer_views, slope_bias, culled }
    }

    /// Lists, for each cascade `redraw` marks, the leaf triangles of `order` (indices
    /// into `vertices`) whose corners, swayed by up to 0.2 m, can reach its
    /// window. A single map draws every leaf and lists none.
    pub fn cull(
        &mut self,
        queue: &wgpu::Queue,
        vertices: &[Vertex],
        order: &[u32],
        (frusta, redraw): (&[ShadowFrustum], &[bool]),
    ) {
        for (c, culled) in self.culled.iter_mut().enumerate().filter(|(c, _)| redraw[*c]) {
            cull_into(&mut culled.scratch, vertices, order, frusta[c].view_proj);
            culled.count = culled.scratch.len() as u32;
            if culled.count > 0 {
                queue.write_buffer(&culled.indices, 0, bytemuck::cast_slice(&culled.scratch));
            }
        }
    }

    /// The leaf indices each cascade draws (all of them with a single map).
    pub fn leaf_indices(&self, scene: &SceneGpu, c: usize) -> u64 {
        self.culled.get(c).map_or(scene.foliage.as_ref().map_or(0, |m| m.index_count), |l| l.count) as u64
    }

    /// Whether this pass was built for these settings (else rebuild it).
    pub fn matches(&self, resolution: u32, cascades: u32, slope_bias: f32) -> bool {
        self.map.width() == resolution && self.layer_views.len() == cascades as usize && self.slope_bias == slope_bias
    }

    /// The cascades the map holds.
    pub fn cascades(&self) -> usize {
        self.layer_views.len()
    }

    /// A view of cascade `c`'s layer alone.
    pub fn layer_view(&self, c: usize) -> &wgpu::TextureView {
        &self.layer_views[c]
    }

    /// Records the pass into the layers `redraw` marks, each with its frustum: opaque
    /// casters, then alpha-tested leaves nearest the sun first. The timestamps, if any,
    /// span them all.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        queue: &wgpu::Queue,
        frame: &FrameBindings,
        scene: &SceneGpu,
        (frusta, redraw): (&[ShadowFrustum], &[bool]),
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let layers: Vec<usize> = (0..self.layer_views.len()).filter(|&c| redraw[c]).collect();
        for &c in &layers {
            self.views.write(queue, c, frusta[c].view_proj);
        }
        for (k, &c) in layers.iter().enumerate() {
            let timestamps = span_timestamps(ts.as_ref(), k == 0, k + 1 == layers.len());
            let mut pass = depth_pass(enc, "shadow", &self.layer_views[c], 1.0, timestamps);
            pass.set_bind_group(0, &frame.group, &[]);
            pass.set_bind_group(1, &self.materials, &[]);
            self.views.bind(&mut pass, 2, c);
            if let Some(m) = &scene.opaque {
                pass.set_pipeline(&self.opaque);
                m.draw(&mut pass);
            }
            if let (Some(m), Some(order)) = (&scene.foliage, &scene.foliage_shadow_order) {
                pass.set_pipeline(&self.foliage);
                match self.culled.get(c) {
                    Some(l) if l.count > 0 => m.draw_first(&mut pass, &l.indices, l.count),
                    Some(_) => {}
                    None => m.draw_with(&mut pass, order),
                }
            }
        }
    }
}

/// One view-projection per layer of a layered map, bound at a dynamic offset as the
/// casters' `layer_view` (shaders/shadow.wgsl `vs_layer`).
pub struct LayerViews {
    /// The bind group's layout.
    pub layout: wgpu::BindGroupLayout,
    buffer: wgpu::Buffer,
    group: wgpu::BindGroup,
}

impl LayerViews {
    /// Room for `layers` matrices.
    pub fn new(device: &wgpu::Device, label: &str, layers: u32) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    // Storage, not uniform: see `targets::Params`.
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(64),
                },
                count: None,
            }],
        });
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: VIEW_STRIDE * layers.max(1) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(64),
                }),
            }],
        });
        LayerViews { layout, buffer, group }
    }

    /// Writes layer `layer`'s view-projection.
    pub fn write(&self, queue: &wgpu::Queue, layer: usize, m: glam::Mat4) {
        queue.write_buffer(&self.buffer, layer as u64 * VIEW_STRIDE, bytemuck::cast_slice(&m.to_cols_array()));
    }

    /// Binds layer `layer`'s matrix as group `index`.
    pub fn bind(&self, pass: &mut wgpu::RenderPass<'_>, index: u32, layer: usize) {
        pass.set_bind_group(index, &self.group, &[(layer as u64 * VIEW_STRIDE) as u32]);
    }
}

/// A Depth32Float map of `layers` layers of `resolution`² (with a spare where
/// [`crate::gpu::array_layers`] needs one): the texture, all layers as an array view,
/// and one view per used layer to render into.
pub fn layered_map(
    device: &wgpu::Device,
    label: &str,
    resolution: u32,
    layers: u32,
    extra_usage: wgpu::TextureUsages,
) -> (wgpu::Texture, wgpu::TextureView, Vec<wgpu::TextureView>) {
    let map = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: resolution,
            height: resolution,
            depth_or_array_layers: crate::gpu::array_layers(resolution, resolution, layers),
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING | extra_usage,
        view_formats: &[],
    });
    let array = map.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    let layer_views = (0..layers)
        .map(|layer| {
            map.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_array_layer: layer,
                array_layer_count: Some(1),
                ..Default::default()
            })
        })
        .collect();
    (map, array, layer_views)
}

/// A depth-only pass into one layer's `view`, cleared to `clear` (the far depth of its
/// convention).
pub fn depth_pass<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    label: &str,
    view: &wgpu::TextureView,
    clear: f32,
    timestamps: Option<wgpu::RenderPassTimestampWrites>,
) -> wgpu::RenderPass<'e> {
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(clear), store: wgpu::StoreOp::Store }),
            stencil_ops: None,
        }),
        timestamp_writes: timestamps,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// The timestamps of one of several passes that a single timed span covers: the first
/// pass writes its beginning, the last its end.
pub fn span_timestamps<'a>(
    ts: Option<&wgpu::RenderPassTimestampWrites<'a>>,
    first: bool,
    last: bool,
) -> Option<wgpu::RenderPassTimestampWrites<'a>> {
    ts.filter(|_| first || last).map(|t| wgpu::RenderPassTimestampWrites {
        query_set: t.query_set,
        beginning_of_pass_write_index: t.beginning_of_pass_write_index.filter(|_| first),
        end_of_pass_write_index: t.end_of_pass_write_index.filter(|_| last),
    })
}

/// Fills `out` with the triangles of `order` (indices into `vertices`) whose corners,
/// swayed by up to [`SWAY_MARGIN_M`], can reach the window of the orthographic
/// `view_proj`, in their order.
fn cull_into(out: &mut Vec<u32>, vertices: &[Vertex], order: &[u32], view_proj: glam::Mat4) {
    let (rx, ry) = (view_proj.row(0), view_proj.row(1));
    // The margin in clip units along each axis.
    let (mx, my) = (SWAY_MARGIN_M * rx.truncate().length(), SWAY_MARGIN_M * ry.truncate().length());
    out.clear();
    for t in order.chunks_exact(3) {
        let (mut lo, mut hi) = (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY));
        for &i in t {
            let p = glam::Vec3::from(vertices[i as usize].position).extend(1.0);
            let q = glam::Vec2::new(rx.dot(p), ry.dot(p));
            (lo, hi) = (lo.min(q), hi.max(q));
        }
        if lo.x <= 1.0 + mx && hi.x >= -1.0 - mx && lo.y <= 1.0 + my && hi.y >= -1.0 - my {
            out.extend_from_slice(t);
        }
    }
}

/// The leaves' material textures as the casters' group 1: their alpha test, through the
/// nearest-texel, nearest-mip sampler (`caster_alpha`).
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
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&scene.caster_sampler) },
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cascade_keeps_the_leaves_that_can_reach_its_window_in_their_order() {
        // A 10 m window around the origin, looking down −y.
        let view = glam::camera::rh::view::look_to_mat4(glam::Vec3::Y * 10.0, glam::Vec3::NEG_Y, glam::Vec3::Z);
        let proj = glam::camera::rh::proj::directx::orthographic(-5.0, 5.0, -5.0, 5.0, 0.0, 20.0);
        let at = |x: f32, z: f32| Vertex { position: [x, 0.0, z], ..bytemuck::Zeroable::zeroed() };
        // Triangles: inside; across the edge; outside by 0.1 m, within the sway margin;
        // outside by 0.5 m; inside again.
        let vertices: Vec<Vertex> = [(0.0, 0.0), (4.95, 1.0), (5.1, 0.0), (5.5, 0.0), (-1.0, 2.0)]
            .iter()
            .flat_map(|&(x, z)| [at(x, z), at(x + 0.1, z), at(x, z + 0.1)])
            .collect();
        let order: Vec<u32> = [4u32, 3, 2, 1, 0].iter().flat_map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        let mut out = Vec::new();
        cull_into(&mut out, &vertices, &order, proj * view);
        let kept: Vec<u32> = out.chunks_exact(3).map(|t| t[0] / 3).collect();
        assert_eq!(kept, [4, 2, 1, 0], "all but the one beyond the margin, in the given order");
    }
}
