// Depth-only pass from the sun. Opaque geometry needs no fragment stage; leaves run a
// fragment stage that discards where the leaf texture is transparent, so light passes
// through the gaps in the canopy.

@group(1) @binding(0) var materials: texture_2d_array<f32>;
// The nearest mip level and texel (`SceneGpu::caster_sampler`), for `caster_alpha`.
@group(1) @binding(1) var caster_sampler: sampler;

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

// The alpha test's alpha: one texel, the nearest, of the mip level one finer than the
// map's footprint picks (the sampler takes the nearest level and the nearest texel; the
// bias is −1), where a trilinear lookup reads eight. On lavapipe the test was about
// 40 ms of a 2048² map's pass. Thresholding a finer level gives the leaves' own sharper
// outline, as a map of higher resolution sees it: against the reference's 4096² cascades
// every shaft technique's FLIP is a little lower than with the blend, where a bilinear
// lookup in the footprint's own level raised them (see the README's performance notes).
fn caster_alpha(uv: vec2<f32>, layer: u32) -> f32 {
    return textureSampleBias(materials, caster_sampler, material_uv(materials, uv, layer), layer & 0xffffffu, -1.0).a;
}

@fragment
fn fs_alpha_test(in: ShadowOut) {
    let a = caster_alpha(in.uv, in.layer);
    if (a < 0.5) {
        discard;
    }
}

// One layer of a layered map, through that layer's view-projection: a sun cascade
// (src/passes/shadow.rs) or a spot light (src/passes/light_shadow.rs, reversed Z).
struct LayerView {
    view_proj: mat4x4<f32>,
};

@group(2) @binding(0) var<storage, read> layer_view: LayerView;

@vertex
fn vs_layer(v: VertexIn) -> ShadowOut {
    return caster(v, layer_view.view_proj);
}
