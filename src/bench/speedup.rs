//! `bench --speedup`: each technique that approximates a brute-force method (its
//! registry entry says which) against that method, in one run per size: the
//! technique's own passes' GPU time, the brute force's, the ratio, and the FLIP of both
//! against the converged reference. Yusov (2013) reports epipolar sampling this way.

use super::sweep::{apply, gpu_ms, own_passes_ms, reference_image, DeviceInfo};
use super::{metrics, time_frames, PassTiming, Timings};
use crate::headless::Headless;
use crate::settings::Settings;
use crate::shafts::registry::REGISTRY;
use serde::{Deserialize, Serialize};

/// What a speed-up run covers.
pub struct SpeedupOptions {
    /// Sizes, each measured in full.
    pub sizes: Vec<(u32, u32)>,
    /// Timed frames of each technique rung.
    pub frames: u32,
    /// Timed frames of the brute force (slow: a few suffice for a median).
    pub brute_frames: u32,
    /// The technique's quick ladder only.
    pub quick: bool,
}

/// One rung of one technique at one size, against its brute force.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpeedupRow {
    /// The technique's name.
    pub technique: String,
    /// The rung's settings in short.
    pub label: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Median GPU ms per pass of the technique's frame, in submission order.
    pub passes: Vec<PassTiming>,
    /// Median GPU ms of the technique's whole frame.
    pub total_ms: f64,
    /// The technique's own passes (all but shadow, forward and resolve), ms.
    pub shafts_ms: f64,
    /// The brute force's own passes, ms.
    pub brute_shafts_ms: f64,
    /// The brute force's whole frame, ms.
    pub brute_total_ms: f64,
    /// brute_shafts_ms ÷ shafts_ms.
    pub speedup: f64,
    /// Mean FLIP of the technique's frame against the reference.
    pub flip: f64,
    /// Mean FLIP of the brute force's frame against the reference.
    pub brute_flip: f64,
    /// Mean FLIP of the technique's frame against the brute force's: its own error,
    /// without the floor that both share against the reference (its four 4096² shadow cascades).
    /// None in reports written before it was measured.
    #[serde(default)]
    pub flip_vs_brute: Option<f64>,
    /// The technique's own `frame.json` entries for this frame.
    pub report: serde_json::Map<String, serde_json::Value>,
}

/// A whole speed-up run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpeedupReport {
    /// Where it ran.
    pub device: DeviceInfo,
    /// Timed frames per rung.
    pub frames: u32,
    /// Timed frames of the brute force.
    pub brute_frames: u32,
    /// `gpu-timestamps` or `cpu-wall`.
    pub timing: String,
    /// Every rung at every size.
    pub rows: Vec<SpeedupRow>,
}

/// Times `settings` and scores its frame against `reference`: (timings, FLIP, frame).
fn measure(
    h: &mut Headless,
    settings: &Settings,
    frames: u32,
    reference: &crate::gpu::readback::Image,
) -> anyhow::Result<(Timings, f64, crate::gpu::readback::Image)> {
    h.set_settings(settings)?;
    let t = time_frames(h, 1, frames)?;
    h.renderer.capture_buffers = true;
    h.render()?;
    let image = h.read_ldr();
    Ok((t, metrics::flip_mean(reference, &image), image))
}

