// The radial blur's occlusion image (Mitchell 2007), built from the frame's depth
// buffer instead of a second geometry pass: geometry black (leaves included, exactly
// as alpha-tested in the forward pass), the sky in its own colour, the sun a white
// disk (a crescent in an eclipse, as the sky's). Each texel averages its full-resolution footprint, so leaf edges are
// antialiased rather than aliased at the lower resolution.

struct OcclusionParams {
    // Angular radius of the enlarged disk and angular size of one texel, radians.
    disk_radius: f32,
    texel_angle: f32,
    // Disk radiance (already faded near the screen border), border fade width.
    disk_brightness: f32,
    edge_fade: f32,
    // Full-resolution footprint taps per axis.
    taps: u32,
    _pad: u32,
    // The occlusion target's size in texels.
    target_size: vec2<u32>,
};

@group(1) @binding(0) var linear_depth: texture_2d<u32>;
// Values from the uniform view, the loop bound and the switch from the storage view of
// the same buffer (see common.wgsl's `frame_branch`).
@group(1) @binding(1) var<uniform> params: OcclusionParams;
@group(1) @binding(2) var<storage, read> params_branch: OcclusionParams;


// 1 inside, falling smoothly to 0 at the image border (`width` > 0).
fn edge_window(uv: vec2<f32>, width: f32) -> f32 {
    let d = min(uv, 1.0 - uv);
    let w = smoothstep(vec2<f32>(0.0), vec2<f32>(width), d);
    return w.x * w.y;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let full = vec2<f32>(textureDimensions(linear_depth));
    let n = max(params_branch.taps, 1u);
    // From the exact pixel position, not the interpolated uv: the same taps on every backend.
    let centre = (floor(in.clip.xy) + 0.5) * full / vec2<f32>(params.target_size);
    let origin = centre - 0.5 * f32(n);
    var sky = 0.0;
    for (var y = 0u; y < n; y++) {
        for (var x = 0u; x < n; x++) {
            let p = clamp(vec2<i32>(origin + vec2<f32>(f32(x), f32(y)) + 0.5), vec2<i32>(0), vec2<i32>(full) - 1);
            sky += select(0.0, 1.0, is_sky(load_linear_depth(linear_depth, p)));
        }
    }
    let coverage = sky / f32(n * n);
    // Geometry covers the whole footprint (most texels under the canopy): black, without
    // the sky's and the disk's cost.
    if (coverage == 0.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let dir = normalize(view_ray(in.uv));
    // Analytic coverage of the disk over this texel: a one-texel ramp at its rim keeps
    // the disk's total energy constant as it moves by fractions of a texel.
    let angle = acos(clamp(dot(dir, frame.sun_dir.xyz), -1.0, 1.0));
    let cover = clamp((params.disk_radius - angle) / params.texel_angle + 0.5, 0.0, 1.0)
        * moon_clear(dir, params.disk_radius, params.texel_angle);
    // The disk takes the sunlight's colour: white at noon, orange-red at sunset.
    let tint = frame.sun_color.rgb / max(max(frame.sun_color.r, max(frame.sun_color.g, frame.sun_color.b)), 1e-6);
    let disk = tint * cover * params.disk_brightness * frame.sun_color.w;
    let window = select(1.0, edge_window(in.uv, params.edge_fade), params.edge_fade > 0.0);
    let color = (sky_base(dir) + disk) * coverage * window;
    return vec4<f32>(color, 1.0);
}
