// `sky.model = physical`: the sky from the atmosphere's sky-view table, not Preetham's
// fit (a pipeline constant: lavapipe would run the other model's code all the same).
override PHYSICAL_SKY: bool = false;

// The Preetham (1999) daylight sky, evaluated per pixel from coefficients the CPU
// computes once per frame. CPU reference: src/atmosphere/preetham.rs. Radiance is in
// kcd/m², Komorebi's HDR unit.

fn perez(k: u32, cos_theta: f32, gamma: f32) -> f32 {
    let a = frame.sky_perez[0][k];
    let b = frame.sky_perez[1][k];
    let c = frame.sky_perez[2][k];
    let d = frame.sky_perez[3][k];
    let e = frame.sky_perez[4][k];
    let cg = cos(gamma);
    return (1.0 + a * exp(b / cos_theta)) * (1.0 + c * exp(d * gamma) + e * cg * cg);
}

fn yxy_to_linear_srgb(yxy: vec3<f32>) -> vec3<f32> {
    if (yxy.z <= 0.0) {
        return vec3<f32>(0.0);
    }
    let xyz = vec3<f32>(yxy.y / yxy.z * yxy.x, yxy.x, (1.0 - yxy.y - yxy.z) / yxy.z * yxy.x);
    return vec3<f32>(
        3.2404542 * xyz.x - 1.5371385 * xyz.y - 0.4985314 * xyz.z,
        -0.9692660 * xyz.x + 1.8760108 * xyz.y + 0.0415560 * xyz.z,
        0.0556434 * xyz.x - 0.2040259 * xyz.y + 1.0572252 * xyz.z,
    );
}

// Sky radiance without the sun disk: shared by the sky pass and the radial blur's
// occlusion image. Views below the horizon reuse the horizon's value, darkened as if
// seeing distant ground; a faint night floor keeps the sky from going fully black.
fn sky_base(dir: vec3<f32>) -> vec3<f32> {
    let night = vec3<f32>(0.0004, 0.0006, 0.0012);
    if (PHYSICAL_SKY) {
        return physical_sky(dir) + night;
    }
    let cos_theta = max(dir.y, 0.01);
    let gamma = acos(clamp(dot(dir, frame.sun_dir.xyz), -1.0, 1.0));
    let yxy = vec3<f32>(
        frame.sky_norm.x * perez(0u, cos_theta, gamma) * frame.sky_norm.w,
        frame.sky_norm.y * perez(1u, cos_theta, gamma),
        frame.sky_norm.z * perez(2u, cos_theta, gamma),
    );
    var sky = max(yxy_to_linear_srgb(yxy), vec3<f32>(0.0));
    sky = select(sky, sky * 0.35, dir.y < 0.0);
    return sky + night;
}

// The physical sky (Hillaire 2020) from its sky-view table, which the atmosphere's
// tables pass rebuilt for this sun and eye (shaders/atmosphere_luts.wgsl).
fn physical_sky(dir: vec3<f32>) -> vec3<f32> {
    let bottom = frame.sky_physical.y;
    let at = Place(bottom + frame.sky_physical.x, frame.sky_physical.x);
    let a = sky_angles(dir, frame.sun_dir.xyz);
    let size = vec2<f32>(textureDimensions(sky_view_lut));
    let uv = texel_centres(sky_view_coords(bottom, at, a.x, a.y), size);
    return textureSampleLevel(sky_view_lut, atmosphere_sampler, uv, 0.0).rgb;
}