/// Runs every technique with a brute force, every rung, every size; `progress` gets
/// (done, total, label) after each step.
pub fn run(
    base: &Settings,
    o: &SpeedupOptions,
    mut progress: impl FnMut(usize, usize, &str),
) -> anyhow::Result<SpeedupReport> {
    let entries: Vec<_> = REGISTRY.iter().filter_map(|e| e.brute_force.map(|b| (e, b))).collect();
    let steps: usize = entries.iter().map(|(e, _)| (e.ladder)(o.quick).len() + 1).sum::<usize>() + 1;
    let total = steps * o.sizes.len();
    let (mut rows, mut done, mut timing, mut device) = (Vec::new(), 0, "gpu-timestamps", None);
    for &(w, ht) in &o.sizes {
        let mut h = Headless::new(base, w, ht)?;
        device.get_or_insert_with(|| DeviceInfo::of(&h.ctx));
        let reference = reference_image(&mut h, base)?;
        done += 1;
        progress(done, total, &format!("reference {w}x{ht}"));
        for (entry, brute) in &entries {
            let technique = apply(base, &[("technique", entry.name)])?;
            let (bt, brute_flip, brute_image) =
                measure(&mut h, &apply(&technique, &brute(&technique))?, o.brute_frames, &reference)?;
            done += 1;
            progress(done, total, &format!("{} brute force {w}x{ht}", entry.name));
            for rung in (entry.ladder)(o.quick) {
                let settings = apply(&technique, &rung)?;
                let (t, flip, image) = measure(&mut h, &settings, o.frames, &reference)?;
                timing = t.source;
                let report = h.renderer.technique().map(|t| t.report(&h.ctx.device, &h.ctx.queue, &settings));
                let shafts_ms = own_passes_ms(&gpu_ms(&t));
                let brute_shafts_ms = own_passes_ms(&gpu_ms(&bt));
                rows.push(SpeedupRow {
                    technique: entry.name.to_string(),
                    label: super::sweep::rung_label(&rung),
                    width: w,
                    height: ht,
                    passes: t.passes.clone(),
                    total_ms: t.total_ms,
                    shafts_ms,
                    brute_shafts_ms,
                    brute_total_ms: bt.total_ms,
                    speedup: brute_shafts_ms / shafts_ms,
                    flip,
                    brute_flip,
                    flip_vs_brute: Some(metrics::flip_mean(&brute_image, &image)),
                    report: report.unwrap_or_default(),
                });
                done += 1;
                progress(done, total, &format!("{} {w}x{ht}", entry.name));
            }
        }
    }
    let device = device.ok_or_else(|| anyhow::anyhow!("no size to measure"))?;
    Ok(SpeedupReport { device, frames: o.frames, brute_frames: o.brute_frames, timing: timing.to_string(), rows })
}

/// The table printed on stdout: one line per rung, then each rung's passes.
pub fn table(r: &SpeedupReport) -> String {
    let mut s = format!(
        "{} ({}, {}), {} frames ({} brute force), medians, {}\n",
        r.device.adapter, r.device.backend, r.device.device_type, r.frames, r.brute_frames, r.timing
    );
    s += &format!(
        "{:<10} {:>9} {:<40} {:>10} {:>10} {:>8} {:>8} {:>8} {:>8}\n",
        "technique", "size", "settings", "shafts ms", "brute ms", "speedup", "FLIP", "brute", "vs brute"
    );
    for x in &r.rows {
        s += &format!(
            "{:<10} {:>9} {:<40} {:>10.2} {:>10.2} {:>7.1}x {:>8.4} {:>8.4} {:>8}\n",
            x.technique,
            format!("{}x{}", x.width, x.height),
            x.label,
            x.shafts_ms,
            x.brute_shafts_ms,
            x.speedup,
            x.flip,
            x.brute_flip,
            x.flip_vs_brute.map_or("-".to_string(), |f| format!("{f:.4}"))
        );
    }
    s += "\nper pass (ms) and the technique's report\n";
    for x in &r.rows {
        let passes: Vec<String> = x.passes.iter().map(|p| format!("{} {:.2}", p.pass, p.median_ms)).collect();
        s += &format!(
            "{} {}x{} {}: {}, total {:.2}\n",
            x.technique,
            x.width,
            x.height,
            x.label,
            passes.join(", "),
            x.total_ms
        );
        if !x.report.is_empty() {
            s += &format!("  {}\n", serde_json::Value::Object(x.report.clone()));
        }
    }
    s
}
