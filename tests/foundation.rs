//! The renderer core on lavapipe: scenes, shadows, depth conventions, determinism.

mod common;

use common::*;
use glam::Vec2;
use komorebi::scene::{Scene, Sun};

#[test]
fn avenue_frame_has_structure_and_sky_brighter_than_ground() {
    let mut h = headless(&["shadow.resolution=1024"], 320, 180);
    h.render().unwrap();
    let hdr = h.read_hdr();
    let depth = h.read_linear_depth();
    let cam = h.renderer.frame_info().camera;
    let (mut sky, mut ground, mut all) = (vec![], vec![], vec![]);
    for y in 0..hdr.height {
        for x in 0..hdr.width {
            let l = luminance(hdr.at(x, y));
            all.push(l);
            let d = depth.at(x, y)[0];
            let uv = Vec2::new((x as f32 + 0.5) / 320.0, (y as f32 + 0.5) / 180.0);
            if d >= cam.far * 0.999 {
                sky.push(l);
            } else if (cam.position + cam.ray_dir(uv) * d).y < 0.05 {
                ground.push(l);
            }
        }
    }
    assert!(sky.len() > 500 && ground.len() > 2000, "sky {} ground {}", sky.len(), ground.len());
    assert!(variance(&all) > 0.01 * mean(&all).powi(2), "frame is nearly uniform");
    assert!(mean(&sky) > 2.0 * mean(&ground), "sky {} ground {}", mean(&sky), mean(&ground));
}

#[test]
fn linear_depth_dump_matches_ground_plane_geometry() {
    let mut h = headless(&["scene.kind=open", "shadow.resolution=512"], 160, 90);
    h.render().unwrap();
    let depth = h.read_linear_depth();
    let eq3 = h.read_depth_buffer_linearized();
    let cam = h.renderer.frame_info().camera;
    let mut checked = 0;
    for y in 0..90 {
        for x in 0..160 {
            let uv = Vec2::new((x as f32 + 0.5) / 160.0, (y as f32 + 0.5) / 90.0);
            let dir = cam.ray_dir(uv);
            // Ray-plane intersection with y = 0; dir has unit component along the view axis,
            // so t is exactly the expected linear view depth (paper eqs (1)-(3)).
            let t = -cam.position.y / dir.y;
            let d = depth.at(x, y)[0];
            let from_buffer = eq3.at(x, y)[0];
            assert!(((d - from_buffer) / d).abs() < 1e-3, "({x},{y}): target {d}, eq (3) of the buffer {from_buffer}");
            if dir.y < 0.0 && t < 300.0 {
                assert!(((d - t) / t).abs() < 2e-3, "pixel ({x},{y}): depth {d}, geometry {t}");
                checked += 1;
            } else if dir.y > 0.0 {
                assert_eq!(d, cam.far, "sky pixel ({x},{y}) must hold the far plane");
            }
        }
    }
    assert!(checked > 3000);
}

#[test]
fn trunk_shadow_on_ground_is_darker_than_lit_ground_beside_it() {
    for softness in ["shadow.softness=hard", "shadow.softness=sun_disk"] {
        let single = trunk_shadow_darkness(softness, "shadow.cascades=1");
        let four = trunk_shadow_darkness(softness, "shadow.cascades=4");
        // In every cascade, and across every split's band, the cascades keep the trunk
        // shadows at least as dark as the single map does on the same ground.
        let groups: Vec<usize> = (0..8).filter(|&g| single[g].is_some()).collect();
        assert!(groups.len() >= 4, "{softness}: only the cascades and bands {groups:?} had trunk shadow to check");
        for g in groups {
            let (one, four) = (single[g].unwrap(), four[g].unwrap());
            assert!(
                four >= one - 0.02,
                "{softness}: group {g}: {:.1}% dark with cascades, {:.1}% without",
                four * 100.0,
                one * 100.0
            );
        }
    }
}

/// The group of the ground at view depth `d` by the cascade that four cascades read
/// there: the cascade, or cascade + 4 inside the band before its split (where two blend).
fn cascade_group(info: &komorebi::frame::FrameInfo, scene: &Scene, d: f32) -> usize {
    let four = settings(&["shadow.cascades=4"]).shadow;
    let cascades =
        komorebi::frame::ShadowCascades::fit(&info.camera, info.sun_direction, &scene.bounds, &scene.casters, &four);
    let (c, w) = cascades.cascade_at(d);
    c + if w > 0.0 { 4 } else { 0 }
}

