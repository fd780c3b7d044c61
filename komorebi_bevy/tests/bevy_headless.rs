//! Komorebi inside Bevy, headless on the software device (lavapipe): Bevy renders
//! Komorebi's avenue, exported to glTF and loaded by Bevy's glTF loader, to an image
//! target with no window; a render-world system reads the image back after Bevy's frame.
//!
//! The tests share one process-wide lock: each builds a Bevy app with its own device, and
//! two at once would only halve the two cores each gets.

#[path = "../examples/common/mod.rs"]
mod common;

use bevy::app::PluginsState;
use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::prelude::*;
use bevy::render::render_asset::RenderAssets;
use bevy::render::render_resource::{TextureFormat, TextureUsages};
use bevy::render::renderer::{RenderDevice, RenderQueue};
use bevy::render::texture::GpuImage;
use bevy::render::{Render, RenderApp, RenderSystems};
use bevy::window::ExitCondition;
use komorebi::gpu::memory::GpuCounts;
use komorebi::gpu::readback::{try_read_texture, Image as Texels};
use komorebi_bevy::{KomorebiPlugin, KomorebiShafts};
use std::sync::{Arc, Mutex};

const W: u32 = 160;
const H: u32 = 90;

static ONE_APP_AT_A_TIME: Mutex<()> = Mutex::new(());

/// What the render world read after the last frame: the target's texels and wgpu's
/// live-object counts, and how many pipelines wait to compile. (The render world runs on
/// its own thread: the main world cannot look into it.)
#[derive(Resource, Clone, Default)]
struct Captured(Arc<Mutex<Option<(Texels, GpuCounts)>>>, Arc<std::sync::atomic::AtomicUsize>);

#[derive(Resource, Clone)]
struct Target(Handle<Image>);

/// A headless app at Komorebi's view of the avenue, rendering HDR to an image without
/// tonemapping; with `black`, every surface and the sky are black, so the frame is the
/// light Komorebi adds and nothing else.
struct Headless {
    app: App,
    camera: Entity,
    captured: Captured,
    _dir: TempDir,
}

