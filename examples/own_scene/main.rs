//! Komorebi's volumetric shafts in someone else's wgpu renderer.
//!
//! `app.rs` is an ordinary small wgpu program: pillars under a roof with holes, its own
//! shaders, a standard-Z depth buffer and its own sun shadow map. The lines marked
//! KOMOREBI below are all it takes to add light shafts.
//!
//! ```text
//! cargo run --release --example own_scene -- --out shafts.png [--technique radial-blur] [--width W --height H]
//! cargo run --release --example own_scene            # a window, where there is a display
//! ```

mod app;

use app::OwnScene;
use clap::Parser;
use glam::Vec3;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Render one frame to this PNG instead of opening a window.
    #[arg(long)]
    out: Option<PathBuf>,
    /// A technique the library offers (volumetric, radial-blur).
    #[arg(long, default_value = "volumetric")]
    technique: String,
    #[arg(long, default_value_t = 960)]
    width: u32,
    #[arg(long, default_value_t = 540)]
    height: u32,
}

/// KOMOREBI: the application's frame, as the library takes it.
fn komorebi_frame<'a>(scene: &'a OwnScene, output: &'a wgpu::TextureView) -> komorebi::AppFrame<'a> {
    let c = &scene.camera;
    let depth = if c.reversed_z { komorebi::DepthConvention::Reversed } else { komorebi::DepthConvention::Standard };
    komorebi::AppFrame {
        color: &scene.color_view,
        depth: &scene.depth_view,
        camera: komorebi::CameraInput { view: c.view, projection: c.projection, near: app::NEAR, far: app::FAR, depth },
        shadow: komorebi::ShadowInput {
            map: &scene.shadow_view,
            light_view_proj: app::light_view_proj(),
            depth: komorebi::DepthConvention::Standard,
            cascades: komorebi::Cascades::NONE,
        },
        sun: komorebi::SunInput { direction: app::sun_direction(), illuminance: Vec3::splat(app::SUN_ILLUMINANCE) },
        output,
    }
}

/// KOMOREBI: the technique, a dustier medium than the default so the beams read, and a
/// march that ends 30 m out so the open air beyond the roof does not veil them.
fn options(technique: &str) -> komorebi::ShaftOptions {
    let medium = komorebi::Medium { beta_mie: Vec3::splat(0.04), ..Default::default() };
    let volumetric = komorebi::settings::VolumetricSettings { max_distance: 30.0, ..Default::default() };
    komorebi::ShaftOptions { technique: technique.into(), medium, volumetric, ..Default::default() }
}

fn main() {
    let args = Args::parse();
    let result = match &args.out {
        Some(path) => headless(&args, path),
        None if std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some() => window(&args),
        None => {
            eprintln!("own_scene: no display; writing own_scene.png instead (or pass --out FILE.png)");
            headless(&args, &PathBuf::from("own_scene.png"))
        }
    };
    if let Err(e) = result {
        eprintln!("own_scene: {e}");
        std::process::exit(1);
    }
}

fn device(
    instance: &wgpu::Instance,
    surface: Option<&wgpu::Surface>,
) -> anyhow::Result<(wgpu::Adapter, wgpu::Device, wgpu::Queue)> {
    let adapter = pollster::block_on(
        instance.request_adapter(&wgpu::RequestAdapterOptions { compatible_surface: surface, ..Default::default() }),
    )?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))?;
    Ok((adapter, device, queue))
}

