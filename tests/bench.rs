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
        .args(["--set", "scene.leaves_per_tree=300"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("FLIP") && stdout.contains("volumetric"), "{stdout}");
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
    for t in ["none", "radial-blur", "volumetric"] {
        assert!(results.iter().any(|x| x["technique"] == t), "no {t} result");
    }
    for x in results {
        assert!(x["label"].is_string() && x["settings"].is_object());
        assert!(x["gpu_ms"]["total"].as_f64().unwrap() > 0.0);
        let flip = x["flip_mean"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&flip));
        assert!(x["psnr_db"].as_f64().unwrap() > 0.0);
    }
    let volumetric = results.iter().find(|x| x["technique"] == "volumetric").unwrap();
    assert!(volumetric["gpu_ms"]["march"].as_f64().unwrap() > 0.0, "per-pass times");
    assert!(volumetric["settings"]["volumetric.samples"].is_string());
    let plot = image::open(dir.join("report-pareto.png")).unwrap();
    assert!(plot.width() > 400 && plot.height() > 300);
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
fn compare_writes_four_figures_with_their_panels() {
    let dir = temp_dir("figures");
    let (w, h) = (128, 72);
    let s = settings(&["scene.leaves_per_tree=300", "shadow.resolution=512"]);
    let written = komorebi::figures::compare(&s, &dir, w, h).unwrap();
    assert_eq!(written.len(), 4);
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