/// A temporary folder, removed on drop.
struct TempDir(std::path::PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl Headless {
    fn new(name: &str, black: bool) -> Self {
        Self::with_target(name, black, TextureFormat::Rgba16Float)
    }

    /// The same app rendering to an image of `format`, which is also the main textures'
    /// format while the camera has no `Hdr`.
    fn with_target(name: &str, black: bool, format: TextureFormat) -> Self {
        quiet_mesa();
        let dir = TempDir(std::env::temp_dir().join(format!("komorebi-bevy-{name}-{}", std::process::id())));
        let avenue = common::export_avenue(&dir.0).unwrap_or_else(|e| panic!("exporting the avenue: {e}"));
        let mut app = App::new();
        // Pipelines compile when queued: a frame is complete once the scene is in.
        let render = bevy::render::RenderPlugin { synchronous_pipeline_compilation: true, ..default() };
        let window = WindowPlugin { primary_window: None, exit_condition: ExitCondition::DontExit, ..default() };
        let assets = AssetPlugin { file_path: dir.0.display().to_string(), ..default() };
        app.add_plugins((
            // No log subscriber: each test's app would try to install one more.
            DefaultPlugins
                .set(window)
                .set(assets)
                .set(render)
                .disable::<bevy::winit::WinitPlugin>()
                .disable::<bevy::log::LogPlugin>(),
            KomorebiPlugin,
        ));
        let clear = if black { Color::BLACK } else { Color::linear_rgb(3.0, 4.5, 7.0) };
        app.insert_resource(ClearColor(clear));
        let captured = Captured::default();
        let mut image = Image::new_target_texture(W, H, format, None);
        image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
        let target = app.world_mut().resource_mut::<Assets<Image>>().add(image);
        let render_app = app.sub_app_mut(RenderApp);
        render_app.insert_resource(captured.clone()).insert_resource(Target(target.clone()));
        render_app.add_systems(Render, read_back.in_set(RenderSystems::Cleanup));
        while app.plugins_state() == PluginsState::Adding {
            bevy::tasks::tick_global_task_pools_on_main_thread();
        }
        app.finish();
        app.cleanup();
        let world = app.world_mut();
        let assets = world.resource::<AssetServer>().clone();
        let mut commands = world.commands();
        common::spawn_scene(&mut commands, &assets, &avenue);
        let camera = commands
            .spawn((
                common::camera_bundle(&avenue, Tonemapping::None),
                DebandDither::Disabled,
                RenderTarget::Image(target.into()),
            ))
            .id();
        world.flush();
        let mut h = Headless { app, camera, captured, _dir: dir };
        h.wait_for_the_scene(black);
        h
    }

    /// Updates until the glTF's meshes are in the world and drawn, then blackens them.
    fn wait_for_the_scene(&mut self, black: bool) {
        for _ in 0..600 {
            self.app.update();
            let world = self.app.world_mut();
            let meshes = world.query::<&Mesh3d>().iter(world).count();
            if meshes > 0 {
                let world = self.app.world_mut();
                world.resource_scope(|world, materials: Mut<Assets<StandardMaterial>>| {
                    let mipped = common::mip_leaf_textures(&materials, &mut world.resource_mut::<Assets<Image>>());
                    assert!(mipped > 0, "the avenue has leaf textures");
                });
                if black {
                    let mut materials = world.resource_mut::<Assets<StandardMaterial>>();
                    for (_, m) in materials.iter_mut() {
                        // Black times the texture, alpha 1 times its alpha: the leaves keep
                        // their cut-outs in the shadow map.
                        m.base_color = Color::BLACK;
                        m.emissive = LinearRgba::BLACK;
                        m.reflectance = 0.0;
                    }
                }
                self.settle();
                return;
            }
        }
        panic!("the avenue's glTF did not load in 600 updates");
    }

    /// Updates until no pipeline has waited to compile for three frames in a row.
    fn settle(&mut self) {
        let mut idle = 0;
        for _ in 0..600 {
            self.app.update();
            let waiting = self.captured.1.load(std::sync::atomic::Ordering::SeqCst);
            idle = if waiting == 0 { idle + 1 } else { 0 };
            if idle == 3 {
                return;
            }
        }
        panic!("Bevy's pipelines did not finish compiling in 600 frames");
    }

    fn frames(&mut self, n: usize) {
        for _ in 0..n {
            self.app.update();
        }
    }

    fn set_shafts(&mut self, shafts: Option<KomorebiShafts>) {
        let mut camera = self.app.world_mut().entity_mut(self.camera);
        match shafts {
            Some(s) => camera.insert(s),
            None => camera.remove::<KomorebiShafts>(),
        };
    }

    /// The last frame's texels and counts.
    fn last(&self) -> (Texels, GpuCounts) {
        self.captured.0.lock().unwrap().clone().expect("a frame was read back")
    }
}

/// After Bevy's frame is submitted: the target's texels, and wgpu's counts.
fn read_back(
    target: Res<Target>,
    images: Res<RenderAssets<GpuImage>>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    captured: Res<Captured>,
    pipelines: Res<bevy::render::render_resource::PipelineCache>,
) {
    captured.1.store(pipelines.waiting_pipelines().count(), std::sync::atomic::Ordering::SeqCst);
    let Some(image) = images.get(&target.0) else { return };
    let device = device.wgpu_device();
    let texels = try_read_texture(device, &queue, &image.texture).unwrap_or_else(|e| panic!("readback: {e}"));
    let _ = device.poll(wgpu::PollType::wait_indefinitely());
    *captured.0.lock().unwrap() = Some((texels, GpuCounts::of(device)));
}

/// Mesa prints an error on every device creation without a runtime directory: point an
/// unset one at a private folder of this test process.
fn quiet_mesa() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("komorebi-bevy-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
}

fn luminance(t: &[f32]) -> f64 {
    (0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]) as f64
}

