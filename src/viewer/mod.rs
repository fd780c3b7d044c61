//! The interactive window: the live renderer with an egui panel holding every setting,
//! a technique switch and split-screen comparison, time of day and wind, a GPU timings
//! overlay, screenshots and camera bookmarks.
//!
//! Keys: WASD move, Q/E down/up, Shift faster, drag with the left mouse button to look;
//! 1–3 pick the technique (none, radial blur, volumetric); F1–F4 camera bookmarks; F12
//! screenshot; Tab hides the panel; Esc quits. The shortcuts work whenever no text field
//! is being edited, even while a slider holds focus; Tab never moves widget focus, and a
//! click into the 3D view clears it. Resizing and minimizing (0×0) are safe:
//! frames are skipped until the window has an area again, and a lost or outdated
//! surface is reconfigured.

mod bookmarks;
pub mod chaos;
mod fly;
mod frame_times;
mod gui;
mod overlay;
mod panel;

use crate::gpu::{GpuContext, GpuError};
use crate::render::{Renderer, Split};
use crate::scene::sun::sun_at_hour;
use crate::settings::Settings;
use crate::shafts::registry::REGISTRY;
use fly::FlyCamera;
use gui::Gui;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// Why the viewer could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No window system to open a window on: fall back to a headless render.
    #[error("no display available ({0}); set DISPLAY or WAYLAND_DISPLAY, or use `komorebi render`")]
    NoDisplay(String),
    /// Anything else (the device, a frame, a screenshot).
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
    /// Write the last frame, panel included, here as PNG before exiting.
    pub screenshot: Option<PathBuf>,
    /// Window sizes to step through, one every few frames; 0×0 acts like minimizing.
    pub resizes: Vec<(u32, u32)>,
    /// Initial window size in physical pixels (default 1280×720).
    pub size: Option<(u32, u32)>,
    /// The preset the settings came from, for "reset to preset".
    pub preset: Option<String>,
    /// Start in split screen with this technique on the right.
    pub split: Option<&'static str>,
    /// Print what the viewer does (technique and panel changes, screenshots, edits, the
    /// time-of-day slider's position) to stderr, one `komorebi-event:` line each: how
    /// the tests that drive the window with real key events see the result.
    pub trace: bool,
    /// `--chaos SEED`: drive the window with seeded random events, reporting memory and
    /// wgpu's live objects every `chaos_report_every` frames (see [`chaos`]).
    pub chaos: Option<u64>,
    /// Frames between chaos reports (default 1000).
    pub chaos_report_every: u64,
    /// Replay the chaos soak from this frame on ([`chaos::Chaos::replay_from`]): the
    /// frames before it after the warm-up are skipped, their events drawn and dropped.
    pub chaos_from: Option<u64>,
}

/// One line of `--trace-events` output.
fn trace(on: bool, what: std::fmt::Arguments) {
    if on {
        eprintln!("komorebi-event: {what}");
    }
}

/// Opens the viewer until the window closes.
pub fn run(settings: Settings) -> Result<(), ViewerError> {
    run_script(settings, Script::default())
}

/// Opens the viewer and follows `script` (frames, resizes, a screenshot) where given.
pub fn run_script(settings: Settings, script: Script) -> Result<(), ViewerError> {
    if !display_available() {
        return Err(ViewerError::NoDisplay("DISPLAY and WAYLAND_DISPLAY are unset".into()));
    }
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    let chaos = match script.chaos {
        Some(seed) => Some(
            chaos::Chaos::new(seed, script.chaos_report_every)
                .map(|mut c| {
                    if let Some(n) = script.frames {
                        c = c.ending_at(n.into());
                    }
                    if let Some(from) = script.chaos_from {
                        c.replay_from(from, &settings);
                    }
                    c
                })
                .map_err(|e| ViewerError::Other(anyhow::anyhow!("cannot create the chaos soak's directory: {e}")))?,
        ),
        None => None,
    };
    let mut app = App { settings, script, state: None, error: None, ticks: 0, chaos };
    event_loop.run_app(&mut app).map_err(|e| ViewerError::Other(e.into()))?;
    if let (None, Some(c)) = (&app.error, &app.chaos) {
        match c.verdict() {
            Ok(v) => eprintln!("komorebi-chaos: {v}"),
            Err(e) => app.error = Some(anyhow::anyhow!("the chaos soak failed: {e}")),
        }
    }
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
    /// The chaos soak, when `--chaos` asked for one.
    chaos: Option<chaos::Chaos>,
}

