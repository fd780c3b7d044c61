//! No NaN or Inf anywhere (#16 §2): every registered technique, at 32×18, over every
//! sun elevation the issue names, twelve camera yaws, three pitches, the views along and
//! away from the sun, cameras in odd places and the field of view's range ends. Every
//! buffer `--dump-buffers` writes is read back and checked.

mod common;

use common::{all_finite, settings, techniques};
use glam::Vec3;
use komorebi::gpu::readback::{read_texture, Image};
use komorebi::headless::Headless;
use komorebi::Settings;

const ELEVATIONS_DEG: [f32; 9] = [-10.0, -1.0, 0.0, 0.26, 1.0, 5.0, 30.0, 60.0, 90.0];
const YAWS: usize = 12;
/// Pitches straight up, level and straight down, degrees.
const PITCHES_DEG: [f32; 3] = [90.0, 0.0, -90.0];

/// Every buffer `--dump-buffers` writes for the last frame, by name.
fn dumped_buffers(h: &Headless) -> Vec<(String, Image)> {
    let (device, queue) = (&h.ctx.device, &h.ctx.queue);
    let mut out = vec![
        ("color".to_string(), h.read_hdr()),
        ("output".to_string(), h.read_ldr()),
        ("depth".to_string(), h.read_linear_depth()),
        ("sun_visibility".to_string(), h.read_sun_visibility()),
        ("shadow_map".to_string(), h.read_shadow_map()),
    ];
    for (name, texture) in h.renderer.buffers() {
        out.push((name.to_string(), read_texture(device, queue, texture)));
    }
    if let Some(t) = h.renderer.technique() {
        out.extend(t.derived(device, queue).into_iter().map(|d| (d.name.to_string(), d.image)));
    }
    out
}

/// A unit direction from a yaw and pitch in degrees (yaw 0 looks down −Z).
fn direction(yaw_deg: f32, pitch_deg: f32) -> Vec3 {
    let (yaw, pitch) = (yaw_deg.to_radians(), pitch_deg.to_radians());
    Vec3::new(yaw.sin() * pitch.cos(), pitch.sin(), -yaw.cos() * pitch.cos())
}

/// One view: the camera's position and look direction, and the field of view.
struct View {
    what: String,
    position: Vec3,
    forward: Vec3,
    fov_deg: f32,
}

/// Renders `view` under `elevation_deg` and checks every buffer; the failure names both.
/// Returns how many buffers were checked.
fn check(h: &mut Headless, base: &Settings, elevation_deg: f32, view: &View) -> usize {
    let mut s = base.clone();
    s.sun.elevation_deg = elevation_deg;
    s.camera.position = view.position.to_array();
    s.camera.target = (view.position + view.forward).to_array();
    s.camera.fov_deg = view.fov_deg;
    s.validate().unwrap_or_else(|e| panic!("{}: {e}", view.what));
    let modes = format!("froxel.shadow {:?}, epipolar.march {:?}", s.froxel.shadow, s.epipolar.march);
    let case = format!("{} ({modes}) with the sun at {elevation_deg}°, {}", s.technique, view.what);
    h.set_settings(&s).unwrap_or_else(|e| panic!("{case}: {e}"));
    h.render().unwrap_or_else(|e| panic!("{case}: {e}"));
    let buffers = dumped_buffers(h);
    for (name, img) in &buffers {
        assert!(all_finite(img), "{case}: `{name}` has NaN or Inf");
    }
    buffers.len()
}

/// The sun's direction (toward it) for an elevation, at the settings' azimuth.
fn toward_sun(s: &Settings, elevation_deg: f32) -> Vec3 {
    let mut s = s.clone();
    s.sun.elevation_deg = elevation_deg;
    komorebi::scene::Sun::from_settings(&s.sun).direction()
}

