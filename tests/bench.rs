//! The benchmark and the comparison figures.

mod common;

use common::*;
use komorebi::bench::metrics::{flip_mean, psnr_db};
use komorebi::bench::sweep::{apply, reference_image};
use std::process::Command;

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("komorebi-bench-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn quick_bench_fills_the_json_shape_and_plots() {
    let dir = temp_dir("smoke");
    let json = dir.join("report.json");
    let o = Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .args([
            "bench",
            "--quick",
            "--width",
            "96",
            "--height",
            "54",
            "--frames",
            "2",
            "--json",
            json.to_str().unwrap(),
        ])
        .args(["--stability-frames", "2", "--steady-frames", "2"])
        .args(["--set", "scene.leaves_per_tree=300"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("FLIP") && stdout.contains("volumetric") && stdout.contains("ghosting"), "{stdout}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for k in ["adapter", "backend", "device_type", "driver"] {
        assert!(r["device"][k].is_string(), "device.{k}");
    }
    assert_eq!(r["width"], 96);
    assert_eq!(r["height"], 54);
    assert_eq!(r["frames"], 2);
    assert!(["gpu-timestamps", "cpu-wall"].contains(&r["timing"].as_str().unwrap()));
    assert!(r["base_frame_ms"].as_f64().unwrap() > 0.0);
    let results = r["results"].as_array().unwrap();
    // Unless told otherwise the sweep runs on the avenue and in the window room.
    for scene in ["avenue", "window"] {
        for t in common::techniques() {
            assert!(results.iter().any(|x| x["technique"] == t && x["scene"] == scene), "no {t} result on {scene}");
        }
    }
    assert_fronts_marked(results);
    for x in results {
        assert!(x["label"].is_string() && x["settings"].is_object());
        assert!(x["gpu_ms"]["total"].as_f64().unwrap() > 0.0);
        let flip = x["flip_mean"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&flip));
        assert!(x["psnr_db"].as_f64().unwrap() > 0.0);
        // Techniques without history leave nothing behind a pan.
        let stochastic = x["settings"]["epipolar.march"] == "stochastic";
        if !["froxel", "volumetric"].contains(&x["technique"].as_str().unwrap()) && !stochastic
            || x["settings"]["volumetric.temporal"] == "false"
        {
            assert_eq!(x["ghosting"].as_f64().unwrap(), 0.0, "{x}");
        }
    }
    // flicker is flicker_raw less the brute force's own, which every configuration with
    // the default shadow settings shares.
    for scene in ["avenue", "window"] {
        let brute_flicker: Vec<f64> = results
            .iter()
            .filter(|x| x["scene"] == scene)
            .map(|x| x["flicker_raw"].as_f64().unwrap() - x["flicker"].as_f64().unwrap())
            .collect();
        assert!(brute_flicker.iter().all(|b| (b - brute_flicker[0]).abs() < 1e-9), "{scene}: {brute_flicker:?}");
        // The avenue's leaves sway; nothing in the window room moves with the wind.
        assert_eq!(brute_flicker[0] > 0.0, scene == "avenue", "{scene}: {brute_flicker:?}");
    }
    // The physical reference is far from no shafts and near the march.
    let flip = |t: &str| results.iter().find(|x| x["technique"] == t).unwrap()["flip_mean"].as_f64().unwrap();
    assert!(flip("none") > 2.0 * flip("volumetric"), "none {} volumetric {}", flip("none"), flip("volumetric"));
    // The resolution sweep: every technique at both quick sizes.
    let sweep = r["resolution_sweep"].as_array().unwrap();
    for t in common::techniques() {
        for (w, h) in [(160, 90), (320, 180)] {
            let n = sweep.iter().filter(|p| p["technique"] == t && p["width"] == w && p["height"] == h).count();
            assert_eq!(n, 1, "{t} at {w}x{h} in the resolution sweep");
        }
    }
    assert!(sweep.iter().all(|p| p["total_ms"].as_f64().unwrap() > 0.0));
    // Temporal on and off for the march, grid sizes for the froxels.
    let temporal = |on: &str| results.iter().any(|x| x["settings"]["volumetric.temporal"] == on);
    assert!(temporal("true") && temporal("false"), "the volumetric ladder has temporal on and off");
    assert!(results.iter().filter(|x| x["technique"] == "froxel").any(|x| x["settings"]["froxel.grid"].is_string()));
    let stochastic = |x: &&serde_json::Value| x["settings"]["epipolar.march"] == "stochastic";
    assert!(results.iter().filter(stochastic).all(|x| x["ghosting"].as_f64().unwrap() > 0.0), "its history trails");
    let volumetric = results.iter().find(|x| x["technique"] == "volumetric").unwrap();
    assert!(volumetric["gpu_ms"]["march"].as_f64().unwrap() > 0.0, "per-pass times");
    assert!(volumetric["settings"]["volumetric.samples"].is_string());
    // One plot a scene.
    let report: komorebi::bench::sweep::Report = serde_json::from_value(r.clone()).unwrap();
    for scene in ["avenue", "window"] {
        let plot = image::open(dir.join(format!("report-pareto-{scene}.png"))).unwrap().to_rgb8();
        check_plot(&plot, &komorebi::bench::sweep::pareto_points(&report, scene));
    }
}

