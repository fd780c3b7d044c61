//! Epipolar sampling against the closed form, the per-pixel march, itself with the tree
//! off, and the CPU reference of its slice geometry; every sun position covered.

mod common;

use common::*;
use glam::{DVec2, Vec2, Vec3};
use komorebi::atmosphere::scattering::inscatter_closed_form;
use komorebi::gpu::readback::Image;
use komorebi::headless::Headless;
use komorebi::shafts::epipolar::{geometry, marched_at};

/// Converged settings: no jitter, no blur, no shadow emphasis, full resolution.
const EXACT: &[&str] = &[
    "volumetric.jitter=none",
    "volumetric.blur=none",
    "volumetric.resolution_scale=1",
    "volumetric.shadow_contrast=0",
];

fn render(overrides: &[&str], w: u32, h: u32) -> Headless {
    let mut h = headless(overrides, w, h);
    h.render().unwrap();
    h
}

fn with(a: &[&str], b: &[&str]) -> Vec<String> {
    a.iter().chain(b).map(|s| s.to_string()).collect()
}

fn run(overrides: &[String], w: u32, h: u32) -> Headless {
    let o: Vec<&str> = overrides.iter().map(String::as_str).collect();
    render(&o, w, h)
}

fn lum(t: &[f32]) -> f64 {
    luminance(t) as f64
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

#[test]
fn open_ground_matches_the_closed_form_per_pixel() {
    let o = with(EXACT, &["technique=epipolar", "scene.kind=open", "shadow.resolution=512", "atmosphere.haze=0.01"]);
    let (w, ht) = (160, 90);
    let h = run(&o, w, ht);
    let inscatter = buffer(&h, "inscatter");
    let depth = h.read_linear_depth();
    let info = h.last.clone().unwrap();
    let c = info.medium;
    let max_d = h.renderer.settings.volumetric.max_distance as f64;
    let mut errors = Vec::new();
    for y in 0..ht {
        for x in 0..w {
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / ht as f32);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = depth.at(x, y)[0] as f64;
            let s = if z >= info.camera.far as f64 { max_d } else { (z * ray.length()).min(max_d) };
            let expect = inscatter_closed_form(
                &c,
                ray.normalize().dot(info.sun_direction.as_dvec3()),
                info.sun_color.as_dvec3(),
                s,
            );
            let got = inscatter.at(x, y);
            for k in 0..3 {
                errors.push((got[k] as f64 - expect[k]).abs() / expect[k].max(1e-9));
            }
        }
    }
    let (median, p95) = (percentile(errors.clone(), 0.5), percentile(errors, 0.95));
    println!("closed form: median {median:.2e}, 95th percentile {p95:.2e}");
    assert!(median < 0.01 && p95 < 0.03, "median {median}, p95 {p95}");
}

/// The in-scatter of the samples that two renders both ray-marched, as pairs.
fn marched(a: &Headless, b: &Headless) -> Vec<(f64, f64)> {
    // The march's own output, before any f16 storage.
    let (ia, ib) = (buffer(a, "epipolar_rays"), buffer(b, "epipolar_rays"));
    let (sa, sb) = (buffer(a, "epipolar_sources"), buffer(b, "epipolar_sources"));
    let mut out = Vec::new();
    for i in 0..ia.height {
        for j in 0..ia.width {
            if marched_at(sa.at(j, i), j) && marched_at(sb.at(j, i), j) {
                for k in 0..3 {
                    out.push((ia.at(j, i)[k] as f64, ib.at(j, i)[k] as f64));
                }
            }
        }
    }
    out
}

