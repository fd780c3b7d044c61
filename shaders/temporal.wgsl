// Temporal accumulation of a march-resolution in-scatter image (rgb L_in, a = linear
// depth), after Karis 2014's TAA without the jitter resolve: each texel's surface point,
// rebuilt from its depth, is projected with the previous frame's view-projection; the
// history there is read with bilinear weights, keeping only taps whose stored depth
// matches the depth that point had in the previous view (disocclusion rejection); the
// result is clamped to the current 3×3 neighbourhood's range, so a shadow that moved
// cannot leave a trail, and blended as mix(current, history, weight). With no history
// the current texel passes through unchanged, bit for bit.

// The pipeline with the neighbourhood clamp (values.y asks for it): without it the
// clamp's code is left out, which lavapipe would pay for even untaken.
override CLAMP: bool = false;

struct TemporalParams {
    previous_view_proj: mat4x4<f32>,
    // xyz: the previous eye position (m); w: 1 when the history may be used, else 0.
    previous_pos: vec4<f32>,
    // xyz: the previous unit view direction; w: the history's weight.
    previous_fwd: vec4<f32>,
    // x: relative depth difference beyond which a history tap counts as disoccluded;
    // y: 1 to clamp the history to the current neighbourhood (0 in a still view).
    values: vec4<f32>,
};

@group(1) @binding(0) var current: texture_2d<f32>;
@group(1) @binding(1) var history: texture_2d<f32>;
@group(1) @binding(2) var linear_depth: texture_2d<u32>;
// Values from the uniform view, the two switches from the storage view of the same
// buffer (see common.wgsl's `frame_branch`).
@group(1) @binding(3) var<uniform> params: TemporalParams;
@group(1) @binding(6) var<storage, read> params_branch: TemporalParams;
// The accumulation at f32 (the next frame's history) and as the image passes read on.
@group(1) @binding(4) var accumulated: texture_storage_2d<rgba32float, write>;
@group(1) @binding(5) var image: texture_storage_2d<rgba16float, write>;

// The range of the current image's 3×3 neighbourhood of `p`.
fn neighbourhood(p: vec2<i32>, size: vec2<i32>) -> array<vec3<f32>, 2> {
    var lo = vec3<f32>(1e30);
    var hi = vec3<f32>(-1e30);
    for (var k = 0; k < 9; k++) {
        let q = clamp(p + vec2<i32>(k % 3 - 1, k / 3 - 1), vec2<i32>(0), size - 1);
        let c = textureLoad(current, q, 0).rgb;
        lo = min(lo, c);
        hi = max(hi, c);
    }
    return array<vec3<f32>, 2>(lo, hi);
}

// The history at a previous-frame uv, from the bilinear taps whose depth matches
// `expected`; w = 0 where none does.
fn history_at(prev_uv: vec2<f32>, expected: f32, size: vec2<i32>) -> vec4<f32> {
    let hp = prev_uv * vec2<f32>(size) - 0.5;
    let base = vec2<i32>(floor(hp));
    let f = hp - floor(hp);
    let tolerance = params.values.x * expected;
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var k = 0; k < 4; k++) {
        let o = vec2<i32>(k & 1, k >> 1u);
        let q = clamp(base + o, vec2<i32>(0), size - 1);
        let h = textureLoad(history, q, 0);
        let bw = mix(1.0 - f.x, f.x, f32(o.x)) * mix(1.0 - f.y, f.y, f32(o.y));
        let w = select(0.0, bw, abs(h.a - expected) <= tolerance);
        sum += h.rgb * w;
        weight += w;
    }
    return vec4<f32>(sum / max(weight, 1e-6), weight);
}

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(current));
    let p = vec2<i32>(id.xy);
    if (any(p >= size)) {
        return;
    }
    // Without local lights the march writes the sun's in-scatter with its sign (shadow
    // contrast can make it negative): the history accumulates it so, the image is its
    // clamped mean. With lights each frame is clamped already.
    let out = accumulate(p, size);
    textureStore(accumulated, p, out);
    textureStore(image, p, vec4<f32>(max(out.rgb, vec3<f32>(0.0)), out.a));
}

fn accumulate(p: vec2<i32>, size: vec2<i32>) -> vec4<f32> {
    let cur = textureLoad(current, p, 0);
    if (params_branch.previous_pos.w < 0.5) {
        return cur;
    }
    // The full-resolution texel this march texel stands for, as the march chose it.
    let full = vec2<f32>(textureDimensions(linear_depth));
    let texel = min(floor((vec2<f32>(p) + 0.5) * full / vec2<f32>(size)), full - 1.0);
    let uv = (texel + 0.5) / full;
    let world = frame.camera_pos.xyz + view_ray(uv) * cur.a;
    let clip = params.previous_view_proj * vec4<f32>(world, 1.0);
    if (clip.w <= 1e-4) {
        return cur;
    }
    // The point's motion moves this march texel's centre: a still camera reads the
    // history texel itself, with no resampling blur that would build up over frames.
    let motion = vec2<f32>(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5) - uv;
    let prev_uv = (vec2<f32>(p) + 0.5) / vec2<f32>(size) + motion;
    if (any(prev_uv < vec2<f32>(0.0)) || any(prev_uv > vec2<f32>(1.0))) {
        return cur;
    }
    let expected = dot(world - params.previous_pos.xyz, params.previous_fwd.xyz);
    let h = history_at(prev_uv, expected, size);
    if (h.w < 0.05) {
        return cur;
    }
    var clamped = h.rgb;
    if (CLAMP && params_branch.values.y > 0.5) {
        let range = neighbourhood(p, size);
        clamped = clamp(h.rgb, range[0], range[1]);
    }
    return vec4<f32>(mix(cur.rgb, clamped, params.previous_fwd.w), cur.a);
}
