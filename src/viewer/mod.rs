//! The interactive window: a fly camera over the live renderer.
//!
//! WASD moves, Q/E go down/up, dragging with the left mouse button looks around, Shift
//! moves faster, Esc quits. Resizing and minimizing (0×0) are handled by skipping
//! frames until the window has an area again.

mod fly;

use crate::gpu::GpuContext;
use crate::render::Renderer;
use crate::settings::Settings;
use fly::FlyCamera;
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("no display available ({0}); set DISPLAY or WAYLAND_DISPLAY, or use `komorebi render`")]
    NoDisplay(String),
    #[error(transparent)]
    Other(#[from] anyhow::Error),
}

/// True if a window system looks reachable; winit would otherwise fail or panic.
pub fn display_available() -> bool {
    std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some()
}

pub fn run(settings: Settings) -> Result<(), ViewerError> {
    if !display_available() {
        return Err(ViewerError::NoDisplay("DISPLAY and WAYLAND_DISPLAY are unset".into()));
    }
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    let mut app = App {
        settings,
        state: None,
        error: None,
    };
    event_loop.run_app(&mut app).map_err(|e| ViewerError::Other(e.into()))?;
    match app.error {
        Some(e) => Err(ViewerError::Other(e)),
        None => Ok(()),
    }
}

struct App {
    settings: Settings,
    state: Option<State>,
    error: Option<anyhow::Error>,
}

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    ctx: GpuContext,
    renderer: Renderer,
    fly: FlyCamera,
    last_frame: Instant,
}

impl State {
    fn new(event_loop: &ActiveEventLoop, settings: &Settings) -> anyhow::Result<Self> {
        let window = Arc::new(
            event_loop.create_window(
                Window::default_attributes()
                    .with_title("Komorebi")
                    .with_inner_size(winit::dpi::LogicalSize::new(1280.0, 720.0)),
            )?,
        );
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
            event_loop.owned_display_handle(),
        )));
        let surface = instance.create_surface(window.clone())?;
        let ctx = pollster::block_on(GpuContext::with_instance(instance, Some(&surface)))?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(&ctx.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .ok_or_else(|| anyhow::anyhow!("the window surface offers no sRGB format"))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&ctx.device, &config);
        let renderer = Renderer::new(&ctx, settings, config.width, config.height, format)?;
        Ok(State {
            fly: FlyCamera::from_settings(&settings.camera),
            window,
            surface,
            config,
            ctx,
            renderer,
            last_frame: Instant::now(),
        })
    }

    fn resize(&mut self, width: u32, height: u32) -> anyhow::Result<()> {
        if width == 0 || height == 0 {
            return Ok(()); // minimized: keep the old configuration, skip frames
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.ctx.device, &self.config);
        self.renderer.resize(&self.ctx, width, height)?;
        Ok(())
    }

    fn redraw(&mut self) -> anyhow::Result<()> {
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return Ok(());
        }
        let now = Instant::now();
        let dt = (now - self.last_frame).as_secs_f32().min(0.1);
        self.last_frame = now;
        let mut settings = self.renderer.settings.clone();
        self.fly.update(dt, &mut settings.camera);
        self.renderer.set_settings(&self.ctx, &settings)?;
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.ctx.device, &self.config);
                return Ok(());
            }
            _ => return Ok(()), // timeout or occluded: try again next frame
        };
        if (frame.texture.width(), frame.texture.height()) != self.renderer.targets.size() {
            self.renderer
                .resize(&self.ctx, frame.texture.width(), frame.texture.height())?;
        }
        let view = frame.texture.create_view(&Default::default());
        self.renderer.render(&self.ctx, &view);
        self.window.pre_present_notify();
        self.ctx.queue.present(frame);
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_some() {
            return;
        }
        match State::new(event_loop, &self.settings) {
            Ok(s) => self.state = Some(s),
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(state) = self.state.as_mut() else { return };
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::KeyboardInput { event, .. } => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    if code == KeyCode::Escape && event.state == ElementState::Pressed {
                        event_loop.exit();
                    }
                    state.fly.key(code, event.state == ElementState::Pressed);
                }
                Ok(())
            }
            WindowEvent::MouseInput {
                state: s,
                button: MouseButton::Left,
                ..
            } => {
                state.fly.drag(s == ElementState::Pressed);
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                state.fly.cursor(position.x as f32, position.y as f32);
                Ok(())
            }
            WindowEvent::Resized(size) => state.resize(size.width, size.height),
            WindowEvent::RedrawRequested => state.redraw(),
            _ => Ok(()),
        };
        if let Err(e) = result {
            self.error = Some(e);
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(state) = &self.state {
            state.window.request_redraw();
        }
    }
}