/// Per cascade group ([`cascade_group`]) with 20 or more pixels of trunk-shadowed ground,
/// the fraction darker than 0.6× the lit ground's median; asserts that over 90% of all of
/// it is.
fn trunk_shadow_darkness(softness: &str, cascades: &str) -> [Option<f32>; 8] {
    let overrides = [
        "technique=none",
        "scene.leaves_per_tree=0",
        "sun.elevation_deg=35",
        "sun.azimuth_deg=15",
        "shadow.resolution=2048",
        softness,
        cascades,
    ];
    let (w, ht) = (320, 180);
    let mut h = headless(&overrides, w, ht);
    let info = h.render().unwrap().clone();
    let hdr = h.read_hdr();
    let depth = h.read_linear_depth();
    let cam = info.camera;
    let scene = Scene::build(&settings(&overrides).scene).unwrap();
    let to_sun = Sun::from_settings(&settings(&overrides).sun).direction();
    // Classify the ground each pixel shows by casting its own shadow ray against the
    // trunks' and branches' capsules on the CPU.
    let (mut shadowed, mut lit) = (Vec::new(), Vec::new());
    let mut groups: [Vec<f32>; 8] = Default::default();
    for y in 0..ht {
        for x in 0..w {
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / ht as f32);
            let d = depth.at(x, y)[0];
            let p = cam.position + cam.ray_dir(uv) * d;
            if p.y.abs() > 0.02 || d > 25.0 {
                continue; // not ground, or too far for a pixel to pin down one spot
            }
            let l = luminance(hdr.at(x, y));
            if scene.capsule_shadowed(p, to_sun) {
                shadowed.push(l);
                groups[cascade_group(&info, &scene, d)].push(l);
            } else if !scene.near_capsule_shadow(p, to_sun, 0.15) {
                lit.push(l);
            }
        }
    }
    assert!(shadowed.len() > 100 && lit.len() > 1000, "{} shadowed, {} lit pixels", shadowed.len(), lit.len());
    lit.sort_by(f32::total_cmp);
    let lit_median = lit[lit.len() / 2];
    let dark = shadowed.iter().filter(|&&l| l < 0.6 * lit_median).count() as f32 / shadowed.len() as f32;
    assert!(
        dark > 0.9,
        "{softness} {cascades}: only {:.0}% of trunk-shadowed ground is darker than 0.6x lit ground",
        dark * 100.0
    );
    groups.map(|ls| {
        (ls.len() >= 20).then(|| ls.iter().filter(|&&l| l < 0.6 * lit_median).count() as f32 / ls.len() as f32)
    })
}

/// The sun's visibility on the open ground within the shadow map's reach, grouped by
/// cascade and band ([`cascade_group`]); group 8 holds all of it.
fn ground_visibility_by_cascade(overrides: &[&str]) -> [Vec<f32>; 9] {
    let mut all = vec!["scene.kind=open", "shading.debug_view=shadow", "sun.elevation_deg=10", "sun.azimuth_deg=30"];
    all.extend_from_slice(overrides);
    let mut h = headless(&all, 320, 180);
    let info = h.render().unwrap().clone();
    let hdr = h.read_hdr();
    let depth = h.read_linear_depth();
    let far = h.renderer.settings.camera.far;
    let scene = Scene::build(&h.renderer.settings.scene).unwrap();
    let mut groups: [Vec<f32>; 9] = Default::default();
    // Ground within the shadow map's reach (beyond it, everything counts as lit).
    for (t, &d) in hdr.texels().zip(depth.data.iter()).filter(|(_, &d)| d < 60.0 && d < far) {
        groups[cascade_group(&info, &scene, d)].push(t[0]);
        groups[8].push(t[0]);
    }
    groups
}

fn ground_visibility(overrides: &[&str]) -> Vec<f32> {
    ground_visibility_by_cascade(overrides)[8].clone()
}

#[test]
fn lit_open_ground_shows_no_acne() {
    for softness in ["shadow.softness=hard", "shadow.softness=sun_disk"] {
        for cascades in ["shadow.cascades=1", "shadow.cascades=4"] {
            let groups = ground_visibility_by_cascade(&[softness, cascades]);
            assert!(groups[8].len() > 10_000);
            let checked = groups[..8].iter().filter(|vis| vis.len() > 200).count();
            assert!(checked >= 7, "{cascades}: only {checked} of 4 cascades and 3 bands seen");
            for (g, vis) in groups.iter().enumerate().filter(|(_, v)| !v.is_empty()) {
                let min = vis.iter().cloned().fold(f32::INFINITY, f32::min);
                assert!(min > 0.99, "{softness} {cascades} group {g}: min visibility {min}");
                assert!(variance(vis) < 1e-5, "{softness} {cascades} group {g}: visibility variance {}", variance(vis));
            }
        }
    }
}