/// Frames between scripted resizes.
const RESIZE_EVERY: u64 = 4;

/// Keys 1–9 pick the registry's first nine techniques, in its order.
const DIGITS: [KeyCode; 9] = [
    KeyCode::Digit1,
    KeyCode::Digit2,
    KeyCode::Digit3,
    KeyCode::Digit4,
    KeyCode::Digit5,
    KeyCode::Digit6,
    KeyCode::Digit7,
    KeyCode::Digit8,
    KeyCode::Digit9,
];

/// The technique a digit key picks, if that many are registered.
fn technique_key(code: KeyCode) -> Option<&'static str> {
    DIGITS.iter().position(|k| *k == code).and_then(|i| REGISTRY.get(i)).map(|e| e.name)
}

/// What the panel holds besides the settings themselves.
struct UiState {
    preset: Option<String>,
    preset_path: String,
    message: String,
    show_panel: bool,
    split: bool,
    split_right: &'static str,
    /// Divider position as a fraction of the window width.
    split_at: f32,
    hours: f32,
    playing: bool,
    wind: bool,
    timings: overlay::Timings,
    /// Where the time-of-day slider was drawn (physical pixels), for `--trace-events`.
    day_slider: Option<egui::Rect>,
}

/// Requests from the panel that are not plain settings edits.
#[derive(Default)]
struct Actions {
    edits: Vec<panel::Edit>,
    reset: bool,
    load: bool,
    save: bool,
    screenshot: bool,
    bookmark: Option<usize>,
}

struct State {
    window: Arc<Window>,
    /// Dropped by hand (see `Drop for State`): never once the device is lost.
    surface: std::mem::ManuallyDrop<wgpu::Surface<'static>>,
    config: wgpu::SurfaceConfiguration,
    ctx: GpuContext,
    renderer: Renderer,
    gui: Gui,
    ui: UiState,
    fly: FlyCamera,
    last_frame: Instant,
    minimized: bool,
    pending: Actions,
    trace: bool,
    frames: u64,
    /// Redraw-to-redraw intervals, reported when a scripted run exits.
    frame_times: frame_times::FrameTimes,
}

impl Drop for State {
    /// wgpu-hal 30 panics when a surface is dropped after its device was lost with a
    /// texture acquired ("SwapchainAcquireSemaphore that is still in use"). A lost device
    /// ends the viewer, so the surface is left to the process's exit instead: the error
    /// reaches the user as a message and exit 1.
    fn drop(&mut self) {
        if self.ctx.check_lost().is_ok() {
            // SAFETY: the surface is not used after this; `drop` runs once.
            unsafe { std::mem::ManuallyDrop::drop(&mut self.surface) };
        }
    }
}