#[test]
fn the_min_max_tree_changes_nothing() {
    for scene in ["window", "avenue"] {
        let kind = format!("scene.kind={scene}");
        let base = with(EXACT, &["technique=epipolar", &kind, "shadow.resolution=1024", "scene.leaves_per_tree=600"]);
        let on = run(&with(&base.iter().map(String::as_str).collect::<Vec<_>>(), &["epipolar.min_max=true"]), 128, 72);
        let off =
            run(&with(&base.iter().map(String::as_str).collect::<Vec<_>>(), &["epipolar.min_max=false"]), 128, 72);
        let pairs = marched(&on, &off);
        assert!(pairs.len() > 3000, "{scene}: {} marched channels", pairs.len());
        let worst = pairs.iter().map(|(a, b)| (a - b).abs() / b.abs().max(1e-3)).fold(0.0, f64::max);
        println!("{scene}: tree on against off, worst relative difference {worst:.2e} over {} values", pairs.len());
        assert!(worst < 1e-3, "{scene}: {worst}");
    }
}

/// Pixels within 2 px of a depth break (10% relative), where interpolation across
/// slices may miss by more than half.
fn near_depth_break(depth: &Image, x: u32, y: u32) -> bool {
    let z = depth.at(x, y)[0];
    for dy in -2i32..=2 {
        for dx in -2i32..=2 {
            let (xx, yy) = (x as i32 + dx, y as i32 + dy);
            if xx < 0 || yy < 0 || xx >= depth.width as i32 || yy >= depth.height as i32 {
                continue;
            }
            let o = depth.at(xx as u32, yy as u32)[0];
            if (o - z).abs() > 0.1 * z.min(o) {
                return true;
            }
        }
    }
    false
}

/// Epipolar against the per-pixel march with one step per shadow-map texel (its own step
/// count), same settings otherwise: the mean relative error over the frame, and the worst
/// pixel away from depth breaks as a share of its local in-scatter, or of `floor` times the
/// frame's brightest in-scatter where that is more.
fn against_the_march(base: &[&str], w: u32, ht: u32, floor: f64) -> (f64, f64, usize) {
    let ep = render(&[base, &["technique=epipolar"]].concat(), w, ht);
    let vo = render(&[base, &["technique=volumetric", "volumetric.samples=1024"]].concat(), w, ht);
    let (e, v, depth) = (buffer(&ep, "inscatter"), buffer(&vo, "inscatter"), ep.read_linear_depth());
    let floor = v.texels().map(lum).fold(0.0, f64::max) * floor;
    let (mut sum_err, mut sum_ref, mut worst, mut excused) = (0.0, 0.0, 0.0f64, 0);
    for y in 0..ht {
        for x in 0..w {
            let (a, b) = (lum(e.at(x, y)), lum(v.at(x, y)));
            sum_err += (a - b).abs();
            sum_ref += b;
            // The local in-scatter: the march's 3×3 mean here.
            let local = window_luminance(&v, x, y, 1) as f64;
            let off = (a - b).abs() / local.max(floor);
            if near_depth_break(&depth, x, y) {
                excused += 1;
                continue;
            }
            worst = worst.max(off);
        }
    }
    (sum_err / sum_ref, worst, excused)
}

#[test]
fn epipolar_matches_the_per_pixel_march_with_the_same_steps() {
    for scene in ["window", "avenue"] {
        let kind = format!("scene.kind={scene}");
        let base = [EXACT, &[kind.as_str(), "shadow.resolution=1024", "scene.leaves_per_tree=600"]].concat();
        let (mean, worst, excused) = against_the_march(&base, 160, 90, 1e-3);
        println!("{scene}: mean relative error {mean:.4}, worst off-break pixel {worst:.3} of the local in-scatter ({excused} pixels near depth breaks)");
        assert!(mean < 0.03, "{scene}: mean relative error {mean}");
        assert!(worst <= 0.5, "{scene}: a pixel away from depth breaks is off by {worst} of its local in-scatter");
    }
}

