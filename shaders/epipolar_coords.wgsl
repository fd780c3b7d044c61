// Epipolar coordinates: each sample's screen position and the linear depth under it.
// One texel per sample: x = sample along the slice, y = slice.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var ends_tex: texture_2d<u32>;
@group(1) @binding(2) var linear_depth: texture_2d<u32>;

// xy: NDC position; z: linear depth (m); w: 1 valid, 0 not (outside the screen, or an
// invalid slice). Invalid samples hold −1e30 in xy.
@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<u32> {
    let j = u32(in.clip.x);
    let i = u32(in.clip.y);
    let ends = unpack4(textureLoad(ends_tex, vec2<u32>(i, 0u), 0));
    let q = sample_position(ends, j, params.counts.y);
    if (ends.x < -1e29 || !inside_screen(q, screen_extent(params))) {
        return pack4(vec4<f32>(-1e30, -1e30, 0.0, 0.0));
    }
    let size = vec2<f32>(textureDimensions(linear_depth));
    let texel = vec2<i32>(clamp(floor(ndc_to_uv(q) * size), vec2<f32>(0.0), size - 1.0));
    return pack4(vec4<f32>(q, load_linear_depth(linear_depth, texel), 1.0));
}
