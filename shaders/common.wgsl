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
    // x: fog volumes in use.
    volume_count: vec4<u32>,
    volumes: array<FogVolume, 8>,
    // x: local lights in use.
    light_count: vec4<u32>,
    lights: array<LocalLight, 8>,
    // x: the sun's shadow cascades in use (1 to 4); yzw: unused.
    cascade_count: vec4<f32>,
    // The cascades, nearest first; `light_view_proj` is cascade 0's matrix.
    cascades: array<Cascade, 4>,
    // The physical sky: x: the eye's altitude and y: the ground's radius (km); z: the
    // aerial-perspective volume's range (km); w: unused.
    sky_physical: vec4<f32>,
};

// One sun shadow cascade, relative to cascade 0 (src/frame/cascades.rs `CascadeUniform`,
// which is also the reference for `cascade_at`). All cascades share the light's rotation,
// so a point's place in cascade c's map is its place in cascade 0's, scaled and offset.
struct Cascade {
    // xyz: scale from cascade 0's (uv, depth) to this cascade's; w: the bias scale.
    scale: vec4<f32>,
    // xyz: offset after the scale; w: the view depth (m) where this cascade ends.
    offset: vec4<f32>,
    // x, y: the map's width and height (m); z: a texel (m); w: the view depth where the
    // band into the next cascade begins (its end when there is none).
    size: vec4<f32>,
};

// A local light (src/atmosphere/local_light.rs is the reference).
struct LocalLight {
    // A shadowed spot's perspective map (reversed Z, infinite far plane).
    view_proj: mat4x4<f32>,
    // xyz: position (m); w: range (m).
    position: vec4<f32>,
    // xyz: unit axis; w: cos of the outer half-angle, −2 for a point light (no cone).
    axis: vec4<f32>,
    // rgb: intensity (kcd per channel); w: cos of the inner half-angle.
    intensity: vec4<f32>,
    // x: shadow-map layer, −1 for none; y: a texel's width per metre of distance from
    // the light; z: normal offset, w: constant bias toward the light, both in texels.
    shadow: vec4<f32>,
};

// A local fog volume (src/atmosphere/volumes.rs is the reference), with the constants
// its formulas need worked out on the CPU once per frame (no division per sample).
struct FogVolume {
    // xyz: centre (m); w: 0 box, 1 ellipsoid.
    centre: vec4<f32>,
    // Box: xyz half extents (m). Ellipsoid: xyz 1 / radii (1/m). w: density (1/m).
    scale: vec4<f32>,
    // Toward the sun. Box: xyz 1 / the sun direction per axis (finite). Ellipsoid: xyz
    // the sun direction divided by the radii; w: its squared length.
    sun: vec4<f32>,
    // Box: xyz the half-density surface's half extents (m). Ellipsoid: x: k², the
    // half-density surface being the ellipsoid scaled by k; y: the smallest radius (m).
    // w: the soft edge's width (m).
    core: vec4<f32>,
    // x: the radius of a sphere about the centre holding the volume (m).
    bound: vec4<f32>,
};

// The frame block, twice over one buffer (src/passes/mod.rs `FrameBindings`). Reads come
// from the uniform view: lavapipe loads uniforms once per draw, but storage buffers once
// per pixel and lane. Every branch and loop bound that would depend on frame values alone
// reads the storage view `frame_branch` instead, because lavapipe recompiles (and leaks)
// a shader at every draw whose conditions depend only on uniforms (tests/shaders.rs).
@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(5) var<storage, read> frame_branch: Frame;
// The physical sky's tables (src/passes/atmosphere.rs), unwritten under Preetham's sky.
@group(0) @binding(6) var sky_view_lut: texture_2d<f32>;
@group(0) @binding(7) var aerial_lut: texture_3d<f32>;
@group(0) @binding(8) var atmosphere_sampler: sampler;

// The cascade a point at view depth `depth` (m along the view axis) reads (x), and the
// weight of the next one across the band at the end of it (y; 0 outside a band).
// The ends rise, so the cascade is the count of the first three ends at or before the
// depth, at most the last one. No loop: a loop whose bound is in the storage view, nested
// in a march's loop, has read other cascades than this on lavapipe.
fn cascade_at(depth: f32) -> vec2<f32> {
    let last = u32(frame_branch.cascade_count.x) - 1u;
    let ends = vec3<f32>(frame.cascades[0].offset.w, frame.cascades[1].offset.w, frame.cascades[2].offset.w);
    let passed = select(vec3<u32>(0u), vec3<u32>(1u), vec3<f32>(depth) >= ends);
    let i = min(passed.x + passed.y + passed.z, last);
    let start = frame.cascades[i].size.w;
    let end = frame.cascades[i].offset.w;
    let w = select(0.0, clamp((depth - start) / max(end - start, 1e-6), 0.0, 1.0), i < last && end > start);
    return vec2<f32>(f32(i), w);
}

