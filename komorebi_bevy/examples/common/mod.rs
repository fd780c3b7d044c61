//! Komorebi's avenue in Bevy, shared by the examples and the tests: the scene exported to
//! glTF by Komorebi (`komorebi export-scene` does the same), loaded by Bevy's glTF loader,
//! seen from Komorebi's default camera and lit by Komorebi's sun, in Komorebi's units.
//!
//! Units: Bevy's lights are in lux; Komorebi's HDR unit is 1 kcd/m² and its sunlight is in
//! klx. An exposure of exactly 1/1000 (`EV100`) makes one Bevy HDR unit one of Komorebi's,
//! so the same sun gives the same shafts.

#![allow(dead_code)] // Each example and test uses its own part.

use bevy::camera::{Exposure, Hdr};
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::gltf::GltfLoaderSettings;
use bevy::light::{CascadeShadowConfigBuilder, DirectionalLightShadowMap};
use bevy::prelude::*;
use std::path::{Path, PathBuf};

/// ev100 with exposure 2^−ev100 / 1.2 = 1/1000: lux in, Komorebi's HDR units out.
pub const EV100: f32 = 9.702_708;

/// Komorebi's default avenue, as Bevy needs it.
#[derive(Resource)]
pub struct Avenue {
    /// The folder holding `avenue.glb`, Bevy's asset root.
    pub dir: PathBuf,
    /// Komorebi's default camera as a Bevy transform.
    pub camera: Transform,
    /// Its vertical field of view, radians, and near plane, metres.
    pub fov_y_rad: f32,
    pub near: f32,
    /// Unit vector toward the sun (Bevy's glam).
    pub to_sun: Vec3,
    /// The sunlight reaching the avenue, lux per channel (Komorebi's klx × 1000).
    pub sun_lux: Vec3,
    /// Komorebi's settings the avenue was exported from.
    pub settings: komorebi::Settings,
}

/// Writes Komorebi's avenue (default settings) to `dir/avenue.glb`.
pub fn export_avenue(dir: &Path) -> Result<Avenue, String> {
    let settings = komorebi::Settings::default();
    let scene = komorebi::scene::Scene::build(&settings.scene).map_err(|e| e.to_string())?;
    let camera = komorebi::scene::Camera::from_settings(&settings.camera, 16, 9);
    let glb = komorebi::scene::gltf_export::to_glb(&scene, &camera);
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("avenue.glb");
    komorebi::output::write_atomic(&path, |tmp| std::fs::write(tmp, &glb).map_err(|e| e.to_string()))
        .map_err(|e| e.to_string())?;
    let v = |v: glam::Vec3| Vec3::from_array(v.to_array());
    let sun = komorebi::scene::Sun::from_settings(&settings.sun);
    let a = &settings.atmosphere;
    let transmittance = komorebi::atmosphere::sunlight::sun_transmittance(a, sun.elevation_deg as f64).as_vec3();
    let sun_klx = transmittance * a.sun_intensity * sun.above_horizon();
    let (eye, target) = (v(camera.position), v(camera.target()));
    Ok(Avenue {
        dir: dir.to_path_buf(),
        camera: Transform::from_translation(eye).looking_at(target, Vec3::Y),
        fov_y_rad: camera.fov_y_rad,
        near: camera.near,
        to_sun: v(sun.direction()),
        sun_lux: v(sun_klx) * 1000.0,
        settings,
    })
}

/// Spawns the avenue's meshes (not its glTF camera) and its sun, with one shadow cascade
/// over Komorebi's `shadow.max_distance`, as Komorebi's own renderer has by default.
pub fn spawn_scene(commands: &mut Commands, assets: &AssetServer, avenue: &Avenue) {
    let scene = assets
        .load_builder()
        .with_settings(|s: &mut GltfLoaderSettings| {
            s.load_cameras = false;
            s.load_lights = false;
        })
        .load(GltfAssetLabel::Scene(0).from_asset("avenue.glb"));
    commands.spawn(WorldAssetRoot(scene));
    let lux = avenue.sun_lux;
    let illuminance = lux.max_element();
    commands.spawn((
        DirectionalLight {
            color: Color::linear_rgb(lux.x / illuminance, lux.y / illuminance, lux.z / illuminance),
            illuminance,
            shadow_maps_enabled: true,
            ..default()
        },
        // Bevy's own fog scatters only lights marked volumetric (bevy_side_by_side).
        bevy::light::VolumetricLight,
        Transform::default().looking_to(-avenue.to_sun, Vec3::Y),
        CascadeShadowConfigBuilder {
            num_cascades: 1,
            maximum_distance: avenue.settings.shadow.max_distance,
            ..default()
        }
        .build(),
    ));
    commands.insert_resource(DirectionalLightShadowMap { size: avenue.settings.shadow.resolution as usize });
    commands.insert_resource(GlobalAmbientLight { brightness: 0.0, ..default() });
}

