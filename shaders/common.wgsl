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
    // The haze as its own term: x: density at and below the base (1/m; 0: the plain
    // homogeneous haze, part of each technique's Mie term); y: scale height H (m; 0: no
    // falloff); z: base height (m); w: noise amplitude.
    haze: vec4<f32>,
    // xyz: the noise's drift so far (m); w: 1 / its tile size (1/m).
    haze_noise: vec4<f32>,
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

// The haze as its own term, the shader side of atmosphere/height_fog.rs and
// atmosphere/noise.rs: density β(h) = β₀ below the base and β₀·exp(−(h − base)/H) above
// it (H = 0: no falloff), times the drifting noise's factor. Everything but the noise is
// closed form; with the plain homogeneous haze (carried in the Mie term) frame.haze.x is
// 0 and each function is neutral.
@group(0) @binding(1) var haze_noise_volume: texture_3d<f32>;
@group(0) @binding(2) var haze_noise_sampler: sampler;

fn haze_on() -> bool {
    return frame.haze.x > 0.0;
}

fn haze_falls_off() -> bool {
    return frame.haze.y > 0.0;
}

fn haze_density(h: f32) -> f32 {
    if (!haze_falls_off()) {
        return frame.haze.x;
    }
    return frame.haze.x * exp(-max(h - frame.haze.z, 0.0) / frame.haze.y);
}

// The noise's factor on the density at p: 1 + a·(2n − 1), never below 0; 1 without noise.
fn haze_noise_factor(p: vec3<f32>) -> f32 {
    let a = frame.haze.w;
    if (a <= 0.0) {
        return 1.0;
    }
    let uvw = (p - frame.haze_noise.xyz) * frame.haze_noise.w;
    let n = textureSampleLevel(haze_noise_volume, haze_noise_sampler, uvw, 0.0).r;
    return max(1.0 + a * (2.0 * n - 1.0), 0.0);
}

// (1 − e^{−x})/x for x ≥ 0, exact near 0.
fn one_minus_exp_over(x: f32) -> f32 {
    if (x < 1e-3) {
        return 1.0 - x * 0.5 + x * x / 6.0;
    }
    return (1.0 - exp(-x)) / x;
}

// ∫β over a segment wholly on one side of the base, from its lower end (no overflow).
fn haze_one_side(p: vec3<f32>, d: vec3<f32>, s: f32) -> f32 {
    if (!haze_falls_off() || p.y + d.y * s * 0.5 <= frame.haze.z) {
        return frame.haze.x * s;
    }
    let low = min(p.y, p.y + d.y * s);
    return haze_density(low) * s * one_minus_exp_over(abs(d.y) * s / frame.haze.y);
}

// Optical depth of the haze (without its noise) from p along unit d over s metres.
fn haze_optical_depth(p: vec3<f32>, d: vec3<f32>, s: f32) -> f32 {
    if (!haze_on()) {
        return 0.0;
    }
    let crossing = select(-1.0, (frame.haze.z - p.y) / d.y, d.y != 0.0);
    if (crossing > 0.0 && crossing < s) {
        return haze_one_side(p, d, crossing) + haze_one_side(p + d * crossing, d, s - crossing);
    }
    return haze_one_side(p, d, s);
}

// Transmittance of the haze from height h toward the sun: τ = β₀·(H·e^{−max(h−base,0)/H}
// + max(base − h, 0))/sin ε, with no second ray marched. A haze without falloff keeps
// the homogeneous model (no attenuation toward the sun).
fn haze_sun_transmittance(h: f32) -> f32 {
    if (!haze_on() || !haze_falls_off()) {
        return 1.0;
    }
    let sin_elevation = frame.sun_dir.y;
    if (sin_elevation <= 0.0) {
        return 0.0;
    }
    let above = frame.haze.y * exp(-max(h - frame.haze.z, 0.0) / frame.haze.y);
    return exp(-frame.haze.x * (above + max(frame.haze.z - h, 0.0)) / sin_elevation);
}
