// The scene's vertex (src/scene/mesh.rs, `Vertex`), and leaf sway: the same
// displacement in the shadow and forward passes, so shadows and leaves never disagree.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) layer: u32,
    @location(4) sway: f32,
    @location(5) sky_view: f32,
};

fn wind_offset(p: vec3<f32>, sway: f32) -> vec3<f32> {
    let strength = frame.time.y * sway;
    let t = frame.time.x;
    let phase = dot(p.xz, vec2<f32>(0.37, 0.21));
    let gust = sin(t * 1.3 + phase) * 0.6 + sin(t * 3.1 + phase * 2.7) * 0.4;
    return p + vec3<f32>(gust, 0.3 * sin(t * 2.3 + phase * 1.9), gust * 0.5) * 0.06 * strength;
}
