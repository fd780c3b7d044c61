// The paper's 5×5 Gaussian, integers over 273, with clamp-to-edge, in 9 bilinear taps
// instead of 25 loads. The kernel is not separable (41 is not a square), but each of its
// four 2×2 corner blocks is ((1, 4) ⊗ (1, 4)), and so is each pair beside the centre
// ((7, 26)): one bilinear tap placed between the texels at the ratio of their weights
// reads a block exactly, and clamp-to-edge clamps its texels as the loads did. Offsets in
// texels from the centre, weights over 273; src/passes/gauss5.rs expands them back to
// the paper's integers in a test.
//   corners: ±(1 + 1/5) on both axes, weight 1 + 4 + 4 + 16 = 25
//   edges:   ±(1 + 7/33) on one axis,  weight 7 + 26 = 33
//   centre:  41

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var linear_clamp: sampler;

const CORNER: f32 = 1.2;
const EDGE: f32 = 1.2121212;

fn tap(centre: vec2<f32>, offset: vec2<f32>, inv_size: vec2<f32>) -> vec3<f32> {
    return textureSampleLevel(source, linear_clamp, (centre + offset) * inv_size, 0.0).rgb;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let inv_size = 1.0 / vec2<f32>(textureDimensions(source));
    let centre = floor(in.clip.xy) + 0.5;
    let corners = tap(centre, vec2<f32>(-CORNER, -CORNER), inv_size) + tap(centre, vec2<f32>(CORNER, -CORNER), inv_size)
        + tap(centre, vec2<f32>(-CORNER, CORNER), inv_size) + tap(centre, vec2<f32>(CORNER, CORNER), inv_size);
    let edges = tap(centre, vec2<f32>(0.0, -EDGE), inv_size) + tap(centre, vec2<f32>(-EDGE, 0.0), inv_size)
        + tap(centre, vec2<f32>(EDGE, 0.0), inv_size) + tap(centre, vec2<f32>(0.0, EDGE), inv_size);
    let middle = textureLoad(source, vec2<i32>(in.clip.xy), 0).rgb;
    return vec4<f32>((corners * 25.0 + edges * 33.0 + middle * 41.0) / 273.0, 1.0);
}
