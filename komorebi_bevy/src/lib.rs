//! Komorebi's light-shaft techniques on a Bevy 0.20 camera.
//!
//! Bevy 0.20.1 and Komorebi share wgpu 30.0.2, so Komorebi's library ([`LightShafts`])
//! runs inside Bevy's frame on Bevy's own device, encoder and textures: after the main
//! pass (and Bevy's own `VolumetricFog`), before tonemapping, it reads the view's HDR
//! colour, depth, matrices and exposure and the sun's cascaded shadow map, and writes
//! L = L₀·T + L_in into the view's other main texture.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use komorebi_bevy::{KomorebiPlugin, KomorebiShafts};
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, KomorebiPlugin))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         // Komorebi reads single-sampled depth: no MSAA on its cameras.
//!         commands.spawn((Camera3d::default(), bevy::camera::Hdr, Msaa::Off, KomorebiShafts::technique("volumetric")));
//!         commands.spawn((DirectionalLight { shadow_maps_enabled: true, ..default() },
//!                         Transform::from_xyz(1.0, 1.0, 1.0).looking_at(Vec3::ZERO, Vec3::Y)));
//!     })
//!     .run();
//! ```
//!
//! What it needs of the camera, and why:
//! - `Msaa::Off`: Bevy's default 4× MSAA makes the depth texture multisampled, and
//!   Komorebi's passes load single depth texels. A multisampled camera draws no shafts
//!   and logs an error naming `Msaa::Off`.
//! - `Hdr` (recommended): the shafts are added in linear HDR before tonemapping; without
//!   it the main texture is 8-bit sRGB and bright shafts clip.
//! - A perspective projection: Bevy's is infinite reversed Z, read as
//!   [`komorebi::DepthConvention::ReversedInfinite`]; sky pixels lie at
//!   [`KomorebiShafts::sky_distance_m`].
//! - A `DirectionalLight` with shadows: its cascades (up to
//!   [`komorebi::frame::MAX_CASCADES`]) are Komorebi's cascades, read from Bevy's
//!   reversed-Z depth array with each cascade's `clip_from_world` and far bound.
//!
//! The plugin adds `TEXTURE_BINDING` to the camera's depth texture usages, as Bevy's own
//! fog does. Komorebi's pass is timed in Bevy's render diagnostics as
//! [`render::DIAGNOSTIC_NAME`] (with `RenderDiagnosticsPlugin`).

pub mod inputs;
pub mod render;

use bevy::core_pipeline::schedule::Core3d;
use bevy::core_pipeline::Core3dSystems;
use bevy::prelude::*;
use bevy::render::extract_component::{ExtractComponent, ExtractComponentPlugin};
use bevy::render::render_resource::TextureUsages;
use bevy::render::{Render, RenderApp, RenderSystems};
pub use komorebi::{LightShafts, ShaftOptions};

/// Komorebi's light shafts on this camera: the technique and its parameters. Change it
/// at any time: a new technique builds its passes on the next frame, other options take
/// effect on the next frame.
#[derive(Component, Clone, Debug, PartialEq, ExtractComponent)]
#[extract_component_filter(With<Camera3d>)]
#[extract_app(RenderApp)]
pub struct KomorebiShafts {
    /// The technique (`volumetric`, `epipolar`, `froxel` or `radial-blur`) and its
    /// parameters, with the units and ranges of Komorebi's settings.
    pub options: ShaftOptions,
    /// Where sky pixels are taken to lie, metres: Bevy's projection has no far plane.
    /// Default 1000; it must exceed the camera's near plane.
    pub sky_distance_m: f32,
}

impl Default for KomorebiShafts {
    fn default() -> Self {
        KomorebiShafts { options: ShaftOptions::default(), sky_distance_m: 1000.0 }
    }
}

impl KomorebiShafts {
    /// A registered technique with Komorebi's default parameters.
    pub fn technique(name: &str) -> Self {
        KomorebiShafts { options: ShaftOptions { technique: name.into(), ..default() }, ..default() }
    }
}

/// Adds Komorebi's pass to every camera with a [`KomorebiShafts`].
pub struct KomorebiPlugin;

impl Plugin for KomorebiPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(ExtractComponentPlugin::<KomorebiShafts>::default())
            .add_systems(PostUpdate, depth_texture_binding);
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .init_resource::<render::KomorebiViews>()
            .add_systems(Render, render::forget_removed_views.in_set(RenderSystems::Cleanup))
            .add_systems(Core3d, render::komorebi_pass.in_set(Core3dSystems::EarlyPostProcess));
    }
}

/// Komorebi reads the camera's depth: add `TEXTURE_BINDING` to its depth texture, as
/// Bevy's volumetric fog does (only when missing, so the camera is not marked changed).
fn depth_texture_binding(mut cameras: Query<&mut Camera3d, With<KomorebiShafts>>) {
    for mut camera in &mut cameras {
        let usages = TextureUsages::from_bits_truncate(camera.depth_texture_usages.0);
        if !usages.contains(TextureUsages::TEXTURE_BINDING) {
            camera.depth_texture_usages.0 |= TextureUsages::TEXTURE_BINDING.bits();
        }
    }
}
