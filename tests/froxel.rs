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

fn relative_difference(a: &Image, b: &Image) -> f64 {
    let rgb = |i: &usize| i % 4 != 3;
    let num: f64 = (0..a.data.len()).filter(rgb).map(|i| (a.data[i] as f64 - b.data[i] as f64).abs()).sum();
    let den: f64 = (0..b.data.len()).filter(rgb).map(|i| (b.data[i] as f64).abs()).sum();
    num / den.max(1e-30)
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