/// The same comparison with the sun off every edge, far off screen, square to the view
/// and behind the camera, where the slices come in from outside the screen or run from
/// the anti-solar point. Behind the camera the shafts are back-scatter, a hundredth of
/// the forward peak, and the ground a few metres ahead under the leaves holds the
/// finest detail across slices: there pixels of 2–4·10⁻³ are off by up to their own
/// value (also with every sample marched: the error is the slices' sampling of that
/// ground, not the refinement), so the worst pixel is taken against the larger of its
/// local in-scatter and 1% of the frame's peak.
#[test]
fn epipolar_matches_the_per_pixel_march_with_the_sun_off_screen_or_behind() {
    for (case, camera) in sun_cases().into_iter().filter(|(c, _)| *c != "on screen" && *c != "straight down the sun") {
        let camera: Vec<&str> = camera.iter().map(String::as_str).collect();
        let base = [EXACT, &["shadow.resolution=1024", "scene.leaves_per_tree=600"], &camera[..]].concat();
        let (mean, worst, excused) = against_the_march(&base, 96, 54, 0.01);
        println!(
            "{case}: mean relative error {mean:.4}, worst off-break pixel {worst:.3} ({excused} near depth breaks)"
        );
        assert!(mean < 0.03, "{case}: mean relative error {mean}");
        assert!(worst <= 0.5, "{case}: a pixel away from depth breaks is off by {worst} of its local in-scatter");
    }
}

/// Camera settings that put the sun where a case wants it: (name, target offset from
/// the eye in the camera's basis toward the sun).
fn sun_cases() -> Vec<(&'static str, Vec<String>)> {
    let eye = Vec3::new(0.4, 1.7, 18.0);
    let sun = komorebi::scene::Sun { elevation_deg: 20.0, azimuth_deg: 0.0, angular_diameter_deg: 0.53 }.direction();
    // An orthonormal basis around the sun direction.
    let right = sun.cross(Vec3::Y).normalize();
    let up = right.cross(sun).normalize();
    let look = |yaw_deg: f32, pitch_deg: f32| {
        let (y, p) = (yaw_deg.to_radians(), pitch_deg.to_radians());
        let d = (sun * y.cos() * p.cos() + right * y.sin() * p.cos() + up * p.sin()).normalize();
        let t = eye + d * 10.0;
        vec![
            format!("camera.position=[{}, {}, {}]", eye.x, eye.y, eye.z),
            format!("camera.target=[{}, {}, {}]", t.x, t.y, t.z),
        ]
    };
    vec![
        ("on screen", look(8.0, 5.0)),
        ("off the left edge", look(50.0, 0.0)),
        ("off the right edge", look(-50.0, 0.0)),
        ("off the top edge", look(0.0, -35.0)),
        ("off the bottom edge", look(0.0, 35.0)),
        ("off a corner", look(45.0, 30.0)),
        ("off the opposite corner", look(-45.0, -30.0)),
        ("far off screen", look(80.0, 5.0)),
        ("behind the camera", look(160.0, 10.0)),
        ("straight down the sun", look(0.0, 0.0)),
        ("nearly square to the sun (the epipole clamped)", look(89.9, 0.05)),
    ]
}

/// The sun's screen position from the camera's own basis, not its matrices: the pinhole
/// projection (d·right, d·up)/(d·forward) over the half-extents tan(fov/2)·(aspect, 1),
/// scaled back along its line to ±100 where it lies farther out. A sun behind the camera
/// (d·forward < 0) projects to the same formula's anti-solar point. Returns (NDC, in front).
fn projected_sun(settings: &komorebi::Settings, to_sun: Vec3, w: u32, h: u32) -> (DVec2, bool) {
    let c = &settings.camera;
    let (eye, target) = (glam::DVec3::from(Vec3::from(c.position)), glam::DVec3::from(Vec3::from(c.target)));
    let forward = (target - eye).normalize();
    let right = forward.cross(glam::DVec3::Y).normalize();
    let up = right.cross(forward);
    let d = to_sun.as_dvec3();
    let half = (c.fov_deg as f64).to_radians() * 0.5;
    let (sx, sy) = (half.tan() * w as f64 / h as f64, half.tan());
    let z = d.dot(forward);
    let p = DVec2::new(d.dot(right) / (z * sx), d.dot(up) / (z * sy));
    let m = p.abs().max_element();
    (if m > 100.0 { p * (100.0 / m) } else { p }, z > 0.0)
}

