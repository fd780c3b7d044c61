//! Radial-blur light shafts: GPU against the f64 CPU reference, streaks where the
//! canopy breaks the light, zero behind the camera, and no popping or border streaks
//! as the sun leaves the screen.

mod common;

use common::*;
use komorebi::gpu::readback::{read_texture, Image};
use komorebi::passes::radial_blur::RadialParams;
use komorebi::passes::targets::ColorTarget;
use komorebi::shafts::radial::{blur_image, hierarchical_image};
use komorebi::shafts::reference::{gauss5, radial_blur, radial_hierarchical, ImageF64, RadialBlurParams};

const MODES: [&str; 2] = ["radial.mode=mitchell", "radial.mode=hierarchical"];

/// A bright disk behind a comb of vertical bars, on a dim background: f16-exact values.
fn synthetic_occlusion(w: usize, h: usize) -> ImageF64 {
    let mut img = ImageF64::new(w, h, 4);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let d = ((u - 0.55) * w as f64).hypot((v - 0.4) * h as f64);
            let mut c = if d < 12.0 { 8.0 } else { 0.25 + 0.25 * v };
            // The comb: bars 3 px wide every 8 px across the middle band.
            if (20..60).contains(&y) && x % 8 < 3 {
                c = 0.0;
            }
            let c = half::f16::from_f64(c).to_f64();
            img.at_mut(x, y).copy_from_slice(&[c, c * 0.75, c * 0.5, 1.0]);
        }
    }
    img
}

fn upload(h: &komorebi::headless::Headless, img: &ImageF64) -> ColorTarget {
    let rgba: Vec<f32> = img.data.iter().map(|v| *v as f32).collect();
    ColorTarget::from_rgba(&h.ctx.device, &h.ctx.queue, "synthetic", img.width as u32, img.height as u32, &rgba)
}

/// Mean and max relative error over RGB, relative to the reference's scale.
fn compare(gpu: &Image, cpu: &ImageF64) -> (f64, f64) {
    let scale = cpu.data.iter().cloned().fold(0.0, f64::max);
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0);
    for (i, (g, c)) in gpu.data.iter().zip(&cpu.data).enumerate() {
        if i % 4 == 3 {
            continue;
        }
        // Relative error per texel, floored at 1% of the image's peak so near-black
        // texels do not divide by almost zero.
        let e = (*g as f64 - c).abs() / c.abs().max(0.01 * scale);
        sum += e;
        max = max.max(e);
        n += 1;
    }
    (sum / n as f64, max)
}

#[test]
fn gpu_radial_blur_and_gauss_match_the_cpu_reference() {
    let h = headless(&["shadow.resolution=256", "scene.kind=open"], 16, 16);
    let (w, ht) = (160, 90);
    let occ = synthetic_occlusion(w, ht);
    let target = upload(&h, &occ);
    let p =
        RadialBlurParams { sun_uv: [0.55, 0.4], samples: 64, density: 0.9, weight: 0.4, decay: 0.97, exposure: 0.05 };
    let params = RadialParams {
        sun_uv: [p.sun_uv[0] as f32, p.sun_uv[1] as f32],
        density: p.density as f32,
        weight: p.weight as f32,
        decay: p.decay as f32,
        exposure: p.exposure as f32,
        samples: p.samples,
        enabled: 1.0,
    };
    let (radial, blurred) = blur_image(&h.ctx.device, &h.ctx.queue, &target, &params);
    let gpu_radial = read_texture(&h.ctx.device, &h.ctx.queue, &radial.texture);
    let gpu_gauss = read_texture(&h.ctx.device, &h.ctx.queue, &blurred.texture);
    let cpu_radial = radial_blur(&occ, &p);
    // The Gaussian is checked on its own: its input is the GPU's f16 loop output.
    let gpu_radial_f64 =
        ImageF64 { width: w, height: ht, channels: 4, data: gpu_radial.data.iter().map(|v| *v as f64).collect() };
    let cpu_gauss = gauss5(&gpu_radial_f64);
    let (mean_r, max_r) = compare(&gpu_radial, &cpu_radial);
    let (mean_g, max_g) = compare(&gpu_gauss, &cpu_gauss);
    println!("radial: mean {mean_r:.2e} max {max_r:.2e}; gauss: mean {mean_g:.2e} max {max_g:.2e}");
    // Mean within 1e-3. The max allows 1e-2: the loop sums 65 bilinear taps of an image with
    // hard edges, where the GPU's fixed-point filter weights (8 bits of sub-texel
    // position) differ most from exact f64 weights, and the result is stored as f16
    // (relative step 1e-3).
    assert!(mean_r < 1e-3 && max_r < 1e-2, "radial: mean {mean_r} max {max_r}");
    assert!(mean_g < 1e-3 && max_g < 1e-2, "gauss: mean {mean_g} max {max_g}");
}

