// The paper's 5×5 Gaussian, integers over 273, with clamp-to-edge. The kernel is not
// separable (41 is not a square), so it runs as 25 direct loads.

@group(0) @binding(0) var source: texture_2d<f32>;

const KERNEL = array<f32, 25>(
    1.0, 4.0, 7.0, 4.0, 1.0,
    4.0, 16.0, 26.0, 16.0, 4.0,
    7.0, 26.0, 41.0, 26.0, 7.0,
    4.0, 16.0, 26.0, 16.0, 4.0,
    1.0, 4.0, 7.0, 4.0, 1.0,
);


@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(source));
    let centre = vec2<i32>(in.clip.xy);
    var sum = vec3<f32>(0.0);
    for (var j = 0; j < 5; j++) {
        for (var i = 0; i < 5; i++) {
            let p = clamp(centre + vec2<i32>(i - 2, j - 2), vec2<i32>(0), size - 1);
            sum += textureLoad(source, p, 0).rgb * KERNEL[j * 5 + i];
        }
    }
    return vec4<f32>(sum / 273.0, 1.0);
}
