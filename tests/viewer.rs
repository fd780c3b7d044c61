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
    let lum: Vec<f32> = img.pixels().map(|p| p[0] as f32 + p[1] as f32 + p[2] as f32).collect();
    let mean = lum.iter().sum::<f32>() / lum.len() as f32;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / lum.len() as f32;
    assert!(mean > 30.0 && var > 100.0, "blank screenshot: mean {mean} var {var}");
}
