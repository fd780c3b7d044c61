//! Volumetric shafts against the closed-form integral, the shadowed case, the blur, the
//! paper's Figure 9 claim, and the degenerate cases.

mod common;

use common::*;
use glam::{DVec3, Vec2, Vec3};
use komorebi::atmosphere::scattering::{inscatter_closed_form, inscatter_interval};
use komorebi::atmosphere::Coefficients;
use komorebi::gpu::readback::{read_texture, Image};
use komorebi::headless::Headless;

/// Open ground and the exact march: no jitter, no blur, full resolution, no shadow emphasis.
const OPEN_EXACT: [&str; 7] = [
    "scene.kind=open",
    "technique=volumetric",
    "volumetric.jitter=none",
    "volumetric.blur=none",
    "volumetric.resolution_scale=1",
    "volumetric.shadow_contrast=0",
    "shadow.resolution=1024",
];

fn march(h: &mut Headless) -> Image {
    h.render().unwrap();
    buffer(h, "inscatter_raw")
}

/// Mean and max relative error of every pixel's L_in against the closed form for its
/// ray length, on open ground (nothing occludes the sun).
fn analytic_error(samples: u32) -> (f64, f64) {
    let s = format!("volumetric.samples={samples}");
    let o = [&OPEN_EXACT[..], &["atmosphere.haze=0.01", &s]].concat();
    let mut h = headless(&o, 160, 90);
    let raw = march(&mut h);
    let info = h.last.clone().unwrap();
    let c = Coefficients::from_settings(&h.renderer.settings.atmosphere);
    let e_sun = info.sun_color.as_dvec3();
    let max_d = h.renderer.settings.volumetric.max_distance as f64;
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0);
    for y in 0..raw.height {
        for x in 0..raw.width {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / 160.0, (y as f32 + 0.5) / 90.0);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = t[3] as f64;
            let s = if z >= info.camera.far as f64 * 0.999 { max_d } else { (z * ray.length()).min(max_d) };
            let expect = inscatter_closed_form(&c, ray.normalize().dot(info.sun_direction.as_dvec3()), e_sun, s);
            for k in 0..3 {
                let e = (t[k] as f64 - expect[k]).abs() / expect[k];
                sum += e;
                max = max.max(e);
                n += 1;
            }
        }
    }
    (sum / n as f64, max)
}

#[test]
fn open_ground_matches_the_closed_form_integral() {
    let (mean, max) = analytic_error(512);
    println!("512 samples: mean {mean:.2e} max {max:.2e}");
    assert!(max < 0.01, "max relative error {max}");
}

#[test]
fn error_falls_as_samples_rise() {
    let e: Vec<f64> = [8, 32, 128].iter().map(|&n| analytic_error(n).0).collect();
    println!("mean relative error at 8/32/128 samples: {e:?}");
    assert!(e[0] > e[1] && e[1] > e[2], "{e:?}");
}

#[test]
fn shaft_through_the_window_matches_the_integral_over_its_lit_part() {
    let o = [
        "scene.kind=window",
        "technique=volumetric",
        "volumetric.jitter=none",
        "volumetric.blur=none",
        "volumetric.resolution_scale=1",
        "volumetric.shadow_contrast=0",
        "volumetric.samples=512",
        "shadow.resolution=4096",
        "sun.azimuth_deg=0",
        "sun.elevation_deg=25",
        "atmosphere.haze=0.02",
    ];
    let mut h = headless(&o, 96, 54);
    let raw = march(&mut h);
    let info = h.last.clone().unwrap();
    let c = Coefficients::from_settings(&h.renderer.settings.atmosphere);
    let e_sun = info.sun_color.as_dvec3();
    let (mut sum_gpu, mut sum_cpu, mut lit_pixels) = (0.0, 0.0, 0);
    for y in 0..raw.height {
        for x in 0..raw.width {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / 96.0, (y as f32 + 0.5) / 54.0);
            let ray = info.camera.ray_dir(uv);
            let s = (t[3] * ray.length()).min(150.0) as f64;
            let dir = ray.normalize();
            // The exact integral over the ray's lit intervals, found by fine stepping.
            let steps = 4000;
            let mut expect = DVec3::ZERO;
            let cos = dir.as_dvec3().dot(info.sun_direction.as_dvec3());
            for i in 0..steps {
                let (a, b) = (s * i as f64 / steps as f64, s * (i + 1) as f64 / steps as f64);
                let mid = info.camera.position + dir * (0.5 * (a + b)) as f32;
                if lit_in_room(mid, info.sun_direction) {
                    expect += inscatter_interval(&c, cos, e_sun, a, b);
                }
            }
            // Only rays that are lit for part of their length: the interesting case.
            let full = inscatter_closed_form(&c, cos, e_sun, s);
            if expect.y > 0.05 * full.y && expect.y < 0.95 * full.y {
                sum_gpu += t[1] as f64;
                sum_cpu += expect.y;
                lit_pixels += 1;
            }
        }
    }
    assert!(lit_pixels > 50, "only {lit_pixels} rays cross the shaft's edge");
    let rel = (sum_gpu - sum_cpu).abs() / sum_cpu;
    println!("{lit_pixels} partly lit rays, total in-scatter GPU {sum_gpu:.4} vs exact {sum_cpu:.4} ({rel:.2e})");
    assert!(rel < 0.03, "march {sum_gpu} vs analytic {sum_cpu}");
}

