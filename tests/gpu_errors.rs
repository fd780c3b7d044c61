//! No silent GPU errors (#16 §4): a wgpu validation error fails the frame (or, in the
//! tests' strict mode, the very call) that caused it, and a lost device is a clear error
//! from the library's frames, `render` and `bench`, never a hang.

mod common;

use komorebi::gpu::{GpuContext, GpuError};
use komorebi::headless::Headless;
use std::process::Command;
use std::sync::mpsc;
use std::time::Duration;

const SMALL: [&str; 2] = ["shadow.resolution=256", "scene.leaves_per_tree=100"];

/// Runs `f` on its own thread and fails the test if it takes longer than `limit`: a
/// lost device must give an error, never a hang.
fn within<T: Send + 'static>(limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(limit).unwrap_or_else(|e| panic!("no answer within {limit:?} ({e}): a hang"))
}

/// A buffer both mappable for reading and writing: invalid without MAPPABLE_PRIMARY_BUFFERS.
fn invalid_buffer(device: &wgpu::Device) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("invalid on purpose"),
        size: 256,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::MAP_WRITE,
        mapped_at_creation: false,
    })
}

#[test]
fn a_validation_error_fails_the_frame_after_it_and_names_itself() {
    let mut h = Headless::new(&common::settings(&SMALL), 32, 18).unwrap_or_else(|e| panic!("{e}"));
    h.render().expect("a clean frame");
    let _bad = invalid_buffer(&h.ctx.device);
    let err = h.render().expect_err("the error no scope caught fails the next frame").to_string();
    assert!(err.contains("GPU reported an error") && err.contains("invalid on purpose"), "{err}");
    h.render().expect("reported once, then cleared");
}

#[test]
fn in_strict_mode_a_validation_error_panics_at_the_call_that_caused_it() {
    let ctx = GpuContext::headless().unwrap_or_else(|e| panic!("{e}"));
    ctx.panic_on_uncaptured_errors();
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| invalid_buffer(&ctx.device)));
    let message = caught.err().and_then(|p| p.downcast::<String>().ok()).expect("the call panicked with a message");
    assert!(message.contains("no scope caught") && message.contains("invalid on purpose"), "{message}");
    // Errors inside an error scope are the scope's, never the handler's.
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let _quiet = invalid_buffer(&ctx.device);
    assert!(pollster::block_on(scope.pop()).is_some());
}

#[test]
fn a_lost_device_fails_every_frame_and_readback_quickly() {
    let errors = within(Duration::from_secs(120), || {
        let mut h = Headless::new(&common::settings(&SMALL), 32, 18).unwrap_or_else(|e| panic!("{e}"));
        h.render().expect("a frame before the loss");
        h.ctx.lose_device();
        let first = h.render().err().map(|e| e.to_string());
        let second = h.render().err().map(|e| e.to_string());
        let readback = h.try_read_sun_visibility().err().map(|e| e.to_string());
        let save_dir = tempdir("lost");
        let out = save_dir.join("frame.png");
        let saved = h.save(&out).err().map(|e| e.to_string());
        (first, second, readback, saved, out.exists())
    });
    let (first, second, readback, saved, written) = errors;
    for (what, e) in [("first frame", &first), ("second frame", &second)] {
        let e = e.as_deref().unwrap_or_else(|| panic!("the {what} after the loss succeeded"));
        assert!(e.contains("was lost") && e.contains("Restart Komorebi"), "{what}: {e}");
    }
    assert!(readback.is_some(), "a readback from a lost device succeeded");
    assert!(saved.is_some() && !written, "saving from a lost device wrote a file: {saved:?}");
}

#[test]
fn lost_device_errors_are_typed() {
    let h = Headless::new(&common::settings(&SMALL), 32, 18).unwrap_or_else(|e| panic!("{e}"));
    h.ctx.lose_device();
    assert!(matches!(h.ctx.check("after the loss"), Err(GpuError::DeviceLost { .. })));
}

/// A fresh directory under the system's temporary directory, for this test only.
fn tempdir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("komorebi-gpu-errors-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `komorebi ARGS` with the device destroyed as frame `after`+1 begins.
fn run_losing_device(after: u32, args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_komorebi"));
    cmd.env(komorebi::gpu::context::LOSE_DEVICE_AFTER_FRAMES, after.to_string()).args(args);
    for s in SMALL {
        cmd.args(["--set", s]);
    }
    within(Duration::from_secs(180), move || cmd.output().unwrap())
}

#[test]
fn render_and_bench_report_a_lost_device_and_exit_1() {
    let dir = tempdir("cli");
    let out = dir.join("frame.png");
    let cases = [
        ("render", vec!["render", "--width", "32", "--height", "18", "--frames", "3", "--out", out.to_str().unwrap()]),
        ("bench", vec!["bench", "--single", "--width", "32", "--height", "18", "--frames", "6"]),
    ];
    for (what, args) in cases {
        let o = run_losing_device(2, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: exit status, stderr:\n{err}");
        assert!(err.contains("was lost") && !err.contains("panicked"), "{what}:\n{err}");
    }
    assert!(!out.exists(), "render wrote a frame after losing the device");
}
