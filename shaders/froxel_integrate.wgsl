// Froxel integration, one thread per column, front to back (Hillaire 2015). Slice k
// spans ray distances s_k..s_k+1 (true ray length, clamped to the reach, slice 0 from
// the eye), d = s_k+1 − s_k, and with T = exp(−σt·d):
//   analytic:  ΔL = T_acc·S·(1 − T)/σt   (∫0..d S·e^(−σt·x) dx: never adds energy)
//   naive:     ΔL = T_acc·S·d
// Writes, per slice, the light accumulated up to its far boundary and T_acc there.

@group(1) @binding(1) var injected: texture_2d_array<f32>;
@group(1) @binding(2) var inscatter_volume: texture_storage_2d_array<rgba16float, write>;
@group(1) @binding(3) var transmittance_volume: texture_storage_2d_array<rgba16float, write>;
// The parameters again, for branches and loop bounds (froxel_common.wgsl).
@group(1) @binding(4) var<storage, read> params_branch: FroxelParams;

// A pipeline constant, as in the injection: the varying medium's path only where the
// settings ask for it (lavapipe pays for code that a branch skips).
override MEDIUM_VARIES: bool = false;

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id.xy >= params_branch.size.xy)) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(params.size.xy);
    let ray = view_ray(uv);
    let ray_scale = length(ray);
    let dir = ray / ray_scale;
    let reach = params.grid.x;
    let clear = extinction();
    let fog = medium_varies();
    let naive = params.modes.x == 1u;
    var accum = vec3<f32>(0.0);
    var t_acc = vec3<f32>(1.0);
    var s0 = 0.0;
    for (var k = 0u; k < params_branch.size.z; k++) {
        let s1 = min(slice_depth(f32(k + 1u)) * ray_scale, reach);
        let d = max(s1 - s0, 0.0);
        // Height fog: the slice's own haze, from the exact optical depth across it; fog
        // volumes: their density at the slice's middle, where the injection took it.
        var sigma = clear;
        if (MEDIUM_VARIES && fog) {
            let start = frame.camera_pos.xyz + dir * s0;
            let middle = start + dir * (d * 0.5);
            let local = haze_optical_depth(start, dir, d) / max(d, 1e-6) + volumes_density(middle);
            sigma += vec3<f32>(local * haze_noise_factor(middle));
        }
        let source = textureLoad(injected, id.xy, k, 0).rgb;
        let t = exp(-sigma * d);
        let step = select(source * (1.0 - t) / max(sigma, vec3<f32>(1e-7)), source * d, naive);
        accum += t_acc * step;
        t_acc *= t;
        s0 = s1;
        textureStore(inscatter_volume, id.xy, k, vec4<f32>(accum, 1.0));
        textureStore(transmittance_volume, id.xy, k, vec4<f32>(t_acc, 1.0));
    }
}
