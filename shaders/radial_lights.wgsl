// Radial-blur streaks of the local lights on screen (#18): Mitchell's loop toward each
// light's screen position, over an occlusion image that holds only that light's glow,
// read analytically at each sample instead of from a texture: a disk of angular radius
// `place.w` about the light's direction with radiance `radiance.rgb`, wherever the
// frame's depth at the sample lies beyond the light (nothing stands in front of it) and
// the sample is on screen. So one light's loop never smears another's glow or the sky.
// Added onto the sun's radial blur. CPU reference: src/shafts/reference.rs `light_streaks`.

struct LightGlow {
    // xy: screen position (0..1, y down); z: view depth (m); w: the glow's angular radius (rad).
    place: vec4<f32>,
    // xyz: unit direction from the eye; w: a bound on the glow's radius, in texels of
    // this pass's target, that holds anywhere on screen (the CPU works it out).
    dir: vec4<f32>,
    // rgb: the glow's radiance (HDR units); w: angular size of one texel (rad), the rim's ramp.
    radiance: vec4<f32>,
};

struct RadialLightsParams {
    density: f32,
    weight: f32,
    decay: f32,
    exposure: f32,
    samples: u32,
    count: u32,
    // The target's size in texels.
    size: vec2<f32>,
    lights: array<LightGlow, 8>,
};

@group(1) @binding(0) var linear_depth: texture_2d<u32>;
@group(1) @binding(1) var<storage, read> params: RadialLightsParams;

// The light's glow in the virtual occlusion image at uv: 0 off screen and behind geometry.
fn glow(l: LightGlow, uv: vec2<f32>) -> vec3<f32> {
    if (any(uv < vec2<f32>(0.0)) || any(uv >= vec2<f32>(1.0))) {
        return vec3<f32>(0.0);
    }
    let size = vec2<i32>(textureDimensions(linear_depth));
    let texel = min(vec2<i32>(uv * vec2<f32>(size)), size - 1);
    if (load_linear_depth(linear_depth, texel) <= l.place.z) {
        return vec3<f32>(0.0);
    }
    let angle = acos(clamp(dot(normalize(view_ray(uv)), l.dir.xyz), -1.0, 1.0));
    return l.radiance.rgb * clamp((l.place.w - angle) / l.radiance.w + 0.5, 0.0, 1.0);
}

// Mitchell's loop toward one light. Sample i sits at uv − i·δ, at a distance D·|1 − i·k|
// from the light (D the pixel's, k = density/samples), and the glow is 0 beyond its
// bound b: only the samples with |1 − i·k| ≤ b/D can add anything, so the loop runs over
// those alone (the pixel itself, i = 0, when D ≤ b). The sum is the full loop's, at the
// cost of the few samples that land on the glow.
fn light_loop(l: LightGlow, uv0: vec2<f32>, n: u32) -> vec3<f32> {
    let delta = (uv0 - l.place.xy) * params.density / f32(n);
    let reach = length((uv0 - l.place.xy) * params.size);
    let bound = l.dir.w;
    var color = vec3<f32>(0.0);
    if (reach <= bound) {
        color = glow(l, uv0);
    }
    let k = params.density / f32(n);
    if (k <= 0.0) {
        return color;
    }
    let b = bound / max(reach, 1e-6);
    let first = u32(clamp(ceil((1.0 - b) / k), 1.0, f32(n) + 1.0));
    let last = u32(clamp(floor((1.0 + b) / k), 0.0, f32(n)));
    var decay_acc = select(pow(params.decay, f32(first - 1u)), 1.0, first == 1u);
    for (var i = first; i <= last; i++) {
        color += glow(l, uv0 - delta * f32(i)) * decay_acc * params.weight;
        decay_acc *= params.decay;
    }
    return color;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    var total = vec3<f32>(0.0);
    let n = max(params.samples, 1u);
    for (var k = 0u; k < params.count; k++) {
        total += light_loop(params.lights[k], in.uv, n);
    }
    return vec4<f32>(total * params.exposure, 0.0);
}
