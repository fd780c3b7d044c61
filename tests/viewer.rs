//! The viewer window under X: scripted frames, resizes (0×0 included), screenshots, and
//! shortcuts driven by real key events (XTEST, through xdotool).
//!
//! Uses the session's display if there is one, else starts a private Xvfb. A missing
//! Xvfb or xdotool fails the test with the package to install; it never skips.

mod common;

use common::x11::{display, Display};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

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

/// A lost device (the test hook destroys it as the fourth frame begins) ends the viewer
/// with a clear message and exit 1, not a hang or a panic.
#[test]
fn the_viewer_reports_a_lost_device_and_exits_1() {
    let d = display();
    let o = Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .env("DISPLAY", &d.name)
        .env_remove("WAYLAND_DISPLAY")
        .env(komorebi::gpu::context::LOSE_DEVICE_AFTER_FRAMES, "3")
        .args(["view", "--frames", "30", "--set", "scene.leaves_per_tree=100", "--set", "shadow.resolution=256"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "exit status; stderr:\n{err}");
    assert!(err.contains("was lost") && err.contains("Restart Komorebi") && !err.contains("panicked"), "{err}");
}

/// The chaos soak (#16 §3) at CI's length: 500 frames of seeded random events under
/// Xvfb, with no crash, no wgpu error, and wgpu's live objects the same at every report
/// after the first (the soak itself fails with exit 1 otherwise). The 10,000-frame run
/// that also judges the resident size is a documented command (README).
#[test]
fn a_500_frame_chaos_soak_survives_with_flat_live_objects() {
    let d = display();
    let args = ["--size", "320x180", "--frames", "500", "--chaos", "20261215", "--chaos-report-every", "100"];
    let o = view(&d, &args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "the soak failed:\n{err}");
    assert!(!err.contains("Validation Error") && !err.contains("panicked"), "{err}");
    let reports: Vec<&str> = err.lines().filter(|l| l.starts_with("komorebi-chaos: frame ")).collect();
    assert_eq!(reports.len(), 5, "a report every 100 frames:\n{err}");
    assert!(reports.iter().all(|r| r.contains(" rss ") && r.contains(" buffers ") && r.contains(" pipelines ")));
    assert!(err.contains("komorebi-chaos: live objects unchanged from frame 200 on"), "{err}");
}

/// The first soak (seed, report frame) whose last 80 frames before the report end with
/// the window minimized and at least five edits, a preset load among them, after it:
/// found from the soak's own event stream, which every new setting reshuffles (a draw
/// picks among the settings' keys).
fn minimized_before_a_report() -> (u64, u64) {
    use komorebi::viewer::chaos::{Chaos, Event, Step};
    let settings = komorebi::Settings::default();
    for seed in 1..=20u64 {
        let mut chaos = Chaos::new(seed, 1000).unwrap();
        let events: Vec<(u64, Event)> = (1..=10_000u64)
            .filter_map(|frame| match chaos.step(frame, &settings) {
                Step::Event(e) => Some((frame, e)),
                _ => None,
            })
            .collect();
        for report in (1000..=10_000u64).step_by(1000) {
            let window: Vec<&Event> =
                events.iter().filter(|(f, _)| (report - 80..report).contains(f)).map(|(_, e)| e).collect();
            let Some(last) = window.iter().rposition(|e| matches!(e, Event::Resize(..))) else { continue };
            let after = &window[last..];
            let minimized = matches!(window[last], Event::Resize(0, _) | Event::Resize(_, 0));
            let edits = after.iter().filter(|e| matches!(e, Event::Set(..) | Event::Preset(_))).count();
            if minimized && edits >= 5 && after.iter().any(|e| matches!(e, Event::Preset(_))) {
                return (seed, report);
            }
        }
    }
    panic!("no soak of seeds 1 to 20 minimizes the window before a report with edits after");
}

/// A defect the 10,000-frame soak found (#31): events that came while the window was
/// minimized (seed 1 minimized it at frame 8929, then loaded a preset and edited
/// settings) waited for the next drawn frame and landed over the soak's return to its
/// start settings, so the report at frame 9000 held 4 more texture views than that state
/// does. Replayed from 80 frames before such a report, its live objects must be those of
/// the replay from 10 frames before it, which leaves no event in between.
#[test]
fn events_queued_while_minimized_do_not_outlive_the_soaks_return_to_its_start() {
    let d = display();
    let (seed, report) = minimized_before_a_report();
    let (seed, frames) = (seed.to_string(), report.to_string());
    let run = |from: u64| {
        let from = from.to_string();
        let args =
            ["--size", "320x180", "--frames", &frames, "--chaos", &seed, "--chaos-from", &from, "--trace-events"];
        let o = view(&d, &args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "the replay failed:\n{err}");
        err
    };
    // The live objects at the report, less the texture count (it falls with every
    // presented frame) and the bytes of buffers (egui's grow with its longest text).
    let objects = |err: &str| -> Vec<String> {
        let head = format!("komorebi-chaos: frame {report} ");
        let line = err.lines().find(|l| l.starts_with(&head)).expect("the report");
        let words: Vec<&str> = line.split_whitespace().collect();
        ["buffers", "views", "bind_groups", "texture_bytes"]
            .iter()
            .map(|k| {
                let at = words.iter().position(|w| w == k).unwrap_or_else(|| panic!("{k} in {line}"));
                format!("{k} {}", words[at + 1])
            })
            .collect()
    };
    let queued = run(report - 80);
    let events: Vec<&str> = queued.lines().filter_map(|l| l.strip_prefix("komorebi-event: chaos ")).collect();
    let minimize = events.iter().rposition(|e| e.starts_with("Resize(")).expect("a resize in the replay");
    assert!(events[minimize].contains("(0,") || events[minimize].contains(" 0)"), "{events:?}");
    let edits_after = events[minimize..].iter().filter(|e| e.starts_with("Set(") || e.starts_with("Preset(")).count();
    assert!(edits_after >= 5, "the window stays minimized through edits and a preset load: {events:?}");
    assert_eq!(objects(&queued), objects(&run(report - 10)));
}

/// The viewer on a glTF scene: the built-in window room exported as .glb, then opened
/// with `--scene FILE` (its camera comes from the file).
#[test]
fn the_viewer_opens_a_gltf_scene_and_writes_a_screenshot() {
    let d = display();
    let dir = std::env::temp_dir().join(format!("komorebi-viewer-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (glb, shot) = (dir.join("room.glb"), dir.join("shot.png"));
    let export = std::process::Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .args(["export-scene", "--scene", "window", "--out", glb.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    let args = ["--scene", glb.to_str().unwrap(), "--frames", "6", "--screenshot", shot.to_str().unwrap()];
    let o = view(&d, &[&args[..], &["--set", "shadow.resolution=512"]].concat());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "viewer failed:\n{err}");
    assert!(!err.contains("Validation Error") && !err.contains("panicked"), "{err}");
    let img = image::open(&shot).unwrap().to_rgba8();
    let (mean, var) = stats(&img, 0..img.width());
    assert!(mean > 10.0 && var > 20.0, "blank screenshot: mean {mean} var {var}");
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
        frame_times_are_reported(&err, 40, technique);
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

/// `view --frames N` ends with its frame times (#32 measures the viewer by them): at
/// least `kept` intervals, a median between the fastest and the 90th percentile, and
/// frames per second that are 1000 over the median.
fn frame_times_are_reported(stderr: &str, kept: usize, what: &str) {
    let line = stderr.lines().find_map(|l| l.strip_prefix("komorebi: frame times over the last "));
    let line = line.unwrap_or_else(|| panic!("{what}: no frame times in\n{stderr}"));
    let numbers: Vec<f64> = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter(|w| !w.is_empty() && *w != "." && *w != "90")
        .map(|w| w.trim_end_matches('.').parse().unwrap())
        .collect();
    let [n, median, fps, p90, min] = numbers[..] else { panic!("{what}: unreadable frame times: {line}") };
    assert!(n as usize >= kept, "{what}: {n} intervals kept: {line}");
    assert!(min > 0.0 && min <= median && median <= p90, "{what}: {line}");
    assert!((fps - 1000.0 / median).abs() < 0.1 + 0.01 * fps, "{what}: {line}");
}

/// A viewer process started with `--trace-events`, and its event lines.
struct Driven {
    child: Child,
    events: mpsc::Receiver<String>,
    seen: Vec<String>,
    /// Events read while waiting for frames, not yet expected.
    backlog: std::collections::VecDeque<String>,
    display: String,
    window: String,
    /// The time-of-day slider's x, y, width, height in window pixels.
    slider: [f32; 4],
}

impl Drop for Driven {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Driven {
    fn start(d: &Display, dir: &std::path::Path) -> Driven {
        let mut child = Command::new(env!("CARGO_BIN_EXE_komorebi"))
            .current_dir(dir)
            .env("DISPLAY", &d.name)
            .env_remove("WAYLAND_DISPLAY")
            .args(["view", "--size", "560x315", "--frames", "1000000", "--trace-events", "--technique", "none"])
            .args(["--set", "scene.leaves_per_tree=100", "--set", "shadow.resolution=256"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = child.stderr.take().unwrap();
        let (tx, events) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let pid = child.id().to_string();
        let mut v = Driven {
            child,
            events,
            seen: Vec::new(),
            backlog: Default::default(),
            display: d.name.clone(),
            window: String::new(),
            slider: [0.0; 4],
        };
        let widget = v.expect("widget time-of-day");
        let numbers: Vec<f32> = widget.split_whitespace().skip(2).map(|t| t.parse().unwrap()).collect();
        v.slider = numbers.try_into().expect("x y w h");
        v.expect("ready");
        let out = v.xdotool(&["search", "--sync", "--pid", &pid]);
        v.window = String::from_utf8_lossy(&out.stdout).lines().next().expect("the viewer's window").to_string();
        let w = v.window.clone();
        v.xdotool(&["windowfocus", "--sync", &w]);
        v
    }

    fn xdotool(&self, args: &[&str]) -> std::process::Output {
        let o = Command::new("xdotool")
            .env("DISPLAY", &self.display)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("cannot run xdotool ({e}): sudo apt-get install xdotool"));
        assert!(o.status.success(), "xdotool {args:?}: {}", String::from_utf8_lossy(&o.stderr));
        o
    }

    /// Waits for the next event line starting with `prefix` (first among those
    /// [`Driven::frames`] kept); returns its text.
    fn expect(&mut self, prefix: &str) -> String {
        while let Some(event) = self.backlog.pop_front() {
            if event.starts_with(prefix) {
                return event;
            }
        }
        let deadline = Instant::now() + Duration::from_secs(90);
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.events.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if let Some(event) = line.strip_prefix("komorebi-event: ") {
                        if event.starts_with(prefix) {
                            return event.to_string();
                        }
                    }
                }
                Err(_) => break,
            }
        }
        let said: Vec<&str> = self.seen.iter().filter(|l| !l.contains("event: frame ")).map(String::as_str).collect();
        panic!("no `{prefix}` event; the viewer said:\n{}", said.join("\n"));
    }

    /// Waits until the viewer has presented `n` more frames than it had when this was
    /// called (it traces each one): input sent before has then been handled, however
    /// slow the frames are. A frame counter, not a clock. Other events read meanwhile are
    /// kept for [`Driven::expect`].
    fn frames(&mut self, n: u64) {
        let number = |line: &str| line.strip_prefix("komorebi-event: frame ").and_then(|k| k.parse::<u64>().ok());
        let start = self.seen.iter().rev().find_map(|l| number(l)).unwrap_or(0);
        let deadline = Instant::now() + Duration::from_secs(90);
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            let Ok(line) = self.events.recv_timeout(left) else { break };
            self.seen.push(line.clone());
            match number(&line) {
                Some(k) if k >= start + n => return,
                Some(_) => {}
                None => self.backlog.extend(line.strip_prefix("komorebi-event: ").map(String::from)),
            }
        }
        panic!("the viewer presented no {n} frames after frame {start}");
    }

    fn key(&mut self, key: &str, then: &str) -> String {
        self.xdotool(&["key", key]);
        self.expect(then)
    }

    fn mouse(&self, x: f32, y: f32) -> Vec<String> {
        vec!["mousemove".into(), "--window".into(), self.window.clone(), format!("{x:.0}"), format!("{y:.0}")]
    }
}

fn panel_fill(img: &image::RgbaImage) -> usize {
    img.enumerate_pixels()
        .filter(|(x, _, p)| *x < 200 && p[0].abs_diff(27) < 4 && p[1].abs_diff(27) < 4 && p[2].abs_diff(27) < 4)
        .count()
}

#[test]
fn shortcuts_work_with_real_key_events_even_after_a_slider_has_focus() {
    let d = display();
    let dir = std::env::temp_dir().join(format!("komorebi-viewer-keys-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut v = Driven::start(&d, &dir);
    let [x, y, w, h] = v.slider;
    // A click into the 3D view, right of the panel, then the shortcuts.
    let click: Vec<String> = v.mouse(500.0, 200.0).into_iter().chain(["click".into(), "1".into()]).collect();
    v.xdotool(&click.iter().map(String::as_str).collect::<Vec<_>>());
    let shown = v.key("F12", "screenshot=");
    v.key("Tab", "panel=hidden");
    let hidden = v.key("F12", "screenshot=");
    for (key, technique) in [("2", "radial-blur"), ("3", "volumetric"), ("1", "none")] {
        v.key(key, &format!("technique={technique}"));
    }
    v.key("Tab", "panel=shown");
    // Drag the time-of-day slider: it takes focus, which once swallowed every key.
    // Each step in its own frame, as a hand would: press, move, release.
    let (sx, sy) = (x + w * 0.3, y + h * 0.5);
    let steps = [
        v.mouse(sx, sy).into_iter().chain(["mousedown".into(), "1".into()]).collect::<Vec<_>>(),
        v.mouse(sx + 20.0, sy),
        v.mouse(sx + 40.0, sy).into_iter().chain(["mouseup".into(), "1".into()]).collect(),
    ];
    for step in steps {
        v.xdotool(&step.iter().map(String::as_str).collect::<Vec<_>>());
        v.frames(3);
    }
    v.expect("sun elevation_deg=");
    v.key("2", "technique=radial-blur");
    v.key("Tab", "panel=hidden");
    v.key("Tab", "panel=shown");
    let after_drag = v.key("F12", "screenshot=");
    v.xdotool(&["key", "Escape"]);
    let status = v.child.wait().unwrap();
    assert!(status.success(), "the viewer exited with {status}");
    // Read the window back: the panel shows, then is hidden, then shows again.
    let shot = |event: &str| image::open(dir.join(event.trim_start_matches("screenshot="))).unwrap().to_rgba8();
    let (shown, hidden, after_drag) = (shot(&shown), shot(&hidden), shot(&after_drag));
    let column = 200 * shown.height() as usize;
    assert!(panel_fill(&shown) > column / 3, "the panel is missing before Tab");
    assert!(panel_fill(&hidden) < column / 20, "Tab did not hide the panel ({} px of panel)", panel_fill(&hidden));
    assert!(panel_fill(&after_drag) > column / 3, "the panel is missing after the second Tab");
}
