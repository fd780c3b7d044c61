//! Resolve pass: the frame's last. In: `hdr` (the shaded frame L₀), `linear_depth`, and a
//! technique's [`ShaftOutput`] (in-scatter at its own resolution, transmittance). Out:
//! L = L₀·T + L_in, tonemapped into the display target, or linear into an HDR target for
//! an application that tonemaps itself; optionally only a column range (split screen).
//!
//! It replaces a full-resolution composite per technique: those were pure
//! read-add-write passes (15 and 26 ms at 1280×720 on lavapipe). The depth-aware
//! upsampling of a low-resolution in-scatter image happens here too.

use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{uniform_params_entry, Params};
use super::{entry, FrameBindings};
use crate::shafts::{ShaftOutput, Transmittance, Upsample};

/// Mirrors `ResolveParams` in shaders/resolve.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ResolveParams {
    /// rgb: β_ext (m⁻¹); w: the medium's reach (m).
    pub extinction: [f32; 4],
    /// In-scatter scale, depth tolerance.
    pub values: [f32; 4],
    /// Upsampling and transmittance modes (also the pipeline's constants).
    pub modes: [u32; 4],
}

impl ResolveParams {
    /// `fog`: [`crate::atmosphere::medium_varies`].
    fn of(output: Option<&ShaftOutput>, fog: bool) -> Self {
        let Some(o) = output else { return ResolveParams::default() };
        let (upsample, tolerance) = match o.upsample {
            Upsample::Bilinear => (1, 0.0),
            Upsample::DepthAware { tolerance } => (2, tolerance),
            Upsample::Full => (3, 0.0),
        };
        let (transmittance, extinction) = match o.transmittance {
            Transmittance::None => (0, [0.0; 4]),
            Transmittance::Homogeneous { beta_ext, max_distance } => {
                (if fog { 3 } else { 1 }, beta_ext.extend(max_distance).to_array())
            }
            Transmittance::Image(_) => (2, [0.0; 4]),
        };
        ResolveParams { extinction, values: [o.scale, tolerance, 0.0, 0.0], modes: [upsample, transmittance, 0, 0] }
    }
}

/// Full-resolution copies of what the resolve computed, for dumps and tests (capture only).
pub struct CaptureTargets<'a> {
    /// L = L₀·T + L_in, before the tonemap.
    pub color: &'a wgpu::TextureView,
    /// L_in as added.
    pub added: &'a wgpu::TextureView,
    /// T.
    pub transmittance: &'a wgpu::TextureView,
}

/// The format of the capture copies.
pub const CAPTURE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// A technique's inputs to the resolve, bound once and rebound when its output changes.
pub struct ResolveBinding {
    group: wgpu::BindGroup,
    params: Params<ResolveParams>,
    /// Which specialised pipelines draw it.
    variant: usize,
    /// The output generation and frame-target generation this was bound for.
    key: (u64, u64, bool),
}

/// Upsampling modes (0–3) × transmittance modes (0–3): the most resolve variants.
pub const RESOLVE_MODE_COMBINATIONS: usize = 16;

/// The pipelines for one combination of upsampling and transmittance modes.
struct Variant {
    modes: [u32; 2],
    main: FullscreenPass,
    capture: Option<FullscreenPass>,
}

/// The resolve pass and its specialised pipelines.
pub struct ResolvePass {
    layout: wgpu::BindGroupLayout,
    frame_layout: wgpu::BindGroupLayout,
    target: ResolveTarget,
    /// Built on first use: one per mode combination a technique asks for.
    variants: Vec<Variant>,
    sampler: wgpu::Sampler,
    /// 1×1 black in-scatter and white transmittance, bound where a technique has none.
    black: wgpu::TextureView,
    white: wgpu::TextureView,
}

/// What the resolve writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResolveTarget {
    /// Exposure, ACES and dither into an sRGB display format; `capture` adds the
    /// full-resolution copies.
    Display {
        /// The display (sRGB) format.
        format: wgpu::TextureFormat,
        /// Whether the capture pipelines are built too.
        capture: bool,
    },
    /// L itself into an HDR format (the library: the application tonemaps).
    Hdr {
        /// The HDR format.
        format: wgpu::TextureFormat,
    },
}

