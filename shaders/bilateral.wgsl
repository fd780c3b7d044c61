// One axis of the separable noise filter at the march resolution. Gaussian weights,
// optionally multiplied by depth similarity to the centre texel (bilateral), so the
// filter does not smear shafts across object edges. Alpha carries linear depth and
// passes through unfiltered.

struct BlurParams {
    // x, y: step between taps in texels (1,0) or (0,1); z: sigma (texels); w: relative depth sigma.
    axis_sigma: vec4<f32>,
    // x: radius in texels; y: 1 for bilateral, 0 for plain Gaussian.
    mode: vec4<u32>,
};

@group(0) @binding(0) var source: texture_2d<f32>;
// Values from the uniform view, the radius and the mode from the storage view of the
// same buffer (see common.wgsl's `frame_branch`).
@group(0) @binding(1) var<uniform> params: BlurParams;
@group(0) @binding(2) var<storage, read> params_branch: BlurParams;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(source));
    let centre = vec2<i32>(in.clip.xy);
    let c = textureLoad(source, centre, 0);
    let step = vec2<i32>(params.axis_sigma.xy);
    let sigma = params.axis_sigma.z;
    let depth_sigma = max(params.axis_sigma.w * c.a, 1e-4);
    let r = i32(params_branch.mode.x);
    let bilateral = params_branch.mode.y == 1u;
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var i = -r; i <= r; i++) {
        let p = clamp(centre + step * i, vec2<i32>(0), size - 1);
        let s = textureLoad(source, p, 0);
        var w = exp(-f32(i * i) / (2.0 * sigma * sigma));
        if (bilateral) {
            let dz = (s.a - c.a) / depth_sigma;
            w *= exp(-0.5 * dz * dz);
        }
        sum += s.rgb * w;
        weight += w;
    }
    return vec4<f32>(sum / weight, c.a);
}