/// Each result's `on_front` against the definition, checked pair by pair: a result is on
/// its scene's front unless another result of that scene is as fast and more accurate,
/// or faster and as accurate (of two equal results, the first is on it).
fn assert_fronts_marked(results: &[serde_json::Value]) {
    let cost =
        |x: &serde_json::Value| (x["gpu_ms"]["total"].as_f64().unwrap(), x["flip_same_shadow"].as_f64().unwrap());
    for (i, a) in results.iter().enumerate() {
        let (ta, ea) = cost(a);
        let beaten = results.iter().enumerate().any(|(j, b)| {
            let (tb, eb) = cost(b);
            j != i && b["scene"] == a["scene"] && tb <= ta && eb <= ea && (tb < ta || eb < ea || j < i)
        });
        assert_eq!(a["on_front"].as_bool().unwrap(), !beaten, "{a}");
    }
    for scene in ["avenue", "window"] {
        assert!(results.iter().any(|x| x["scene"] == scene && x["on_front"] == true), "{scene} has a front");
    }
}

/// The plot draws every point where the layout puts it, in its technique's colour.
fn check_plot(plot: &image::RgbImage, points: &[komorebi::figures::plot::Point]) {
    let legend: Vec<&str> = common::techniques();
    let layout = komorebi::figures::plot::layout(points, &legend);
    assert_eq!(plot.dimensions(), (layout.width, layout.height));
    for (i, (p, m)) in points.iter().zip(&layout.markers).enumerate() {
        let m = m.expect("every point has a time and an error");
        let covered = layout.markers.iter().enumerate().skip(i + 1).any(|(_, o)| o.is_some_and(|o| o.intersects(&m)));
        if covered {
            continue; // a later marker drawn over this one
        }
        let centre = plot.get_pixel(((m.x0 + m.x1) / 2.0) as u32, ((m.y0 + m.y1) / 2.0) as u32).0;
        assert_eq!(centre, komorebi::figures::plot::series_colour(p.series), "{}'s marker", p.label);
    }
}

#[test]
fn flip_of_the_reference_against_itself_is_zero() {
    let mut h = headless(&["scene.leaves_per_tree=300"], 96, 54);
    let base = h.renderer.settings.clone();
    let reference = reference_image(&mut h, &base).unwrap();
    assert_eq!(flip_mean(&reference, &reference), 0.0);
    assert!(psnr_db(&reference, &reference).is_infinite());
    h.set_settings(&apply(&base, &[("technique", "none")]).unwrap()).unwrap();
    h.render().unwrap();
    assert!(flip_mean(&reference, &h.read_ldr()) > 0.01, "no shafts must differ from the reference");
}

