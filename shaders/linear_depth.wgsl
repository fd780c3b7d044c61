// An application's depth buffer to Komorebi's linear depth: view depth in metres (paper
// eq (3), in the buffer's own convention), the far plane for sky, stored as f32 bits in
// an R32Uint target. Near and far come from the frame uniforms. The library entry point
// runs this once per frame; Komorebi's own renderer writes linear depth in its forward
// pass instead. CPU reference: `Camera::linear_depth` in src/scene/camera.rs.

struct LinearDepthParams {
    // x: 1 for reversed Z (1 near, 0 far), 0 for standard Z (0 near, 1 far), 2 for
    // reversed Z with the far plane at infinity (d = n / z).
    convention: vec4<u32>,
};

// The depth texture is bound as unfilterable float (WebGPU allows it for depth formats):
// GLSL has no loads from depth textures, but loads from float ones work everywhere.
@group(1) @binding(0) var depth: texture_2d<f32>;
@group(1) @binding(1) var<storage, read> params: LinearDepthParams;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) u32 {
    let d = textureLoad(depth, vec2<i32>(in.clip.xy), 0).r;
    let n = frame.camera_pos.w;
    let f = frame.camera_fwd.w;
    let reversed = params.convention.x >= 1u;
    let infinite = params.convention.x == 2u;
    // Eq (3) solved for each convention: d = 1 (reversed) or 0 (standard) gives n; with the
    // far plane at infinity it is z = n / d.
    let finite_z = select(n * f / (f - d * (f - n)), n * f / (n + d * (f - n)), reversed);
    let z = select(finite_z, n / max(d, 1e-30), infinite);
    let sky = select(d >= 1.0, d <= 0.0, reversed);
    return bitcast<u32>(select(min(z, f), f, sky));
}