/// A synthetic in-scatter image: bright in front (left, 5 m) and dark behind (right,
/// 50 m), with a hard depth edge at x = 32.
fn edge_image(h: &Headless) -> komorebi::passes::targets::ColorTarget {
    let (w, ht) = (64u32, 16u32);
    let rgba: Vec<f32> =
        (0..w * ht).flat_map(|i| if i % w < 32 { [1.0, 1.0, 1.0, 5.0] } else { [0.0, 0.0, 0.0, 50.0] }).collect();
    komorebi::passes::targets::ColorTarget::from_rgba(&h.ctx.device, &h.ctx.queue, "edge", w, ht, &rgba)
}

#[test]
fn bilateral_blur_keeps_a_depth_edge_that_the_gaussian_bleeds() {
    let h = headless(&["scene.kind=open", "shadow.resolution=256"], 16, 16);
    let src = edge_image(&h);
    let blurred = |mode: &str| {
        let s = settings(&[&format!("volumetric.blur={mode}"), "volumetric.blur_radius=4"]);
        let out = komorebi::shafts::volumetric::blur_image(&h.ctx.device, &h.ctx.queue, &src, &s);
        read_texture(&h.ctx.device, &h.ctx.queue, &out.texture)
    };
    let (bilateral, gauss) = (blurred("bilateral"), blurred("gauss"));
    let just_behind = |img: &Image| img.at(33, 8)[0];
    let just_in_front = |img: &Image| img.at(30, 8)[0];
    println!("behind the edge: bilateral {} gauss {}", just_behind(&bilateral), just_behind(&gauss));
    assert!(just_behind(&bilateral) < 0.01 && just_in_front(&bilateral) > 0.99);
    assert!(just_behind(&gauss) > 0.1, "the plain Gaussian must bleed across the edge");
}

/// RMSE of the full-resolution in-scatter against a converged render.
fn rmse(a: &Image, b: &Image) -> f64 {
    let se: f64 = a
        .data
        .iter()
        .zip(&b.data)
        .enumerate()
        .filter(|(i, _)| i % 4 != 3)
        .map(|(_, (x, y))| ((x - y) as f64).powi(2))
        .sum();
    (se / (a.data.len() as f64 * 0.75)).sqrt()
}

#[test]
fn figure9_jitter_and_bilateral_beat_plain_sampling_at_10_samples() {
    let base = ["technique=volumetric", "shadow.resolution=1024", "scene.leaves_per_tree=1300"];
    let inscatter = |extra: &[&str]| {
        let mut h = headless(&[&base[..], extra].concat(), 160, 90);
        h.render().unwrap();
        buffer(&h, "inscatter")
    };
    let reference = inscatter(&["volumetric.samples=512", "volumetric.jitter=none", "volumetric.blur=none"]);
    let plain = inscatter(&["volumetric.samples=10", "volumetric.jitter=none", "volumetric.blur=none"]);
    let noise = inscatter(&["volumetric.samples=10", "volumetric.jitter=blue", "volumetric.blur=none"]);
    let filtered = inscatter(&["volumetric.samples=10", "volumetric.jitter=blue", "volumetric.blur=bilateral"]);
    let (p, n, f) = (rmse(&plain, &reference), rmse(&noise, &reference), rmse(&filtered, &reference));
    println!("RMSE at 10 samples: plain {p:.4}, noise {n:.4}, noise + bilateral {f:.4}");
    assert!(f < p, "jitter + bilateral ({f}) must beat plain sampling ({p})");
}