impl State {
    fn new(event_loop: &ActiveEventLoop, settings: &Settings, script: &Script) -> anyhow::Result<Self> {
        let (w, h) = script.size.unwrap_or((1280, 720));
        let window = Arc::new(event_loop.create_window(
            Window::default_attributes().with_title("Komorebi").with_inner_size(winit::dpi::PhysicalSize::new(w, h)),
        )?);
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
        // egui blends in gamma space: it draws through a non-sRGB view of the surface
        // where the device allows one (not on GL), else into the sRGB view, which
        // egui-wgpu supports with blending in linear space.
        let ui_format = if ctx.caps.surface_view_formats { format.remove_srgb_suffix() } else { format };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: (ui_format != format).then_some(ui_format).into_iter().collect(),
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&ctx.device, &config);
        let mut renderer = Renderer::new(&ctx, settings, config.width, config.height, format)?;
        // A slider that refits the radial kernel (50-150 ms) must not stall the frame.
        renderer.interactive = true;
        let gui = Gui::new(&window, &ctx.device, ui_format);
        let ui = UiState {
            preset: script.preset.clone(),
            preset_path: "komorebi-preset.toml".into(),
            message: String::new(),
            show_panel: true,
            split: script.split.is_some(),
            split_right: script.split.unwrap_or("none"),
            split_at: 0.5,
            hours: 17.0,
            playing: false,
            wind: false,
            timings: Default::default(),
            day_slider: None,
        };
        Ok(State {
            // The renderer's camera: a glTF scene may bring its own.
            fly: FlyCamera::from_settings(&renderer.settings.camera),
            window,
            surface: std::mem::ManuallyDrop::new(surface),
            config,
            ctx,
            renderer,
            gui,
            ui,
            last_frame: Instant::now(),
            minimized: false,
            pending: Actions::default(),
            trace: script.trace,
            frames: 0,
            frame_times: frame_times::FrameTimes::new(),
        })
    }

    /// One frame of a chaos soak: an event, the return to the start before a report, or
    /// the report itself.
    fn chaos_step(
        &mut self,
        c: &mut chaos::Chaos,
        frame: u64,
        start: &Settings,
        size: Option<(u32, u32)>,
    ) -> anyhow::Result<()> {
        match c.step(frame, &self.renderer.settings) {
            chaos::Step::Event(e) => self.chaos_event(e, c)?,
            chaos::Step::WarmUp(i) => {
                let (heaviest, side) = (chaos::heaviest(start), chaos::max_side());
                let settings = match REGISTRY.get(i) {
                    Some(e) => {
                        if i == 0 {
                            self.set_window_size(side, side)?;
                            self.renderer.build_every_surface_variant(&self.ctx);
                        }
                        (self.ui.split, self.ui.split_right) = (true, REGISTRY[(i + 1) % REGISTRY.len()].name);
                        Settings { technique: e.name.into(), ..heaviest }
                    }
                    None => {
                        let (w, h) = size.unwrap_or((1280, 720));
                        self.set_window_size(w, h)?;
                        self.ui.split = false;
                        start.clone()
                    }
                };
                self.renderer.set_settings(&self.ctx, &settings)?;
                self.fly = FlyCamera::from_settings(&self.renderer.settings.camera);
            }
            chaos::Step::Settle(i) => {
                if i == 0 {
                    let (w, h) = size.unwrap_or((1280, 720));
                    self.set_window_size(w, h)?;
                    self.ui.split = false;
                    // Edits and loads queued while the window was minimized (a minimized
                    // window draws no frame, so nothing takes them) would land on the
                    // next frame, over the start settings.
                    self.pending = Actions::default();
                }
                let mut settings = start.clone();
                if let Some(e) = REGISTRY.get(i) {
                    settings.technique = e.name.into();
                }
                self.renderer.set_settings(&self.ctx, &settings)?;
                self.fly = FlyCamera::from_settings(&self.renderer.settings.camera);
            }
            chaos::Step::Report => {
                c.report(frame, &self.ctx.device, self.renderer.cached_pipelines());
            }
            chaos::Step::Idle => {}
        }
        Ok(())
    }

    fn chaos_event(&mut self, e: chaos::Event, c: &chaos::Chaos) -> anyhow::Result<()> {
        use chaos::Event;
        trace(self.trace, format_args!("chaos {e:?}"));
        let edits = &mut self.pending.edits;
        match e {
            Event::Resize(w, h) => self.set_window_size(w, h)?,
            Event::Technique(t) => edits.push(("technique".into(), t.into())),
            Event::Split { on, right, at } => (self.ui.split, self.ui.split_right, self.ui.split_at) = (on, right, at),
            Event::Set(key, value) => edits.push((key, value)),
            Event::Teleport { position: p, target: t } => {
                edits.push(("camera.position".into(), format!("[{}, {}, {}]", p[0], p[1], p[2])));
                edits.push(("camera.target".into(), format!("[{}, {}, {}]", t[0], t[1], t[2])));
            }
            Event::Preset(name) => {
                self.ui.preset_path = name.into();
                self.pending.load = true;
            }
            Event::Screenshot if !self.minimized => self.screenshot_now(&c.screenshot_path())?,
            Event::Screenshot => {}
        }
        Ok(())
    }

    /// Asks the window system for a size and applies it at once; 0×0 acts as a minimize
    /// (X servers cannot make a 0×0 window: this is the event a minimized window sends).
    fn set_window_size(&mut self, w: u32, h: u32) -> anyhow::Result<()> {
        if w == 0 || h == 0 {
            return self.resize(0, 0);
        }
        self.minimized = false;
        let _ = self.window.request_inner_size(winit::dpi::PhysicalSize::new(w, h));
        self.resize(w, h)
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

    /// The viewer's own keys. They never reach egui, so a focused widget cannot swallow
    /// them and Tab cannot move focus.
    fn is_shortcut(code: KeyCode) -> bool {
        matches!(code, KeyCode::Tab | KeyCode::F12 | KeyCode::Escape)
            || technique_key(code).is_some()
            || bookmarks::BOOKMARKS.iter().any(|b| b.key == code)
    }

    fn key(&mut self, code: KeyCode) {
        if let Some(t) = technique_key(code) {
            self.pending.edits.push(("technique".into(), t.into()));
        }
        if let Some(i) = bookmarks::BOOKMARKS.iter().position(|b| b.key == code) {
            self.pending.bookmark = Some(i);
        }
        match code {
            KeyCode::F12 => self.pending.screenshot = true,
            KeyCode::Tab => {
                self.ui.show_panel = !self.ui.show_panel;
                let shown = if self.ui.show_panel { "shown" } else { "hidden" };
                trace(self.trace, format_args!("panel={shown}"));
            }
            _ => {}
        }
    }

    /// Routes a key: shortcuts and flying unless a text field is being edited, in which
    /// case egui gets it. Returns whether the key was the viewer's.
    fn keyboard(&mut self, key: &winit::event::KeyEvent) -> bool {
        let PhysicalKey::Code(code) = key.physical_key else { return false };
        let pressed = key.state == ElementState::Pressed;
        if self.gui.text_edit_focused() && code != KeyCode::Tab {
            if !pressed {
                self.fly.key(code, false); // a key held before typing began still lets go
            }
            return false;
        }
        if Self::is_shortcut(code) {
            if pressed && !key.repeat {
                self.key(code);
            }
            return true;
        }
        self.fly.key(code, pressed);
        false
    }

    /// Applies edits from the panel, keys, bookmarks and the time of day.
    fn apply(&mut self, actions: Actions, dt: f32) -> anyhow::Result<()> {
        let mut settings = self.renderer.settings.clone();
        let camera_before = settings.camera.clone();
        let mut edits = actions.edits;
        if let Some(b) = actions.bookmark.and_then(|i| bookmarks::BOOKMARKS.get(i)) {
            edits.extend(b.overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())));
            self.ui.message = format!("bookmark: {}", b.name);
        }
        if self.ui.playing {
            self.ui.hours = 4.0 + (self.ui.hours - 4.0 + dt) % 18.0; // one hour per second
            edits.extend(time_of_day_edits(self.ui.hours));
        }
        for (key, value) in edits {
            match settings.with_override(&key, &value) {
                Ok(s) => settings = s,
                Err(e) => self.ui.message = e.to_string(),
            }
        }
        if settings.technique != self.renderer.settings.technique {
            trace(self.trace, format_args!("technique={}", settings.technique));
        }
        if settings.sun != self.renderer.settings.sun {
            trace(self.trace, format_args!("sun elevation_deg={}", settings.sun.elevation_deg));
        }
        if actions.reset {
            settings = self.load_preset(self.ui.preset.clone(), &settings);
        }
        if actions.load {
            settings = self.load_preset(Some(self.ui.preset_path.clone()), &settings);
        }
        if settings.camera != camera_before {
            self.fly = FlyCamera::from_settings(&settings.camera);
        }
        self.fly.update(dt, &mut settings.camera);
        if actions.save {
            self.ui.message = match settings.save(Path::new(&self.ui.preset_path)) {
                Ok(()) => format!("saved {}", self.ui.preset_path),
                Err(e) => e.to_string(),
            };
        }
        let cut = actions.bookmark.is_some() || actions.reset || actions.load;
        if let Err(e) = self.renderer.set_settings(&self.ctx, &settings) {
            // A size beyond the device or a scene file that does not load is the user's
            // to fix: the viewer says so and keeps drawing what it drew.
            if !matches!(e, GpuError::TooLarge { .. } | GpuError::SceneFile(_)) {
                return Err(e.into());
            }
            self.ui.message = e.to_string();
            trace(self.trace, format_args!("refused {e}"));
            self.fly = FlyCamera::from_settings(&self.renderer.settings.camera);
        }
        if cut {
            // A jump to a bookmark or preset is a camera cut: nothing to reproject.
            self.renderer.cut_history();
        }
        self.renderer.time_s += dt;
        self.renderer.wind = if self.ui.wind { 1.0 } else { 0.0 };
        Ok(())
    }

    fn load_preset(&mut self, preset: Option<String>, current: &Settings) -> Settings {
        match Settings::load(preset.as_deref(), &[]) {
            Ok(s) => {
                self.ui.message = format!("loaded {}", preset.as_deref().unwrap_or("defaults"));
                s
            }
            Err(e) => {
                self.ui.message = e.to_string();
                current.clone()
            }
        }
    }

    fn split(&self) -> Option<Split> {
        let x = (self.ui.split_at * self.config.width as f32) as u32;
        self.ui.split.then_some(Split { right: self.ui.split_right, x })
    }

    /// Runs the UI for this frame and returns what it asked for.
    fn run_ui(&mut self) -> (Actions, Vec<egui::ClippedPrimitive>, egui::TexturesDelta, f32) {
        let mut actions = std::mem::take(&mut self.pending);
        let settings = self.renderer.settings.clone();
        let ui = &mut self.ui;
        let width = self.config.width as f32;
        let out = self.gui.run(&self.window, |root| draw_ui(root, ui, &settings, &mut actions, width));
        (actions, out.0, out.1, out.2)
    }

    fn redraw(&mut self) -> anyhow::Result<()> {
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 || self.minimized {
            return Ok(());
        }
        let now = Instant::now();
        let interval = now - self.last_frame;
        let dt = interval.as_secs_f32().min(0.1);
        self.last_frame = now;
        if self.frames > 0 {
            self.frame_times.push(interval.as_secs_f64() * 1e3);
        }
        let (actions, jobs, textures, ppp) = self.run_ui();
        let screenshot = actions.screenshot;
        self.apply(actions, dt)?;
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.ctx.device, &self.config);
                self.gui.free(textures);
                return Ok(());
            }
            _ => {
                self.gui.free(textures);
                return Ok(()); // timeout or occluded: try again next frame
            }
        };
        if (frame.texture.width(), frame.texture.height()) != self.renderer.targets.size() {
            self.renderer.resize(&self.ctx, frame.texture.width(), frame.texture.height())?;
        }
        self.draw(&frame.texture, &jobs, textures, ppp)?;
        self.window.pre_present_notify();
        self.ctx.queue.present(frame);
        self.ctx.check("a viewer frame")?;
        let cpu_ms = now.elapsed().as_secs_f64() * 1e3;
        // The newest frame the GPU has finished: waiting for this one's would stall the
        // next frame's CPU work behind it.
        let passes = self.renderer.profiler.read_latest(&self.ctx.device);
        self.ui.timings.update(passes, cpu_ms, self.renderer.profiler.enabled());
        if screenshot {
            self.screenshot(&unused_screenshot_path(), &jobs, ppp)?;
        }
        self.frames += 1;
        // Tests wait for frames, not for time, after sending input.
        trace(self.trace, format_args!("frame {}", self.frames));
        if self.frames == 2 {
            if let Some(r) = self.ui.day_slider {
                let ppp = self.window.scale_factor() as f32;
                let (x, y) = (r.min.x * ppp, r.min.y * ppp);
                trace(
                    self.trace,
                    format_args!("widget time-of-day {x:.0} {y:.0} {:.0} {:.0}", r.width() * ppp, r.height() * ppp),
                );
            }
            trace(self.trace, format_args!("ready"));
        }
        Ok(())
    }

    /// The 3D frame through an sRGB view of `target`, then the UI on top through the
    /// surface's UI view (non-sRGB where the device allows it).
    fn draw(
        &mut self,
        target: &wgpu::Texture,
        jobs: &[egui::ClippedPrimitive],
        textures: egui::TexturesDelta,
        ppp: f32,
    ) -> anyhow::Result<()> {
        let split = self.split();
        let view =
            |format| target.create_view(&wgpu::TextureViewDescriptor { format: Some(format), ..Default::default() });
        self.renderer.render_split(&self.ctx, &view(self.config.format), split)?;
        let size = [target.width(), target.height()];
        let ui_format = self.config.view_formats.first().copied().unwrap_or(self.config.format);
        self.gui.paint(&self.ctx, &view(ui_format), jobs, textures, size, ppp);
        Ok(())
    }

    /// A screenshot outside the frame loop: the panel laid out afresh, then drawn.
    fn screenshot_now(&mut self, path: &Path) -> anyhow::Result<()> {
        let (_, jobs, textures, ppp) = self.run_ui();
        self.gui.free(textures);
        self.screenshot(path, &jobs, ppp)
    }

    /// Renders the current view, panel included, offscreen in the surface's format and
    /// saves it as PNG.
    fn screenshot(&mut self, path: &Path, jobs: &[egui::ClippedPrimitive], ppp: f32) -> anyhow::Result<()> {
        let (w, h) = (self.config.width, self.config.height);
        let texture = self.ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("screenshot"),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &self.config.view_formats,
        });
        self.draw(&texture, jobs, Default::default(), ppp)?;
        let rgba = crate::gpu::readback::read_rgba8(&self.ctx.device, &self.ctx.queue, &texture)?;
        crate::output::write_ldr(path, w, h, &rgba)?;
        log::info!("screenshot written to {}", path.display());
        eprintln!("komorebi: screenshot written to {}", path.display());
        trace(self.trace, format_args!("screenshot={}", path.display()));
        self.ui.message = format!("screenshot: {}", path.display());
        Ok(())
    }
}