#[test]
fn volumetric_error_falls_as_samples_rise() {
    let mut h = headless(&["scene.leaves_per_tree=600"], 160, 90);
    let base = h.renderer.settings.clone();
    let reference = reference_image(&mut h, &base).unwrap();
    let mut errors = Vec::new();
    for n in ["4", "16", "64"] {
        let o = [
            ("technique", "volumetric"),
            ("volumetric.samples", n),
            ("volumetric.jitter", "none"),
            ("volumetric.blur", "none"),
            ("volumetric.resolution_scale", "1"),
            ("shadow.resolution", "4096"),
        ];
        h.set_settings(&apply(&base, &o).unwrap()).unwrap();
        h.render().unwrap();
        errors.push(flip_mean(&reference, &h.read_ldr()));
    }
    println!("FLIP at 4/16/64 samples: {errors:?}");
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
}

#[test]
fn compare_writes_every_figure_with_its_panels() {
    let dir = temp_dir("figures");
    let (w, h) = (128, 72);
    let s = settings(&["scene.leaves_per_tree=300", "shadow.resolution=512"]);
    let written = komorebi::figures::compare(&s, &dir, w, h).unwrap();
    assert_eq!(written.len(), komorebi::figures::figures().len());
    for (file, panels, columns) in komorebi::figures::figures() {
        let img = image::open(dir.join(file)).unwrap();
        let expect = komorebi::figures::grid::composed_size(panels, columns, w, h);
        assert_eq!((img.width(), img.height()), expect, "{file}: {panels} panels");
        // The panels differ from one another (each shows something else).
        let rgb = img.to_rgb8();
        let panel = |i: u32| {
            let (x0, y0) = (8 + (i % columns) * (w + 8), 34 + (i / columns) * (h + 26 + 8));
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| rgb.get_pixel(x0 + x, y0 + y).0)
                .collect::<Vec<_>>()
        };
        for i in 1..panels {
            assert_ne!(panel(0), panel(i), "{file}: panel {i} equals panel 0");
        }
    }
}