#[test]
fn no_nan_or_inf_in_any_buffer() {
    let cases: [&[&str]; 6] = [
        &["camera.target=[0, 4.5, -20]"],
        &["camera.position=[0, 1.7, 18]", "camera.target=[0, 1.7, 19]"],
        &["sun.elevation_deg=-5"],
        &["sun.elevation_deg=0"],
        &["sun.elevation_deg=1"],
        &["sun.elevation_deg=90"],
    ];
    for (i, extra) in cases.iter().enumerate() {
        let mut o = vec!["technique=volumetric", "shadow.resolution=512", "scene.leaves_per_tree=300"];
        o.extend_from_slice(extra);
        let mut h = headless(&o, 96, 54);
        if i == 0 {
            // Straight at the sun: aim the camera along the sun direction.
            let to_sun = h.renderer.frame_info().sun_direction;
            let target = Vec3::new(0.4, 1.7, 18.0) + to_sun * 10.0;
            let s = h
                .renderer
                .settings
                .with_override("camera.target", &format!("[{}, {}, {}]", target.x, target.y, target.z))
                .unwrap();
            h.set_settings(&s).unwrap();
        }
        h.render().unwrap();
        for (name, texture) in h.renderer.buffers() {
            let img = read_texture(&h.ctx.device, &h.ctx.queue, texture);
            assert!(all_finite(&img), "{extra:?}: {name} has NaN or Inf");
        }
        assert!(h.renderer.buffers().len() >= 3, "raw, inscatter and transmittance are checked");
        assert!(all_finite(&h.read_hdr()), "{extra:?}: the composited frame");
        assert!(all_finite(&h.read_ldr()), "{extra:?}: output");
    }
}

/// Zero density everywhere, homogeneous or with a height profile (#17), in every
/// technique that marches: no light added, and exactly the image without a technique.
#[test]
fn zero_scattering_adds_nothing_and_changes_nothing() {
    let zero = [
        "atmosphere.haze=0",
        "atmosphere.rayleigh_scale=0",
        "atmosphere.mie_scale=0",
        "shadow.resolution=512",
        "scene.leaves_per_tree=300",
    ];
    let mut n = headless(&[&zero[..], &["technique=none"]].concat(), 96, 54);
    n.render().unwrap();
    for (technique, profile) in [("volumetric", "0"), ("volumetric", "3"), ("froxel", "3"), ("epipolar", "3")] {
        let (t, p) = (format!("technique={technique}"), format!("atmosphere.haze_height_m={profile}"));
        let mut v = headless(&[&zero[..], &[t.as_str(), p.as_str()]].concat(), 96, 54);
        v.render().unwrap();
        let inscatter = buffer(&v, "inscatter");
        let case = format!("{technique}, haze_height_m={profile}");
        assert!(inscatter.data.iter().enumerate().all(|(i, x)| i % 4 == 3 || *x == 0.0), "{case}: light added");
        assert_eq!(v.read_ldr().data, n.read_ldr().data, "{case}: the image must equal the one without a technique");
    }
}

