// Depth-only pass from the sun. Opaque geometry needs no fragment stage; leaves run a
// fragment stage that discards where the leaf texture is transparent, so light passes
// through the gaps in the canopy.

@group(1) @binding(0) var materials: texture_2d_array<f32>;
@group(1) @binding(1) var material_sampler: sampler;

struct ShadowOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) @interpolate(flat) layer: u32,
};

// A caster's vertex through a light's view-projection, with the wind's sway.
fn caster(v: VertexIn, view_proj: mat4x4<f32>) -> ShadowOut {
    var out: ShadowOut;
    out.clip = view_proj * vec4<f32>(wind_offset(v.position, v.sway), 1.0);
    out.uv = v.uv;
    out.layer = v.layer;
    return out;
}

@vertex
fn vs_main(v: VertexIn) -> ShadowOut {
    return caster(v, frame.light_view_proj);
}

@fragment
fn fs_alpha_test(in: ShadowOut) {
    let a = material_texel(materials, material_sampler, in.uv, in.layer).a;
    if (a < 0.5) {
        discard;
    }
}

// The spot lights' shadow maps (src/passes/light_shadow.rs): the same casters, from a
// light, into one layer of the lights' map array. Reversed Z: nearer is larger.
struct LightView {
    view_proj: mat4x4<f32>,
};

@group(2) @binding(0) var<storage, read> light_view: LightView;

@vertex
fn vs_light(v: VertexIn) -> ShadowOut {
    return caster(v, light_view.view_proj);
}