fn mean_luminance(img: &Texels) -> f64 {
    img.texels().map(luminance).sum::<f64>() / (img.width * img.height) as f64
}

/// Every technique the library offers renders finite values in Bevy and adds light to
/// Bevy's frame; switching between them on a running camera works each time.
#[test]
fn every_technique_renders_finite_in_bevy_and_switches_at_runtime() {
    let _one = ONE_APP_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut h = Headless::new("techniques", false);
    let (bevy_alone, _) = h.last();
    let base = mean_luminance(&bevy_alone);
    let nonfinite = bevy_alone.texels().filter(|t| !t.iter().all(|v| v.is_finite())).count();
    assert!(base > 0.0 && nonfinite == 0, "Bevy's own frame: mean {base}, {nonfinite} texels not finite");
    for name in common::techniques() {
        h.set_shafts(Some(KomorebiShafts::technique(name)));
        h.settle();
        let (img, _) = h.last();
        let nonfinite = img.texels().filter(|t| !t.iter().all(|v| v.is_finite())).count();
        assert_eq!(nonfinite, 0, "{name}: {nonfinite} texels are NaN or infinite");
        let mean = mean_luminance(&img);
        println!("{name}: mean luminance {mean:.4} against Bevy's {base:.4}");
        assert!((mean - base).abs() > 1e-3 * base, "{name} changed nothing in Bevy's frame ({mean} against {base})");
    }
    h.set_shafts(None);
    h.frames(3);
    let (img, _) = h.last();
    let back = mean_luminance(&img);
    assert!((back - base).abs() <= 1e-3 * base, "without shafts again {back} against {base}");
}

/// A camera whose `Hdr` is switched off and on again while it has shafts keeps drawing
/// them: on an 8-bit target its main textures change format (Rgba16Float and the
/// target's Rgba8UnormSrgb), and the shafts are rebuilt for the new one. (They logged a
/// format error and drew nothing until the component was added anew.)
#[test]
fn shafts_follow_the_camera_when_its_hdr_is_switched() {
    let _one = ONE_APP_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut h = Headless::with_target("hdr", false, TextureFormat::Rgba8UnormSrgb);
    let shafts = || Some(KomorebiShafts::technique("volumetric"));
    h.set_shafts(shafts());
    h.settle();
    let hdr_shafts = mean_luminance(&h.last().0);
    h.app.world_mut().entity_mut(h.camera).remove::<bevy::camera::Hdr>();
    h.settle();
    let ldr_shafts = mean_luminance(&h.last().0);
    h.set_shafts(None);
    h.frames(3);
    let ldr_alone = mean_luminance(&h.last().0);
    println!(
        "mean luminance: HDR with shafts {hdr_shafts:.4}, LDR with shafts {ldr_shafts:.4}, LDR alone {ldr_alone:.4}"
    );
    assert!(ldr_shafts > ldr_alone * 1.01, "no shafts without Hdr: {ldr_shafts} against Bevy's {ldr_alone}");
    // Back to HDR, on the view's kept state.
    h.app.world_mut().entity_mut(h.camera).insert(bevy::camera::Hdr);
    h.set_shafts(shafts());
    h.settle();
    let again = mean_luminance(&h.last().0);
    assert!((again / hdr_shafts - 1.0).abs() < 0.02, "HDR again {again} against {hdr_shafts} before");
}

/// wgpu's live-object counts as one array, to subtract.
fn counts(c: &GpuCounts) -> [isize; 11] {
    [
        c.buffers,
        c.textures,
        c.texture_views,
        c.bind_groups,
        c.pipelines,
        c.samplers,
        c.shader_modules,
        c.query_sets,
        c.buffer_bytes,
        c.texture_bytes,
        c.allocations,
    ]
}

