//! A run prints nothing a newcomer would read as broken: on GL (the fallback where
//! Vulkan is missing) and on Vulkan, `render`, `bench --single` and the viewer's scripted
//! frames write no line at WARN or ERROR level from wgpu, naga or Komorebi to stderr.
//!
//! GL once logged "wgpu-hal heuristics assumed that the view dimension will be equal to
//! `D2` rather than `D2Array`" twice a run: one-layer textures bound as arrays
//! (`komorebi::gpu::array_layers`).

mod common;

use std::process::Command;

const BACKENDS: [&str; 2] = ["gl", "vulkan"];

/// The stderr lines env_logger wrote at WARN or ERROR for wgpu's, naga's or Komorebi's
/// modules (`[WARN  wgpu_hal::gles] …`).
fn loud_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| {
            let mut words = l.strip_prefix('[').unwrap_or("").split_whitespace();
            let (Some(level), Some(target)) = (words.next(), words.next()) else { return false };
            matches!(level, "WARN" | "ERROR") && ["wgpu", "naga", "komorebi"].iter().any(|t| target.starts_with(t))
        })
        .collect()
}

/// Runs the binary on `backend` at the default log level; returns its stderr after
/// checking that it succeeded.
fn run(backend: &str, args: &[&str], display: Option<&str>) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_komorebi"));
    c.env_remove("RUST_LOG").env("WGPU_BACKEND", backend).args(args);
    if let Some(d) = display {
        c.env("DISPLAY", d).env_remove("WAYLAND_DISPLAY");
    }
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{backend} {args:?} failed:\n{err}");
    err
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("komorebi-quiet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_filter_catches_the_lines_a_newcomer_saw() {
    let seen = "[ERROR wgpu_hal::gles] wgpu-hal heuristics assumed that the view dimension will be equal to `D2` \
                rather than `D2Array`.\n    `D2` textures with `depth_or_array_layers == 1` are assumed\n\
                [WARN  naga::back::glsl] something\n[WARN  winit::platform_impl::linux::x11] not ours\n\
                [INFO  wgpu_core] fine\n[ERROR komorebi::gpu::context] wgpu: Validation Error";
    assert_eq!(loud_lines(seen).len(), 3, "{:?}", loud_lines(seen));
}

#[test]
fn render_and_bench_print_no_wgpu_warnings_on_gl_or_vulkan() {
    let dir = temp_dir("render");
    let out = dir.join("x.png");
    let out = out.to_str().unwrap();
    let spot = "lights=[{kind=\"spot\", position=[0, 7, 6], direction=[0, -1, -0.3], shadows=true}]";
    for backend in BACKENDS {
        for technique in common::techniques() {
            let args = ["render", "--out", out, "--width", "32", "--height", "18", "--technique", technique];
            let err = run(backend, &[&args[..], &["--set", "scene.leaves_per_tree=200", "--set", spot]].concat(), None);
            assert!(loud_lines(&err).is_empty(), "{backend} render {technique}:\n{err}");
        }
        let bench = ["bench", "--single", "--frames", "1", "--rounds", "1", "--width", "32", "--height", "18"];
        let err = run(backend, &[&bench[..], &["--set", "scene.leaves_per_tree=200"]].concat(), None);
        assert!(loud_lines(&err).is_empty(), "{backend} bench --single:\n{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_viewers_scripted_frames_print_no_wgpu_warnings_on_gl_or_vulkan() {
    let display = common::x11::display();
    let dir = temp_dir("viewer");
    for backend in BACKENDS {
        let shot = dir.join(format!("{backend}.png"));
        let args = ["view", "--frames", "3", "--size", "160x90", "--screenshot", shot.to_str().unwrap()];
        let err = run(backend, &[&args[..], &["--set", "scene.leaves_per_tree=200"]].concat(), Some(&display.name));
        assert!(loud_lines(&err).is_empty(), "{backend} viewer:\n{err}");
        let img = image::open(&shot).unwrap_or_else(|e| panic!("{backend}: no screenshot: {e}")).to_rgba8();
        assert_eq!(img.dimensions(), (160, 90), "{backend}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
