//! Frames read back in bands of rows when they exceed the largest buffer the device
//! allows (wgpu's default is 256 MiB: less than one 12000×6000 frame).

mod common;

use komorebi::gpu::readback::{read_texture, read_texture_in_bands};

#[test]
fn a_readback_in_bands_matches_the_same_frame_read_in_one_piece() {
    let mut h = common::headless(&["scene.leaves_per_tree=200", "shadow.resolution=512"], 200, 120);
    h.render().unwrap();
    let (device, queue) = (&h.ctx.device, &h.ctx.queue);
    for texture in [&h.renderer.targets.hdr, &h.renderer.targets.linear_depth] {
        let whole = read_texture(device, queue, texture);
        // 200 texels of 8 bytes pad to 1792 bytes a row: a 4 KiB buffer holds two rows.
        let banded = read_texture_in_bands(device, queue, texture, 4096).unwrap();
        assert_eq!((banded.width, banded.height, banded.channels), (whole.width, whole.height, whole.channels));
        assert!(banded.data == whole.data, "{:?}: banded readback differs", texture.format());
        assert!(whole.data.iter().any(|v| *v != whole.data[0]), "the frame is not uniform");
    }
    let row_too_wide = read_texture_in_bands(device, queue, &h.renderer.targets.hdr, 1000);
    assert!(row_too_wide.is_err_and(|e| e.to_string().contains("exceeds the largest buffer")));
    // Depth copies must be whole (WebGPU): refused clearly, never read as garbage.
    let depth = read_texture_in_bands(device, queue, &h.renderer.targets.depth, 4096);
    assert!(depth.is_err_and(|e| e.to_string().contains("cannot be copied in parts")));
}

/// The viewer takes the newest finished frame's pass timings without waiting (waiting for
/// the frame just submitted stalled its next frame's CPU work behind the GPU). On lavapipe a
/// submit runs most of its frame before it returns, so whether a frame is still running
/// when it is read is a race; what is checked is what holds either way.
#[test]
fn the_latest_pass_timings_name_the_newest_finished_frame_and_only_once() {
    let base = ["shadow.cache=false", "scene.leaves_per_tree=200"];
    let with = |technique: &str| common::settings(&[&base[..], &[technique]].concat());
    let mut h = common::headless(&base, 160, 90);
    let device = h.ctx.device.clone();
    let wait = || device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let names = |t: &Vec<(&str, f64)>| t.iter().map(|(n, _)| n.to_string()).collect::<Vec<_>>();
    h.submit().unwrap();
    let early = h.renderer.profiler.read_latest(&device);
    wait();
    let first = early.or_else(|| h.renderer.profiler.read_latest(&device)).expect("the finished frame's timings");
    assert!(["shadow", "forward", "resolve"].iter().all(|p| names(&first).contains(&p.to_string())), "{first:?}");
    assert!(first.iter().all(|(_, ms)| *ms > 0.0), "{first:?}");
    assert!(h.renderer.profiler.read_latest(&device).is_none(), "no newer frame finished: nothing to read");
    // Frames read without waiting never return a later frame's names than were submitted,
    // and no buffer still mapping is written (the strict device would panic).
    for technique in ["technique=none", "technique=volumetric", "technique=radial-blur"] {
        h.set_settings(&with(technique)).unwrap();
        for _ in 0..2 {
            h.submit().unwrap();
            if let Some(t) = h.renderer.profiler.read_latest(&device) {
                let later = if technique.ends_with("none") { ["march", "occlusion"] } else { ["", ""] };
                assert!(!names(&t).iter().any(|n| later.contains(&n.as_str())), "{technique}: {t:?}");
            }
        }
    }
    wait();
    if let Some(newest) = h.renderer.profiler.read_latest(&device) {
        assert!(names(&newest).contains(&"occlusion".to_string()), "the last frames are radial blur's: {newest:?}");
    }
    assert!(h.renderer.profiler.read_latest(&device).is_none(), "each finished frame is read once");
    // Bench's blocking read returns the frame it just rendered.
    h.set_settings(&with("technique=volumetric")).unwrap();
    h.render().unwrap();
    let blocking = names(&h.renderer.profiler.read(&device));
    assert!(blocking.contains(&"march".to_string()), "{blocking:?}");
}
