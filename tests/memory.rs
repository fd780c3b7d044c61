//! Memory stays flat: hundreds of frames of every technique, headless at a tiny size.
//!
//! Mesa 22.3's lavapipe recompiled and leaked the volumetric march's fragment shader on
//! every frame (about 1.3 MB) while its parameters sat in a uniform buffer. This binary
//! holds a single test, so the process's resident size is this test's alone.

mod common;

use komorebi::gpu::memory::{resident_bytes, GpuCounts};

const WARMUP: u32 = 40;
const FRAMES: u32 = 240;
/// A leak of 1 MB per frame grows by 240 MB here; allocator noise stays well under this.
const MARGIN_BYTES: u64 = 24 << 20;

#[test]
fn every_technique_renders_hundreds_of_frames_in_flat_memory() {
    for technique in common::techniques() {
        let t = format!("technique={technique}");
        let small = ["scene.leaves_per_tree=100", "shadow.resolution=256", "froxel.grid=[16, 9, 16]"];
        let mut h = common::headless(&[&[t.as_str()], &small[..]].concat(), 48, 27);
        for _ in 0..WARMUP {
            h.render().unwrap();
        }
        let (rss0, gpu0) = (resident_bytes().expect("resident size"), GpuCounts::of(&h.ctx.device));
        // Relative counts: wgpu-hal does not count every texture it creates, only changes matter.
        assert!(gpu0.buffers > 0 && gpu0.pipelines > 0, "wgpu counters are off: {gpu0:?}");
        for _ in 0..FRAMES {
            h.render().unwrap();
        }
        let (rss1, gpu1) = (resident_bytes().unwrap(), GpuCounts::of(&h.ctx.device));
        let grown = rss1.saturating_sub(rss0);
        println!("{}: RSS {} -> {} MB over {FRAMES} frames", technique, rss0 >> 20, rss1 >> 20);
        assert!(grown < MARGIN_BYTES, "{}: RSS grew by {} MB in {FRAMES} frames", technique, grown >> 20);
        assert_eq!(gpu0, gpu1, "{}: live wgpu objects changed after warm-up", technique);
    }
}