fn headless(args: &Args, path: &std::path::Path) -> anyhow::Result<()> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let (_, device, queue) = device(&instance, None)?;
    let scene = OwnScene::new(&device, args.width, args.height, false, app::LDR);
    let shafted = app::hdr_target(&device, args.width, args.height);
    let shafted_view = shafted.create_view(&Default::default());
    // KOMOREBI: create once, with the technique and its parameters.
    let options = options(&args.technique);
    let mut shafts = komorebi::LightShafts::new(&device, &queue, &options, app::HDR)?;
    let ldr = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("ldr"),
        size: wgpu::Extent3d { width: args.width, height: args.height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: app::LDR,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    scene.draw(&queue, &mut encoder);
    // KOMOREBI: add the shafts each frame, between the app's shading and its tonemap.
    shafts.render(&device, &queue, &mut encoder, &komorebi_frame(&scene, &shafted_view))?;
    scene.tonemap(&device, &mut encoder, &shafted_view, &ldr.create_view(&Default::default()));
    queue.submit([encoder.finish()]);
    let rgba = komorebi::gpu::readback::read_rgba8(&device, &queue, &ldr)?;
    komorebi::output::write_ldr(path, args.width, args.height, &rgba)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn window(args: &Args) -> anyhow::Result<()> {
    use winit::application::ApplicationHandler;
    use winit::event::WindowEvent;
    use winit::event_loop::{ActiveEventLoop, EventLoop};
    use winit::window::{Window, WindowId};

    struct Running {
        window: std::sync::Arc<Window>,
        surface: wgpu::Surface<'static>,
        device: wgpu::Device,
        queue: wgpu::Queue,
        scene: OwnScene,
        shafted: wgpu::TextureView,
        shafts: komorebi::LightShafts,
    }
    struct App<'a> {
        args: &'a Args,
        running: Option<Running>,
        error: Option<anyhow::Error>,
    }
    impl App<'_> {
        fn start(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<Running> {
            let (w, h) = (self.args.width, self.args.height);
            let attributes = Window::default_attributes()
                .with_title("Komorebi in your own renderer")
                .with_inner_size(winit::dpi::PhysicalSize::new(w, h))
                .with_resizable(false);
            let window = std::sync::Arc::new(event_loop.create_window(attributes)?);
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
                event_loop.owned_display_handle(),
            )));
            let surface = instance.create_surface(window.clone())?;
            let (adapter, device, queue) = device(&instance, Some(&surface))?;
            let caps = surface.get_capabilities(&adapter);
            let format = caps.formats.iter().copied().find(|f| f.is_srgb()).unwrap_or(caps.formats[0]);
            let size = window.inner_size();
            let mut config = surface.get_default_config(&adapter, size.width, size.height).expect("surface config");
            config.format = format;
            config.present_mode = wgpu::PresentMode::Fifo;
            surface.configure(&device, &config);
            let scene = OwnScene::new(&device, size.width, size.height, false, format);
            let shafted = app::hdr_target(&device, size.width, size.height).create_view(&Default::default());
            let options = options(&self.args.technique);
            let shafts = komorebi::LightShafts::new(&device, &queue, &options, app::HDR)?;
            Ok(Running { window, surface, device, queue, scene, shafted, shafts })
        }
    }
    impl ApplicationHandler for App<'_> {
        fn resumed(&mut self, event_loop: &ActiveEventLoop) {
            if self.running.is_none() {
                match self.start(event_loop) {
                    Ok(r) => self.running = Some(r),
                    Err(e) => {
                        self.error = Some(e);
                        event_loop.exit();
                    }
                }
            }
        }
        fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
            let Some(r) = &mut self.running else { return };
            match event {
                WindowEvent::CloseRequested => event_loop.exit(),
                WindowEvent::RedrawRequested => {
                    let frame = match r.surface.get_current_texture() {
                        wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
                        _ => return,
                    };
                    let target = frame.texture.create_view(&Default::default());
                    let mut encoder = r.device.create_command_encoder(&Default::default());
                    r.scene.draw(&r.queue, &mut encoder);
                    let frame_in = komorebi_frame(&r.scene, &r.shafted);
                    if let Err(e) = r.shafts.render(&r.device, &r.queue, &mut encoder, &frame_in) {
                        self.error = Some(e.into());
                        event_loop.exit();
                        return;
                    }
                    r.scene.tonemap(&r.device, &mut encoder, &r.shafted, &target);
                    r.queue.submit([encoder.finish()]);
                    r.window.pre_present_notify();
                    r.queue.present(frame);
                    r.window.request_redraw();
                }
                _ => {}
            }
        }
    }
    let event_loop = EventLoop::new()?;
    let mut app = App { args, running: None, error: None };
    event_loop.run_app(&mut app)?;
    app.error.map_or(Ok(()), Err)
}
