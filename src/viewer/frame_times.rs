//! The viewer's own frame times, for `view --frames N`: the interval from one redraw to
//! the next, which is what a user waits per frame (the UI, the frame, the present and
//! the wait for the GPU), kept for the last frames of a scripted run and summed up when
//! it exits.

/// How many of the last intervals are kept (a fixed ring: nothing is allocated per frame).
const KEPT: usize = 512;
/// Intervals not counted at the start: the first frames build pipelines and fill caches.
const SKIPPED: u64 = 5;

/// The last [`KEPT`] frame intervals, in milliseconds.
pub struct FrameTimes {
    ring: Vec<f64>,
    seen: u64,
}

impl FrameTimes {
    /// An empty record.
    pub fn new() -> Self {
        FrameTimes { ring: Vec::with_capacity(KEPT), seen: 0 }
    }

    /// Records the interval `ms` since the last redraw (the first few are skipped).
    pub fn push(&mut self, ms: f64) {
        self.seen += 1;
        if self.seen <= SKIPPED {
            return;
        }
        if self.ring.len() < KEPT {
            self.ring.push(ms);
        } else {
            self.ring[(self.seen as usize) % KEPT] = ms;
        }
    }

    /// `frame times over the last n frames: median … ms (… fps), 90th percentile …, min …`,
    /// or `None` before any interval was kept.
    pub fn summary(&self) -> Option<String> {
        if self.ring.is_empty() {
            return None;
        }
        let mut v = self.ring.clone();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        let median = (v[(v.len() - 1) / 2] + v[v.len() / 2]) / 2.0;
        Some(format!(
            "frame times over the last {} frames: median {median:.1} ms ({:.1} fps), 90th percentile {:.1} ms, min {:.1} ms",
            v.len(),
            1000.0 / median.max(1e-6),
            at(0.9),
            v[0]
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skips_the_warm_up_and_summarises_the_kept_intervals() {
        let mut t = FrameTimes::new();
        assert!(t.summary().is_none());
        for ms in [900.0; SKIPPED as usize] {
            t.push(ms);
        }
        assert!(t.summary().is_none(), "warm-up frames are not counted");
        for ms in [50.0, 40.0, 60.0, 100.0, 45.0] {
            t.push(ms);
        }
        let s = t.summary().unwrap();
        assert!(s.contains("last 5 frames: median 50.0 ms (20.0 fps), 90th percentile 100.0 ms, min 40.0 ms"), "{s}");
        for _ in 0..2 * KEPT {
            t.push(10.0);
        }
        assert!(
            t.summary().unwrap().contains(&format!("last {KEPT} frames: median 10.0 ms")),
            "a full ring keeps the newest"
        );
    }
}
