//! Volumetric composite. In: `hdr`, `linear_depth`, (blurred) `inscatter`.
//! Out: the composited frame L = L_surface·F_ex + L_in (a second HDR target), and,
//! when capturing, full-resolution `inscatter` and `transmittance` buffers.

use super::entry;
use super::fullscreen::{FullscreenDesc, FullscreenPass};
use super::targets::{params_entry, Params};

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VolumetricCompositeParams {
    pub beta_ext: [f32; 4],
    /// max distance, relative depth tolerance of the upsampling.
    pub misc: [f32; 4],
}

pub struct VolumetricCompositePass {
    /// Writes only the composited frame.
    plain: FullscreenPass,
    /// Also writes `inscatter` and `transmittance`.
    capture: FullscreenPass,
    pub params: Params<VolumetricCompositeParams>,
}

impl VolumetricCompositePass {
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout, format: wgpu::TextureFormat) -> Self {
        let unfiltered = wgpu::TextureSampleType::Float { filterable: false };
        let d2 = wgpu::TextureViewDimension::D2;
        let entries = [
            entry::texture(0, unfiltered, d2),
            entry::linear_depth(1),
            entry::texture(2, unfiltered, d2),
            params_entry(3),
        ];
        let target = Some(wgpu::ColorTargetState::from(format));
        let desc = |fragment, targets| FullscreenDesc {
            label: "volumetric composite",
            module: "composite_volumetric",
            entries: &entries,
            targets,
            frame: Some(frame),
            fragment,
        };
        let (one, three) = ([target.clone()], [target.clone(), target.clone(), target]);
        VolumetricCompositePass {
            plain: FullscreenPass::new(device, &desc("fs_main", &one)),
            capture: FullscreenPass::new(device, &desc("fs_capture", &three)),
            params: Params::new(device, "volumetric composite params"),
        }
    }

    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        hdr: &wgpu::TextureView,
        linear_depth: &wgpu::TextureView,
        inscatter: &wgpu::TextureView,
    ) {
        let resources = [
            wgpu::BindingResource::TextureView(hdr),
            wgpu::BindingResource::TextureView(linear_depth),
            wgpu::BindingResource::TextureView(inscatter),
            self.params.buffer.as_entire_binding(),
        ];
        self.plain.bind(device, &resources);
        self.capture.bind(device, &resources);
    }

    /// Writes `outputs[0]` and, when `capture` is set, the other two.
    pub fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        outputs: [&wgpu::TextureView; 3],
        capture: bool,
        ts: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let count = if capture { 3 } else { 1 };
        let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = outputs[..count]
            .iter()
            .map(|view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("volumetric composite"),
            color_attachments: &attachments,
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let pipeline = if capture { &self.capture } else { &self.plain };
        pipeline.draw(&mut pass, Some(frame));
    }
}