#[test]
fn gpu_hierarchical_blur_matches_the_cpu_reference() {
    let h = headless(&["shadow.resolution=256", "scene.kind=open"], 16, 16);
    let occ = synthetic_occlusion(160, 90);
    let target = upload(&h, &occ);
    for sun_uv in [[0.55, 0.4], [1.4, -0.3]] {
        let p = RadialBlurParams { sun_uv, samples: 64, density: 0.9, weight: 0.4, decay: 0.97, exposure: 0.05 };
        let params = RadialParams {
            sun_uv: [sun_uv[0] as f32, sun_uv[1] as f32],
            density: 0.9,
            weight: 0.4,
            decay: 0.97,
            exposure: 0.05,
            samples: 64,
            enabled: 1.0,
        };
        let gpu = read_texture(
            &h.ctx.device,
            &h.ctx.queue,
            &hierarchical_image(&h.ctx.device, &h.ctx.queue, &target, &params).texture,
        );
        let (mean_e, max_e) = compare(&gpu, &radial_hierarchical(&occ, &p));
        println!("hierarchical, sun at {sun_uv:?}: mean {mean_e:.2e} max {max_e:.2e}");
        // Three passes of f16 storage and bilinear taps compound: 3e-3 mean, 3e-2 max.
        assert!(mean_e < 3e-3 && max_e < 3e-2, "hierarchical: mean {mean_e} max {max_e}");
        // A kernel fitted to Mitchell's loop: about the same light in total.
        let mitchell = radial_blur(&occ, &p);
        let total = |d: &[f64]| d.iter().enumerate().filter(|(i, _)| i % 4 != 3).map(|(_, v)| v).sum::<f64>();
        let gpu_f64: Vec<f64> = gpu.data.iter().map(|v| *v as f64).collect();
        let ratio = total(&gpu_f64) / total(&mitchell.data);
        println!("  total light against Mitchell's loop: {ratio:.3}");
        // Measured 0.975 and 0.82 on this comb (with the sun off screen the fitted kernel
        // reaches the bright disk a little less); a broken pass (missing, doubled) lands
        // far outside.
        assert!((0.7..1.3).contains(&ratio), "hierarchical adds {ratio:.3}× Mitchell's light");
    }
}