impl ResolvePass {
    /// The pass for a target; pipelines for each mode are built on first use.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, frame: &FrameBindings, target: ResolveTarget) -> Self {
        let entries = [
            entry::texture(0, wgpu::TextureSampleType::Float { filterable: false }, wgpu::TextureViewDimension::D2),
            entry::linear_depth(1),
            entry::float_texture(2),
            entry::sampler(3, wgpu::SamplerBindingType::Filtering),
            entry::float_texture(4),
            uniform_params_entry(5),
        ];
        let layout = device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("resolve"), entries: &entries });
        let pixel = |label, value: f32| {
            super::targets::ColorTarget::from_rgba(device, queue, label, 1, 1, &[value, value, value, 1.0]).view
        };
        let mut pass = ResolvePass {
            layout,
            frame_layout: frame.layout.clone(),
            target,
            variants: Vec::new(),
            sampler: super::targets::linear_clamp_sampler(device),
            black: pixel("no in-scatter", 0.0),
            white: pixel("no transmittance", 1.0),
        };
        pass.variant(device, [0, 0]); // the plain frame's, built up front
        pass
    }

    /// The pipelines built on first use beyond the plain frame's: one or two (with
    /// capture) per mode combination a technique asked for, at most
    /// [`RESOLVE_MODE_COMBINATIONS`] combinations.
    pub fn cached_pipelines(&self) -> usize {
        self.variants.iter().skip(1).map(|v| 1 + v.capture.is_some() as usize).sum()
    }

    /// The index of the pipelines for `modes`, building them the first time.
    fn variant(&mut self, device: &wgpu::Device, modes: [u32; 2]) -> usize {
        if let Some(i) = self.variants.iter().position(|v| v.modes == modes) {
            return i;
        }
        debug_assert!(modes[0] < 4 && modes[1] < 4, "resolve modes {modes:?} beyond the shader's");
        let constants = [("UPSAMPLE", modes[0] as f64), ("TRANSMITTANCE", modes[1] as f64)];
        let pipeline = |fragment, targets: &[Option<wgpu::ColorTargetState>]| {
            let desc = FullscreenDesc {
                label: "resolve",
                module: "resolve",
                entries: &[],
                targets,
                frame: Some(&self.frame_layout),
                fragment,
            };
            FullscreenPass::specialized(device, &desc, self.layout.clone(), &constants)
        };
        let capture_format = Some(wgpu::ColorTargetState::from(CAPTURE_FORMAT));
        let (main, capture) = match self.target {
            ResolveTarget::Display { format, capture } => {
                let all = [Some(format.into()), capture_format.clone(), capture_format.clone(), capture_format];
                (pipeline("fs_display", &[Some(format.into())]), capture.then(|| pipeline("fs_capture", &all)))
            }
            ResolveTarget::Hdr { format } => (pipeline("fs_hdr", &[Some(format.into())]), None),
        };
        self.variants.push(Variant { modes, main, capture });
        self.variants.len() - 1
    }

    /// Binds the shaded frame and a technique's output (or none); reuses `previous`
    /// when neither changed. `fog`: whether the medium varies in space
    /// ([`crate::atmosphere::medium_varies`]), which a homogeneous transmittance then
    /// adds per pixel.
    #[allow(clippy::too_many_arguments)]
    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        hdr: &wgpu::TextureView,
        linear_depth: &wgpu::TextureView,
        output: Option<&ShaftOutput>,
        fog: bool,
        target_generation: u64,
        previous: Option<ResolveBinding>,
    ) -> ResolveBinding {
        let key = (output.map_or(u64::MAX, |o| o.generation), target_generation, fog);
        if let Some(p) = previous.filter(|p| p.key == key) {
            return p;
        }
        let p = ResolveParams::of(output, fog);
        let variant = self.variant(device, [p.modes[0], p.modes[1]]);
        let params = Params::new(device, "resolve params");
        let inscatter = output.map_or(&self.black, |o| o.inscatter);
        let transmittance = match output.map(|o| o.transmittance) {
            Some(Transmittance::Image(view)) => view,
            _ => &self.white,
        };
        let resources = [
            wgpu::BindingResource::TextureView(hdr),
            wgpu::BindingResource::TextureView(linear_depth),
            wgpu::BindingResource::TextureView(inscatter),
            wgpu::BindingResource::Sampler(&self.sampler),
            wgpu::BindingResource::TextureView(transmittance),
            params.buffer.as_entire_binding(),
        ];
        ResolveBinding { group: self.variants[variant].main.make_group(device, &resources), params, variant, key }
    }

    /// Writes this frame's parameters for a bound technique.
    pub fn prepare(&self, queue: &wgpu::Queue, binding: &ResolveBinding, output: Option<&ShaftOutput>) {
        binding.params.write(queue, &ResolveParams::of(output, binding.key.2));
    }

    /// Draws the columns `columns` of `target` (and of the capture targets, if given).
    /// The leftmost range clears; ranges right of it draw over what is there.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &FrameBindings,
        binding: &ResolveBinding,
        target: &wgpu::TextureView,
        capture: Option<&CaptureTargets>,
        columns: std::ops::Range<u32>,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let load = if columns.start == 0 { wgpu::LoadOp::Clear(wgpu::Color::BLACK) } else { wgpu::LoadOp::Load };
        let attachment = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
            })
        };
        let v = &self.variants[binding.variant];
        let (pass_pipeline, attachments) = match (capture, &v.capture) {
            (Some(c), Some(p)) => {
                (p, vec![attachment(target), attachment(c.color), attachment(c.added), attachment(c.transmittance)])
            }
            _ => (&v.main, vec![attachment(target)]),
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("resolve"),
            color_attachments: &attachments,
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if columns.is_empty() {
            return;
        }
        let height = target.texture().height();
        pass.set_scissor_rect(columns.start, 0, columns.end - columns.start, height);
        pass_pipeline.draw_with(&mut pass, &frame.group, &binding.group);
    }
}
