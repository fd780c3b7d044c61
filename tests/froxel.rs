//! The froxel technique against the closed form of eq (4), the energy bound of
//! Hillaire's analytic step, convergence over frames, and its dumps.

mod common;

use common::*;
use komorebi::atmosphere::scattering::inscatter_closed_form;
use komorebi::atmosphere::Coefficients;
use komorebi::gpu::readback::Image;
use komorebi::headless::Headless;

const W: u32 = 160;
const H: u32 = 90;

/// Per-pixel relative errors of the froxel in-scatter against the closed form for the
/// pixel's own ray length on open ground (the sun is never occluded), all channels.
fn closed_form_errors(h: &Headless) -> (Vec<f64>, Vec<f64>) {
    let added = buffer(h, "inscatter");
    let depth = h.read_linear_depth();
    let info = h.last.clone().unwrap();
    let s = &h.renderer.settings;
    let c = Coefficients::from_settings(&s.atmosphere);
    let e_sun = info.sun_color.as_dvec3();
    let reach = s.froxel.reach(&s.volumetric) as f64;
    let (mut signed, mut abs) = (Vec::new(), Vec::new());
    for y in 0..added.height {
        for x in 0..added.width {
            let t = added.at(x, y);
            let uv = glam::Vec2::new((x as f32 + 0.5) / W as f32, (y as f32 + 0.5) / H as f32);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = depth.at(x, y)[0] as f64;
            let sky = z >= info.camera.far as f64 * 0.999;
            let len = if sky { reach } else { (z * ray.length()).min(reach) };
            let expect = inscatter_closed_form(&c, ray.normalize().dot(info.sun_direction.as_dvec3()), e_sun, len);
            for k in 0..3 {
                let e = (t[k] as f64 - expect[k]) / expect[k];
                signed.push(e);
                abs.push(e.abs());
            }
        }
    }
    (signed, abs)
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn open(extra: &[&str]) -> Headless {
    let mut o = vec!["scene.kind=open", "technique=froxel", "atmosphere.haze=0.01", "shadow.resolution=1024"];
    o.extend_from_slice(extra);
    let mut h = headless(&o, W, H);
    h.render().unwrap();
    h
}

#[test]
fn open_ground_at_128_slices_matches_the_closed_form() {
    let h = open(&["froxel.grid=[160, 90, 128]"]);
    let (_, abs) = closed_form_errors(&h);
    let (median, p95) = (percentile(abs.clone(), 0.5), percentile(abs, 0.95));
    eprintln!("froxel 128 slices vs closed form: median {median:.4}, p95 {p95:.4}");
    assert!(median < 0.02, "median relative error {median:.4}");
    assert!(p95 < 0.05, "95th percentile relative error {p95:.4}");
}

#[test]
fn at_64_slices_the_analytic_step_beats_the_naive_one() {
    let err = |mode: &str| {
        let h = open(&["froxel.grid=[160, 90, 64]", mode]);
        let (_, abs) = closed_form_errors(&h);
        percentile(abs, 0.5)
    };
    let (analytic, naive) = (err("froxel.integration=analytic"), err("froxel.integration=naive"));
    eprintln!("64 slices, median relative error: analytic {analytic:.5}, naive {naive:.5}");
    assert!(analytic < naive, "analytic {analytic:.5} is not below naive {naive:.5}");
}

/// Dense haze (σt = 0.5/m) in 8 slices over 150 m: slices tens of metres thick, σt·d ≫ 1.
#[test]
fn thick_slices_never_add_energy_with_the_analytic_step() {
    let dense = ["froxel.grid=[160, 90, 8]", "froxel.depth_distribution=8", "atmosphere.haze=0.5"];
    let run = |mode: &str| {
        let mut o = dense.to_vec();
        o.push(mode);
        let h = open(&o);
        closed_form_errors(&h).0
    };
    let analytic = run("froxel.integration=analytic");
    let naive = run("froxel.integration=naive");
    let worst = analytic.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let naive_median = percentile(naive, 0.5);
    eprintln!("σt·d ≫ 1: analytic worst excess {worst:.4}; naive median excess {naive_median:.2}");
    // f16 storage and the column's phase at its centre leave ~1% either way.
    assert!(worst < 0.02, "the analytic step exceeds the closed form by {:.1}%", worst * 100.0);
    assert!(naive_median > 1.0, "the naive step should overshoot (median excess only {naive_median:.2})");
}

#[test]
fn froxel_converges_and_beats_every_single_frame() {
    let mut r = headless(
        &[
            "technique=volumetric",
            "volumetric.samples=1024",
            "volumetric.jitter=none",
            "volumetric.blur=none",
            "volumetric.resolution_scale=1",
        ],
        W,
        H,
    );
    r.render().unwrap();
    let reference = buffer(&r, "inscatter");
    let run = |weight: &str| {
        let mut h = headless(&["technique=froxel", QUARTER_FROXEL_GRID, weight], W, H);
        (0..33)
            .map(|_| {
                h.render().unwrap();
                buffer(&h, "inscatter")
            })
            .collect::<Vec<_>>()
    };
    // History weight 0: the jitter still advances, so each frame is a single frame's.
    let singles: Vec<f64> = run("froxel.history_weight=0").iter().map(|f| relative_difference(f, &reference)).collect();
    let seq = run("froxel.history_weight=0.9");
    let change = relative_difference(&seq[32], &seq[31]);
    let accumulated = relative_difference(&seq[32], &reference);
    let best = singles.iter().cloned().fold(f64::INFINITY, f64::min);

    eprintln!("froxel: change at frame 32 {change:.2e}; error {accumulated:.5} vs single frames best {best:.5}");
    assert!(change < 1e-3, "frame 32 still changes by {change:.2e}");
    assert!(accumulated < best, "frame 32's error {accumulated:.5} is not below the best single frame's {best:.5}");
}

#[test]
fn dumps_tile_the_volumes_and_stay_finite() {
    let mut h = headless(&["technique=froxel", "froxel.grid=[40, 24, 16]"], W, H);
    h.render().unwrap();
    let derived = |name| komorebi::shafts::epipolar::derived_image(&h, name).unwrap_or_else(|| panic!("no {name}"));
    let (l, t) = (derived("froxel_inscatter"), derived("froxel_transmittance"));
    // 16 slices tile as 4×4.
    assert_eq!((l.width, l.height), (160, 96));
    assert!(all_finite(&l) && all_finite(&t));
    // Transmittance falls from the first slice to the last, in-scatter grows.
    let at = |img: &Image, k: u32, c: usize| img.at((k % 4) * 40 + 20, (k / 4) * 24 + 12)[c];
    assert!(at(&t, 15, 1) < at(&t, 0, 1) && at(&l, 15, 1) > at(&l, 0, 1));
    assert!(all_finite(&buffer(&h, "inscatter")) && all_finite(&buffer(&h, "transmittance")));
}

/// The froxel image on the window room with `froxel.shadow` = `shadow`, after 8 still
/// frames: the sun due north and 25° up, so one shaft enters through the window.
fn window_room(extra: &[&str]) -> Headless {
    let mut o = vec![
        "scene.kind=window",
        "technique=froxel",
        "volumetric.shadow_contrast=0",
        "sun.azimuth_deg=0",
        "sun.elevation_deg=25",
        "atmosphere.haze=0.02",
        "froxel.max_distance=40",
    ];
    o.extend_from_slice(extra);
    let mut h = headless(&o, W, H);
    h.render_frames(8).unwrap();
    h
}

/// The share of the in-scatter on rays the sun reaches nowhere, not even within 0.4 m of
/// them: every point lies behind the room's walls (0.3 m thick) or roof, as the CPU's ray
/// test finds, and far enough from the shaft that no cell or filter straddles its edge.
/// What the froxels put there has leaked through the wall.
fn wall_leak(h: &Headless) -> f64 {
    let added = buffer(h, "inscatter");
    let depth = h.read_linear_depth();
    let info = h.last.clone().unwrap();
    let reach = h.renderer.settings.froxel.max_distance;
    let (mut dark, mut total) = (0.0, 0.0);
    for y in 0..H {
        for x in 0..W {
            let uv = glam::Vec2::new((x as f32 + 0.5) / W as f32, (y as f32 + 0.5) / H as f32);
            let ray = info.camera.ray_dir(uv);
            let s = (depth.at(x, y)[0] * ray.length()).min(reach);
            let dir = ray.normalize();
            let steps = 400;
            let near =
                [glam::Vec3::ZERO, glam::Vec3::X, -glam::Vec3::X, glam::Vec3::Y, -glam::Vec3::Y].map(|d| d * 0.4);
            let lit = (0..steps).any(|i| {
                let p = info.camera.position + dir * (s * (i as f32 + 0.5) / steps as f32);
                near.iter().any(|d| lit_in_room(p + *d, info.sun_direction))
            });
            let l = added.at(x, y)[1] as f64;
            total += l;
            if !lit {
                dark += l;
            }
        }
    }
    dark / total
}

/// The prefiltered map adds no leak: it lets no more light through the wall than the
/// same one point a cell of the full map does. The default 8 taps spread through each cell
/// leak a little less than either, because a cell that straddles the wall is sampled at
/// more depths each frame; the prefiltered cell must stay within a quarter of that.
#[test]
fn prefiltered_shadows_leak_no_more_light_through_the_wall_than_taps() {
    let taps = wall_leak(&window_room(&["froxel.shadow=taps"]));
    let one_tap = wall_leak(&window_room(&["froxel.shadow=taps", "froxel.shadow_taps=1"]));
    let prefiltered = wall_leak(&window_room(&["froxel.shadow=prefiltered"]));
    println!(
        "in-scatter on rays the sun never reaches: 8 taps {taps:.4}, 1 tap {one_tap:.4}, prefiltered {prefiltered:.4}"
    );
    assert!(taps < 0.02, "the taps' own leak {taps}");
    assert!(prefiltered <= one_tap * 1.05, "prefiltered {prefiltered} against one tap's {one_tap}");
    assert!(prefiltered <= taps * 1.25, "prefiltered {prefiltered} against 8 taps' {taps}");
}

#[test]
fn the_prefiltered_map_matches_its_cpu_reference() {
    use komorebi::passes::shadow_moments::prefilter;
    for factor in [4u32, 3] {
        let f = format!("froxel.shadow_downsample={factor}");
        let o = ["froxel.shadow=prefiltered", "shadow.resolution=256", "froxel.shadow_exponent=4", &f];
        let h = window_room(&o);
        let range = h.last.as_ref().unwrap().shadow.first().depth_range as f64;
        let depths: Vec<f64> = h.read_shadow_map().texels().map(|t| t[0] as f64 * range).collect();
        let cpu = prefilter(&depths, 256, factor, 4.0);
        let gpu = komorebi::shafts::epipolar::derived_image(&h, "froxel_shadow_moments").expect("the moments map");
        assert_eq!((gpu.width, gpu.height), (256u32.div_ceil(factor), 256u32.div_ceil(factor)));
        let mut worst = [0.0f64; 3];
        for (g, c) in gpu.texels().zip(&cpu) {
            for (w, d) in worst.iter_mut().zip([g[0] as f64 - c.z0, g[1] as f64 - c.m1, g[2] as f64 - c.m2]) {
                *w = w.max(d.abs());
            }
        }
        println!(
            "downsample {factor}: worst |GPU - CPU| z0 {:.2e} m, m1 {:.2e}, m2 {:.2e}",
            worst[0], worst[1], worst[2]
        );
        // z0 to f32's precision over the map's depth range; the moments to the exp's.
        assert!(worst[0] < 1e-5 * range && worst[1] < 2e-4 && worst[2] < 2e-4, "{worst:?}");
        // The room's walls and the ground beyond the window: real mixtures, not one depth.
        assert!(cpu.iter().any(|m| m.m1 < 0.9), "no texel mixes depths");
    }
}

#[test]
fn the_prefiltered_map_is_remade_exactly_when_the_sun_map_is_redrawn() {
    let remade = |h: &Headless| h.frame_json()["froxel"]["shadow_moments_remade"].as_bool().unwrap();
    let mut h = window_room(&["froxel.shadow=prefiltered"]);
    // 8 still frames: the map drawn once, then reused, and the moments with it.
    assert!(h.renderer.shadow_cached && !remade(&h));
    let first = komorebi::shafts::epipolar::derived_image(&h, "froxel_shadow_moments").unwrap();
    let mut s = h.renderer.settings.clone();
    s.sun.azimuth_deg = 10.0;
    h.set_settings(&s).unwrap();
    h.render().unwrap();
    assert!(!h.renderer.shadow_cached && remade(&h), "a new sun redraws both");
    let moved = komorebi::shafts::epipolar::derived_image(&h, "froxel_shadow_moments").unwrap();
    assert!(first.data != moved.data, "the moments follow the new map");
    // Away to another technique while the sun moves back, then back: remade again.
    s.technique = "none".into();
    s.sun.azimuth_deg = 0.0;
    h.set_settings(&s).unwrap();
    h.render().unwrap();
    s.technique = "froxel".into();
    h.set_settings(&s).unwrap();
    h.render().unwrap();
    assert!(remade(&h), "a map drawn while froxel was not running is not taken for the old one");
    let back = komorebi::shafts::epipolar::derived_image(&h, "froxel_shadow_moments").unwrap();
    assert!(back.data == first.data, "the same sun gives the same moments");
}