#[test]
fn acne_test_detects_acne_without_bias() {
    // The check above must be able to fail: with every bias off, the flat ground shadows itself.
    let o = ["shadow.softness=hard", "shadow.slope_bias=0", "shadow.constant_bias=0", "shadow.normal_offset=0"];
    let vis = ground_visibility(&o);
    assert!(variance(&vis) > 1e-3, "variance {}", variance(&vis));
    // In the far cascades too: their bias scales with their texels.
    let far = &ground_visibility_by_cascade(&[&o[..], &["shadow.cascades=4"]].concat())[3];
    assert!(far.len() > 200 && variance(far) > 1e-3, "{} px, variance {}", far.len(), variance(far));
}

#[test]
fn renders_are_deterministic_and_seed_changes_trees() {
    let o = ["shadow.resolution=512", "scene.leaves_per_tree=300"];
    let mut a = headless(&o, 160, 90);
    a.render().unwrap();
    let img_a = a.read_ldr();
    // Temporal techniques accumulate over frames by design; without history, a frame
    // must repeat exactly.
    a.renderer.cut_history();
    a.render().unwrap();
    let img_a2 = a.read_ldr();
    let mut b = headless(&o, 160, 90);
    b.render().unwrap();
    let img_b = b.read_ldr();
    assert_eq!(img_a.data, img_a2.data, "same renderer, same frame");
    assert_eq!(img_a.data, img_b.data, "fresh renderer, same settings");
    let mut c = headless(&["shadow.resolution=512", "scene.leaves_per_tree=300", "scene.seed=8"], 160, 90);
    c.render().unwrap();
    assert_ne!(img_a.data, c.read_ldr().data, "another seed must change the trees");
    let s7 = Scene::build(&settings(&o).scene).unwrap();
    let s8 = Scene::build(&settings(&["scene.leaves_per_tree=300", "scene.seed=8"]).scene).unwrap();
    assert_ne!(s7.capsules[0].b, s8.capsules[0].b);
}

#[test]
fn avenue_meets_the_brief() {
    let s = settings(&[]);
    let scene = Scene::build(&s.scene).unwrap();
    let trunks = scene.capsules.iter().filter(|c| c.a.y == 0.0).count();
    assert!(trunks >= 16, "{trunks} trees");
    assert!(scene.leaf_cards() >= 20_000, "{} leaf cards", scene.leaf_cards());
    let left = scene.capsules.iter().filter(|c| c.a.y == 0.0 && c.a.x < 0.0).count();
    assert!(left >= 8 && trunks - left >= 8);
}

#[test]
fn sun_uv_points_at_the_sun_disk() {
    let mut h =
        headless(&["scene.kind=open", "sun.elevation_deg=12", "sun.azimuth_deg=10", "shadow.resolution=512"], 320, 180);
    let info = h.render().unwrap().clone();
    assert!(info.sun_in_front);
    let hdr = h.read_hdr();
    let (mut best, mut at) = (0.0, (0, 0));
    for y in 0..180 {
        for x in 0..320 {
            let l = luminance(hdr.at(x, y));
            if l > best {
                best = l;
                at = (x, y);
            }
        }
    }
    let px = info.sun_uv * Vec2::new(320.0, 180.0);
    assert!((px - Vec2::new(at.0 as f32 + 0.5, at.1 as f32 + 0.5)).length() < 2.0, "sun_uv {px} brightest {at:?}");
}

#[test]
fn no_nan_for_extreme_suns_and_views() {
    // Each sun and view, with the sun's disk (a total eclipse in the last) lighting the
    // shadows and the march.
    let cases = [
        (-5.0, "[0, 4.5, 0]", 0.0),
        (0.0, "[0, 4.5, 0]", 0.5),
        (90.0, "[0.6, 100, 34]", 0.0),
        (1.0, "[0.6, -100, 34.01]", 1.0),
    ];
    for (el, target, eclipse) in cases {
        let el = format!("sun.elevation_deg={el}");
        let t = format!("camera.target={target}");
        let e = format!("sun.eclipse={eclipse}");
        let o = [&el, &t, &e, "shadow.resolution=512", "scene.leaves_per_tree=200", "volumetric.soft_shadows=true"];
        let mut h = headless(&o, 96, 54);
        h.render().unwrap();
        assert!(all_finite(&h.read_hdr()), "{el} {t} {e}");
        assert!(all_finite(&h.read_linear_depth()), "{el} {t} {e}");
        assert!(all_finite(&h.read_sun_visibility()), "{el} {t} {e}");
    }
}