/// #13's criterion for the fast mode as the default: against Mitchell's loop with the
/// same five parameters, on `avenue` at the default view and three other suns (one
/// behind the canopy near the screen's edge), FLIP ≤ 0.05 at 128 samples, and at the
/// preset's 64; the same light within 2%. Measured FLIP 0.016–0.021 at 128 and
/// 0.027–0.042 at 64, light within 1.4% (the geometric taps with Mitchell's decay, before
/// the fitted kernel, gave 0.04–0.21). 600 leaves per tree keep it quick.
#[test]
fn hierarchical_blur_matches_mitchell_with_the_same_parameters() {
    let suns = [(20.0, 0.0), (12.0, 15.0), (30.0, -20.0), (8.0, 35.0)];
    let mut h = headless(&["technique=radial-blur", "scene.leaves_per_tree=600"], 320, 180);
    for (elevation, azimuth) in suns {
        for samples in ["64", "128"] {
            let mitchell = settings(&["technique=radial-blur", "scene.leaves_per_tree=600", "radial.mode=mitchell"])
                .with_override("sun.elevation_deg", &elevation.to_string())
                .and_then(|s| s.with_override("sun.azimuth_deg", &azimuth.to_string()))
                .and_then(|s| s.with_override("radial.samples", samples))
                .unwrap();
            h.set_settings(&mitchell).unwrap();
            h.render().unwrap();
            let (reference, light_m) = (h.read_ldr(), mean(&buffer(&h, "shafts").data));
            h.set_settings(&mitchell.with_override("radial.mode", "hierarchical").unwrap()).unwrap();
            h.render().unwrap();
            let (image, light_h) = (h.read_ldr(), mean(&buffer(&h, "shafts").data));
            let flip = komorebi::bench::metrics::flip_mean(&reference, &image);
            let light = (light_h - light_m).abs() / light_m;
            println!("sun {elevation}°/{azimuth}°, {samples} samples: FLIP {flip:.4}, light {:+.2}%", light * 100.0);
            assert!(flip <= 0.05, "sun {elevation}°/{azimuth}°, {samples} samples: FLIP {flip:.4}");
            assert!(light < 0.02, "sun {elevation}°/{azimuth}°: the shafts' mean differs by {:.1}%", light * 100.0);
        }
    }
}

fn shafts_for(h: &mut komorebi::headless::Headless) -> Image {
    h.render().unwrap();
    buffer(h, "shafts")
}

/// Brightness along a circle of `radius` (in screen heights) around the sun.
fn ring(img: &Image, sun_uv: glam::Vec2, radius: f32) -> Vec<f32> {
    (0..360)
        .filter_map(|deg| {
            let a = (deg as f32).to_radians();
            let x = sun_uv.x * img.width as f32 + a.cos() * radius * img.height as f32;
            let y = sun_uv.y * img.height as f32 + a.sin() * radius * img.height as f32;
            let (x, y) = (x as i32, y as i32);
            ((0..img.width as i32).contains(&x) && (0..img.height as i32).contains(&y))
                .then(|| luminance(img.at(x as u32, y as u32)))
        })
        .collect()
}

fn coefficient_of_variation(v: &[f32]) -> f32 {
    variance(v).sqrt() / mean(v).max(1e-9)
}

#[test]
fn canopy_breaks_the_light_into_streaks_that_open_ground_lacks() {
    for mode in MODES {
        streaks(mode);
    }
}

fn streaks(mode: &str) {
    let mut avenue = headless(&["technique=radial-blur", "shadow.resolution=1024", mode], 320, 180);
    let shafts_avenue = shafts_for(&mut avenue);
    let sun_uv = avenue.last.as_ref().unwrap().sun_uv;
    let mut open = headless(&["technique=radial-blur", "scene.kind=open", "shadow.resolution=256", mode], 320, 180);
    let shafts_open = shafts_for(&mut open);
    let (a, o) = (ring(&shafts_avenue, sun_uv, 0.15), ring(&shafts_open, sun_uv, 0.15));
    assert!(a.len() > 200 && o.len() > 200);
    let (cv_a, cv_o) = (coefficient_of_variation(&a), coefficient_of_variation(&o));
    assert!(mean(&a) > 0.0 && mean(&o) > 0.0);
    assert!(cv_a > 5.0 * cv_o, "{mode}: avenue ring variation {cv_a}, open {cv_o}");
}

