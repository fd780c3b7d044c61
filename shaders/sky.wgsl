// Placeholder analytic sky: a zenith-to-horizon gradient, a forward glow and the sun
// disk. Drawn at the far plane after the geometry so only uncovered pixels pay for it.

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> FullscreenOut {
    return fullscreen_vertex(i, 0.0); // the far plane under reversed Z
}

fn sky_radiance(dir: vec3<f32>) -> vec3<f32> {
    let up = clamp(dir.y, -1.0, 1.0);
    let t = pow(max(up, 0.0), 0.45);
    var sky = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, t);
    // Below the horizon the view meets distant ground: darker and bluish-grey.
    sky = select(sky, frame.sky_horizon.rgb * 0.35, up < 0.0);
    let cos_sun = dot(dir, frame.sun_dir.xyz);
    // Forward-scattering glow around the sun, and the disk itself.
    let glow = pow(max(cos_sun, 0.0), 48.0) * 0.25 + pow(max(cos_sun, 0.0), 600.0) * 2.0;
    sky += frame.sun_color.rgb * glow;
    if (cos_sun > frame.sun_dir.w && up > -0.01) {
        let solid_angle = 2.0 * PI * (1.0 - frame.sun_dir.w);
        sky += frame.sun_color.rgb / solid_angle;
    }
    return sky;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    if (u32(frame.shading.w) != 0u) {
        return vec4<f32>(1.0);
    }
    let dir = normalize(view_ray(in.uv));
    return vec4<f32>(sky_radiance(dir), 1.0);
}
