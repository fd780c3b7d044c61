//! Spot-light shadow pass. In: scene meshes, the frame uniforms (for the leaves' sway),
//! and one view-projection per shadowed spot ([`crate::frame::spot_shadow_view_proj`]).
//! Out: `maps`, a Depth32Float array of `shadow.light_resolution`², one layer per
//! shadowed spot, which group 0 binds for the forward pass and the media.
//!
//! Perspective maps with reversed Z (nearer is larger, an infinite far plane), so f32
//! depth keeps its precision tens of metres from a headlight. Casters get the sun's
//! slope-scaled bias, negated for reversed Z; receivers add the normal offset and the
//! constant bias in world space, scaled by a texel's width at their distance (common.wgsl
//! `light_visibility`).

use super::pipeline_layout;
use super::shadow::{depth_pass, layered_map, span_timestamps, LayerViews, FORMAT};
use crate::scene::gpu::SceneGpu;

/// The pipelines and the map array of the spot lights' shadows.
pub struct LightShadowPass {
    opaque: wgpu::RenderPipeline,
    foliage: wgpu::RenderPipeline,
    frame_group: wgpu::BindGroup,
    materials: wgpu::BindGroup,
    views: LayerViews,
    /// The maps, one layer per shadowed spot (one 1×1 layer, unused, while none is).
    pub maps: wgpu::Texture,
    /// All layers, as group 0 binds them.
    pub array_view: wgpu::TextureView,
    layer_views: Vec<wgpu::TextureView>,
    slope_bias: f32,
    /// What the maps were last drawn with: each layer's view-projection, and the leaves'
    /// animation state ([`crate::frame::swaying_leaves`]).
    drawn: Option<(Vec<glam::Mat4>, Option<[f32; 2]>)>,
}

impl LightShadowPass {
    /// Maps of `resolution`² for `layers` shadowed spots (at least one layer is made).
    pub fn new(
        device: &wgpu::Device,
        frame_buffer: &wgpu::Buffer,
        scene: &SceneGpu,
        resolution: u32,
        layers: u32,
        slope_bias: f32,
    ) -> Self {
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("light shadow frame"),
            // The frame's uniform view only (`FrameBindings`): the casters branch on none of it.
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("light shadow frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: frame_buffer.as_entire_binding() }],
        });
        let (materials_layout, materials) = super::shadow::materials_group(device, scene);
        let (resolution, layers) = map_size(resolution, layers);
        let views = LayerViews::new(device, "light views", layers);
        let pl = pipeline_layout(device, "light shadow", &[&frame_layout, &materials_layout, &views.layout]);
        let module = crate::shaders::create(device, "shadow");
        let bias = wgpu::DepthBiasState { constant: 0, slope_scale: -slope_bias, clamp: 0.0 };
        let make = |label, fragment| {
            super::shadow::caster_pipeline(
                device,
                &pl,
                &module,
                label,
                "vs_layer",
                fragment,
                wgpu::CompareFunction::Greater,
                bias,
                scene.wrap_modes,
            )
        };
        let opaque = make("light shadow opaque", None);
        let foliage = make("light shadow foliage", Some("fs_alpha_test"));
        let (maps, array_view, layer_views) =
            layered_map(device, "light shadow maps", resolution, layers, wgpu::TextureUsages::empty());
        LightShadowPass {
            opaque,
            foliage,
            frame_group,
            materials,
            views,
            maps,
            array_view,
            layer_views,
            slope_bias,
            drawn: None,
        }
    }

    /// Whether the maps already hold these layers with these leaves, so the frame may
    /// reuse them: each shadowed spot's map costs as much as a third of the sun's.
    pub fn holds(&self, view_projs: impl Iterator<Item = glam::Mat4>, swaying_at: Option<[f32; 2]>) -> bool {
        let Some((drawn, sway)) = &self.drawn else { return false };
        *sway == swaying_at && drawn.iter().copied().eq(view_projs.take(self.layer_views.len()))
    }

    /// Whether this pass was built for these settings (else rebuild it, and rebind group 0).
    pub fn matches(&self, resolution: u32, layers: u32, slope_bias: f32) -> bool {
        let (resolution, layers) = map_size(resolution, layers);
        self.maps.width() == resolution && self.layer_views.len() == layers as usize && self.slope_bias == slope_bias
    }

    /// Forgets what the maps hold, so the next frame redraws them (a new scene).
    pub fn forget(&mut self) {
        self.drawn = None;
    }

    /// Writes the shadowed spots' view-projections, in layer order, for a frame that
    /// draws the maps with the leaves at `swaying_at` (see [`LightShadowPass::holds`]).
    pub fn prepare(
        &mut self,
        queue: &wgpu::Queue,
        view_projs: impl Iterator<Item = glam::Mat4>,
        swaying_at: Option<[f32; 2]>,
    ) {
        let (drawn, sway) = self.drawn.get_or_insert_with(|| (Vec::new(), None));
        drawn.clear();
        *sway = swaying_at;
        for (layer, m) in view_projs.take(self.layer_views.len()).enumerate() {
            self.views.write(queue, layer, m);
            drawn.push(m);
        }
    }

    /// Records one depth pass per shadowed spot (`layers` of them): opaque casters, then
    /// alpha-tested leaves. The timestamps, if any, span them all: the first pass's
    /// beginning to the last pass's end.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        scene: &SceneGpu,
        layers: u32,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let count = (layers as usize).min(self.layer_views.len());
        for (layer, view) in self.layer_views.iter().enumerate().take(count) {
            let (first, last) = (layer == 0, layer + 1 == count);
            let timestamps = span_timestamps(ts.as_ref(), first, last);
            let mut pass = depth_pass(enc, "light shadow", view, 0.0, timestamps);
            pass.set_bind_group(0, &self.frame_group, &[]);
            pass.set_bind_group(1, &self.materials, &[]);
            self.views.bind(&mut pass, 2, layer);
            if let Some(m) = &scene.opaque {
                pass.set_pipeline(&self.opaque);
                m.draw(&mut pass);
            }
            if let Some(m) = &scene.foliage {
                pass.set_pipeline(&self.foliage);
                m.draw(&mut pass);
            }
        }
    }
}

/// The maps' side and layer count for `layers` shadowed spots: a single 1×1 layer while
/// there are none, so that a large `shadow.light_resolution` costs nothing unused.
fn map_size(resolution: u32, layers: u32) -> (u32, u32) {
    if layers == 0 {
        (1, 1)
    } else {
        (resolution, layers)
    }
}

/// A 1×1 map, bound while no light is shadowed (or before the pass exists).
pub fn placeholder_maps(device: &wgpu::Device) -> wgpu::TextureView {
    crate::gpu::one_texel_array(device, "no light shadow maps", FORMAT, wgpu::TextureUsages::TEXTURE_BINDING)
}
