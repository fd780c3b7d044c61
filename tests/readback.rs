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
