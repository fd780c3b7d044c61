//! The profiler's timestamps against the wall clock, alone in its own test binary.

mod common;

use common::*;

/// The pass timestamps account for the frame: their sum is most of its wall time, also
/// where compute passes do most of the work. lavapipe wrote a compute pass's opening
/// timestamp only after the dispatch had run, so froxel's injection read 0.01 ms of a
/// 1.8 s frame (the sum was 7% of the wall time) until the profiler opened each compute
/// pass's interval with an empty render pass. Not a speed test: it compares two clocks
/// over the same frames.
///
/// It is this binary's only test, so that no other test's frames share the cores while it
/// compares the clocks (cargo runs test binaries one after another, and a binary's tests
/// in parallel threads): otherwise the other threads' work stretches the wall time and
/// not the timestamps. Keep other tests out of this file.
#[test]
fn pass_timestamps_account_for_a_compute_heavy_frame() {
    let mut h = headless(&["technique=froxel", "froxel.grid=[160, 90, 64]", "scene.leaves_per_tree=300"], 96, 54);
    let t = komorebi::bench::time_frames(&mut h, 1, 3).unwrap();
    assert_eq!(t.source, "gpu-timestamps", "lavapipe has timestamp queries");
    let injection = t.passes.iter().find(|p| p.pass == "injection").expect("the injection is timed").median_ms;
    println!("injection {injection:.1} ms, passes {:.1} ms, wall {:.1} ms", t.total_ms, t.wall_ms);
    assert!(
        t.total_ms > 0.6 * t.wall_ms,
        "the passes' {:.1} ms miss most of the frame's {:.1} ms",
        t.total_ms,
        t.wall_ms
    );
    assert!(injection > 0.3 * t.total_ms, "160×90×64 cells × 8 taps are most of this small frame: {injection:.1} ms");
}
