// Interpolation along slices: every sample takes its two sources' ray-marched
// in-scattering, linearly by position, as a fraction of the closed form (see
// `lit_fraction`); marched samples keep their own.
// Out: rgb = the lit fraction, a = the sample's linear depth (for the unwarp's depth
// weights). The in-scattering is the fraction times the coarse pass's closed form.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var coords: texture_2d<u32>;
@group(1) @binding(2) var sources: texture_2d<u32>;
@group(1) @binding(3) var marched: texture_2d<f32>;
// rgb: each sample's unshadowed in-scattering.
@group(1) @binding(4) var coarse: texture_2d<f32>;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let j = u32(in.clip.x);
    let i = u32(in.clip.y);
    let src = textureLoad(sources, vec2<u32>(j, i), 0).rg;
    if (src.x == NO_SAMPLE) {
        return vec4<f32>(0.0, 0.0, 0.0, -1.0);
    }
    let left = src.x;
    let right = src.y;
    let z = unpack4(textureLoad(coords, vec2<u32>(j, i), 0)).z;
    let a = lit_fraction(textureLoad(marched, vec2<u32>(left, i), 0).rgb, textureLoad(coarse, vec2<u32>(left, i), 0).rgb);
    if (left == right) {
        return vec4<f32>(a, z);
    }
    let b = lit_fraction(textureLoad(marched, vec2<u32>(right, i), 0).rgb, textureLoad(coarse, vec2<u32>(right, i), 0).rgb);
    return vec4<f32>(mix(a, b, f32(j - left) / f32(right - left)), z);
}