// The cascade a march sample at view depth `depth` reads: within a band the next one,
// with the band's weight as its probability for `u` uniform in 0..1 (the sample's
// jitter), so that the march's blur and history blend the two.
fn cascade_pick(depth: f32, u: f32) -> u32 {
    let c = cascade_at(depth);
    return u32(c.x) + u32(u < c.y);
}

// The view depth of world point `p` (m along the view axis): what picks its cascade.
fn view_depth_of(p: vec3<f32>) -> f32 {
    return dot(p - frame.camera_pos.xyz, frame.camera_fwd.xyz);
}

// A point in cascade 0's map space (uv with v down, depth) in cascade `c`'s.
fn to_cascade(l: vec3<f32>, c: u32) -> vec3<f32> {
    let k = frame.cascades[c];
    return l * k.scale.xyz + k.offset.xyz;
}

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

// The haze as its own term, the shader side of atmosphere/height_fog.rs and
// atmosphere/noise.rs: density β(h) = β₀ below the base and β₀·exp(−(h − base)/H) above
// it (H = 0: no falloff), times the drifting noise's factor. Everything but the noise is
// closed form; with the plain homogeneous haze (carried in the Mie term) frame.haze.x is
// 0 and each function is neutral.
@group(0) @binding(1) var haze_noise_volume: texture_3d<f32>;
@group(0) @binding(2) var haze_noise_sampler: sampler;

fn haze_on() -> bool {
    return frame_branch.haze.x > 0.0;
}

fn haze_falls_off() -> bool {
    return frame_branch.haze.y > 0.0;
}

fn haze_density(h: f32) -> f32 {
    if (!haze_falls_off()) {
        return frame.haze.x;
    }
    return frame.haze.x * exp(-max(h - frame.haze.z, 0.0) / frame.haze.y);
}

// The noise's factor on the density at p: 1 + a·(2n − 1), never below 0; 1 without noise.
fn haze_noise_factor(p: vec3<f32>) -> f32 {
    let a = frame_branch.haze.w;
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
    let sin_elevation = frame_branch.sun_dir.y;
    if (sin_elevation <= 0.0) {
        return 0.0;
    }
    let above = frame.haze.y * exp(-max(h - frame.haze.z, 0.0) / frame.haze.y);
    return exp(-frame.haze.x * (above + max(frame.haze.z - h, 0.0)) / sin_elevation);
}

// Local fog volumes, the shader side of atmosphere/volumes.rs: density rising along a
// smoothstep from 0 at the surface to full at the soft edge's width inside; toward the
// sun, the closed-form chord through the half-density surface.
fn volumes_on() -> bool {
    return frame_branch.volume_count.x > 0u;
}

// Whether the medium varies in space (height fog, noise or volumes): the marches then
// take their heterogeneous path.
fn medium_varies() -> bool {
    return haze_on() || volumes_on();
}

fn min3(v: vec3<f32>) -> f32 {
    return min(v.x, min(v.y, v.z));
}

fn volume_density(v: FogVolume, p: vec3<f32>) -> f32 {
    let q = p - v.centre.xyz;
    var depth = min3(v.scale.xyz - abs(q));
    if (v.centre.w > 0.5) {
        depth = (1.0 - length(q * v.scale.xyz)) * v.core.y;
    }
    let e = v.core.w;
    let ramp = select(select(0.0, 1.0, depth > 0.0), smoothstep(0.0, max(e, 1e-6), depth), e > 0.0);
    return v.scale.w * ramp;
}

// Total density of the volumes at p (1/m).
fn volumes_density(p: vec3<f32>) -> f32 {
    var sum = 0.0;
    for (var i = 0u; i < frame_branch.volume_count.x; i++) {
        sum += volume_density(frame.volumes[i], p);
    }
    return sum;
}

