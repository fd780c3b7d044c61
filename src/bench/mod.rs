//! Timing: median GPU milliseconds per pass over many frames, from timestamp queries,
//! or CPU wall time per frame where the device has no timestamps.

pub mod metrics;
pub mod single;
pub mod speedup;
pub mod stability;
pub mod sweep;

use crate::headless::Headless;
use std::time::Instant;

/// One pass's median time.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct PassTiming {
    /// The pass's name, as the profiler labels it.
    pub pass: String,
    /// Median GPU (or CPU wall) milliseconds.
    pub median_ms: f64,
}

/// Median times of a run of frames, per pass and in total.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Timings {
    /// "gpu-timestamps" or "cpu-wall".
    pub source: &'static str,
    /// Each pass, in submission order.
    pub passes: Vec<PassTiming>,
    /// Median of the frames' summed pass times (or wall time).
    pub total_ms: f64,
    /// Median CPU wall time from recording a frame to its completion: beside the
    /// timestamps, it shows any work they miss (see [`crate::gpu::GpuProfiler`]'s note
    /// on lavapipe's compute passes).
    pub wall_ms: f64,
}

/// The median; NaN for no values.
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One frame's milliseconds per pass name, in the order each name first ran: a name that
/// runs several times in a frame (the epipolar refinement's rounds, its compaction and
/// march per round) is their sum, so that the pass's median is a frame's cost of it.
pub fn frame_passes(times: &[(&'static str, f64)]) -> Vec<(&'static str, f64)> {
    let mut out: Vec<(&'static str, f64)> = Vec::new();
    for &(name, ms) in times {
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some((_, sum)) => *sum += ms,
            None => out.push((name, ms)),
        }
    }
    out
}

/// Renders `warmup` frames untimed, then `frames` timed ones.
pub fn time_frames(h: &mut Headless, warmup: u32, frames: u32) -> Result<Timings, crate::GpuError> {
    // Time what an application pays: no debug-only buffers.
    h.renderer.capture_buffers = false;
    for _ in 0..warmup {
        h.render()?;
    }
    let mut per_pass: Vec<(&'static str, Vec<f64>)> = Vec::new();
    let mut totals = Vec::new();
    let mut walls = Vec::new();
    for _ in 0..frames.max(1) {
        let t0 = Instant::now();
        h.render()?;
        let wall = t0.elapsed().as_secs_f64() * 1e3;
        walls.push(wall);
        let times = h.renderer.profiler.read(&h.ctx.device);
        if times.is_empty() {
            totals.push(wall);
            continue;
        }
        totals.push(times.iter().map(|(_, ms)| ms).sum());
        for (name, ms) in frame_passes(&times) {
            match per_pass.iter_mut().find(|(n, _)| *n == name) {
                Some((_, v)) => v.push(ms),
                None => per_pass.push((name, vec![ms])),
            }
        }
    }
    Ok(Timings {
        source: if per_pass.is_empty() { "cpu-wall" } else { "gpu-timestamps" },
        passes: per_pass.into_iter().map(|(n, v)| PassTiming { pass: n.to_string(), median_ms: median(v) }).collect(),
        total_ms: median(totals),
        wall_ms: median(walls),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_pass_that_runs_several_times_in_a_frame_costs_their_sum() {
        let times =
            [("epi refine", 1.0), ("epi march", 4.0), ("epi refine", 0.5), ("epi march", 2.0), ("resolve", 3.0)];
        assert_eq!(super::frame_passes(&times), vec![("epi refine", 1.5), ("epi march", 6.0), ("resolve", 3.0)]);
    }

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(super::median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