/// Gives the avenue's alpha-masked (leaf) textures the coverage-preserving mip chain
/// Komorebi's own renderer filters them with. Bevy's glTF loader makes no mip chain, so
/// its shadow pass would test the leaves' level-0 alpha at every distance, which lets
/// about a quarter more sunlight through the canopy of the avenue than Komorebi's
/// renderer does. Returns how many images it gave a chain (0 until the glTF is loaded).
pub fn mip_leaf_textures(materials: &Assets<StandardMaterial>, images: &mut Assets<Image>) -> usize {
    let size = komorebi::scene::textures::SIZE;
    let mut done = 0;
    for (_, m) in materials.iter() {
        let (AlphaMode::Mask(_), Some(handle)) = (m.alpha_mode, &m.base_color_texture) else { continue };
        let Some(mut image) = images.get_mut(handle) else { continue };
        let d = &image.texture_descriptor;
        if d.mip_level_count != 1
            || (d.size.width, d.size.height) != (size, size)
            || d.format.block_copy_size(None) != Some(4)
        {
            continue;
        }
        let Some(level0) = image.data.as_ref().map(|b| b.as_chunks::<4>().0.to_vec()) else {
            continue;
        };
        let set = komorebi::scene::textures::generate_with(&[level0]);
        let chain = set.layers.last().expect("the imported layer");
        image.texture_descriptor.mip_level_count = chain.len() as u32;
        image.data = Some(chain.iter().flatten().flatten().copied().collect());
        done += 1;
    }
    done
}

/// An app for an example: the avenue exported to a temporary folder that is Bevy's asset
/// root, Bevy's default plugins with Komorebi's, a sky-blue clear colour, the avenue as a
/// resource, and the leaves' mip chains once the glTF is in. A failed export is printed,
/// naming the example, and is the exit status.
pub fn example_app(example: &str) -> Result<App, AppExit> {
    let dir = std::env::temp_dir().join("komorebi-bevy-avenue");
    let avenue = export_avenue(&dir).map_err(|e| {
        eprintln!("{example}: could not export the avenue: {e}");
        AppExit::error()
    })?;
    let mut app = App::new();
    let assets = AssetPlugin { file_path: dir.display().to_string(), ..default() };
    app.add_plugins((DefaultPlugins.set(assets), komorebi_bevy::KomorebiPlugin))
        .insert_resource(ClearColor(Color::linear_rgb(3.0, 4.5, 7.0)))
        .insert_resource(avenue)
        .add_systems(Update, mip_leaves_once);
    Ok(app)
}

/// [`mip_leaf_textures`] once, when the glTF's leaf textures are in.
fn mip_leaves_once(mut done: Local<bool>, materials: Res<Assets<StandardMaterial>>, mut images: ResMut<Assets<Image>>) {
    if !*done {
        *done = mip_leaf_textures(&materials, &mut images) > 0;
    }
}

/// A camera at Komorebi's view: HDR, no MSAA (Komorebi reads single-sampled depth),
/// Komorebi's exposure, and `tonemapping` (one without lookup tables: `AcesFitted` to
/// look at, `None` to measure).
pub fn camera_bundle(avenue: &Avenue, tonemapping: Tonemapping) -> impl Bundle {
    (
        Camera3d::default(),
        Hdr,
        Msaa::Off,
        Exposure { ev100: EV100 },
        tonemapping,
        Projection::Perspective(PerspectiveProjection { fov: avenue.fov_y_rad, near: avenue.near, ..default() }),
        avenue.camera,
    )
}

/// The libraries' techniques, in Komorebi's registry order.
pub fn techniques() -> Vec<&'static str> {
    komorebi::shafts::registry::REGISTRY.iter().filter(|e| e.library).map(|e| e.name).collect()
}