// Length of q + d·t (q relative to the centre), t in [0, s], inside a volume's
// half-density surface. `along`: for an ellipsoid d divided by the radii, and `a` its
// squared length; for a box 1/d per axis (finite), `a` unused.
fn volume_chord(v: FogVolume, q: vec3<f32>, along: vec3<f32>, a: f32, s: f32) -> f32 {
    var t0 = 0.0;
    var t1 = 0.0;
    if (v.centre.w > 0.5) {
        // In the space where the ellipsoid is the unit sphere, the half-density surface
        // is the sphere of radius k.
        let qs = q * v.scale.xyz;
        let b = dot(qs, along);
        let disc = b * b - a * (dot(qs, qs) - v.core.x);
        if (disc <= 0.0) {
            return 0.0;
        }
        let root = sqrt(disc);
        t0 = (-b - root) / a;
        t1 = (-b + root) / a;
    } else {
        // Slabs; an axis the ray hardly moves along gives ±huge bounds, never 0/0.
        let lo = (-v.core.xyz - q) * along;
        let hi = (v.core.xyz - q) * along;
        let near = min(lo, hi);
        let far = max(lo, hi);
        t0 = max(near.x, max(near.y, near.z));
        t1 = min(far.x, min(far.y, far.z));
    }
    return max(min(t1, s) - max(t0, 0.0), 0.0);
}

// 1/d per axis, kept finite where d is (nearly) 0.
fn finite_reciprocal(d: vec3<f32>) -> vec3<f32> {
    let tiny = abs(d) < vec3<f32>(1e-20);
    return 1.0 / select(d, vec3<f32>(1e-20), tiny);
}

// Optical depth of the volumes along p + d·t, t in [0, s] (closed form, half-density chords).
fn volumes_optical_depth(p: vec3<f32>, d: vec3<f32>, s: f32) -> f32 {
    var sum = 0.0;
    let inv = finite_reciprocal(d);
    for (var i = 0u; i < frame_branch.volume_count.x; i++) {
        let v = frame.volumes[i];
        let ds = d * v.scale.xyz;
        let along = select(inv, ds, v.centre.w > 0.5);
        sum += v.scale.w * volume_chord(v, p - v.centre.xyz, along, dot(ds, ds), s);
    }
    return sum;
}

// A volume at p: x: its density (1/m); y: its optical depth from p toward the sun.
fn volume_at(v: FogVolume, p: vec3<f32>) -> vec2<f32> {
    let to_sun = volume_chord(v, p - v.centre.xyz, v.sun.xyz, v.sun.w, 3e38);
    return vec2<f32>(volume_density(v, p), v.scale.w * to_sun);
}

// All volumes at p in one pass over them (as volume_at), skipping each volume whose
// sun-ward cylinder (see volume_reach) p is outside.
fn volumes_at(p: vec3<f32>) -> vec2<f32> {
    var sum = vec2<f32>(0.0);
    let l = frame.sun_dir.xyz;
    for (var i = 0u; i < frame_branch.volume_count.x; i++) {
        let v = frame.volumes[i];
        let q = p - v.centre.xyz;
        let off_axis = q - l * dot(q, l);
        if (dot(off_axis, off_axis) <= v.bound.x * v.bound.x) {
            sum += volume_at(v, p);
        }
    }
    return sum;
}

// The stretch of the ray o + d·t (d a unit vector) where a volume can matter: inside
// the infinite cylinder along the sun direction through its centre, as wide as its
// bounding sphere. That cylinder holds the volume and every point whose path to the sun
// crosses it, so outside the stretch volume_at is exactly 0. Empty as (1, 0).
fn volume_reach(v: FogVolume, o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let l = frame.sun_dir.xyz;
    let q = o - v.centre.xyz;
    let qp = q - l * dot(q, l);
    let dp = d - l * dot(d, l);
    let r = v.bound.x;
    let c = dot(qp, qp) - r * r;
    let a = dot(dp, dp);
    if (a < 1e-12) {
        // Along the sun: inside the cylinder for the whole ray, or never.
        return select(vec2<f32>(1.0, 0.0), vec2<f32>(-3e38, 3e38), c <= 0.0);
    }
    let b = dot(qp, dp);
    let disc = b * b - a * c;
    if (disc < 0.0) {
        return vec2<f32>(1.0, 0.0);
    }
    let root = sqrt(disc);
    return vec2<f32>((-b - root) / a, (-b + root) / a);
}

// Transmittance of the volumes from p toward the sun.
fn volumes_sun_transmittance(p: vec3<f32>) -> f32 {
    if (!volumes_on()) {
        return 1.0;
    }
    return exp(-volumes_at(p).y);
}

// Local lights, the shader side of atmosphere/local_light.rs: E = I·cone·window/d², the
// cone smoothstep(cos outer, cos inner, ω·axis) (1 for a point light), the window
// (1 − (d/range)⁴)².
fn lights_on() -> bool {
    return frame_branch.light_count.x > 0u;
}