/// The views every sun elevation is checked with.
fn views(h: &Headless, base: &Settings, elevation_deg: f32) -> Vec<View> {
    let eye = Vec3::from(base.camera.position);
    let fov = base.camera.fov_deg;
    let mut views = Vec::new();
    for yaw in 0..YAWS {
        let yaw_deg = yaw as f32 * 360.0 / YAWS as f32;
        for pitch in PITCHES_DEG {
            let what = format!("yaw {yaw_deg}°, pitch {pitch}°");
            views.push(View { what, position: eye, forward: direction(yaw_deg, pitch), fov_deg: fov });
        }
    }
    let sun = toward_sun(base, elevation_deg);
    views.push(View { what: "looking at the sun".into(), position: eye, forward: sun, fov_deg: fov });
    views.push(View { what: "looking away from the sun".into(), position: eye, forward: -sun, fov_deg: fov });
    let scene = &h.renderer.scene;
    let trunk = scene.capsules.first().map_or(eye, |c| (c.a + c.b) * 0.5);
    let outside = scene.bounds.max + Vec3::splat(50.0);
    let level = direction(30.0, 0.0);
    for (what, position) in [("below the ground", Vec3::new(eye.x, -2.0, eye.z)), ("inside a trunk", trunk)] {
        views.push(View { what: what.into(), position, forward: level, fov_deg: fov });
    }
    let inward = (Vec3::from(base.camera.position) - outside).normalize();
    views.push(View { what: "outside the scene's bounds".into(), position: outside, forward: inward, fov_deg: fov });
    for fov_deg in [5.0, 150.0] {
        views.push(View { what: format!("fov {fov_deg}°"), position: eye, forward: sun, fov_deg });
    }
    views
}

#[test]
fn no_technique_shows_nan_or_inf_for_any_sun_or_view() {
    // Small shadow maps, canopies and froxel grids keep ~2,000 frames within a few minutes
    // on lavapipe (the default 160×90×64 grid takes 1.6 s a frame there, at any image
    // size); the sun's disk is on in the shadows and the march, the costliest and most
    // divided path.
    let overrides = [
        "shadow.resolution=256",
        "froxel.grid=[32, 18, 32]",
        "scene.leaves_per_tree=120",
        "volumetric.soft_shadows=true",
        "epipolar.slices=64",
        "epipolar.samples_per_slice=64",
    ];
    // Every technique at its defaults, and the modes with code of their own: the
    // prefiltered froxel map's bound and the stochastic epipolar march.
    let mut cases: Vec<Vec<String>> = techniques().into_iter().map(|t| vec![format!("technique={t}")]).collect();
    cases.push(vec!["technique=froxel".into(), "froxel.shadow=prefiltered".into()]);
    cases.push(vec!["technique=epipolar".into(), "epipolar.march=stochastic".into()]);
    let (mut frames, mut buffers) = (0, 0);
    for case in &cases {
        let case: Vec<&str> = case.iter().map(String::as_str).collect();
        let base = settings(&[&overrides[..], &case[..]].concat());
        let mut h = common::open(&base, 32, 18);
        for elevation_deg in ELEVATIONS_DEG {
            for view in views(&h, &base, elevation_deg) {
                buffers += check(&mut h, &base, elevation_deg, &view);
                frames += 1;
            }
        }
    }
    println!("{frames} frames, {buffers} buffers checked");
    assert!(frames >= cases.len() * ELEVATIONS_DEG.len() * (YAWS * PITCHES_DEG.len() + 7));
}

/// Height fog at its extremes (#17): a 0.1 m and a 10 km scale height, the camera inside
/// the dense layer below its base, and the sun on the horizon, in every technique.
#[test]
fn height_fog_at_its_extremes_shows_no_nan_or_inf() {
    let cases = [
        ["atmosphere.haze_height_m=0.1", "atmosphere.haze_base_m=0", "sun.elevation_deg=20"],
        ["atmosphere.haze_height_m=10000", "atmosphere.haze_base_m=0", "sun.elevation_deg=20"],
        ["atmosphere.haze_height_m=2", "atmosphere.haze_base_m=5", "sun.elevation_deg=0"],
        ["atmosphere.haze_height_m=0.1", "atmosphere.haze_base_m=-3", "sun.elevation_deg=0.26"],
    ];
    for technique in techniques() {
        for case in cases {
            let t = format!("technique={technique}");
            let small = [
                "atmosphere.haze=0.5",
                "shadow.resolution=256",
                "scene.leaves_per_tree=100",
                "froxel.grid=[32, 18, 32]",
            ];
            let o = [&case[..], &small[..], &[t.as_str()]].concat();
            let mut h = common::open(&settings(&o), 32, 18);
            h.render().unwrap_or_else(|e| panic!("{o:?}: {e}"));
            for (name, img) in dumped_buffers(&h) {
                assert!(all_finite(&img), "{o:?}: `{name}` has NaN or Inf");
            }
        }
    }
}
