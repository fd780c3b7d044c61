#![allow(dead_code)]
//! Shared helpers for the GPU tests: every test renders on a real (software) device.

use komorebi::gpu::readback::Image;
use komorebi::gpu::GpuContext;
use komorebi::headless::Headless;
use komorebi::Settings;

pub mod x11;

/// Mesa's drivers print "error: XDG_RUNTIME_DIR is invalid or not set" at every device
/// creation without one, and a passing run full of "error:" reads as a failure: every
/// test process takes the binary's private directory, once, before `main` (so before any
/// test thread could read the environment).
#[ctor::ctor(unsafe)]
fn private_runtime_dir() {
    komorebi::gpu::environment::ensure_runtime_dir();
}

/// froxel's grid at a quarter of the default's columns, for tests of its accumulation
/// over many frames: what they assert does not depend on the grid, and a froxel frame's
/// cost is the grid's, whatever the image size.
pub const QUARTER_FROXEL_GRID: &str = "froxel.grid=[80, 45, 64]";

/// Settings from overrides; panics with the error so a bad test setup is obvious.
pub fn settings(overrides: &[&str]) -> Settings {
    let v: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Settings::load(None, &v).unwrap_or_else(|e| panic!("test settings: {e}"))
}

/// A headless renderer; fails loudly (never skips) when no adapter exists.
pub fn headless(overrides: &[&str], w: u32, h: u32) -> Headless {
    open(&settings(overrides), w, h)
}

/// A headless renderer for `settings` on a strict device ([`strict`]); fails loudly
/// (never skips) when no adapter exists.
pub fn open(settings: &Settings, w: u32, h: u32) -> Headless {
    let ctx = strict(GpuContext::headless().unwrap_or_else(|e| panic!("{e}")));
    Headless::with_context(ctx, settings, w, h).unwrap_or_else(|e| panic!("{e}"))
}

/// Every test device is strict: a wgpu error no error scope catches panics at the call
/// that caused it, so it fails the test that caused it, wherever it happens (a frame,
/// a readback, a test's own resource).
pub fn strict(ctx: GpuContext) -> GpuContext {
    ctx.panic_on_uncaptured_errors();
    ctx
}

pub fn luminance(t: &[f32]) -> f32 {
    0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]
}

pub fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

pub fn variance(v: &[f32]) -> f32 {
    let m = mean(v);
    v.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / v.len().max(1) as f32
}

/// Mean luminance of a (2r+1)² window around a pixel.
pub fn window_luminance(img: &Image, x: u32, y: u32, r: u32) -> f32 {
    let mut acc = Vec::new();
    for yy in y.saturating_sub(r)..=(y + r).min(img.height - 1) {
        for xx in x.saturating_sub(r)..=(x + r).min(img.width - 1) {
            acc.push(luminance(img.at(xx, yy)));
        }
    }
    mean(&acc)
}

pub fn all_finite(img: &Image) -> bool {
    img.data.iter().all(|v| v.is_finite())
}

/// A named buffer of the last frame's technique (as `--dump-buffers` names it).
pub fn buffer(h: &Headless, name: &str) -> Image {
    let texture = h.renderer.buffer(name).unwrap_or_else(|| {
        let names: Vec<&str> = h.renderer.buffers().iter().map(|(n, _)| *n).collect();
        panic!("no buffer `{name}`; the technique has {names:?}")
    });
    komorebi::gpu::readback::read_texture(&h.ctx.device, &h.ctx.queue, texture)
}

/// Every registered technique's name.
pub fn techniques() -> Vec<&'static str> {
    komorebi::shafts::registry::names().collect()
}

/// Whether the sun reaches `p` inside the window room: the ray toward the sun must
/// leave through the window opening in the north wall (the door faces east, and with
/// the sun due north no light enters there).
pub fn lit_in_room(p: glam::Vec3, to_sun: glam::Vec3) -> bool {
    use komorebi::scene::window_room::{ROOM_MAX, ROOM_MIN, WINDOW_X, WINDOW_Y};
    let inside = p.cmpgt(ROOM_MIN).all() && p.cmplt(ROOM_MAX).all();
    if !inside {
        return true; // outside the room the air is lit (nothing else casts a shadow)
    }
    let t = (ROOM_MIN.z - p.z) / to_sun.z; // to the wall's inner face
    let q = p + to_sun * t;
    t > 0.0 && (WINDOW_X.0..WINDOW_X.1).contains(&q.x) && (WINDOW_Y.0..WINDOW_Y.1).contains(&q.y)
}

/// Mean |a − b| over mean |b|, over the RGB channels.
pub fn relative_difference(a: &Image, b: &Image) -> f64 {
    let rgb = |i: &usize| i % 4 != 3;
    let num: f64 = (0..a.data.len()).filter(rgb).map(|i| (a.data[i] as f64 - b.data[i] as f64).abs()).sum();
    let den: f64 = (0..b.data.len()).filter(rgb).map(|i| (b.data[i] as f64).abs()).sum();
    num / den.max(1e-30)
}