// Within this distance (m) the medium sees a light as a small sphere (local_light.rs's
// MEDIUM_RADIUS_M), so that a ray through it stays finite.
const LIGHT_MEDIUM_RADIUS: f32 = 0.05;

fn light_cone(l: LocalLight, w: vec3<f32>) -> f32 {
    if (l.axis.w < -1.5) {
        return 1.0;
    }
    return smoothstep(l.axis.w, l.intensity.w, dot(w, l.axis.xyz));
}

fn light_window(l: LocalLight, d: f32) -> f32 {
    let x = d / l.position.w;
    let x2 = x * x;
    let f = clamp(1.0 - x2 * x2, 0.0, 1.0);
    return f * f;
}

// The shadowed spots' maps (src/passes/light_shadow.rs), one layer per light, and their
// comparison sampler (GreaterEqual: reversed Z, lit where the receiver is nearest).
@group(0) @binding(3) var light_shadow_maps: texture_depth_2d_array;
@group(0) @binding(4) var light_shadow_sampler: sampler_comparison;

// How much of light l reaches p (1 for an unshadowed light): a bilinear comparison in
// its map, or four of them half a texel apart (a 3×3 tent) when `filtered`. The receiver
// moves toward the light by the constant bias and along n (zero in the medium) by the
// normal offset, both in texels of the map at p's distance, so that the bias is the same
// fraction of a texel near the light and far from it. Outside the map's square (beyond
// the outer cone, where no light goes) nothing is shadowed.
fn light_visibility(l: LocalLight, p: vec3<f32>, n: vec3<f32>, filtered: bool) -> f32 {
    if (l.shadow.x < 0.0) {
        return 1.0;
    }
    let to_light = l.position.xyz - p;
    let d = length(to_light);
    let texel = l.shadow.y * max(dot(-to_light, l.axis.xyz), 0.0);
    let q = p + n * (l.shadow.z * texel) + to_light * (l.shadow.w * texel / max(d, 1e-6));
    let c = l.view_proj * vec4<f32>(q, 1.0);
    if (c.w <= 1e-6) {
        return 1.0;
    }
    let ndc = c.xyz / c.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0))) {
        return 1.0;
    }
    let layer = i32(l.shadow.x);
    if (!filtered) {
        return textureSampleCompareLevel(light_shadow_maps, light_shadow_sampler, uv, layer, ndc.z);
    }
    let h = 0.5 / vec2<f32>(textureDimensions(light_shadow_maps).xy);
    var v = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let o = vec2<f32>(select(-h.x, h.x, (k & 1u) == 1u), select(-h.y, h.y, k >= 2u));
        v += textureSampleCompareLevel(light_shadow_maps, light_shadow_sampler, uv + o, layer, ndc.z);
    }
    return v * 0.25;
}

// I·cone·window toward p at distance d from the light, unit direction w from it (no 1/d²).
fn light_intensity_toward(l: LocalLight, w: vec3<f32>, d: f32) -> vec3<f32> {
    return l.intensity.rgb * (light_cone(l, w) * light_window(l, d));
}

// Blinn-Phong light of every local light on a surface at p (normal n, unit direction v
// toward the eye): the same terms as the sun's, with E = I·cone·window/d², through the
// light's shadow map if it has one. A light out of range, behind the surface or outside
// its cone adds exactly nothing, so it is skipped before its shadow map is read.
fn lights_on_surface(p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    var c = vec3<f32>(0.0);
    for (var k = 0u; k < frame_branch.light_count.x; k++) {
        let l = frame.lights[k];
        let to_light = l.position.xyz - p;
        let d2 = max(dot(to_light, to_light), 1e-8);
        if (d2 >= l.position.w * l.position.w) {
            continue;
        }
        let d = sqrt(d2);
        let dir = to_light / d;
        let n_dot_l = dot(n, dir);
        let cone = light_cone(l, -dir);
        if (n_dot_l <= 0.0 || cone <= 0.0) {
            continue;
        }
        let e = l.intensity.rgb * (cone * light_window(l, d) / d2) * light_visibility(l, p, n, true);
        let h = normalize(dir + v);
        let spec = pow(max(dot(n, h), 0.0), frame.shading.y) * 0.04 * (frame.shading.y + 8.0) / (8.0 * PI);
        c += e * (albedo / PI * n_dot_l + spec);
    }
    return c;
}