#[test]
fn depth_aware_upsampling_keeps_shafts_off_edges_that_bilinear_smears() {
    use komorebi::shafts::reference::ImageF64;
    let o = [
        "technique=volumetric",
        "volumetric.jitter=none",
        "volumetric.blur=none",
        "volumetric.samples=32",
        "shadow.resolution=1024",
    ];
    let run = |scale: &str| {
        let s = format!("volumetric.resolution_scale={scale}");
        let mut h = headless(&[&o[..], &[&s]].concat(), 160, 90);
        h.render().unwrap();
        (buffer(&h, "inscatter_raw"), buffer(&h, "inscatter"), h.read_linear_depth())
    };
    let (_, full, depth) = run("1");
    let (raw_half, upsampled, _) = run("0.5");
    let low = ImageF64 {
        width: raw_half.width as usize,
        height: raw_half.height as usize,
        channels: 4,
        data: raw_half.data.iter().map(|v| *v as f64).collect(),
    };
    // Pixels at a depth edge: a neighbour within 2 px is at least 30% nearer or farther.
    let (mut err_aware, mut err_bilinear, mut n) = (0.0, 0.0, 0);
    for y in 2..88u32 {
        for x in 2..158u32 {
            let z = depth.at(x, y)[0];
            let edge = (0..25).any(|k| {
                let (dx, dy) = (k % 5, k / 5);
                let zn = depth.at(x + dx - 2, y + dy - 2)[0];
                (zn - z).abs() > 0.3 * z.min(zn)
            });
            if !edge {
                continue;
            }
            let mut bilinear = [0.0; 4];
            low.sample_bilinear((x as f64 + 0.5) / 160.0, (y as f64 + 0.5) / 90.0, &mut bilinear);
            let truth = full.at(x, y)[1] as f64;
            err_aware += (upsampled.at(x, y)[1] as f64 - truth).abs();
            err_bilinear += (bilinear[1] - truth).abs();
            n += 1;
        }
    }
    println!("{n} edge pixels: depth-aware error {:.4}, bilinear {:.4}", err_aware / n as f64, err_bilinear / n as f64);
    assert!(n > 300, "{n} edge pixels");
    assert!(err_aware < 0.6 * err_bilinear, "depth-aware {err_aware} vs bilinear {err_bilinear}");
}

/// #17: the march through a height fog against the f64 reference of the same integral
/// (`atmosphere::height_fog::inscatter_march`, 4,096 steps per ray, the sunlight dimmed by
/// the closed-form optical depth toward the sun), on open ground with nothing shadowing.
#[test]
fn height_fog_matches_the_f64_quadrature_with_sun_path_attenuation() {
    use komorebi::atmosphere::height_fog::{inscatter_march, HeightFog};
    let fog = [
        "volumetric.samples=512",
        "sun.elevation_deg=20",
        "atmosphere.haze=0.02",
        "atmosphere.haze_height_m=3",
        "atmosphere.haze_base_m=0.5",
    ];
    let o = [&OPEN_EXACT[..], &fog[..]].concat();
    let (w, h_px) = (96, 54);
    let mut h = headless(&o, w, h_px);
    let raw = march(&mut h);
    let info = h.last.clone().unwrap();
    let a = &h.renderer.settings.atmosphere;
    let (clear, fog) = (Coefficients::from_settings(a), HeightFog::from_settings(a).expect("a height profile"));
    assert_eq!(clear, Coefficients::clear_air(a), "the haze is its own term, not in the Mie coefficient");
    let (e_sun, to_sun) = (info.sun_color.as_dvec3(), info.sun_direction.as_dvec3());
    let origin = info.camera.position.as_dvec3();
    let max_d = h.renderer.settings.volumetric.max_distance as f64;
    // The same haze without its height profile, homogeneous at β₀ along the whole ray
    // and to the sun: the paper's eq (4) in closed form.
    let homogeneous =
        Coefficients::from_settings(&komorebi::settings::AtmosphereSettings { haze_height_m: 0.0, ..a.clone() });
    let (mut errors, mut profile_effect) = (Vec::new(), Vec::new());
    for y in (0..raw.height).step_by(3) {
        for x in (0..raw.width).step_by(3) {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h_px as f32);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = t[3] as f64;
            let s = if z >= info.camera.far as f64 * 0.999 { max_d } else { (z * ray.length()).min(max_d) };
            let sun = |height: f64| (-fog.optical_depth_to_sun(height, to_sun.y)).exp();
            let dir = ray.normalize();
            let expect = inscatter_march(&clear, &fog, &[], origin, dir, to_sun, e_sun, s, 4096, sun, |_| 1.0);
            let got = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            errors.push(((got - expect).abs() / expect).max_element());
            let flat = komorebi::atmosphere::scattering::inscatter_closed_form(&homogeneous, dir.dot(to_sun), e_sun, s);
            profile_effect.push(((flat - expect).abs() / expect).max_element());
        }
    }
    errors.sort_by(f64::total_cmp);
    let (median, p95) = (errors[errors.len() / 2], errors[errors.len() * 95 / 100]);
    println!("height fog, 512 samples: median {median:.2e}, 95th percentile {p95:.2e} over {} rays", errors.len());
    // The mist is thick near the ground and the sunlight through it dims: the profile's
    // integral is far from the homogeneous one's, so matching it says something.
    profile_effect.sort_by(f64::total_cmp);
    let effect = profile_effect[profile_effect.len() / 2];
    println!("the profile against homogeneous haze: median relative difference {effect:.3}");
    assert!(effect > 0.1, "the height profile changes the integral by only {effect}");
    assert!(median < 0.01 && p95 < 0.03, "median {median}, 95th percentile {p95}");
}