#[test]
fn composite_adds_exactly_the_shafts_buffer() {
    let o = ["technique=radial-blur", "shadow.resolution=512", "scene.leaves_per_tree=400"];
    let mut with = headless(&o, 160, 90);
    let shafts = shafts_for(&mut with);
    let hdr_with = with.read_hdr();
    let mut without = headless(&[&o[..], &["technique=none"]].concat(), 160, 90);
    without.render().unwrap();
    let hdr_without = without.read_hdr();
    let mut max_err = 0.0f32;
    for (i, ((a, b), s)) in hdr_with.data.iter().zip(&hdr_without.data).zip(&shafts.data).enumerate() {
        if i % 4 != 3 {
            max_err = max_err.max((a - b - s).abs() / (1.0 + a.abs()));
        }
    }
    assert!(mean(&shafts.data) > 0.01);
    assert!(max_err < 4e-3, "hdr(radial) - hdr(none) differs from shafts by {max_err}");
}

#[test]
fn sun_behind_the_camera_gives_exactly_zero() {
    for mode in MODES {
        let mut h = headless(
            &["technique=radial-blur", "shadow.resolution=512", "sun.azimuth_deg=180", "sun.elevation_deg=20", mode],
            160,
            90,
        );
        let shafts = shafts_for(&mut h);
        assert!(!h.last.as_ref().unwrap().sun_in_front);
        assert!(
            shafts.data.iter().enumerate().all(|(i, v)| i % 4 == 3 || *v == 0.0),
            "{mode}: shafts with the sun behind"
        );
    }
}

/// Renders the sun at azimuths 0..=80 degrees and returns the shafts' total energy per
/// step, asserting on the way that no border row or column outshines its neighbours.
fn sweep(base: &[&str]) -> Vec<f32> {
    let mut h = headless(base, 160, 90);
    let mut energy = Vec::new();
    for az in 0..=80 {
        let s = settings(base).with_override("sun.azimuth_deg", &az.to_string()).unwrap();
        h.set_settings(&s).unwrap();
        let img = shafts_for(&mut h);
        energy.push(img.texels().map(luminance).sum::<f32>());
        let col = |x: u32| mean(&(0..img.height).map(|y| luminance(img.at(x, y))).collect::<Vec<_>>());
        let row = |y: u32| mean(&(0..img.width).map(|x| luminance(img.at(x, y))).collect::<Vec<_>>());
        let (w, ht) = (img.width, img.height);
        for (edge, inner) in [(col(0), col(3)), (col(w - 1), col(w - 4)), (row(0), row(3)), (row(ht - 1), row(ht - 4))]
        {
            assert!(edge <= inner * 1.05 + 1e-4, "{base:?} azimuth {az}: border {edge} vs inside {inner}");
        }
    }
    energy
}

#[test]
fn sweeping_the_sun_off_screen_is_smooth_and_leaves_no_border_streaks() {
    // On open ground nothing but the technique changes the energy as the sun moves, so
    // any jump is the technique's (the disk popping out at the screen edge).
    for mode in MODES {
        sweep_smoothly(mode);
    }
}

fn sweep_smoothly(mode: &str) {
    let energy =
        sweep(&["technique=radial-blur", "scene.kind=open", "shadow.resolution=256", "sun.elevation_deg=10", mode]);
    let peak = energy.iter().cloned().fold(0.0, f32::max);
    assert!(peak > 0.0);
    // A smooth fade may slope, but no single degree may change it by a tenth of its
    // peak, and the slope itself must not kink (a pop shows as a spike in the second
    // difference).
    for (i, w) in energy.windows(3).enumerate() {
        let step = (w[2] - w[1]).abs() / peak;
        let kink = (w[2] - 2.0 * w[1] + w[0]).abs() / peak;
        assert!(step < 0.1, "azimuth {}->{}: energy jumps by {step:.3} of its peak ({energy:?})", i + 1, i + 2);
        assert!(kink < 0.03, "azimuth {}: the energy curve kinks by {kink:.3} ({energy:?})", i + 1);
    }
    assert!(energy[80] < 0.02 * peak, "the effect must have faded by 80 degrees");
    // Under the canopy the energy varies with what the sun hides behind, but the
    // border must stay clean all the same.
    sweep(&[
        "technique=radial-blur",
        "shadow.resolution=512",
        "scene.leaves_per_tree=400",
        "sun.elevation_deg=10",
        mode,
    ]);
}

