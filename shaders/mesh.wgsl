// The scene's vertex (src/scene/mesh.rs, `Vertex`), and leaf sway: the same
// displacement in the shadow and forward passes, so shadows and leaves never disagree.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) layer: u32,
    @location(4) sway: f32,
    @location(5) sky_view: f32,
    @location(6) emissive: vec3<f32>,
};

// A material texel: the layer in the low 24 bits of `layer`, the wrap modes above
// (src/scene/mesh.rs `wrap`: 0 repeat, which the sampler does; 1 clamp; 2 mirror).
// Implicit derivatives of the wrapped coordinates (lavapipe takes a third longer over
// explicit gradients); where they break, at a mirror seam, one pixel picks a finer mip.
// WRAP_MODES: whether any material of the scene clamps or mirrors (a pipeline constant;
// without, the texel is a plain repeating sample, as the sampler wraps).
override WRAP_MODES: bool = true;

fn material_texel(t: texture_2d_array<f32>, s: sampler, uv: vec2<f32>, layer: u32) -> vec4<f32> {
    return textureSample(t, s, material_uv(t, uv, layer), layer & 0xffffffu);
}

// `uv` wrapped as `layer`'s modes ask (the sampler repeats).
fn material_uv(t: texture_2d_array<f32>, uv: vec2<f32>, layer: u32) -> vec2<f32> {
    if (!WRAP_MODES) {
        return uv;
    }
    let modes = vec2<u32>((layer >> 24u) & 3u, (layer >> 26u) & 3u);
    // Half a texel of the mip level the gradients pick: closer to the edge, the repeating
    // sampler's bilinear footprint would reach around to the far edge.
    let size = vec2<f32>(textureDimensions(t).xy);
    let footprint = max(length(dpdx(uv) * size), length(dpdy(uv) * size));
    let half = 0.5 * max(footprint, 1.0) / size;
    let clamped = clamp(uv, half, 1.0 - half);
    let mirrored = clamp(1.0 - abs(fract(uv * 0.5) * 2.0 - 1.0), half, 1.0 - half);
    let w = select(uv, clamped, modes == vec2<u32>(1u));
    return select(w, mirrored, modes == vec2<u32>(2u));
}

fn wind_offset(p: vec3<f32>, sway: f32) -> vec3<f32> {
    let strength = frame.time.y * sway;
    let t = frame.time.x;
    let phase = dot(p.xz, vec2<f32>(0.37, 0.21));
    let gust = sin(t * 1.3 + phase) * 0.6 + sin(t * 3.1 + phase * 2.7) * 0.4;
    return p + vec3<f32>(gust, 0.3 * sin(t * 2.3 + phase * 1.9), gust * 0.5) * 0.06 * strength;
}