fn time_of_day_edits(hours: f32) -> Vec<panel::Edit> {
    let (el, az) = sun_at_hour(hours, 62.0);
    vec![("sun.elevation_deg".into(), format!("{el}")), ("sun.azimuth_deg".into(), format!("{az}"))]
}

/// The whole UI: the settings panel on the left, the timings top right, the split divider.
fn draw_ui(root: &mut egui::Ui, ui: &mut UiState, settings: &Settings, actions: &mut Actions, width: f32) {
    if ui.show_panel {
        egui::Panel::left("settings").resizable(true).default_size(330.0).show(root, |p| {
            egui::ScrollArea::vertical().show(p, |p| controls_ui(p, ui, settings, actions));
        });
    }
    egui::Window::new("GPU timings")
        .anchor(egui::Align2::RIGHT_TOP, [-8.0, 8.0])
        .resizable(false)
        .collapsible(true)
        .show(root.ctx(), |w| ui.timings.ui(w));
    if ui.split {
        divider_ui(root, ui, width);
    }
}

fn controls_ui(p: &mut egui::Ui, ui: &mut UiState, settings: &Settings, actions: &mut Actions) {
    p.heading("Komorebi");
    let label = format!("technique (1–{})", REGISTRY.len().min(9));
    if let Some(t) = panel::choice_ui(p, "technique", &label, &settings.technique) {
        actions.edits.push(("technique".into(), t));
    }
    p.horizontal(|p| {
        p.checkbox(&mut ui.split, "split screen, right:");
        if let Some(t) = panel::choice_ui(p, "technique", "", ui.split_right) {
            ui.split_right = crate::shafts::registry::entry(&t).map_or("none", |e| e.name);
        }
    });
    p.horizontal(|p| {
        let day = p.add(egui::Slider::new(&mut ui.hours, 4.0..=22.0).text("time of day (h)"));
        ui.day_slider = Some(day.rect);
        if day.changed() {
            actions.edits.extend(time_of_day_edits(ui.hours));
        }
        let label = if ui.playing { "pause" } else { "play" };
        p.toggle_value(&mut ui.playing, label);
    });
    p.checkbox(&mut ui.wind, "wind (leaves sway; the shadow map follows every frame)");
    p.horizontal(|p| {
        for (i, b) in bookmarks::BOOKMARKS.iter().enumerate() {
            if p.button(format!("F{}", i + 1)).on_hover_text(b.name).clicked() {
                actions.bookmark = Some(i);
            }
        }
        if p.button("screenshot (F12)").clicked() {
            actions.screenshot = true;
        }
    });
    p.separator();
    p.horizontal(|p| {
        if p.button("reset to preset").clicked() {
            actions.reset = true;
        }
        p.label(ui.preset.as_deref().unwrap_or("defaults"));
    });
    p.horizontal(|p| {
        p.text_edit_singleline(&mut ui.preset_path);
        actions.load |= p.button("load").clicked();
        actions.save |= p.button("save").clicked();
    });
    if !ui.message.is_empty() {
        p.label(&ui.message);
    }
    p.separator();
    actions.edits.extend(panel::settings_ui(p, settings));
}