/// #32: the sunlight on the ground is dimmed by the height fog's closed-form
/// transmittance toward the sun (`HeightFog::optical_depth_to_sun`), pixel for pixel
/// against the same frame with the haze homogeneous, which leaves the sunlight whole. With
/// no ambient light and inside the march's range (no aerial perspective), the forward
/// pass's radiance is the sunlight times the surface's response, so the ratio of the two
/// frames is the transmittance itself. A forward shader specialised without its medium
/// code (the `MEDIUM` pipeline constant off while the medium varies) gives 1.
#[test]
fn height_fog_dims_the_sunlight_on_the_ground_by_its_transmittance() {
    use komorebi::atmosphere::height_fog::HeightFog;
    let fog = ["sun.elevation_deg=20", "atmosphere.haze=0.05", "atmosphere.haze_base_m=0.5", "shading.ambient=0"];
    let shaded = |height: &str| {
        let o = [&OPEN_EXACT[..], &fog[..], &[height][..]].concat();
        let mut h = headless(&o, 96, 54);
        h.render().unwrap();
        let hdr = read_texture(&h.ctx.device, &h.ctx.queue, &h.renderer.targets.hdr);
        (hdr, h.read_linear_depth(), h)
    };
    let (clear, _, _) = shaded("atmosphere.haze_height_m=0");
    let (dimmed, depth, h) = shaded("atmosphere.haze_height_m=3");
    let a = &h.renderer.settings.atmosphere;
    let profile = HeightFog::from_settings(a).expect("a height profile");
    let sin_elevation = h.last.as_ref().unwrap().sun_direction.y as f64;
    let expect = (-profile.optical_depth_to_sun(0.0, sin_elevation)).exp();
    let max_d = h.renderer.settings.volumetric.max_distance;
    let mut ratios = Vec::new();
    for y in 0..clear.height {
        for x in 0..clear.width {
            let (c, d) = (luminance(clear.at(x, y)), luminance(dimmed.at(x, y)));
            if depth.at(x, y)[0] < 0.9 * max_d && c > 1e-3 {
                ratios.push((d / c) as f64);
            }
        }
    }
    assert!(ratios.len() > 500, "{} ground pixels in range", ratios.len());
    ratios.sort_by(f64::total_cmp);
    let (lo, hi) = (ratios[0], ratios[ratios.len() - 1]);
    println!("ground under the fog / clear: {lo:.5}..{hi:.5} over {} pixels, closed form {expect:.5}", ratios.len());
    assert!(expect < 0.7, "the fog dims the sun to only {expect}: the test needs a denser one");
    assert!((lo - expect).abs() < 2e-3 * expect && (hi - expect).abs() < 2e-3 * expect, "{lo}..{hi} against {expect}");
}

/// #17: the `mist` preset keeps the sunlit open field beyond the avenue from turning
/// white, where today's homogeneous haze veils it, and its light gathers under the trees:
/// the light added over the avenue's sunlit ground, against that over the field, is a
/// larger share than with today's haze.
#[test]
fn the_mist_preset_leaves_the_open_field_clear() {
    use komorebi::figures::mist::{mist_settings, sunlit_ground};
    let small = ["shadow.resolution=1024", "scene.leaves_per_tree=600", "technique=volumetric"];
    let base = settings(&small);
    let mut h = common::open(&base, 160, 90);
    h.render().unwrap();
    let [default, default_avenue] = sunlit_ground(&h);
    h.set_settings(&mist_settings(&base).unwrap()).unwrap();
    h.render().unwrap();
    let [field, avenue] = sunlit_ground(&h);
    let (share, default_share) = (avenue.added / field.added, default_avenue.added / default.added);
    println!(
        "open field, displayed: default {:.3}, mist {:.3}; added over the avenue / over the field: default {default_share:.3}, mist {share:.3}",
        default.displayed, field.displayed
    );
    assert!(default.pixels > 100 && field.pixels > 100 && avenue.pixels > 100, "{default:?} {field:?} {avenue:?}");
    assert!(
        field.displayed < default.displayed,
        "the mist veils the field more than today: {field:?} against {default:?}"
    );
    assert!(
        share > default_share,
        "the mist's light is no more under the trees than today's: {share} against {default_share}"
    );
}

