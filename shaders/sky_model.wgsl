// Sky radiance without the sun disk: shared by the sky pass and the radial blur's
// occlusion image. A placeholder gradient until the Preetham model replaces it.

fn sky_base(dir: vec3<f32>) -> vec3<f32> {
    let up = clamp(dir.y, -1.0, 1.0);
    let t = pow(max(up, 0.0), 0.45);
    var sky = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, t);
    // Below the horizon the view meets distant ground: darker and bluish-grey.
    sky = select(sky, frame.sky_horizon.rgb * 0.35, up < 0.0);
    let cos_sun = dot(dir, frame.sun_dir.xyz);
    // Forward-scattering glow around the sun.
    let glow = pow(max(cos_sun, 0.0), 48.0) * 0.25 + pow(max(cos_sun, 0.0), 600.0) * 2.0;
    return sky + frame.sun_color.rgb * glow;
}
