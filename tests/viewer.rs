//! The viewer window under X: scripted frames, resizes (0×0 included) and screenshots.
//!
//! Uses the session's display if there is one, else starts a private Xvfb. A missing
//! Xvfb fails the test with the package to install; it never skips.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

struct Display {
    name: String,
    server: Option<Child>,
}

impl Drop for Display {
    fn drop(&mut self) {
        if let Some(s) = &mut self.server {
            let _ = s.kill();
            let _ = s.wait();
        }
    }
}

fn display() -> Display {
    if let Ok(name) = std::env::var("DISPLAY") {
        return Display { name, server: None };
    }
    let mut server = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1280x720x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("no DISPLAY and cannot start Xvfb ({e}): sudo apt-get install xvfb"));
    let mut line = String::new();
    BufReader::new(server.stdout.take().unwrap()).read_line(&mut line).unwrap();
    Display { name: format!(":{}", line.trim()), server: Some(server) }
}

fn view(display: &Display, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .env("DISPLAY", &display.name)
        .env_remove("WAYLAND_DISPLAY")
        .arg("view")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn scripted_viewer_survives_resizes_and_writes_a_screenshot() {
    let d = display();
    let dir = std::env::temp_dir().join(format!("komorebi-viewer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("shot.png");
    let o = view(
        &d,
        &[
            "--frames",
            "6",
            "--screenshot",
            shot.to_str().unwrap(),
            "--resize",
            "320x180,0x0,1x1,0x0,257x131,300x170",
            "--set",
            "scene.leaves_per_tree=200",
            "--set",
            "shadow.resolution=512",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "viewer failed:\n{err}");
    assert!(!err.contains("Validation Error") && !err.contains("panicked"), "{err}");
    let img = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (300, 170), "screenshot has the last window size");
    let (mean, var) = stats(&img, 0..300);
    assert!(mean > 30.0 && var > 100.0, "blank screenshot: mean {mean} var {var}");
}

/// Mean and variance of the summed RGB over a range of columns.
fn stats(img: &image::RgbaImage, columns: std::ops::Range<u32>) -> (f32, f32) {
    let lum: Vec<f32> = img
        .enumerate_pixels()
        .filter(|(x, _, _)| columns.contains(x))
        .map(|(_, _, p)| p[0] as f32 + p[1] as f32 + p[2] as f32)
        .collect();
    let mean = lum.iter().sum::<f32>() / lum.len() as f32;
    (mean, lum.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / lum.len() as f32)
}

#[test]
fn each_technique_runs_60_frames_with_the_panel_showing() {
    let d = display();
    let dir = std::env::temp_dir().join(format!("komorebi-viewer-tech-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for technique in ["none", "radial-blur", "volumetric"] {
        let shot = dir.join(format!("{technique}.png"));
        let o = view(
            &d,
            &[
                "--frames",
                "60",
                "--size",
                "640x360",
                "--screenshot",
                shot.to_str().unwrap(),
                "--technique",
                technique,
                "--set",
                "shadow.resolution=1024",
                "--set",
                "scene.leaves_per_tree=400",
            ],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{technique}: viewer failed:\n{err}");
        let img = image::open(&shot).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (640, 360));
        // The panel: egui's dark panel fill covers most of the left columns, with text on it.
        let panel_fill = img
            .enumerate_pixels()
            .filter(|(x, _, p)| *x < 200 && p[0].abs_diff(27) < 4 && p[1].abs_diff(27) < 4 && p[2].abs_diff(27) < 4)
            .count();
        assert!(panel_fill > 200 * 360 / 3, "{technique}: no settings panel in the screenshot ({panel_fill} px)");
        let (_, panel_var) = stats(&img, 0..200);
        assert!(panel_var > 200.0, "{technique}: the panel has no text");
        // The 3D view right of the panel is a real frame, not a cleared target.
        let (mean, var) = stats(&img, 420..640);
        assert!(mean > 40.0 && var > 200.0, "{technique}: blank view (mean {mean}, var {var})");
    }
}