/// #17: the drifting noise moves the haze about (per-pixel in-scatter changes) without
/// adding or removing much of it (the mean stays within 15%), on open ground.
#[test]
fn density_noise_moves_the_haze_about_without_adding_much() {
    let o = |noise: &str| {
        let n = format!("atmosphere.noise={noise}");
        let base = ["scene.kind=open", "technique=volumetric", "volumetric.jitter=none", "volumetric.blur=none"];
        let fog = [
            "atmosphere.haze=0.02",
            "atmosphere.haze_height_m=3",
            "atmosphere.noise_scale_m=8",
            "shadow.resolution=512",
        ];
        let mut h = headless(&[&base[..], &fog[..], &[n.as_str()]].concat(), 96, 54);
        march(&mut h)
    };
    let (plain, noisy) = (o("0"), o("0.8"));
    assert!(all_finite(&noisy));
    let lum = |img: &Image| img.data.chunks_exact(4).map(luminance).collect::<Vec<f32>>();
    let (a, b) = (lum(&plain), lum(&noisy));
    let (ma, mb) = (mean(&a), mean(&b));
    let changed = a.iter().zip(&b).filter(|(x, y)| (*x - *y).abs() > 0.05 * x.abs().max(1e-6)).count();
    println!("noise: mean in-scatter {mb:.4} against {ma:.4}, {changed} of {} pixels changed by over 5%", a.len());
    assert!((mb / ma - 1.0).abs() < 0.15, "the noise added or removed haze: {mb} against {ma}");
    assert!(changed > a.len() / 10, "the noise changed only {changed} pixels");
}

/// #17: with wind the noise drifts: frames a second apart differ far more than without
/// wind. Open ground, so no swaying leaves move the shadows.
#[test]
fn density_noise_drifts_with_the_wind_and_only_then() {
    let frames = |wind: &str| {
        let w = format!("animation.wind={wind}");
        let o = [
            "scene.kind=open",
            "technique=volumetric",
            "volumetric.jitter=none",
            "volumetric.blur=none",
            "atmosphere.haze=0.02",
            "atmosphere.noise=0.8",
            "atmosphere.noise_scale_m=8",
            "animation.frame_rate=2",
            "shadow.resolution=512",
            "volumetric.resolution_scale=1",
            "volumetric.history_weight=0",
            &w,
        ];
        let mut h = headless(&o, 64, 36);
        h.render_frames(1).unwrap();
        let first = buffer(&h, "inscatter_raw");
        h.renderer.settings.animation.time_s = 1.0;
        h.render_frames(3).unwrap();
        (first, buffer(&h, "inscatter_raw"))
    };
    // Values that moved by more than 2%. Without wind only the march's per-frame start
    // offset moves the samples through the (still) noise; with wind the noise itself moves.
    let moved = |(a, b): &(Image, Image)| {
        a.data.iter().zip(&b.data).filter(|(x, y)| (*x - *y).abs() > 0.02 * x.abs().max(1e-3)).count()
    };
    let (still, windy) = (moved(&frames("0")), moved(&frames("2")));
    let n = 64 * 36 * 4;
    println!("values moved by over 2%: {still} still, {windy} with wind, of {n}");
    assert!(
        windy > n / 10 && windy > 5 * still,
        "with wind the haze did not drift: {windy} values moved, {still} without"
    );
}

/// `atmosphere.volumes=[…]` for one volume.
fn volume(shape: &str, center: [f32; 3], size: [f32; 3], density: f32, edge: f32) -> String {
    format!("{{shape=\"{shape}\", center={center:?}, size={size:?}, density={density}, edge_m={edge}}}")
}

fn volumes(list: &[String]) -> String {
    format!("atmosphere.volumes=[{}]", list.join(", "))
}

