//! The shadow map is redrawn only when something it depends on changed, and reusing it
//! changes nothing in the image.

mod common;

use common::*;
use komorebi::gpu::readback::Image;
use komorebi::headless::Headless;

const BASE: [&str; 2] = ["shadow.resolution=512", "scene.leaves_per_tree=300"];

fn frame(h: &mut Headless) -> (Image, bool) {
    h.render().unwrap();
    (h.read_ldr(), h.renderer.shadow_cached)
}

fn with(h: &Headless, key: &str, value: &str) -> komorebi::Settings {
    h.renderer.settings.with_override(key, value).unwrap()
}

#[test]
fn a_static_view_renders_bit_identically_with_the_cache_on_and_off() {
    let mut on = headless(&BASE, 160, 90);
    let mut off = headless(&[&BASE[..], &["shadow.cache=false"]].concat(), 160, 90);
    for i in 0..4 {
        let ((a, cached), (b, redrawn_cached)) = (frame(&mut on), frame(&mut off));
        assert_eq!(cached, i > 0, "frame {i}: only the first frame draws the map");
        assert!(!redrawn_cached, "with the cache off every frame draws the map");
        assert_eq!(a.data, b.data, "frame {i}: the cached map changed the image");
    }
}

#[test]
fn the_sun_swaying_leaves_and_a_moved_fit_redraw_the_map() {
    let mut h = headless(&BASE, 160, 90);
    frame(&mut h);
    let before = h.read_shadow_map();
    // Time passing with still leaves reuses the map.
    h.renderer.time_s = 1.0;
    assert!(frame(&mut h).1, "still leaves: the map is reused");
    // The sun moves: redrawn, and different.
    h.set_settings(&with(&h, "sun.elevation_deg", "24")).unwrap();
    assert!(!frame(&mut h).1, "a new sun must redraw the map");
    assert_ne!(h.read_shadow_map().data, before.data);
    // Wind: every new time redraws.
    h.renderer.wind = 1.0;
    assert!(!frame(&mut h).1);
    assert!(frame(&mut h).1, "the same wind time: reused");
    h.renderer.time_s = 1.5;
    let swayed = h.read_shadow_map();
    assert!(!frame(&mut h).1, "the leaves moved: redrawn");
    assert_ne!(h.read_shadow_map().data, swayed.data, "swaying leaves move their shadows");
    h.renderer.wind = 0.0;
    frame(&mut h);
    // A camera step far below a texel keeps the fit; a long move changes it.
    let p = h.renderer.settings.camera.position;
    h.set_settings(&with(&h, "camera.position", &format!("[{}, {}, {}]", p[0] + 1e-4, p[1], p[2]))).unwrap();
    assert!(frame(&mut h).1, "a sub-texel camera step reuses the map");
    h.set_settings(&with(&h, "camera.position", "[0.4, 30.0, 60.0]")).unwrap();
    assert!(!frame(&mut h).1, "a camera far away moves the fit: redrawn");
}

#[test]
fn no_stale_shadows_after_new_settings_or_a_new_scene() {
    let mut h = headless(&BASE, 160, 90);
    frame(&mut h);
    for (key, value) in [("scene.seed", "11"), ("shadow.resolution", "1024"), ("shadow.max_distance", "40")] {
        let s = with(&h, key, value);
        h.set_settings(&s).unwrap();
        let (image, cached) = frame(&mut h);
        let mut fresh = common::open(&s, 160, 90);
        let (expected, _) = frame(&mut fresh);
        assert!(!cached, "{key}: the map must be redrawn");
        assert_eq!(h.read_shadow_map().data, fresh.read_shadow_map().data, "{key}: a stale shadow map");
        assert_eq!(image.data, expected.data, "{key}: the frame differs from a fresh renderer's");
    }
}

/// A shadowed spot over the avenue: `lights=[…]` at height `y`.
fn spot_at(y: f32) -> String {
    format!(
        "lights=[{{kind=\"spot\", position=[0, {y}, 6], direction=[0, -1, -0.3], intensity_cd=2e6, range_m=100, \
         inner_deg=25, outer_deg=35, color=[1, 1, 1], shadows=true}}]"
    )
}

