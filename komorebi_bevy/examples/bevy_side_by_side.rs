//! Bevy's `VolumetricFog` beside a Komorebi technique on the same scene: two cameras at
//! one view render the avenue to two images, shown side by side by a third camera, with
//! both passes' GPU times (Bevy's `RenderDiagnosticsPlugin`) in the log and the title.
//!
//! `cargo run --release -p komorebi_bevy --example bevy_side_by_side [-- TECHNIQUE [full] [OUT.png]]`
//! (default `volumetric`). Both march 64 steps; Komorebi's march runs at its default half
//! resolution, or with `full` at full resolution without temporal accumulation, as Bevy's
//! fog does. With `OUT.png` it saves the window there after 20 s and exits.

mod common;

use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::diagnostic::DiagnosticsStore;
use bevy::light::{FogVolume, VolumetricFog};
use bevy::prelude::*;
use bevy::render::diagnostic::RenderDiagnosticsPlugin;
use bevy::render::render_resource::{TextureFormat, TextureUsages};
use komorebi_bevy::KomorebiShafts;

/// Each image's size, texels.
const SIZE: UVec2 = UVec2::new(640, 360);
/// Ray-march steps of both.
const STEPS: u32 = 64;

fn main() -> AppExit {
    let technique = std::env::args().nth(1).unwrap_or_else(|| "volumetric".into());
    if !common::techniques().contains(&technique.as_str()) {
        eprintln!("bevy_side_by_side: unknown technique `{technique}`; one of: {}", common::techniques().join(", "));
        return AppExit::error();
    }
    let mut app = match common::example_app("bevy_side_by_side") {
        Ok(app) => app,
        Err(exit) => return exit,
    };
    app.add_plugins(RenderDiagnosticsPlugin)
        .insert_resource(Technique(technique, std::env::args().any(|a| a == "full")))
        .insert_resource(ScreenshotTo(std::env::args().skip(1).find(|a| a.ends_with(".png"))))
        .add_systems(Startup, setup)
        .add_systems(Update, (report_times, screenshot))
        .run()
}

/// The technique on the right, and whether it marches at full resolution.
#[derive(Resource)]
struct Technique(String, bool);

/// An HDR image a camera renders into and a quad shows.
fn target(images: &mut Assets<Image>) -> Handle<Image> {
    let mut image = Image::new_target_texture(SIZE.x, SIZE.y, TextureFormat::Rgba16Float, None);
    image.texture_descriptor.usage |= TextureUsages::TEXTURE_BINDING;
    images.add(image)
}

fn setup(
    mut commands: Commands,
    assets: Res<AssetServer>,
    avenue: Res<common::Avenue>,
    technique: Res<Technique>,
    mut images: ResMut<Assets<Image>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    common::spawn_scene(&mut commands, &assets, &avenue);
    // Bevy's fog fills a box around the avenue with Komorebi's medium.
    let medium = komorebi::ShaftOptions::default().medium;
    let scattering = medium.beta_mie.max_element() + medium.beta_rayleigh.max_element();
    commands.spawn((
        FogVolume {
            density_factor: scattering,
            scattering: 1.0,
            absorption: 0.0,
            scattering_asymmetry: medium.mie_g,
            ..default()
        },
        Transform::from_xyz(0.0, 15.0, 0.0).with_scale(Vec3::new(120.0, 30.0, 160.0)),
    ));
    let (fog_image, komorebi_image) = (target(&mut images), target(&mut images));
    commands.spawn((
        common::camera_bundle(&avenue, Tonemapping::AcesFitted),
        RenderTarget::Image(fog_image.clone().into()),
        VolumetricFog { step_count: STEPS, ambient_intensity: 0.0, ..default() },
    ));
    let mut shafts = KomorebiShafts::technique(&technique.0);
    shafts.options.volumetric.samples = STEPS;
    if technique.1 {
        shafts.options.volumetric.resolution_scale = 1.0;
        shafts.options.volumetric.temporal = false;
    }
    commands.spawn((
        common::camera_bundle(&avenue, Tonemapping::AcesFitted),
        RenderTarget::Image(komorebi_image.clone().into()),
        shafts,
    ));
    // The window's camera shows the two images, already tonemapped: no tonemapping of its
    // own (its default needs lookup tables this build leaves out), a black background,
    // 2.1 units across the default 1280-pixel window.
    commands.spawn((
        Camera3d::default(),
        Camera { order: 1, clear_color: ClearColorConfig::Custom(Color::BLACK), ..default() },
        Tonemapping::None,
        bevy::core_pipeline::tonemapping::DebandDither::Disabled,
        Projection::Orthographic(OrthographicProjection {
            scale: 2.1 / 1280.0,
            ..OrthographicProjection::default_3d()
        }),
        Transform::from_xyz(0.0, 0.0, 5.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    let quad = meshes.add(Rectangle::new(1.0, SIZE.y as f32 / SIZE.x as f32));
    for (x, image) in [(-0.51, fog_image), (0.51, komorebi_image)] {
        let material = materials.add(StandardMaterial { base_color_texture: Some(image), unlit: true, ..default() });
        commands.spawn((Mesh3d(quad.clone()), MeshMaterial3d(material), Transform::from_xyz(x, 0.0, 0.0)));
    }
}

/// Where to save the window, if anywhere.
#[derive(Resource)]
struct ScreenshotTo(Option<String>);

/// Saves the window once, 20 s in, then exits.
fn screenshot(
    mut commands: Commands,
    time: Res<Time>,
    mut to: ResMut<ScreenshotTo>,
    mut exit_at: Local<Option<f32>>,
    mut exit: MessageWriter<AppExit>,
) {
    use bevy::render::view::screenshot::{save_to_disk, Screenshot};
    if exit_at.is_some_and(|t| time.elapsed_secs() > t) {
        exit.write(AppExit::Success);
    }
    if time.elapsed_secs() < 20.0 {
        return;
    }
    if let Some(path) = to.0.take() {
        commands.spawn(Screenshot::primary_window()).observe(save_to_disk(path));
        *exit_at = Some(time.elapsed_secs() + 3.0);
    }
}

/// Both passes' GPU times, once a second.
fn report_times(
    store: Res<DiagnosticsStore>,
    time: Res<Time>,
    technique: Res<Technique>,
    mut last: Local<f32>,
    mut windows: Query<&mut Window>,
) {
    if time.elapsed_secs() - *last < 1.0 {
        return;
    }
    *last = time.elapsed_secs();
    let ms = |name: &str| {
        let path = bevy::diagnostic::DiagnosticPath::new(format!("render/{name}/elapsed_gpu"));
        store.get(&path).and_then(|d| d.smoothed()).map_or("–".into(), |v| format!("{v:.2} ms"))
    };
    let line = format!(
        "Bevy VolumetricFog (left) {} | Komorebi {} (right) {}",
        ms("volumetric_lighting"),
        technique.0,
        ms(komorebi_bevy::render::DIAGNOSTIC_NAME)
    );
    info!("{line}");
    for mut w in &mut windows {
        w.title = line.clone();
    }
}