#[test]
fn split_screen_shows_each_technique_on_its_side() {
    use komorebi::render::Split;
    let o = ["shadow.resolution=512", "scene.leaves_per_tree=300"];
    let full = |t: &str| {
        let mut h = headless(&[&o[..], &[t]].concat(), 160, 90);
        h.render().unwrap();
        h.read_ldr()
    };
    let (none, volumetric) = (full("technique=none"), full("technique=volumetric"));
    let mut h = headless(&[&o[..], &["technique=none"]].concat(), 160, 90);
    h.render_split(Split { right: "volumetric", x: 64 }).unwrap();
    let split = h.read_ldr();
    for y in 0..90 {
        for x in 0..160 {
            let expect = if x < 64 { none.at(x, y) } else { volumetric.at(x, y) };
            assert_eq!(split.at(x, y), expect, "pixel ({x},{y})");
        }
    }
    assert_ne!(none.data, volumetric.data);
}

#[test]
fn wind_moves_the_shadows_with_the_leaves_and_leaves_no_stale_state() {
    let mut h = headless(&["shadow.resolution=512", "scene.leaves_per_tree=400", "technique=none"], 96, 54);
    h.renderer.wind = 1.0;
    let at = |h: &mut komorebi::headless::Headless, t: f32| {
        h.renderer.time_s = t;
        h.render().unwrap();
        (h.read_shadow_map().data, h.read_ldr().data)
    };
    let (shadow0, frame0) = at(&mut h, 0.0);
    let (shadow1, frame1) = at(&mut h, 1.3);
    assert_ne!(shadow0, shadow1, "swaying leaves must move their shadows");
    assert_ne!(frame0, frame1);
    let (shadow0_again, frame0_again) = at(&mut h, 0.0);
    assert_eq!(shadow0, shadow0_again, "the shadow map is redrawn each frame from the current leaves");
    assert_eq!(frame0, frame0_again);
}

#[test]
fn shadows_touch_the_trunk_bases() {
    for softness in ["shadow.softness=hard", "shadow.softness=sun_disk"] {
        for cascades in ["shadow.cascades=1", "shadow.cascades=4"] {
            shadow_touches_trunk_bases(softness, cascades);
        }
    }
}

fn shadow_touches_trunk_bases(softness: &str, cascades: &str) {
    // No peter-panning: ground right behind a trunk (seen from the sun) is in its shadow.
    let o = [
        "technique=none",
        "scene.leaves_per_tree=0",
        "sun.elevation_deg=35",
        "sun.azimuth_deg=15",
        "shading.debug_view=shadow",
        softness,
        cascades,
    ];
    let (w, ht) = (320, 180);
    let mut h = headless(&o, w, ht);
    let info = h.render().unwrap().clone();
    let vis = h.read_hdr();
    let depth = h.read_linear_depth();
    let cam = info.camera;
    let scene = Scene::build(&settings(&o).scene).unwrap();
    let to_sun = Sun::from_settings(&settings(&o).sun).direction();
    let away = glam::Vec3::new(-to_sun.x, 0.0, -to_sun.z).normalize();
    let mut checked = 0;
    let mut groups = std::collections::BTreeSet::new();
    for trunk in scene.capsules.iter().filter(|c| c.a.y == 0.0) {
        // 5 cm beyond the trunk's widest radius, on the side away from the sun.
        let p = trunk.a + away * (trunk.outer_radius + 0.05);
        let Some((uv, _)) = cam.project(p) else { continue };
        let (x, y) = ((uv.x * w as f32) as u32, (uv.y * ht as f32) as u32);
        if x >= w || y >= ht {
            continue;
        }
        let expect = (p - cam.position).dot(cam.forward());
        if expect > 25.0 || (depth.at(x, y)[0] - expect).abs() > 0.03 * expect {
            continue; // too far to resolve, or hidden behind the trunk itself
        }
        assert!(
            vis.at(x, y)[0] < 0.5,
            "{softness} {cascades}: ground 5 cm behind the trunk at {:?} is lit: {}",
            trunk.a,
            vis.at(x, y)[0]
        );
        checked += 1;
        groups.insert(cascade_group(&info, &scene, expect));
    }
    assert!(checked >= 2, "only {checked} trunk bases were visible");
    assert!(groups.len() >= 2, "{cascades}: trunk bases in only the cascade groups {groups:?}");
}
