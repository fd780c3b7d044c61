//! egui glue: winit input in, egui-wgpu painting out.

use winit::window::Window;

pub struct Gui {
    ctx: egui::Context,
    state: egui_winit::State,
    renderer: egui_wgpu::Renderer,
}

impl Gui {
    pub fn new(window: &Window, device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let ctx = egui::Context::default();
        let max_texture = device.limits().max_texture_dimension_2d as usize;
        let state = egui_winit::State::new(ctx.clone(), egui::ViewportId::ROOT, window, None, None, Some(max_texture));
        let renderer = egui_wgpu::Renderer::new(device, format, egui_wgpu::RendererOptions::default());
        Gui { ctx, state, renderer }
    }

    /// Feeds a window event to egui; true if egui used it (typing in a text field, say).
    pub fn on_event(&mut self, window: &Window, event: &winit::event::WindowEvent) -> bool {
        self.state.on_window_event(window, event).consumed
    }

    pub fn wants_pointer(&self) -> bool {
        self.ctx.egui_wants_pointer_input()
    }

    /// Whether a text field (or a drag value typed into) has the keyboard: only then do
    /// keys belong to egui rather than to the viewer's shortcuts.
    pub fn text_edit_focused(&self) -> bool {
        self.ctx.text_edit_focused()
    }

    /// Takes keyboard focus away from whatever widget holds it.
    pub fn clear_focus(&self) {
        self.ctx.memory_mut(|m| {
            if let Some(id) = m.focused() {
                m.surrender_focus(id);
            }
        });
    }

    /// Runs one UI pass and tessellates it.
    pub fn run(
        &mut self,
        window: &Window,
        build: impl FnMut(&mut egui::Ui),
    ) -> (Vec<egui::ClippedPrimitive>, egui::TexturesDelta, f32) {
        let input = self.state.take_egui_input(window);
        let out = self.ctx.run_ui(input, build);
        self.state.handle_platform_output(window, out.platform_output);
        let jobs = self.ctx.tessellate(out.shapes, out.pixels_per_point);
        (jobs, out.textures_delta, out.pixels_per_point)
    }

    /// Uploads texture changes, draws the UI over `view`, then frees released textures.
    pub fn paint(
        &mut self,
        gpu: &crate::gpu::GpuContext,
        view: &wgpu::TextureView,
        jobs: &[egui::ClippedPrimitive],
        mut textures: egui::TexturesDelta,
        size: [u32; 2],
        pixels_per_point: f32,
    ) {
        let (device, queue) = (&gpu.device, &gpu.queue);
        for (id, deltas) in std::mem::take(&mut textures.set) {
            for delta in &deltas {
                self.renderer.update_texture(device, queue, id, delta);
            }
        }
        let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: size, pixels_per_point };
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("egui") });
        let extra = self.renderer.update_buffers(device, queue, &mut enc, jobs, &screen);
        {
            let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.renderer.render(&mut pass.forget_lifetime(), jobs, &screen);
        }
        queue.submit(extra.into_iter().chain([enc.finish()]));
        self.free(textures);
    }

    /// Releases the textures egui no longer needs.
    pub fn free(&mut self, mut textures: egui::TexturesDelta) {
        for id in std::mem::take(&mut textures.free) {
            self.renderer.free_texture(&id);
        }
    }
}