#[test]
fn a_shadowed_spots_map_is_reused_until_the_light_or_the_leaves_move() {
    let spot = spot_at(7.0);
    let base: Vec<&str> =
        BASE.iter().copied().chain(["sun.elevation_deg=-10", "technique=volumetric", &spot]).collect();
    let mut on = headless(&base, 160, 90);
    let mut off = headless(&[&base[..], &["shadow.cache=false"]].concat(), 160, 90);
    let both = |on: &mut Headless, off: &mut Headless| {
        let (a, b) = (frame(on).0, frame(off).0);
        assert!(!off.renderer.light_shadows_cached, "with the cache off every frame draws the spot's map");
        assert_eq!(a.data, b.data, "the reused spot map changed the image");
        on.renderer.light_shadows_cached
    };
    for i in 0..3 {
        assert_eq!(both(&mut on, &mut off), i > 0, "frame {i}: only the first frame draws the spot's map");
    }
    // The light moves: its map is redrawn, and the image is the uncached one.
    let moved = spot_at(8.0);
    for h in [&mut on, &mut off] {
        let s = h.renderer.settings.with_override("lights", moved.trim_start_matches("lights=")).unwrap();
        h.set_settings(&s).unwrap();
    }
    assert!(!both(&mut on, &mut off), "a moved spot redraws its map");
    assert!(both(&mut on, &mut off), "and then reuses it");
    // Swaying leaves redraw it every frame.
    for h in [&mut on, &mut off] {
        h.renderer.wind = 1.0;
        h.renderer.time_s = 2.0;
    }
    assert!(!both(&mut on, &mut off), "the wind moved the leaves");
    for h in [&mut on, &mut off] {
        h.renderer.time_s = 2.5;
    }
    assert!(!both(&mut on, &mut off), "and moves them again a moment later");
    // A stronger wind at the same moment sways them further: both maps are redrawn.
    for h in [&mut on, &mut off] {
        h.renderer.wind = 2.0;
    }
    assert!(!both(&mut on, &mut off), "a stronger wind redraws the spot's map");
    assert!(!on.renderer.shadow_cached, "and the sun's");
    assert!(both(&mut on, &mut off) && on.renderer.shadow_cached, "the same wind at the same moment reuses both");
}

/// A still view keeps the forward pass's shaded frame (#32: on lavapipe it is most of a
/// still frame); a camera step too small to move the shadow map, any setting the pass
/// reads, a moved spot light or swaying leaves draw it again, and the frame is then a
/// fresh renderer's. `technique=none`, so that no temporal history tells the two apart.
#[test]
fn a_still_view_keeps_the_shaded_frame_and_any_change_redraws_it() {
    let spot = spot_at(7.0);
    let base: Vec<&str> = BASE.iter().copied().chain(["technique=none", "sun.elevation_deg=30"]).collect();
    let mut h = headless(&base, 160, 90);
    frame(&mut h);
    assert!(!h.renderer.forward_cached, "the first frame draws the surfaces");
    h.renderer.time_s = 2.0;
    let (still, _) = frame(&mut h);
    assert!(h.renderer.forward_cached, "a still view a moment later keeps them");
    let p = h.renderer.settings.camera.position;
    let step = format!("[{}, {}, {}]", p[0] + 1e-4, p[1], p[2]);
    let changes: [(&str, &str); 6] = [
        ("camera.position", &step),
        ("shadow.sun_disk_taps", "8"),
        ("shading.debug_view", "albedo"),
        ("shadow.softness", "hard"),
        ("atmosphere.haze_height_m", "40"),
        ("lights", spot.trim_start_matches("lights=")),
    ];
    for (key, value) in changes {
        let s = with(&h, key, value);
        h.set_settings(&s).unwrap();
        let (image, shadow_kept) = frame(&mut h);
        assert!(!h.renderer.forward_cached, "{key}: the surfaces must be drawn again");
        if key == "camera.position" {
            assert!(shadow_kept, "the step kept the shadow map: only the view changed");
        }
        let (expected, _) = frame(&mut common::open(&s, 160, 90));
        assert_eq!(image.data, expected.data, "{key}: the frame differs from a fresh renderer's");
        assert_eq!(frame(&mut h).0.data, image.data, "{key}: kept, the frame stays the same");
        assert!(h.renderer.forward_cached, "{key}: then kept");
    }
    assert_ne!(still.data, frame(&mut h).0.data, "the changes changed the frame");
    h.renderer.wind = 1.0;
    frame(&mut h);
    assert!(!h.renderer.forward_cached, "the wind moved the leaves");
    h.renderer.time_s = 2.5;
    frame(&mut h);
    assert!(!h.renderer.forward_cached, "and moves them again a moment later");
}
