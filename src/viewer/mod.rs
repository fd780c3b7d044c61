//! The interactive window: a fly camera over the live renderer.
//!
//! WASD moves, Q/E go down/up, dragging with the left mouse button looks around, Shift
//! moves faster, 1–3 pick the technique (none, radial blur, volumetric), Esc quits. Resizing and minimizing (0×0) are handled by skipping
//! frames until the window has an area again.

mod fly;

use crate::gpu::GpuContext;
use crate::render::Renderer;
use crate::settings::{Settings, Technique};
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

/// Scripted runs for tests and demos: render a fixed number of frames, optionally
/// resizing the window along the way, then write a screenshot and exit.
#[derive(Clone, Debug, Default)]
pub struct Script {
    /// Exit after this many presented frames.
    pub frames: Option<u32>,
    /// Write the last frame here as PNG before exiting.
    pub screenshot: Option<std::path::PathBuf>,
    /// Window sizes to step through, one every few frames; 0×0 acts like minimizing.
    pub resizes: Vec<(u32, u32)>,
}

pub fn run(settings: Settings) -> Result<(), ViewerError> {
    run_script(settings, Script::default())
}

pub fn run_script(settings: Settings, script: Script) -> Result<(), ViewerError> {
    if !display_available() {
        return Err(ViewerError::NoDisplay("DISPLAY and WAYLAND_DISPLAY are unset".into()));
    }
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    let mut app = App { settings, script, state: None, error: None, ticks: 0 };
    event_loop.run_app(&mut app).map_err(|e| ViewerError::Other(e.into()))?;
    match app.error {
        Some(e) => Err(ViewerError::Other(e)),
        None => Ok(()),
    }
}

struct App {
    settings: Settings,
    script: Script,
    state: Option<State>,
    error: Option<anyhow::Error>,
    /// Redraw requests handled, presented or not: drives the script.
    ticks: u32,
}

/// Frames between scripted resizes.
const RESIZE_EVERY: u32 = 4;

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    ctx: GpuContext,
    renderer: Renderer,
    fly: FlyCamera,
    last_frame: Instant,
    minimized: bool,
}

/// Keys 1–9 pick a technique, in the order of [`Technique`]'s variants.
const TECHNIQUE_KEYS: [(KeyCode, Technique); 3] = [
    (KeyCode::Digit1, Technique::None),
    (KeyCode::Digit2, Technique::RadialBlur),
    (KeyCode::Digit3, Technique::Volumetric),
];

impl State {
    fn technique_key(&mut self, code: KeyCode) {
        if let Some((_, t)) = TECHNIQUE_KEYS.iter().find(|(k, _)| *k == code) {
            let mut s = self.renderer.settings.clone();
            s.technique = *t;
            if self.renderer.set_settings(&self.ctx, &s).is_ok() {
                log::info!("technique: {}", t.name());
                self.window.set_title(&format!("Komorebi — {}", t.name()));
            }
        }
    }
    /// Renders the current view offscreen in the surface's format and saves it as PNG.
    fn screenshot(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        let size = self.window.inner_size();
        let (w, h) = (size.width.max(1), size.height.max(1));
        self.renderer.resize(&self.ctx, w, h)?;
        let texture = self.ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("screenshot"),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        self.renderer.render(&self.ctx, &texture.create_view(&Default::default()));
        let img = crate::gpu::readback::read_texture(&self.ctx.device, &self.ctx.queue, &texture);
        crate::output::write_png_rgba8(path, w, h, &crate::output::to_rgba8(&img))?;
        log::info!("screenshot written to {}", path.display());
        Ok(())
    }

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
            minimized: false,
        })
    }

    fn resize(&mut self, width: u32, height: u32) -> anyhow::Result<()> {
        self.minimized = width == 0 || height == 0;
        if self.minimized {
            return Ok(()); // keep the old configuration and skip frames until restored
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.ctx.device, &self.config);
        self.renderer.resize(&self.ctx, width, height)?;
        Ok(())
    }

    fn redraw(&mut self) -> anyhow::Result<()> {
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 || self.minimized {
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
            self.renderer.resize(&self.ctx, frame.texture.width(), frame.texture.height())?;
        }
        let view = frame.texture.create_view(&Default::default());
        self.renderer.render(&self.ctx, &view);
        self.window.pre_present_notify();
        self.ctx.queue.present(frame);
        Ok(())
    }
}

fn step_script(script: &Script, ticks: u32, state: &mut State, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
    if ticks % RESIZE_EVERY == 0 {
        if let Some(&(w, h)) = script.resizes.get((ticks / RESIZE_EVERY - 1) as usize) {
            if w == 0 || h == 0 {
                // X servers cannot make a 0×0 window: feed the event a minimized window sends.
                state.resize(0, 0)?;
            } else {
                state.minimized = false;
                let _ = state.window.request_inner_size(winit::dpi::PhysicalSize::new(w, h));
                state.resize(w, h)?;
            }
        }
    }
    let resizes_done = ticks >= RESIZE_EVERY * (script.resizes.len() as u32 + 1);
    if let Some(n) = script.frames {
        if ticks >= n && resizes_done {
            if let Some(path) = &script.screenshot {
                state.screenshot(path)?;
            }
            event_loop.exit();
        }
    }
    Ok(())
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
                    if event.state == ElementState::Pressed {
                        state.technique_key(code);
                    }
                    state.fly.key(code, event.state == ElementState::Pressed);
                }
                Ok(())
            }
            WindowEvent::MouseInput { state: s, button: MouseButton::Left, .. } => {
                state.fly.drag(s == ElementState::Pressed);
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                state.fly.cursor(position.x as f32, position.y as f32);
                Ok(())
            }
            WindowEvent::Resized(size) => state.resize(size.width, size.height),
            WindowEvent::RedrawRequested => state.redraw().and_then(|_| {
                self.ticks += 1;
                step_script(&self.script, self.ticks, state, event_loop)
            }),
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