/// A vertical line at the split, draggable anywhere along its height.
fn divider_ui(root: &mut egui::Ui, ui: &mut UiState, width: f32) {
    let ctx = root.ctx().clone();
    let ppp = ctx.pixels_per_point();
    let x = ui.split_at * width / ppp;
    let screen = ctx.content_rect();
    let handle = egui::Rect::from_min_max(egui::pos2(x - 6.0, screen.top()), egui::pos2(x + 6.0, screen.bottom()));
    let response = root.interact(handle, egui::Id::unique("split divider"), egui::Sense::drag());
    if response.dragged() {
        let dx = response.drag_delta().x * ppp / width.max(1.0);
        ui.split_at = (ui.split_at + dx).clamp(0.0, 1.0);
    }
    let painter = ctx.layer_painter(egui::LayerId::new(egui::Order::Foreground, egui::Id::unique("divider")));
    painter.line_segment([egui::pos2(x, screen.top()), egui::pos2(x, screen.bottom())], (2.0, egui::Color32::WHITE));
    if response.hovered() || response.dragged() {
        ctx.set_cursor_icon(egui::CursorIcon::ResizeHorizontal);
    }
}

/// `komorebi-<time>.png` in the working directory, with `-2`, `-3`… when F12 is pressed
/// again within the same second, so no screenshot replaces another.
fn unused_screenshot_path() -> PathBuf {
    let stem = format!("komorebi-{}", timestamp());
    (1..)
        .map(|i| if i == 1 { PathBuf::from(format!("{stem}.png")) } else { PathBuf::from(format!("{stem}-{i}.png")) })
        .find(|p| !p.exists())
        .expect("some name is free")
}