/// `bench --speedup`: the epipolar ladder against its brute force, with the time of both,
/// their ratio (computed from the two, not made up) and FLIP of both.
#[test]
fn speedup_reports_epipolar_against_its_brute_force() {
    let dir = temp_dir("speedup");
    let json = dir.join("speedup.json");
    let o = Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .args(["bench", "--speedup", "--quick", "--sizes", "64x36", "--frames", "1", "--brute-frames", "1"])
        .args([
            "--json",
            json.to_str().unwrap(),
            "--set",
            "scene.leaves_per_tree=200",
            "--set",
            "shadow.resolution=256",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = r["rows"].as_array().unwrap();
    let tree =
        |on: &str| rows.iter().find(|x| x["technique"] == "epipolar" && x["label"].as_str().unwrap().contains(on));
    for row in [tree("min_max=true").expect("tree on"), tree("min_max=false").expect("tree off")] {
        let (own, brute) = (row["shafts_ms"].as_f64().unwrap(), row["brute_shafts_ms"].as_f64().unwrap());
        assert!(own > 0.0 && brute > 0.0);
        assert!((row["speedup"].as_f64().unwrap() - brute / own).abs() < 1e-9 * brute / own);
        for k in ["flip", "brute_flip", "flip_vs_brute"] {
            assert!((0.0..=1.0).contains(&row[k].as_f64().unwrap()), "{k}");
        }
        // Its own error is not zero (it interpolates), and is no more than its distance
        // from the reference plus the brute force's (FLIP is a perceptual distance, not
        // a metric, so with room).
        let (own, total, floor) = (
            row["flip_vs_brute"].as_f64().unwrap(),
            row["flip"].as_f64().unwrap(),
            row["brute_flip"].as_f64().unwrap(),
        );
        assert!(own > 0.0 && own <= 2.0 * (total + floor), "FLIP against the brute force {own}");
        let fraction = row["report"]["epipolar"]["marched_fraction"].as_f64().unwrap();
        assert!(fraction > 0.0 && fraction <= 1.0);
        let passes: Vec<&str> = row["passes"].as_array().unwrap().iter().map(|p| p["pass"].as_str().unwrap()).collect();
        for pass in ["epi endpoints", "epi coords", "epi refine", "epi march", "epi interpolate", "epi unwarp"] {
            assert!(passes.contains(&pass), "{pass} missing from {passes:?}");
        }
    }
    let has_tree = |row: &serde_json::Value| row["passes"].as_array().unwrap().iter().any(|p| p["pass"] == "epi tree");
    assert!(has_tree(tree("min_max=true").unwrap()) && !has_tree(tree("min_max=false").unwrap()));
}

fn bench_single(extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .args(["bench", "--single", "--width", "32", "--height", "18", "--frames", "1"])
        .args(["--set", "scene.leaves_per_tree=200", "--set", "shadow.resolution=256"])
        .args(extra)
        .output()
        .unwrap()
}

/// `bench --single` alternates the base frame and the technique's over rounds and says
/// what the technique adds in milliseconds, with its spread and its share of the base.
#[test]
fn single_bench_reports_the_technique_against_the_base_frame_over_rounds() {
    let o = bench_single(&["--rounds", "2", "--technique", "volumetric"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tables = komorebi::bench::single::parse_tables(&out);
    let kinds: Vec<(bool, komorebi::bench::single::Motion)> =
        tables.iter().map(|t| (t.is_base_frame(), t.motion())).collect();
    use komorebi::bench::single::Motion::{Moving, Static};
    assert_eq!(kinds, [(true, Moving), (false, Moving), (true, Static), (false, Static)], "{out}");
    for t in &tables {
        assert!(t.ms("total").is_some_and(|ms| ms > 0.0), "{out}");
        assert_eq!(t.ms("march").is_some(), !t.is_base_frame(), "the march is the technique's: {out}");
        assert!(
            t.ms("shadow").is_some() == (t.motion() == Moving),
            "the shadow pass runs only for a moving sun: {out}"
        );
    }
    let adds: Vec<&str> = out.lines().filter(|l| l.contains("volumetric adds")).collect();
    assert_eq!(adds.len(), 2, "{out}");
    assert!(adds.iter().all(|l| l.contains(" ms [") && l.contains("% of the base frame's")), "{out}");
}

/// `--baseline` runs another build's binary (here this one) round by round beside this
/// build and prints each pass's milliseconds for both and their ratio; a baseline that
/// cannot run is an error naming it.
#[test]
fn single_bench_compares_pass_by_pass_with_a_baseline_binary() {
    let o = bench_single(&["--rounds", "2", "--baseline", env!("CARGO_BIN_EXE_komorebi")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("medians over 2 rounds each"), "{out}");
    for section in ["moving sun", "static (shadow map reused)"] {
        assert!(out.contains(section), "{section}: {out}");
    }
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| ["forward", "resolve", "total"].contains(&l.split_whitespace().next().unwrap_or("")))
        .collect();
    // A still view keeps the forward pass's frame (`shadow.cache`): static has no forward row.
    assert_eq!(rows.len(), 5, "forward, resolve and total moving, resolve and total static: {out}");
    let static_rows = &out[out.find("static (shadow map reused)").unwrap()..];
    assert!(!static_rows.contains("forward"), "{out}");
    assert!(rows.iter().all(|r| r.matches(" ms [").count() == 2 && r.trim_end().ends_with('×')), "{out}");
    let missing = std::env::temp_dir().join(format!("komorebi-no-such-build-{}", std::process::id()));
    let o = bench_single(&["--baseline", missing.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(missing.to_str().unwrap()) && !err.contains("panicked"), "{err}");
}

/// The sweep's `flip_same_shadow` and `flicker` (the excess over the brute force's) mean
/// what they say: the brute force scored against itself is 0 in both, and a deliberately
/// noisier setting (4 white-jittered samples, no blur) errs and flickers more than a
/// smooth one (64 samples, bilateral blur).
#[test]
fn same_shadow_flip_and_flicker_excess_measure_the_techniques_own_error() {
    use komorebi::bench::stability::StabilityOptions;
    use komorebi::bench::sweep::{config, same_shadow, score, SAME_SHADOW_OVERRIDES};
    let so = StabilityOptions { warmup: 2, frames: 8, steady: 2, ..Default::default() };
    let mut h = headless(&["scene.leaves_per_tree=600", "shadow.resolution=1024"], 160, 90);
    let base = h.renderer.settings.clone();
    let reference = reference_image(&mut h, &base).unwrap();
    let brute = same_shadow(&mut h, &base, &so).unwrap();
    let mut run = |pairs: &[(&str, &str)]| {
        let pairs: Vec<(&str, String)> = pairs.iter().map(|(k, v)| (*k, v.to_string())).collect();
        let c = config("volumetric", &pairs);
        let s = apply(&base, &c.overrides).unwrap();
        score(&mut h, &c, &s, &reference, &brute, 1, &so).unwrap().0
    };
    let itself = run(SAME_SHADOW_OVERRIDES);
    let full = [("volumetric.resolution_scale", "1"), ("volumetric.temporal", "false")];
    let noisy =
        run(&[&full[..], &[("volumetric.samples", "4"), ("volumetric.jitter", "white"), ("volumetric.blur", "none")]]
            .concat());
    let smooth = run(&[&full[..], &[("volumetric.samples", "64"), ("volumetric.blur", "bilateral")]].concat());
    println!(
        "FLIP same shadow / flicker excess: brute force {} / {}, noisy {:.4} / {:.5}, smooth {:.4} / {:.5}",
        itself.flip_same_shadow,
        itself.flicker,
        noisy.flip_same_shadow,
        noisy.flicker,
        smooth.flip_same_shadow,
        smooth.flicker
    );
    assert_eq!((itself.flip_same_shadow, itself.flicker), (0.0, 0.0), "the brute force against itself");
    assert!(itself.flip_mean > 0.0, "its own shadow map is not the reference's");
    assert!(
        noisy.flip_same_shadow > smooth.flip_same_shadow,
        "{} against {}",
        noisy.flip_same_shadow,
        smooth.flip_same_shadow
    );
    assert!(noisy.flicker > smooth.flicker, "the noisy setting's excess {} against {}", noisy.flicker, smooth.flicker);
}

/// The frame's work per pass, by name.
fn work_of(h: &komorebi::headless::Headless) -> Vec<komorebi::passes::work::PassWork> {
    h.renderer.work(&h.ctx)
}

fn pass<'a>(work: &'a [komorebi::passes::work::PassWork], name: &str) -> &'a komorebi::passes::work::PassWork {
    work.iter().find(|w| w.pass == name).unwrap_or_else(|| panic!("no {name} in {work:?}"))
}

/// Work counts against their closed forms: the march's pixels × samples, the froxel
/// injection's cells × taps, the blur's taps, the shadow map's texels; every pass the
/// profiler times has a count, and a still view that keeps its maps counts none for them.
#[test]
fn work_counts_equal_their_closed_forms() {
    let base = ["scene.leaves_per_tree=300", "shadow.resolution=512", "shadow.softness=hard"];
    let march =
        [&base[..], &["technique=volumetric", "volumetric.samples=12", "volumetric.resolution_scale=0.5"]].concat();
    let mut h = headless(&[&march[..], &["volumetric.temporal=false", "volumetric.blur_radius=2"]].concat(), 96, 54);
    h.render().unwrap();
    let w = work_of(&h);
    let m = pass(&w, "march");
    let pixels = 48 * 27;
    assert_eq!((m.invocations, m.samples, m.shadow_taps, m.bound), (Some(pixels), pixels * 12, pixels * 12, false));
    assert_eq!(pass(&w, "blur h").reads, pixels * (2 * 2 + 2), "the centre and 2r + 1 taps");
    assert_eq!(pass(&w, "shadow").writes, 512 * 512);
    assert_eq!(pass(&w, "forward").shadow_taps, 96 * 54 * 4, "the hard tent's (2r)² taps a pixel, r = 1");
    // Soft shadows: up to a blocker search and a filter of `soft_shadow_taps` each.
    h.set_settings(&settings(
        &[&march[..], &["volumetric.soft_shadows=true", "volumetric.soft_shadow_taps=6"]].concat(),
    ))
    .unwrap();
    h.render().unwrap();
    let m = pass(&work_of(&h), "march").clone();
    assert_eq!((m.shadow_taps, m.bound), (pixels * 12 * 12, true));
    // Froxels: a thread per column of cells in workgroups of 8 × 8, `shadow_taps` a cell.
    let froxel = [&base[..], &["technique=froxel", "froxel.grid=[10, 9, 6]", "froxel.shadow_taps=5"]].concat();
    h.set_settings(&settings(&froxel)).unwrap();
    h.render().unwrap();
    let w = work_of(&h);
    let inject = pass(&w, "injection");
    let cells = 10 * 9 * 6;
    assert_eq!((inject.invocations, inject.cells, inject.shadow_taps), (Some(16 * 16), cells, cells * 5));
    assert_eq!(pass(&w, "integration").invocations, Some(16 * 16), "a thread a column, in 8 × 8 groups");
    assert_eq!(pass(&w, "apply").invocations, Some(96 * 54));
    // Prefiltered: no comparison in the cells but one lookup of four moments texels each,
    // beside the history's three reads; the moments pass loads each texel's 3 × 3
    // footprint once, in four steps of 2 × 2 map texels, for ⌈512 / 3⌉² texels.
    let prefiltered = ["froxel.shadow=prefiltered", "froxel.shadow_downsample=3"];
    h.set_settings(&settings(&[&froxel[..], &prefiltered[..]].concat())).unwrap();
    h.render().unwrap();
    let w = work_of(&h);
    let inject = pass(&w, "injection");
    assert_eq!((inject.cells, inject.shadow_taps, inject.reads), (cells, 0, cells * (3 + 4)));
    let moments = pass(&w, "shadow moments");
    let side = 512u64.div_ceil(3);
    assert_eq!(moments.invocations, Some(side.div_ceil(8).pow(2) * 64));
    assert_eq!((moments.shadow_taps, moments.writes), (side * side * 4 * 4, side * side));
    // Every timed pass of a frame has a count, and every count a timed pass.
    let names = |h: &mut komorebi::headless::Headless| {
        h.render().unwrap();
        let timed: std::collections::BTreeSet<String> =
            h.renderer.profiler.read(&h.ctx.device).iter().map(|(n, _)| n.to_string()).collect();
        let counted: std::collections::BTreeSet<String> = work_of(h).into_iter().map(|w| w.pass).collect();
        (timed, counted)
    };
    // Eight split rounds: 34 timed epipolar passes beside the base frame's.
    let largest_epipolar =
        ["technique=epipolar", "epipolar.initial_step=256", "epipolar.slices=32", "epipolar.samples_per_slice=256"];
    // The stochastic march: no trees, and the accumulation's reprojection.
    let stochastic = ["technique=epipolar", "epipolar.march=stochastic"];
    let each = techniques().into_iter().map(|t| vec![format!("technique={t}")]);
    let prefiltered = ["technique=froxel", "froxel.shadow=prefiltered"].map(String::from).to_vec();
    let variants = [largest_epipolar.map(String::from).to_vec(), stochastic.map(String::from).to_vec(), prefiltered];
    for t in each.chain(variants) {
        let t: Vec<&str> = t.iter().map(String::as_str).collect();
        h.set_settings(&settings(&[&base[..], &t[..]].concat())).unwrap();
        let (timed, counted) = names(&mut h);
        assert_eq!(timed, counted, "{t:?}");
    }
    // A still view keeps the shadow map and the shaded surfaces: neither pass runs.
    h.set_settings(&settings(&[&base[..], &["technique=volumetric", "shadow.cache=true"]].concat())).unwrap();
    h.render().unwrap();
    let (timed, counted) = names(&mut h);
    assert!(!counted.contains("shadow") && !counted.contains("forward"), "{counted:?}");
    assert_eq!(timed, counted);
    // Nor does the prefiltered map made from the shadow map.
    h.set_settings(&settings(
        &[&base[..], &["technique=froxel", "froxel.shadow=prefiltered", "shadow.cache=true"]].concat(),
    ))
    .unwrap();
    h.render().unwrap();
    let (timed, counted) = names(&mut h);
    assert!(!counted.contains("shadow moments"), "{counted:?}");
    assert_eq!(timed, counted);
}

/// The epipolar march counts its rays and lookups on the GPU: its rays are the samples the
/// sources texture marks as marched (read back and counted on the CPU), each ray looks
/// up at least its first and last sections, and the min/max tree skips lookups.
#[test]
fn the_epipolar_march_counts_its_own_rays_and_lookups() {
    let base = ["scene.leaves_per_tree=300", "shadow.resolution=512", "technique=epipolar"];
    let sizes = ["epipolar.slices=64", "epipolar.samples_per_slice=32"];
    let run = |min_max: &str| {
        let mut h = headless(&[&base[..], &sizes[..], &[min_max]].concat(), 96, 54);
        h.render().unwrap();
        let report = h.renderer.technique().unwrap().report(&h.ctx.device, &h.ctx.queue, &h.renderer.settings);
        let marched = report["epipolar"]["marched_fraction"].as_f64().unwrap() * 64.0 * 32.0;
        (pass(&work_of(&h), "epi march").clone(), marched.round() as u64)
    };
    let (exact, marched) = run("epipolar.min_max=false");
    assert_eq!(exact.invocations, Some(marched), "{exact:?}");
    assert!(marched > 64, "{marched} marched samples");
    assert!(exact.shadow_taps >= 2 * marched && exact.shadow_taps <= marched * (512 + 1), "{exact:?}");
    assert_eq!(exact.samples, exact.shadow_taps, "the exact march takes a lookup a section");
    let (tree, _) = run("epipolar.min_max=true");
    assert_eq!(tree.invocations, exact.invocations);
    assert!(tree.shadow_taps < exact.shadow_taps, "the tree skips decided nodes: {tree:?} against {exact:?}");
    // The stochastic march: its closed form is rays × `epipolar.samples`; the GPU counts
    // the lookups it took, which a step just outside the shadow map's box skips, and
    // which a ray wholly outside it takes none of.
    for n in [5u64, 24] {
        let mut h = headless(
            &[&base[..], &sizes[..], &["epipolar.march=stochastic", &format!("epipolar.samples={n}")]].concat(),
            96,
            54,
        );
        h.render().unwrap();
        let report = h.renderer.technique().unwrap().report(&h.ctx.device, &h.ctx.queue, &h.renderer.settings);
        let marched = (report["epipolar"]["marched_fraction"].as_f64().unwrap() * 64.0 * 32.0).round() as u64;
        let work = work_of(&h);
        let m = pass(&work, "epi march");
        assert_eq!(m.invocations, Some(marched), "{m:?}");
        assert!(marched > 64, "{marched} marched samples");
        assert_eq!(m.samples, marched * n, "{n} samples a marched ray: {m:?}");
        assert!(m.shadow_taps <= m.samples && m.shadow_taps >= m.samples / 2, "{n} samples a ray: {m:?}");
        assert!(work.iter().all(|w| w.pass != "epi tree"), "the stochastic march builds no trees");
        let reprojection = pass(&work, "epi reprojection");
        assert_eq!(reprojection.invocations, Some(96 * 54), "a thread a pixel");
    }
}