/// The kernel's (density, samples, decay) as the last frame's report gives them.
fn fitted_for(h: &komorebi::headless::Headless) -> f64 {
    let t = h.renderer.technique().expect("radial runs");
    let report = t.report(&h.ctx.device, &h.ctx.queue, &h.renderer.settings);
    report["radial"]["kernel_fitted_for"]["density"].as_f64().expect("a hierarchical kernel")
}

/// The background fit in flight: the density it fits for and whether it has finished.
fn in_flight(h: &komorebi::headless::Headless) -> Option<(f64, bool)> {
    let t = h.renderer.technique().expect("radial runs");
    let report = t.report(&h.ctx.device, &h.ctx.queue, &h.renderer.settings);
    let f = &report["radial"]["kernel_fit_in_flight"];
    (!f.is_null()).then(|| (f["density"].as_f64().unwrap(), f["finished"].as_bool().unwrap()))
}

/// Blocks until the fit in flight says it has finished: the fit's own signal, not a clock
/// (the loop's bound only turns a hang into a failure).
fn wait_for_the_fit(h: &komorebi::headless::Headless) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while in_flight(h).is_some_and(|(_, finished)| !finished) {
        assert!(std::time::Instant::now() < deadline, "the background fit never finished");
        std::thread::yield_now();
    }
}

/// The viewer's frames refit the hierarchical kernel off the render thread: the frame
/// after a change of `radial.density` still draws the previous kernel, and the first
/// frame after the fit has finished lands it, exactly the one a non-interactive renderer
/// draws at once (the fit takes 50-150 ms, a stutter at every step of a dragged slider).
#[test]
fn interactive_frames_refit_the_kernel_in_the_background() {
    let base = ["technique=radial-blur", "radial.mode=hierarchical", "scene.leaves_per_tree=300"];
    let changed: Vec<&str> = base.iter().copied().chain(["radial.density=0.6"]).collect();
    let mut h = headless(&base, 96, 54);
    h.renderer.interactive = true;
    h.render().unwrap();
    let before = fitted_for(&h);
    assert_eq!(in_flight(&h), None, "the first kernel is fitted on the render thread");
    // A change taken back before its fit lands: the fit for it is dropped when it lands,
    // and the kernel stays the right one throughout.
    h.set_settings(&settings(&changed)).unwrap();
    h.render().unwrap();
    assert!(in_flight(&h).is_some_and(|(d, _)| (d - 0.6).abs() < 1e-6), "a fit for 0.6 runs: {:?}", in_flight(&h));
    h.set_settings(&settings(&base)).unwrap();
    h.render().unwrap();
    assert_eq!(fitted_for(&h), before, "a fit for settings taken back replaced the right kernel");
    wait_for_the_fit(&h);
    h.render().unwrap();
    assert_eq!(in_flight(&h), None, "the finished fit was taken in");
    assert_eq!(fitted_for(&h), before, "a fit for settings taken back replaced the right kernel");
    // A change kept: the first frame draws the previous kernel, the first frame after
    // the fit has finished the new one.
    h.set_settings(&settings(&changed)).unwrap();
    h.render().unwrap();
    assert_eq!(fitted_for(&h), before, "the first interactive frame draws the previous kernel");
    wait_for_the_fit(&h);
    h.render().unwrap();
    assert!((fitted_for(&h) - 0.6).abs() < 1e-6, "the frame after the fit finished draws {}", fitted_for(&h));
    let landed = h.read_ldr();
    let mut at_once = headless(&changed, 96, 54);
    at_once.render().unwrap();
    assert!((fitted_for(&at_once) - 0.6).abs() < 1e-6, "a non-interactive frame fits at once");
    assert_eq!(landed.data, at_once.read_ldr().data, "the fitted kernel draws the same image");
}
