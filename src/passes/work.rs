//! What a pass does in a frame, counted in the algorithm's own units rather than in
//! milliseconds: invocations, shadow-map taps, marched samples, froxel cells, and the
//! other fetches and the writes. The counts follow from the sizes and loop counts a pass
//! uploads, so they hold on any device: a reader with a GPU can weigh `bench`'s ranking
//! without trusting lavapipe's cost model, in which a texture fetch costs tens of
//! instructions and bandwidth almost nothing.
//!
//! A loop whose trip count depends on the scene (the sun disk's blocker search, which
//! stops on open ground; the exact epipolar march's texel walk) is counted at its limit
//! and the count marked `bound`. Rasterised geometry's fragment count depends on the
//! scene's overdraw, and is not counted: a geometry pass gives its target's writes.

use serde::{Deserialize, Serialize};

/// One pass's work in one frame.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PassWork {
    /// The pass, as the profiler labels it.
    pub pass: String,
    /// Compute threads or fragment-shader invocations; `None` for rasterised geometry,
    /// whose fragments depend on the scene's overdraw.
    pub invocations: Option<u64>,
    /// Shadow-map reads: comparisons (a bilinear comparison counts once) and depth loads.
    pub shadow_taps: u64,
    /// Points at which a ray's integrand is evaluated (march samples).
    pub samples: u64,
    /// Froxel cells filled (the injection; the integration's reads of them are reads).
    pub cells: u64,
    /// Other texture and buffer fetches (a filtered sample counts once).
    pub reads: u64,
    /// Texels and buffer elements written, copies included.
    pub writes: u64,
    /// Whether some loop's trip count depends on the scene and was counted at its limit.
    pub bound: bool,
}

impl PassWork {
    /// A pass with `invocations` threads or fragments and nothing else yet.
    pub fn threads(pass: &str, invocations: u64) -> Self {
        PassWork { pass: pass.to_string(), invocations: Some(invocations), ..Default::default() }
    }

    /// A pass drawing scene geometry into targets of `texels` texels in all.
    pub fn geometry(pass: &str, texels: u64) -> Self {
        PassWork { pass: pass.to_string(), invocations: None, writes: texels, ..Default::default() }
    }

    /// With `n` shadow taps.
    pub fn taps(self, n: u64) -> Self {
        PassWork { shadow_taps: n, ..self }
    }

    /// With `n` marched samples.
    pub fn samples(self, n: u64) -> Self {
        PassWork { samples: n, ..self }
    }

    /// With `n` froxel cells.
    pub fn cells(self, n: u64) -> Self {
        PassWork { cells: n, ..self }
    }

    /// With `n` other fetches.
    pub fn reads(self, n: u64) -> Self {
        PassWork { reads: n, ..self }
    }

    /// With `n` writes.
    pub fn writes(self, n: u64) -> Self {
        PassWork { writes: n, ..self }
    }

    /// Marked as counted at a data-dependent loop's limit.
    pub fn bounded(self) -> Self {
        PassWork { bound: true, ..self }
    }
}

/// Pixels of a `(width, height)` image.
pub fn pixels((w, h): (u32, u32)) -> u64 {
    w as u64 * h as u64
}

/// The sum of `work` over passes: the frame's or a technique's whole work, `bound` if
/// any part is; invocations where every part counts them.
pub fn total(label: &str, work: &[PassWork]) -> PassWork {
    let sum = |f: fn(&PassWork) -> u64| work.iter().map(f).sum();
    PassWork {
        pass: label.to_string(),
        invocations: work.iter().map(|w| w.invocations).sum(),
        shadow_taps: sum(|w| w.shadow_taps),
        samples: sum(|w| w.samples),
        cells: sum(|w| w.cells),
        reads: sum(|w| w.reads),
        writes: sum(|w| w.writes),
        bound: work.iter().any(|w| w.bound),
    }
}

/// A count for a table: exact below 10,000, else in thousands (k) or millions (M).
pub fn short_count(n: u64) -> String {
    match n {
        0..=9_999 => n.to_string(),
        10_000..=9_999_999 => format!("{:.1}k", n as f64 / 1e3),
        _ => format!("{:.2}M", n as f64 / 1e6),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn totals_add_every_count_and_keep_bounds() {
        let a = PassWork::threads("a", 10).taps(3).samples(4).reads(5).writes(10);
        let b = PassWork::geometry("b", 100).bounded();
        let t = total("t", &[a.clone(), b]);
        assert_eq!((t.shadow_taps, t.samples, t.reads, t.writes), (3, 4, 5, 110));
        assert!(t.bound);
        assert_eq!(t.invocations, None, "a geometry pass's fragments are not counted");
        assert_eq!(total("t", &[a.clone(), a]).invocations, Some(20));
    }

    #[test]
    fn short_counts_keep_three_figures() {
        assert_eq!(short_count(9_999), "9999");
        assert_eq!(short_count(921_600), "921.6k");
        assert_eq!(short_count(7_372_800), "7372.8k");
        assert_eq!(short_count(14_745_600), "14.75M");
    }
}
