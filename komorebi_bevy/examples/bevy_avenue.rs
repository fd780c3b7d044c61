//! Komorebi's avenue in Bevy: the scene exported to glTF by Komorebi and loaded by Bevy,
//! lit by Komorebi's sun with Bevy's shadow map, and Komorebi's shafts on Bevy's camera.
//!
//! Keys 1–4 pick the technique in Komorebi's registry order (radial-blur, volumetric,
//! epipolar, froxel), 0 turns the shafts off.
//! `cargo run --release -p komorebi_bevy --example bevy_avenue`

mod common;

use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use komorebi_bevy::KomorebiShafts;

fn main() -> AppExit {
    match common::example_app("bevy_avenue") {
        Ok(mut app) => app.add_systems(Startup, setup).add_systems(Update, switch_technique).run(),
        Err(exit) => exit,
    }
}

fn setup(mut commands: Commands, assets: Res<AssetServer>, avenue: Res<common::Avenue>) {
    common::spawn_scene(&mut commands, &assets, &avenue);
    commands.spawn((common::camera_bundle(&avenue, Tonemapping::AcesFitted), KomorebiShafts::technique("volumetric")));
    info!("keys 1–4: {}; 0: off", common::techniques().join(", "));
}

fn switch_technique(
    keys: Res<ButtonInput<KeyCode>>,
    mut commands: Commands,
    mut cameras: Query<(Entity, Option<&mut KomorebiShafts>), With<Camera3d>>,
) {
    const KEYS: [KeyCode; 4] = [KeyCode::Digit1, KeyCode::Digit2, KeyCode::Digit3, KeyCode::Digit4];
    let techniques = common::techniques();
    for (entity, shafts) in &mut cameras {
        if keys.just_pressed(KeyCode::Digit0) {
            commands.entity(entity).remove::<KomorebiShafts>();
            info!("shafts off");
        }
        let Some(name) = KEYS.iter().zip(&techniques).find(|(k, _)| keys.just_pressed(**k)).map(|(_, n)| *n) else {
            continue;
        };
        match shafts {
            Some(mut s) => s.options.technique = name.into(),
            None => {
                commands.entity(entity).insert(KomorebiShafts::technique(name));
            }
        }
        info!("technique: {name}");
    }
}