/// How wgpu's live-object counts change over `frames` frames after a warm-up of 6.
fn drift(h: &mut Headless, frames: usize) -> [isize; 11] {
    h.frames(6);
    let (_, before) = h.last();
    h.frames(frames);
    let (img, after) = h.last();
    assert!(img.texels().all(|t| t.iter().all(|v| v.is_finite())), "the frame is finite");
    let (a, b) = (counts(&after), counts(&before));
    std::array::from_fn(|i| a[i] - b[i])
}

/// After warm-up, Komorebi allocates nothing per frame on the device: over 200 frames
/// wgpu's live-object counters move exactly as they do in Bevy's frame without it (all
/// flat but one: Bevy's own frame lowers wgpu's texture count by one per frame, with or
/// without Komorebi), for each technique in turn.
#[test]
fn after_warm_up_wgpus_counters_stay_flat_over_200_frames() {
    let _one = ONE_APP_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut h = Headless::new("counters", false);
    let _ = drift(&mut h, 200);
    let bevy_alone = drift(&mut h, 200);
    println!("Bevy alone over 200 frames: {bevy_alone:?}");
    for name in ["volumetric", "froxel"] {
        h.set_shafts(Some(KomorebiShafts::technique(name)));
        let with = drift(&mut h, 200);
        println!("{name} over 200 frames: {with:?}");
        assert_eq!(with, bevy_alone, "{name}: wgpu's live objects moved otherwise than in Bevy's own frame");
    }
}

/// The in-scatter of Komorebi's own renderer for `technique` on the avenue at W × H, with
/// `options`' volumetric parameters.
fn own_inscatter(technique: &str, shafts: &KomorebiShafts) -> Texels {
    let mut settings = komorebi::Settings { technique: technique.into(), ..Default::default() };
    settings.volumetric = shafts.options.volumetric.clone();
    settings.camera.far = shafts.sky_distance_m;
    let mut own = komorebi::headless::Headless::new(&settings, W, H).unwrap_or_else(|e| panic!("{e}"));
    own.render_frames(4).unwrap_or_else(|e| panic!("{e}"));
    let added = own.renderer.buffers().into_iter().find(|(n, _)| *n == "inscatter").expect("the added in-scatter");
    try_read_texture(&own.ctx.device, &own.ctx.queue, added.1).unwrap_or_else(|e| panic!("{e}"))
}

/// Komorebi's ray-marched techniques in Bevy against Komorebi's own renderer, on the
/// exported avenue at the same view, sun, medium and shadow resolution: the in-scatter
/// (Bevy's surfaces and sky black, so the frame is the added light alone) agrees within
/// 5% mean relative difference, texel by texel. Bevy's shadow map is its own cascade fit,
/// not Komorebi's; its leaves get Komorebi's mip chain ([`common::mip_leaf_textures`]).
#[test]
fn ray_marched_shafts_in_bevy_add_the_in_scatter_of_komorebis_own_renderer() {
    let _one = ONE_APP_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut h = Headless::new("compare", true);
    for technique in ["volumetric", "epipolar"] {
        let mut shafts = KomorebiShafts::technique(technique);
        shafts.options.volumetric.temporal = false;
        h.set_shafts(Some(shafts.clone()));
        h.settle();
        let (bevy, _) = h.last();
        let reference = own_inscatter(technique, &shafts);
        let (mut diff, mut sum) = (0.0, 0.0);
        for (a, b) in bevy.texels().zip(reference.texels()) {
            diff += (luminance(a) - luminance(b)).abs();
            sum += luminance(b);
        }
        let (bevy_mean, own_mean) = (mean_luminance(&bevy), mean_luminance(&reference));
        let e = diff / sum;
        println!(
            "{technique}: in-scatter in Bevy {bevy_mean:.4}, in Komorebi {own_mean:.4}; Σ|Δ|/Σ = {:.2}%",
            100.0 * e
        );
        assert!(sum > 0.0, "{technique}: Komorebi's own renderer added light");
        assert!(e < 0.05, "{technique}: the in-scatter differs by {:.2}% texel by texel", 100.0 * e);
    }
}
