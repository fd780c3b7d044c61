// Mitchell's radial blur loop toward the sun's screen position, verbatim:
//   delta = (uv - sun_uv) * density / samples
//   color = occlusion(uv); decay_acc = 1
//   repeat samples times: uv -= delta; color += occlusion(uv) * decay_acc * weight; decay_acc *= decay
//   result = color * exposure
// Bilinear sampling with clamp-to-edge. CPU reference: src/shafts/reference.rs.

struct RadialParams {
    sun_uv: vec2<f32>,
    density: f32,
    weight: f32,
    decay: f32,
    exposure: f32,
    samples: u32,
    // 0 when the fade has removed the effect: skip the loop.
    enabled: f32,
};

@group(0) @binding(0) var occlusion: texture_2d<f32>;
@group(0) @binding(1) var linear_clamp: sampler;
// Values from the uniform view, the switch and the loop bound from the storage view of
// the same buffer (see common.wgsl's `frame_branch`).
@group(0) @binding(2) var<uniform> params: RadialParams;
@group(0) @binding(3) var<storage, read> params_branch: RadialParams;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    if (params_branch.enabled == 0.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    var uv = in.uv;
    let delta = (uv - params.sun_uv) * params.density / f32(params.samples);
    var color = textureSampleLevel(occlusion, linear_clamp, uv, 0.0).rgb;
    var decay_acc = 1.0;
    let samples = params_branch.samples;
    for (var i = 0u; i < samples; i++) {
        uv -= delta;
        color += textureSampleLevel(occlusion, linear_clamp, uv, 0.0).rgb * decay_acc * params.weight;
        decay_acc *= params.decay;
    }
    return vec4<f32>(color * params.exposure, 1.0);
}
