// One pass of the hierarchical radial blur (Sousa, "Crysis Next-Gen Effects", GDC 2008):
// each pass sums a few taps of the previous pass's output along the ray toward the sun,
// so three passes of m taps reach m³ samples. Tap q of a pass reads the source at
//   sun + (uv − sun)·tap[q].x
// with weight tap[q].y. Positions compose by multiplication, so the three passes sum
// the source at every product of one scale from each pass, weighted by the product of
// their weights; src/passes/radial_kernel.rs fits those tables to Mitchell's loop. The
// last pass adds the centre: L = centre·O(uv) + Σ. Pass 1 samples the occlusion
// clamp-to-edge (its border fades to 0); later passes read 0 outside the image, which is
// exact: beyond the border a point's ray toward the sun stays beyond it.
// CPU reference: src/shafts/reference.rs (radial_hierarchical).

const MAX_TAPS: u32 = 8u;
// The tap count as a pipeline constant (a constant loop bound runs 20% faster on
// lavapipe); 0: the general pipeline, which reads it from the storage view.
override TAPS: u32 = 0u;

struct HierarchicalParams {
    sun_uv: vec2<f32>,
    taps: u32,
    // 1: samples outside the image read 0 (passes after the first).
    outside_zero: u32,
    // 0 when the fade has removed the effect: the output is 0.
    enabled: u32,
    // 1 in the last pass, which adds centre·O(uv).
    last: u32,
    centre: f32,
    _pad: f32,
    // x: scale of (uv − sun); y: weight. Only the first `taps` are used.
    tap: array<vec4<f32>, MAX_TAPS>,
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
    let taps = select(min(params_branch.taps, MAX_TAPS), TAPS, TAPS > 0u);
    for (var q = 0u; q < taps; q++) {
        let t = params.tap[q];
        sum += tap(params.sun_uv + ray * t.x) * t.y;
    }
    if (params_branch.last == 1u) {
        sum += textureSampleLevel(occlusion, linear_clamp, uv, 0.0).rgb * params.centre;
    }
    return vec4<f32>(sum, 1.0);
}
