// Froxel apply: each pixel reads the integrated volume at its own depth, trilinearly.
// Volume layer k holds slice boundary k + 1, so boundary b sits at layer coordinate
// b − 0.5 (layer centres at k + 0.5 in `sample_volume`); within the first slice the light ramps from 0 (and T from 1) at the eye.
// Sky pixels read the far boundary. Writes full-resolution L_in (a = linear depth) and T.

@group(1) @binding(1) var linear_depth: texture_2d<u32>;
@group(1) @binding(2) var inscatter_volume: texture_2d_array<f32>;
@group(1) @binding(3) var transmittance_volume: texture_2d_array<f32>;
@group(1) @binding(4) var linear_clamp: sampler;

struct Applied {
    @location(0) inscatter: vec4<f32>,
    @location(1) transmittance: vec4<f32>,
};

@fragment
fn fs_main(in: FullscreenOut) -> Applied {
    let texel = vec2<i32>(in.clip.xy);
    let full = vec2<f32>(textureDimensions(linear_depth));
    let uv = (floor(in.clip.xy) + 0.5) / full;
    let z = load_linear_depth(linear_depth, texel);
    let slices = f32(params.size.z);
    let b = select(clamp(depth_slice(z), 0.0, slices), slices, is_sky(z));
    let w = max(b - 0.5, 0.5);
    var l = sample_volume(inscatter_volume, linear_clamp, uv, w).rgb;
    var t = sample_volume(transmittance_volume, linear_clamp, uv, w).rgb;
    if (b < 1.0) {
        l *= b;
        t = mix(vec3<f32>(1.0), t, b);
    }
    var out: Applied;
    out.inscatter = vec4<f32>(max(l, vec3<f32>(0.0)), z);
    out.transmittance = vec4<f32>(t, 1.0);
    return out;
}
