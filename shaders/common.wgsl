// Shared by every pass: the frame's uniforms and the depth conventions.
// The depth buffer is reversed Z; passes read linear depth from the `linear_depth` target.
// The CPU reference for these formulas is src/scene/camera.rs.

struct Frame {
    view_proj: mat4x4<f32>,
    inv_view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    // xyz: eye position (m); w: near plane (m).
    camera_pos: vec4<f32>,
    // xyz: unit view direction; w: far plane (m).
    camera_fwd: vec4<f32>,
    // xyz: unit vector toward the sun; w: cos of the sun's angular radius.
    sun_dir: vec4<f32>,
    // rgb: sunlight irradiance reaching the scene; w: fraction of the disk above the horizon.
    sun_color: vec4<f32>,
    // rgb: sky radiance at the zenith and at the horizon.
    sky_zenith: vec4<f32>,
    sky_horizon: vec4<f32>,
    // x: shadow texel size (m); y: normal offset (texels); z: constant bias (shadow NDC depth); w: PCF radius.
    shadow: vec4<f32>,
    // x: ambient scale; y: shininess; z: exposure multiplier; w: debug view id.
    shading: vec4<f32>,
    // x, y: target size in pixels; z, w: their reciprocals.
    viewport: vec4<f32>,
    // x: seconds; y: wind strength (0 = still).
    time: vec4<f32>,
    // Preetham's Perez coefficients A..E, each for (Y, x, y).
    sky_perez: array<vec4<f32>, 5>,
    // Zenith value / F(0, θs) for (Y, x, y); w: twilight scale.
    sky_norm: vec4<f32>,
    // Clear-air Rayleigh β (1/m); w: distance where forward aerial perspective starts (m).
    aerial_rayleigh: vec4<f32>,
    // Clear-air Mie β (1/m); w: Henyey–Greenstein g.
    aerial_mie: vec4<f32>,
    // x: tan of the sun's angular radius; y: fraction of the disk the moon leaves visible;
    // zw: the moon's centre relative to the sun's, in sun radii, along the shadow map's axes.
    sun_disk: vec4<f32>,
    // xyz: the shadow map's x (y) axis in world space; w: the map's width (height), metres.
    shadow_x: vec4<f32>,
    shadow_y: vec4<f32>,
    // x: 1 for sun_disk soft shadows; y: filter taps; z: blocker taps; w: taps per march sample (0 = hard).
    shadow_soft: vec4<f32>,
    // x: metres per unit of shadow-map depth; y: map depth of the casters' top.
    shadow_depth: vec4<f32>,
};

@group(0) @binding(0) var<storage, read> frame: Frame;

const PI: f32 = 3.14159265358979;

// Linear view depth (m) at a texel of the `linear_depth` target, which holds f32 bits.
fn load_linear_depth(t: texture_2d<u32>, p: vec2<i32>) -> f32 {
    return bitcast<f32>(textureLoad(t, p, 0).r);
}

// Whether a linear depth (the `linear_depth` target) is the sky: sky pixels hold the far plane.
fn is_sky(z: f32) -> bool {
    return z >= frame.camera_fwd.w;
}

// Paper eq (2): direction through uv whose component along the view axis is 1.
fn view_ray(uv: vec2<f32>) -> vec3<f32> {
    let ndc = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.5, 1.0);
    let p = frame.inv_view_proj * ndc;
    let d = p.xyz / p.w - frame.camera_pos.xyz;
    return d / dot(d, frame.camera_fwd.xyz);
}

fn luminance(c: vec3<f32>) -> f32 {
    return dot(c, vec3<f32>(0.2126, 0.7152, 0.0722));
}

fn rayleigh_phase(c: f32) -> f32 {
    return 3.0 / (16.0 * PI) * (1.0 + c * c);
}

// Normalised Henyey–Greenstein, (1 − g²) in the numerator (the paper's eq (5) prints (1 − g)²).
fn hg_phase(c: f32, g: f32) -> f32 {
    let d = max(1.0 + g * g - 2.0 * g * c, 1e-6);
    return (1.0 - g * g) / (4.0 * PI * d * sqrt(d));
}
