// One pass of the hierarchical radial blur (Sousa, "Crysis Next-Gen Effects", GDC 2008):
// each pass sums `taps` samples of the previous pass's output along the ray toward the
// sun, so three passes of m taps reach m³ samples. Mitchell's loop spaces its samples
// evenly, sun + (uv − sun)·(1 − t·s) with s = density/samples; passes compose only if
// the spacing is geometric, so here sample t sits at
//   sun + (uv − sun)·exp(−t·s),
// which matches Mitchell's spacing near the pixel, where the decaying weights put most
// of the sum, and never crosses the sun. Pass p's taps step m^(p−1) samples apart with
// weight ratio decay^(m^(p−1)), pass 1's from t = 1, so the passes sum exactly
//   Σ_{t=1..m³} decay^(t−1)·O(sample t),
// Mitchell's sum with that spacing. The last pass adds the centre and scales:
// L = exposure·(O(uv) + weight·Σ). Pass 1 samples the occlusion clamp-to-edge (its
// border fades to 0); later passes read 0 outside the image, which is exact: beyond the
// border a point's ray toward the sun stays beyond it.
// CPU reference: src/shafts/reference.rs (radial_hierarchical).

struct HierarchicalParams {
    sun_uv: vec2<f32>,
    // Exponent step between taps: tap k sits at sun + (uv − sun)·exp(−k·step).
    step: f32,
    // Weight ratio between consecutive taps.
    decay: f32,
    // Index of the first tap: 1 in the first pass (the centre is added at the end), 0 after.
    first: f32,
    taps: u32,
    // 1: samples outside the image read 0 (passes after the first).
    outside_zero: u32,
    // 0 when the fade has removed the effect: the output is 0.
    enabled: u32,
    // x: 1 in the last pass; y: Mitchell's weight; z: exposure.
    last: vec4<f32>,
};

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var occlusion: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;
// Values from the uniform view, the switches and the loop bound from the storage view of
// the same buffer (see common.wgsl's `frame_branch`).
@group(0) @binding(3) var<uniform> params: HierarchicalParams;
@group(0) @binding(4) var<storage, read> params_branch: HierarchicalParams;

fn tap(uv: vec2<f32>) -> vec3<f32> {
    let outside = any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0));
    let c = textureSampleLevel(source, linear_clamp, uv, 0.0).rgb;
    return select(c, vec3<f32>(0.0), outside && params.outside_zero == 1u);
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    if (params_branch.enabled == 0u) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let uv = in.uv;
    let ray = uv - params.sun_uv;
    var sum = vec3<f32>(0.0);
    var w = 1.0;
    let taps = params_branch.taps;
    for (var q = 0u; q < taps; q++) {
        sum += tap(params.sun_uv + ray * exp(-(params.first + f32(q)) * params.step)) * w;
        w *= params.decay;
    }
    if (params_branch.last.x > 0.5) {
        let centre = textureSampleLevel(occlusion, linear_clamp, uv, 0.0).rgb;
        sum = (centre + params.last.y * sum) * params.last.z;
    }
    return vec4<f32>(sum, 1.0);
}
