// Froxel volumetric fog: the grid shared by injection, integration and apply.
// Boundary b = 0..Z of the depth slices sits at view depth
//   z(b) = (2^(b/S) − O)/B,   O = (F − N·2^(Z/S))/(F − N),   B = (1 − O)/N
// (Unreal's distribution, with slice 0 starting at the near plane N and slice Z at the
// reach F), and b(z) = log2(z·B + O)·S inverts it. CPU reference: src/shafts/froxel.rs.

struct FroxelParams {
    // rgb: Rayleigh β (1/m).
    beta_rayleigh: vec4<f32>,
    // rgb: Mie β (1/m); w: Henyey–Greenstein g.
    beta_mie: vec4<f32>,
    // x: reach F (m); y: near N (m); z: distribution scale S; w: shadow contrast.
    grid: vec4<f32>,
    // x: O; y: B; z: history weight (0: no history); w: shadow bias toward the sun.
    mapping: vec4<f32>,
    // xyz: this frame's jitter inside a cell, 0..1; w: 1 to clamp the history.
    jitter: vec4<f32>,
    previous_view_proj: mat4x4<f32>,
    // xyz: the previous eye position (m).
    previous_pos: vec4<f32>,
    // xyz: the previous unit view direction.
    previous_fwd: vec4<f32>,
    // xyz: grid size; w: shadow taps per cell.
    size: vec4<u32>,
    // x: 0 analytic (Hillaire) slice integration, 1 naive S·d.
    modes: vec4<u32>,
    // The prefiltered shadow map (src/passes/shadow_moments.rs): stored depth d lies
    // z = x·d + y metres along the sun's rays; z: the warp's k (1/m); w: least variance.
    moments: vec4<f32>,
};

// Values from the uniform view: lavapipe loads a uniform once per dispatch or draw, a
// storage buffer once per lane. The injection and the integration read their branches
// and loop bounds from a storage view of the same buffer (`params_branch`, in their own
// files), as the frame block does (common.wgsl's `frame_branch`).
@group(1) @binding(0) var<uniform> params: FroxelParams;

// View depth of slice boundary b.
fn slice_depth(b: f32) -> f32 {
    return (exp2(b / params.grid.z) - params.mapping.x) / params.mapping.y;
}

// Continuous slice coordinate of view depth z, 0..Z inside the grid.
fn depth_slice(z: f32) -> f32 {
    return log2(max(z * params.mapping.y + params.mapping.x, 1e-30)) * params.grid.z;
}

// Henyey–Greenstein and Rayleigh phase mixed by the two coefficients: β(θ), 1/(m·sr).
fn scattering(cos_theta: f32) -> vec3<f32> {
    return params.beta_rayleigh.rgb * rayleigh_phase(cos_theta) + params.beta_mie.rgb * hg_phase(cos_theta, params.beta_mie.w);
}

// A volume (a 2D array, one layer per slice) read trilinearly at uv and continuous
// layer coordinate w (texel centres at k + 0.5), clamped to the grid: bilinear in each
// of the two nearest layers, then linear between them. Arrays rather than 3D textures
// because wgpu's GL backend binds a 3D storage texture one slice at a time.
fn sample_volume(t: texture_2d_array<f32>, s: sampler, uv: vec2<f32>, w: f32) -> vec4<f32> {
    let last = f32(params.size.z - 1u);
    let x = clamp(w - 0.5, 0.0, last);
    let k = floor(x);
    let a = textureSampleLevel(t, s, uv, i32(k), 0.0);
    let b = textureSampleLevel(t, s, uv, i32(min(k + 1.0, last)), 0.0);
    return mix(a, b, x - k);
}

fn extinction() -> vec3<f32> {
    return params.beta_rayleigh.rgb + params.beta_mie.rgb;
}