#[test]
fn every_sun_position_gives_every_pixel_a_finite_in_scatter() {
    for (case, camera) in sun_cases() {
        let mut o =
            vec!["technique=epipolar".to_string(), "shadow.resolution=512".into(), "scene.leaves_per_tree=300".into()];
        o.extend(camera);
        let h = run(&o, 96, 54);
        let (inscatter, info) = (buffer(&h, "inscatter"), buffer(&h, "epipolar_unwarp"));
        assert!(all_finite(&inscatter), "{case}: non-finite in-scatter");
        let mut fallback = 0;
        for t in info.texels() {
            let (weight, fell_back) = (t[0], t[1] > 0.5);
            assert!(fell_back || weight >= 0.01, "{case}: a pixel with weight {weight} and no fallback");
            fallback += fell_back as u32;
        }
        println!("{case}: {fallback} fallback pixels of {}", 96 * 54);
        for (name, texture) in h.renderer.buffers() {
            let img = komorebi::gpu::readback::read_texture(&h.ctx.device, &h.ctx.queue, texture);
            assert!(all_finite(&img), "{case}: {name} has NaN or Inf");
        }
    }
}

#[test]
fn fallback_pixels_stay_under_two_percent_in_the_default_view() {
    let h = render(&["technique=epipolar"], 320, 180);
    let info = buffer(&h, "epipolar_unwarp");
    let fallback = info.texels().filter(|t| t[1] > 0.5).count();
    let share = fallback as f64 / (320.0 * 180.0);
    println!("default view: {fallback} fallback pixels ({:.2}%)", share * 100.0);
    assert!(share < 0.02, "{:.2}% of pixels fell back to a per-pixel march", share * 100.0);
}

#[test]
fn the_gpu_slice_endpoints_match_the_f64_reference() {
    for (case, camera) in sun_cases() {
        let mut o = vec!["technique=epipolar".to_string(), "shadow.resolution=256".into(), "scene.kind=open".into()];
        o.extend(camera);
        o.push("epipolar.slices=64".into());
        o.push("epipolar.samples_per_slice=32".into());
        let h = run(&o, 96, 54);
        let ends = buffer(&h, "epipolar_ends");
        let info = h.last.clone().unwrap();
        let (epipole, front) = projected_sun(&h.renderer.settings, info.sun_direction, 96, 54);
        let (used, used_front) = geometry::epipole(info.camera.view_proj().as_dmat4(), info.sun_direction.as_dvec3());
        assert_eq!(front, used_front, "{case}: in front or behind");
        assert!(
            (used - epipole).length() < 1e-4 * epipole.length().max(1.0),
            "{case}: epipole {used} against {epipole}"
        );
        if case.contains("clamped") {
            assert!((epipole.abs().max_element() - 100.0).abs() < 1e-9, "{case}: {epipole} is not clamped");
        }
        if case.contains("behind") {
            assert!(!front, "{case}: the sun is behind the camera");
        }
        let mut worst = 0.0f64;
        for i in 0..64 {
            let gpu = ends.at(i, 0);
            let cpu = geometry::slice_ends(i, 64, 32, epipole, 96, 54);
            match cpu {
                None => assert!(gpu[0] < -1e29, "{case}: slice {i} is invalid on the CPU, valid on the GPU"),
                Some((entry, far)) => {
                    assert!(gpu[0] > -1e29, "{case}: slice {i} is valid on the CPU, invalid on the GPU");
                    let g = |k: usize| DVec2::new(gpu[k] as f64, gpu[k + 1] as f64);
                    worst = worst.max((g(0) - entry).abs().max_element()).max((g(2) - far).abs().max_element());
                }
            }
        }
        assert!(worst < 1e-4, "{case}: endpoints differ by {worst} NDC");
    }
}