/// #17: the march through two fog volumes (an ellipsoid on the ground across the view
/// and a box nearer the camera, both with soft edges, the sunlight dimmed through them
/// in closed form) against the f64 reference of the same integral
/// (`atmosphere::height_fog::inscatter_march` with the volumes, 4,096 steps per ray).
#[test]
fn fog_volumes_match_the_f64_quadrature_with_sun_path_attenuation() {
    use komorebi::atmosphere::height_fog::{inscatter_march, HeightFog};
    use komorebi::atmosphere::volumes::LocalVolume;
    let list = volumes(&[
        volume("ellipsoid", [0.0, 1.0, -5.0], [30.0, 5.0, 40.0], 0.03, 2.0),
        volume("box", [2.0, 1.5, 10.0], [6.0, 4.0, 5.0], 0.05, 0.8),
    ]);
    let o =
        [&OPEN_EXACT[..], &["volumetric.samples=512", "sun.elevation_deg=25", "atmosphere.haze=0.004", &list]].concat();
    let (w, h_px) = (96, 54);
    let mut h = headless(&o, w, h_px);
    let raw = march(&mut h);
    let info = h.last.clone().unwrap();
    let a = &h.renderer.settings.atmosphere;
    assert_eq!(a.volumes.len(), 2);
    let local: Vec<LocalVolume> = a.volumes.iter().map(LocalVolume::from_settings).collect();
    // No height profile: the plain haze stays in the Mie coefficient, the fog term is empty.
    let (clear, fog) =
        (Coefficients::from_settings(a), HeightFog { beta0: 0.0, scale_height: f64::INFINITY, base: 0.0 });
    let (e_sun, to_sun) = (info.sun_color.as_dvec3(), info.sun_direction.as_dvec3());
    let origin = info.camera.position.as_dvec3();
    let max_d = h.renderer.settings.volumetric.max_distance as f64;
    let (mut errors, mut gain) = (Vec::new(), Vec::new());
    for y in (0..raw.height).step_by(3) {
        for x in (0..raw.width).step_by(3) {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h_px as f32);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = t[3] as f64;
            let s = if z >= info.camera.far as f64 * 0.999 { max_d } else { (z * ray.length()).min(max_d) };
            let dir = ray.normalize();
            let expect = inscatter_march(&clear, &fog, &local, origin, dir, to_sun, e_sun, s, 4096, |_| 1.0, |_| 1.0);
            let without = inscatter_march(&clear, &fog, &[], origin, dir, to_sun, e_sun, s, 4096, |_| 1.0, |_| 1.0);
            let got = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            errors.push(((got - expect).abs() / expect).max_element());
            gain.push(expect.y / without.y);
        }
    }
    errors.sort_by(f64::total_cmp);
    gain.sort_by(f64::total_cmp);
    let (median, p95) = (errors[errors.len() / 2], errors[errors.len() * 95 / 100]);
    println!(
        "fog volumes, 512 samples: median {median:.2e}, 95th percentile {p95:.2e} over {} rays; the volumes scale the in-scatter by {:.2} to {:.2}",
        errors.len(),
        gain[0],
        gain[gain.len() - 1]
    );
    assert!(median < 0.01 && p95 < 0.03, "median {median}, 95th percentile {p95}");
    assert!(gain[gain.len() - 1] > 2.0, "the volumes must matter to the reference: gain {gain:?}");
}

/// The in-scatter of `technique` at 96×54 with `extra` settings.
fn inscatter_with(technique: &str, extra: &[&str]) -> (Image, Vec<f32>) {
    let t = format!("technique={technique}");
    let base = ["scene.kind=open", "volumetric.jitter=none", "shadow.resolution=512", t.as_str()];
    let mut h = headless(&[&base[..], extra].concat(), 96, 54);
    h.render().unwrap();
    (buffer(&h, "inscatter"), h.read_ldr().data)
}

