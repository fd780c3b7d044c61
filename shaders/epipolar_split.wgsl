// Shadow-aware refinement, one round: every run between two ray-marched samples whose
// in-scattering, as a fraction of the closed form (`lit_fraction`), differs by more
// than the refinement threshold gets its middle sample marched, and its samples take
// the half they lie in. Rounds repeat until the runs are one sample long. The closed
// form that the first refinement sees knows nothing of shadows; the marched samples do:
// this is where the light breaks because the ray's end moves into or out of a shaft.
//
// In: the previous round's sources; out: this round's (as `epipolar_refine.wgsl`).

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var sources: texture_2d<u32>;
@group(1) @binding(2) var marched: texture_2d<f32>;
@group(1) @binding(3) var coarse: texture_2d<f32>;

// Whether interpolating from lo to hi could miss the light at mid by more than the
// threshold (relative, above a display-referred floor).
fn light_breaks(lo: u32, mid: u32, hi: u32, i: u32) -> bool {
    let a = lit_fraction(textureLoad(marched, vec2<u32>(lo, i), 0).rgb, textureLoad(coarse, vec2<u32>(lo, i), 0).rgb);
    let b = lit_fraction(textureLoad(marched, vec2<u32>(hi, i), 0).rgb, textureLoad(coarse, vec2<u32>(hi, i), 0).rgb);
    let l0 = textureLoad(coarse, vec2<u32>(mid, i), 0).rgb;
    let l_min = 0.02 / max(frame.shading.z, 1e-6);
    let scale = max(max(a, b) * l0, vec3<f32>(l_min));
    return any(abs(a - b) * l0 >= params.values.x * scale);
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec2<u32> {
    let j = u32(in.clip.x);
    let i = u32(in.clip.y);
    let src = textureLoad(sources, vec2<u32>(j, i), 0).rg;
    if (src.x == NO_SAMPLE || src.y < src.x + 2u) {
        return src;
    }
    let mid = (src.x + src.y) / 2u;
    if (!light_breaks(src.x, mid, src.y, i)) {
        return src;
    }
    if (j == mid) {
        return vec2<u32>(j);
    }
    return select(vec2<u32>(mid, src.y), vec2<u32>(src.x, mid), j < mid);
}