#[test]
fn no_nan_or_inf_for_any_sun_elevation_toward_or_away_from_the_sun() {
    for elevation in [-10.0f32, -1.0, 0.0, 0.26, 1.0, 5.0, 30.0, 60.0, 90.0] {
        for away in [false, true] {
            let el = format!("sun.elevation_deg={elevation}");
            let target = if away { "camera.target=[0.4, 1.7, 40]" } else { "camera.target=[0, 4.5, -20]" };
            let h = render(
                &["technique=epipolar", &el, target, "shadow.resolution=256", "scene.leaves_per_tree=100"],
                64,
                36,
            );
            for (name, texture) in h.renderer.buffers() {
                let img = komorebi::gpu::readback::read_texture(&h.ctx.device, &h.ctx.queue, texture);
                assert!(all_finite(&img), "elevation {elevation}, away {away}: {name} has NaN or Inf");
            }
            assert!(all_finite(&h.read_hdr()), "elevation {elevation}: the frame");
        }
    }
}

/// `--dump-buffers` writes the epipolar buffers the issue lists, and `frame.json` says
/// how many samples were marched (the share the mask shows) and how many slices were
/// valid (those whose endpoints are not marked invalid).
#[test]
fn dumps_hold_the_epipolar_buffers_and_report_the_marched_fraction() {
    let dir = std::env::temp_dir().join(format!("komorebi-epipolar-dump-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let h = render(&["technique=epipolar", "shadow.resolution=512", "scene.leaves_per_tree=300"], 96, 54);
    h.dump_buffers(&dir).unwrap();
    for f in [
        "epipolar_coords.exr",
        "epipolar_inscatter.exr",
        "epipolar_marched.png",
        "min_max.exr",
        "inscatter.exr",
        "transmittance.exr",
        "frame.json",
    ] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("frame.json")).unwrap()).unwrap();
    let e = &json["epipolar"];
    let mask = image::open(dir.join("epipolar_marched.png")).unwrap().to_luma8();
    let share = mask.pixels().filter(|p| p[0] > 127).count() as f64 / (mask.width() * mask.height()) as f64;
    let fraction = e["marched_fraction"].as_f64().unwrap();
    assert!((fraction - share).abs() < 1e-9, "marched_fraction {fraction}, mask {share}");
    assert!(fraction > 0.0 && fraction < 1.0, "{fraction}");
    let ends = buffer(&h, "epipolar_ends");
    let valid = ends.texels().filter(|t| t[0] > -1e29).count() as u64;
    assert_eq!(e["valid_slices"].as_u64(), Some(valid));
    // Unused samples carry the invalid marker in the coordinates.
    let coords = buffer(&h, "epipolar_coords");
    let unused = coords.texels().filter(|t| t[3] == 0.0).count();
    assert!(coords.texels().filter(|t| t[3] == 0.0).all(|t| t[0] < -1e29));
    assert_eq!(unused as u64, (coords.width * coords.height) as u64 - e["valid_samples"].as_u64().unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The largest slice and sample counts (4096 × 4096, 16.7 M samples) exceed WebGPU's
/// 65535 workgroups along one axis for a 1D job: the compaction and the march are laid
/// out in rows. A defect found by the chaos soak: this was a validation error.
#[test]
fn the_largest_slice_and_sample_counts_render_like_the_defaults() {
    let small = ["technique=epipolar", "shadow.resolution=256", "scene.leaves_per_tree=200"];
    let mean_hdr = |extra: &[&str]| {
        let h = render(&[&small[..], extra].concat(), 32, 18);
        let hdr = h.read_hdr();
        assert!(all_finite(&hdr), "{extra:?}: NaN or Inf");
        mean(&hdr.data.chunks_exact(4).map(luminance).collect::<Vec<_>>()) as f64
    };
    let (defaults, largest) = (mean_hdr(&[]), mean_hdr(&["epipolar.slices=4096", "epipolar.samples_per_slice=4096"]));
    assert!((largest / defaults - 1.0).abs() < 0.1, "mean luminance {largest} against {defaults} at the defaults");
}

/// The stochastic march (`epipolar.march = stochastic`) at `samples` lookups a ray.
fn stochastic(base: &[&str], samples: u32) -> Vec<String> {
    let n = format!("epipolar.samples={samples}");
    with(base, &["epipolar.march=stochastic", &n])
}

/// With no jitter and more lookups than the ray crosses texels, the stochastic march's
/// even steps sample what the exact march's texel steps do: the two agree at every
/// sample both marched, on the same frame (the first: no history).
#[test]
fn the_stochastic_march_with_many_unjittered_samples_matches_the_exact_march() {
    let base = with(EXACT, &["technique=epipolar", "shadow.resolution=512", "scene.leaves_per_tree=600"]);
    let base: Vec<&str> = base.iter().map(String::as_str).collect();
    let (w, ht) = (128, 72);
    let exact = run(&with(&base, &["epipolar.min_max=true"]), w, ht);
    let many = run(&stochastic(&base, 2048), w, ht);
    let pairs = marched(&many, &exact);
    assert!(pairs.len() > 3000, "{} marched channels", pairs.len());
    // Relative to the mean marched value: a ray deep in shadow holds almost nothing,
    // and a fraction of a texel's shadow edge is most of it.
    let scale = pairs.iter().map(|(_, b)| b.abs()).sum::<f64>() / pairs.len() as f64;
    let errors: Vec<f64> = pairs.iter().map(|(a, b)| (a - b).abs() / scale).collect();
    let mean_error = errors.iter().sum::<f64>() / errors.len() as f64;
    let (median, p99) = (percentile(errors.clone(), 0.5), percentile(errors, 0.99));
    let image = relative_difference(&buffer(&many, "inscatter"), &buffer(&exact, "inscatter"));
    // Measured: mean 2.0e-3, median 1.9e-4, 99th percentile 2.6e-2, the image 6.3e-4.
    println!(
        "2048 unjittered lookups against the exact march, per sample over the mean sample: mean \
         {mean_error:.2e}, median {median:.2e}, 99th percentile {p99:.2e} over {} values; the image {image:.2e}",
        pairs.len()
    );
    assert!(mean_error < 5e-3 && median < 1e-3 && p99 < 0.05, "mean {mean_error}, median {median}, p99 {p99}");
    assert!(image < 3e-3, "the in-scatter images differ by {image} relative");
}

/// Over still frames the stochastic march's accumulation converges to the exact march:
/// every accumulated frame is closer to it than the first (one frame's 8 jittered
/// lookups a ray), and the last well within it. Frame 0 has no history: the image is
/// that frame's own unwarped march.
#[test]
fn the_stochastic_march_accumulates_toward_the_exact_march_over_still_frames() {
    let base = ["technique=epipolar", "shadow.resolution=512", "scene.leaves_per_tree=600", "volumetric.jitter=blue"];
    let (w, ht) = (160, 90);
    let exact = buffer(&render(&base, w, ht), "inscatter");
    let o = stochastic(&base, 8);
    let o: Vec<&str> = o.iter().map(String::as_str).collect();
    let mut h = headless(&o, w, ht);
    let mut errors = Vec::new();
    for i in 0..24 {
        h.render().unwrap();
        let image = buffer(&h, "inscatter");
        assert!(all_finite(&image), "frame {i}");
        if i == 0 {
            let own = buffer(&h, "epipolar_unwarped");
            let rgb = |img: &Image, clamp: bool| -> Vec<f32> {
                img.texels().flat_map(|t| t[..3].to_vec()).map(|v| if clamp { v.max(0.0) } else { v }).collect()
            };
            let same = rgb(&image, false) == rgb(&own, true);
            assert!(same, "frame 0 has no history: its image must be its own march, clamped");
        }
        let report = h.renderer.technique().unwrap().report(&h.ctx.device, &h.ctx.queue, &h.renderer.settings);
        assert_eq!(report["epipolar"]["history_used"].as_bool(), Some(i > 0), "frame {i}");
        errors.push(relative_difference(&image, &exact));
    }
    let trees = komorebi::shafts::epipolar::derived_image(&h, "min_max");
    assert!(trees.is_none(), "the stochastic march builds no min/max trees, so it dumps none");
    println!("8 lookups a ray, relative error against the exact march per frame: {errors:.4?}");
    let first = errors[0];
    for (i, e) in errors.iter().enumerate().skip(1) {
        assert!(*e < first, "frame {i}: {e:.4} is not below the first frame's {first:.4}");
    }
    // Measured: 0.037 at frame 0, 0.010 at 4, 0.0038 at 23.
    let last = *errors.last().unwrap();
    assert!(last < 0.25 * first && last < 0.01, "frame 23: {last:.4} against the first frame's {first:.4}");
}

/// A camera cut (an explicit one or a teleport) drops the stochastic march's history:
/// the frame after it is bit for bit a history-free render of the new view, with no
/// trace of the old one.
#[test]
fn a_camera_cut_drops_the_stochastic_history_bit_for_bit() {
    let base = stochastic(&["technique=epipolar", "shadow.resolution=256", "scene.leaves_per_tree=300"], 8);
    let base: Vec<&str> = base.iter().map(String::as_str).collect();
    let (w, ht) = (96, 54);
    let moved = "camera.position=[3.0, 2.5, 6.0]";
    let expected = buffer(&run(&with(&base, &[moved]), w, ht), "inscatter");
    for explicit in [true, false] {
        let mut h = headless(&base, w, ht);
        for _ in 0..4 {
            h.render().unwrap();
        }
        let (x, y) = (w / 2, ht / 2);
        let before = buffer(&h, "inscatter");
        let settings = h.renderer.settings.with_override("camera.position", "[3.0, 2.5, 6.0]").unwrap();
        h.set_settings(&settings).unwrap();
        if explicit {
            h.renderer.cut_history();
        } // else: a 12 m jump is a teleport, which cuts on its own.
        h.render().unwrap();
        let after = buffer(&h, "inscatter");
        assert_ne!(before.at(x, y), after.at(x, y), "the view must change");
        assert_eq!(after.data, expected.data, "after a cut (explicit {explicit}), the frame differs from a fresh one");
    }
}

#[test]
fn the_stochastic_march_is_finite_for_every_sun_position() {
    for (case, camera) in sun_cases() {
        let mut o = stochastic(&["technique=epipolar", "shadow.resolution=256", "scene.leaves_per_tree=100"], 4);
        o.extend(camera);
        let o: Vec<&str> = o.iter().map(String::as_str).collect();
        let mut h = headless(&o, 64, 36);
        for frame in 0..2 {
            h.render().unwrap();
            for (name, texture) in h.renderer.buffers() {
                let img = komorebi::gpu::readback::read_texture(&h.ctx.device, &h.ctx.queue, texture);
                assert!(all_finite(&img), "{case}, frame {frame}: {name} has NaN or Inf");
            }
            assert!(all_finite(&h.read_hdr()), "{case}, frame {frame}: the frame");
        }
    }
}

/// `epipolar.march` takes `exact` or `stochastic` and `epipolar.samples` 1 to 4096; the
/// command line exits 1 on anything else with a message that names the key.
#[test]
fn the_stochastic_settings_are_validated() {
    let s = komorebi::Settings::load(None, &["epipolar.march=stochastic".into(), "epipolar.samples=4096".into()]);
    assert_eq!(s.unwrap().epipolar.march, komorebi::settings::EpipolarMarch::Stochastic);
    assert_eq!(komorebi::Settings::default().epipolar.march, komorebi::settings::EpipolarMarch::Exact);
    for (set, words) in [
        ("epipolar.march=bogus", &["epipolar.march", "bogus", "exact, stochastic"][..]),
        ("epipolar.samples=0", &["epipolar.samples", "1 to 4096 samples"][..]),
        ("epipolar.samples=4097", &["epipolar.samples", "1 to 4096 samples"][..]),
    ] {
        let err = komorebi::Settings::load(None, &[set.to_string()]).unwrap_err().to_string();
        assert!(words.iter().all(|w| err.contains(w)), "{set}: {err}");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_komorebi"))
            .args(["render", "--width", "16", "--height", "16", "--out"])
            .arg(std::env::temp_dir().join("komorebi-never-written.png"))
            .args(["--set", set])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{set}: {stderr}");
        assert!(words.iter().all(|w| stderr.contains(w)), "{set}: {stderr}");
    }
}