/// UTC date and time for file names, e.g. 20261213-235959.
fn timestamp() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = (secs / 86400, secs % 86400);
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days as i64 + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn step_script(script: &Script, ticks: u64, state: &mut State, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
    if ticks % RESIZE_EVERY == 0 {
        if let Some(&(w, h)) = script.resizes.get((ticks / RESIZE_EVERY - 1) as usize) {
            state.set_window_size(w, h)?;
        }
    }
    let resizes_done = ticks >= RESIZE_EVERY * (script.resizes.len() as u64 + 1);
    if let Some(n) = script.frames {
        if ticks >= u64::from(n) && resizes_done {
            if let Some(path) = &script.screenshot {
                state.screenshot_now(path)?;
            }
            if let Some(summary) = state.frame_times.summary() {
                eprintln!("komorebi: {summary}");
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
        match State::new(event_loop, &self.settings, &self.script) {
            Ok(s) => self.state = Some(s),
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(state) = self.state.as_mut() else { return };
        if let WindowEvent::KeyboardInput { event: key, .. } = &event {
            if state.keyboard(key) {
                if key.physical_key == PhysicalKey::Code(KeyCode::Escape) && key.state == ElementState::Pressed {
                    event_loop.exit();
                }
                return; // the viewer's key: egui never sees it
            }
        }
        state.gui.on_event(&state.window, &event);
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::MouseInput { state: s, button: MouseButton::Left, .. } => {
                let in_view = !state.gui.wants_pointer();
                if in_view && s == ElementState::Pressed {
                    state.gui.clear_focus();
                }
                state.fly.drag(s == ElementState::Pressed && in_view);
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                state.fly.cursor(position.x as f32, position.y as f32);
                Ok(())
            }
            WindowEvent::Resized(size) => state.resize(size.width, size.height),
            WindowEvent::RedrawRequested => state.redraw().and_then(|_| {
                self.ticks += 1;
                let mut frame = self.ticks as u64;
                if let Some(c) = self.chaos.as_mut() {
                    state.chaos_step(c, c.frame_of(frame), &self.settings, self.script.size)?;
                    // A report that grew plays its frames again: the run's frame goes back.
                    frame = c.frame_of(frame);
                }
                step_script(&self.script, frame, state, event_loop)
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

#[cfg(test)]
mod tests {
    #[test]
    fn timestamps_are_sortable_file_names() {
        let t = super::timestamp();
        assert_eq!(t.len(), 15, "{t}");
        assert!(t.starts_with("20") && t.as_bytes()[8] == b'-');
    }
}
