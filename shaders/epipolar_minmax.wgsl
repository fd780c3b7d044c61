// 1D min/max shadow trees, one row per slice and cascade (Yusov 2013), reduced to the two levels
// the march reads: leaves of 2^F sections (F = `fine_level`) and nodes of 2^L sections
// (L = log2 `max_tree_step`). A section is one texel step along the slice's
// shadow-map line. Texel (n, slice) holds the smallest and largest stored depth (f32
// bits) over every shadow-map texel that the bilinear comparison samples at the
// midpoints of sections n·2^k .. (n+1)·2^k − 1 touch. Texels off the map hold
// FAR_DEPTH ("no occluder"), as the march treats samples off the map as lit. Depths are
// in the standard convention whichever way the map runs (`standard_depth`). The
// levels between are not built: a march that descends through them cost more than it
// saved on lavapipe.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var slice_uv: texture_2d<u32>;
@group(1) @binding(2) var shadow_depth: texture_2d_array<f32>;
// The fine level (for the coarse pass).
@group(1) @binding(3) var fine: texture_2d<u32>;
// Nearest, clamp to edge: gathers the footprint's four texels as the comparison sees them.
@group(1) @binding(4) var nearest: sampler;

// Min and max stored depth over the bilinear footprint at `uv` in cascade `c`'s layer.
fn footprint(uv: vec2<f32>, c: u32, reversed: bool) -> vec2<f32> {
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0))) {
        return vec2<f32>(FAR_DEPTH);
    }
    // A gather at uv returns the 2×2 texels a bilinear comparison at uv filters.
    let g = textureGather(0, shadow_depth, nearest, uv, c);
    let d = vec4<f32>(standard_depth(g.x, reversed), standard_depth(g.y, reversed), standard_depth(g.z, reversed), standard_depth(g.w, reversed));
    return vec2<f32>(min(min(d.x, d.y), min(d.z, d.w)), max(max(d.x, d.y), max(d.z, d.w)));
}

// The fine level, from the shadow map: row i is slice i mod `slices` in cascade i / `slices`.
@fragment
fn fs_fine(in: FullscreenOut) -> @location(0) vec2<u32> {
    let n = u32(in.clip.x);
    let row = u32(in.clip.y);
    let slices = params.counts.x;
    let c = row / slices;
    let slice = unpack4(textureLoad(slice_uv, vec2<u32>(row % slices, 0u), 0));
    let line = cascade_line(slice, c, 1.0 / f32(params.march.x));
    let span = 1u << fine_level(params);
    let reversed = map_reversed(params);
    var m = vec2<f32>(FAR_DEPTH, -FAR_DEPTH);
    for (var s = 0u; s < span; s++) {
        let f = footprint(line.xy + line.zw * (f32(n * span + s) + 0.5), c, reversed);
        m = vec2<f32>(min(m.x, f.x), max(m.y, f.y));
    }
    return bitcast<vec2<u32>>(m);
}

// The coarse level, from the fine one.
@fragment
fn fs_coarse(in: FullscreenOut) -> @location(0) vec2<u32> {
    let n = u32(in.clip.x);
    let i = i32(in.clip.y);
    let per = 1u << (params.march.z - fine_level(params));
    let width = u32(textureDimensions(fine).x);
    var m = vec2<f32>(FAR_DEPTH, -FAR_DEPTH);
    for (var c = n * per; c < min((n + 1u) * per, width); c++) {
        let f = bitcast<vec2<f32>>(textureLoad(fine, vec2<i32>(i32(c), i), 0).rg);
        m = vec2<f32>(min(m.x, f.x), max(m.y, f.y));
    }
    return bitcast<vec2<u32>>(m);
}