/// #17, no energy from nowhere: a volume behind the camera, on the side away from the
/// sun (so no ray toward the sun from anything in view crosses it), changes neither the
/// in-scatter (up to rounding: the marches take their heterogeneous path) nor the image.
#[test]
fn a_fog_volume_outside_the_view_changes_nothing() {
    let h = headless(&["scene.kind=open"], 16, 9);
    let info = h.renderer.frame_info();
    let (eye, forward, to_sun) = (info.camera.position, info.camera.forward(), info.sun_direction);
    assert!(forward.dot(to_sun) > 0.2, "the premise: the sun is ahead of the camera");
    let c = eye - forward * 30.0 - to_sun * 10.0;
    let behind = volumes(&[volume("ellipsoid", c.to_array(), [10.0, 10.0, 10.0], 0.2, 1.0)]);
    for technique in ["volumetric", "froxel", "epipolar"] {
        let (plain, plain_ldr) = inscatter_with(technique, &[]);
        let (with, with_ldr) = inscatter_with(technique, &[&behind]);
        let worst = plain
            .data
            .iter()
            .zip(&with.data)
            .enumerate()
            .filter(|(i, _)| i % 4 != 3)
            .map(|(_, (a, b))| (a - b).abs() / a.abs().max(1e-6))
            .fold(0.0f32, f32::max);
        let image = plain_ldr.iter().zip(&with_ldr).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max) * 255.0;
        println!("{technique}: a volume out of view changes the in-scatter by at most {worst:.1e}, the image by {image:.2} levels of 255");
        // The in-scatter target is f16: one step of its 10-bit mantissa is up to 2⁻¹⁰.
        assert!(worst <= 2.0 / 1024.0, "{technique}: the in-scatter changed by {worst}, over two f16 steps");
        assert!(image <= 1.0, "{technique}: the image changed by {image} levels of 255");
    }
}

/// #17, no energy from nowhere: a volume around the camera adds in-scatter in front of
/// every pixel, in every technique that marches (epipolar takes the medium at the eye).
#[test]
fn a_fog_volume_around_the_camera_adds_in_scatter_in_front_of_every_pixel() {
    let h = headless(&["scene.kind=open"], 16, 9);
    let eye = h.renderer.frame_info().camera.position;
    let around = volumes(&[volume("box", eye.to_array(), [12.0, 8.0, 12.0], 0.03, 1.0)]);
    for technique in ["volumetric", "froxel", "epipolar"] {
        let (plain, _) = inscatter_with(technique, &["atmosphere.haze=0"]);
        let (with, _) = inscatter_with(technique, &["atmosphere.haze=0", &around]);
        let ratios: Vec<f32> = plain
            .data
            .chunks_exact(4)
            .zip(with.data.chunks_exact(4))
            .map(|(a, b)| luminance(b) / luminance(a).max(1e-9))
            .collect();
        let least = ratios.iter().copied().fold(f32::INFINITY, f32::min);
        println!("{technique}: a volume around the camera multiplies every pixel's in-scatter by at least {least:.2}");
        assert!(least > 2.0, "{technique}: some pixel gained only ×{least}");
        assert!(all_finite(&with), "{technique}: NaN or Inf inside the volume");
    }
}

/// #17: no NaN or Inf with the thinnest and the tallest height profile, with the camera
/// inside a volume (and on its surface), and with the sun on the horizon, in every
/// buffer of every technique.
#[test]
fn no_nan_or_inf_in_extreme_media() {
    let inside = volumes(&[
        volume("ellipsoid", [0.4, 1.7, 18.0], [4.0, 4.0, 4.0], 0.5, 2.0),
        volume("box", [0.4, 2.7, 18.0], [2.0, 2.0, 2.0], 0.5, 0.0),
    ]);
    let cases: [&[&str]; 4] = [
        &["atmosphere.haze=0.5", "atmosphere.haze_height_m=0.1", "atmosphere.noise=1"],
        &["atmosphere.haze=0.5", "atmosphere.haze_height_m=10000"],
        &["atmosphere.haze_height_m=3", &inside],
        &["sun.elevation_deg=0", "atmosphere.haze_height_m=3", "atmosphere.noise=0.5", &inside],
    ];
    for technique in techniques() {
        for extra in cases {
            let t = format!("technique={technique}");
            let base = ["shadow.resolution=512", "scene.leaves_per_tree=200", "scene.trees_per_row=4", t.as_str()];
            let mut h = headless(&[&base[..], extra].concat(), 48, 27);
            h.render().unwrap();
            for (name, texture) in h.renderer.buffers() {
                let img = read_texture(&h.ctx.device, &h.ctx.queue, texture);
                assert!(all_finite(&img), "{technique} {extra:?}: {name} has NaN or Inf");
            }
            assert!(all_finite(&h.read_hdr()), "{technique} {extra:?}: the composited frame");
        }
    }
}
