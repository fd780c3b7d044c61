//! Temporal accumulation pass. In: this frame's march-resolution in-scatter (rgb L_in,
//! a = linear depth), the previous frame's accumulated image, the linear depth (for the
//! full-resolution texel each march texel stands for) and the previous camera. Out: the
//! accumulated image at march resolution. See shaders/temporal.wgsl for the method.

use super::compute::ComputePass;
use super::entry;
use super::targets::{params_entry, uniform_params_entry, Params};
use crate::frame::FrameInfo;

/// Mirrors `TemporalParams` in shaders/temporal.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TemporalParams {
    /// The previous frame's world-to-clip matrix.
    pub previous_view_proj: [[f32; 4]; 4],
    /// The previous eye position; w: 1 if the history is valid.
    pub previous_pos: [f32; 4],
    /// The previous view direction; w: the history's weight.
    pub previous_fwd: [f32; 4],
    /// x: relative depth tolerance of the disocclusion test; y: 1 to clamp the history
    /// to the current neighbourhood.
    pub values: [f32; 4],
}

impl TemporalParams {
    /// The parameters for a frame: the history is used when the frame has a previous
    /// camera and `valid` (the caller's own history buffer holds that frame).
    /// `tolerance`: `volumetric.disocclusion_tolerance`, the relative depth difference
    /// beyond which a history tap is disoccluded (0.05 by default: it passes the march's
    /// own depth quantisation, f16 stores depth to 0.05%, and a half-resolution texel's
    /// spread on slanted ground).
    pub fn for_frame(info: &FrameInfo, valid: bool, weight: f32, tolerance: f32) -> Self {
        let previous = info.history.previous.filter(|_| valid);
        let camera = previous.unwrap_or(info.camera);
        TemporalParams {
            previous_view_proj: camera.view_proj().to_cols_array_2d(),
            previous_pos: camera.position.extend(previous.is_some() as u32 as f32).to_array(),
            previous_fwd: camera.forward().extend(weight).to_array(),
            // Nothing moves in a still view: the history needs no clamp, whose noisy
            // bounds would keep re-injecting this frame's noise.
            values: [tolerance, (info.history.still_frames == 0) as u32 as f32, 0.0, 0.0],
        }
    }
}

/// The accumulation pass (compute, 8×8 texels per workgroup).
pub struct TemporalPass {
    pass: ComputePass,
    group: Option<wgpu::BindGroup>,
    size: (u32, u32),
    /// This frame's parameters ([`TemporalPass::write`]).
    params: Params<TemporalParams>,
}

/// What the pass reads and writes.
pub struct TemporalBindings<'a> {
    /// This frame's march (rgb, a = depth).
    pub current: &'a wgpu::TextureView,
    /// The previous accumulation (Rgba32Float).
    pub history: &'a wgpu::TextureView,
    /// The frame's linear depth.
    pub linear_depth: &'a wgpu::TextureView,
    /// This frame's accumulation (Rgba32Float storage).
    pub accumulated: &'a wgpu::TextureView,
    /// The same as Rgba16Float, for the passes after.
    pub image: &'a wgpu::TextureView,
}

impl TemporalPass {
    /// The pipeline.
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout) -> Self {
        let float = wgpu::TextureSampleType::Float { filterable: false };
        let d2 = wgpu::TextureViewDimension::D2;
        let entries = [
            entry::texture(0, float, d2),
            entry::texture(1, float, d2),
            entry::linear_depth(2),
            // Values as a uniform, the switches as storage: `targets::Params`.
            uniform_params_entry(3),
            entry::storage_texture(4, wgpu::TextureFormat::Rgba32Float),
            entry::storage_texture(5, wgpu::TextureFormat::Rgba16Float),
            params_entry(6),
        ];
        // With and without the neighbourhood clamp: lavapipe pays for the clamp's nine
        // loads even where a still view's branch skips them (12.5 → 8.4 ms at 640×360).
        let pass = ComputePass::new(device, "temporal accumulation", "temporal", "cs_main", frame, &entries)
            .with_variant(device, &[("CLAMP", 1.0)]);
        TemporalPass { pass, group: None, size: (1, 1), params: Params::new(device, "temporal params") }
    }

    /// Writes this frame's parameters and picks the pipeline with the neighbourhood
    /// clamp where they ask for it.
    pub fn write(&mut self, queue: &wgpu::Queue, params: &TemporalParams) {
        self.params.write(queue, params);
        self.pass.variant = (params.values[1] > 0.5) as usize;
    }

    /// This frame's parameters, for a technique whose accumulation is `enabled` and whose
    /// history holds the frame of index `held`: the history blends in only when that is
    /// the frame before this one. Returns what [`TemporalPass::record`]'s caller keeps:
    /// `None` with the accumulation off, else (history used, this frame's index).
    pub fn begin_frame(
        &mut self,
        queue: &wgpu::Queue,
        info: &FrameInfo,
        enabled: bool,
        held: Option<u32>,
        (history_weight, tolerance): (f32, f32),
    ) -> Option<(bool, u32)> {
        let index = info.history.index;
        let use_history = enabled && index > 0 && held == Some(index - 1);
        let weight = info.history.blend_weight(history_weight);
        self.write(queue, &TemporalParams::for_frame(info, use_history, weight, tolerance));
        enabled.then_some((use_history, index))
    }

    /// Binds the pass's inputs and outputs, `size` texels of march resolution.
    pub fn bind(&mut self, device: &wgpu::Device, b: &TemporalBindings, size: (u32, u32)) {
        let resources = [
            wgpu::BindingResource::TextureView(b.current),
            wgpu::BindingResource::TextureView(b.history),
            wgpu::BindingResource::TextureView(b.linear_depth),
            self.params.buffer.as_entire_binding(),
            wgpu::BindingResource::TextureView(b.accumulated),
            wgpu::BindingResource::TextureView(b.image),
            self.params.buffer.as_entire_binding(),
        ];
        self.group = Some(self.pass.make_group(device, &resources));
        self.size = size;
    }

    /// Records the pass, then copies its `accumulated` target (the one bound as
    /// `accumulated`) to `history` (bound as `history`) for the next frame to read.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        ts: Option<wgpu::ComputePassTimestampWrites>,
        (accumulated, history): (&wgpu::Texture, &wgpu::Texture),
    ) {
        let Some(group) = &self.group else { return };
        {
            let mut p = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("temporal accumulation"),
                timestamp_writes: ts,
            });
            self.pass.bind(&mut p, frame, group);
            p.dispatch_workgroups(self.size.0.div_ceil(8), self.size.1.div_ceil(8), 1);
        }
        enc.copy_texture_to_texture(accumulated.as_image_copy(), history.as_image_copy(), history.size());
    }
}
