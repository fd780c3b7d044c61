// Hillaire's (2020) tables, each an entry point: transmittance, multiple scattering
// (his f_ms = 1/(1 − L_f) series), the sky view and the aerial perspective. CPU
// reference: src/atmosphere/physical/luts.rs, the same algorithm in f64.
// Needs phase.wgsl and atmosphere.wgsl. Kilometres throughout; radiance per unit of the sun's
// illuminance inside the marches, times it (klx, so kcd/m²) in the sky view and the
// aerial perspective.

struct AtmosphereParams {
    // x: ground radius, y: top radius, z: Rayleigh and w: Mie scale heights (km).
    shell: vec4<f32>,
    // rgb: Rayleigh scattering at the ground (1/km); w: Mie g.
    rayleigh: vec4<f32>,
    // rgb: Mie scattering at the ground; w: the sun's illuminance above the air (klx).
    mie_scattering: vec4<f32>,
    // rgb: Mie extinction at the ground; w: unused.
    mie_extinction: vec4<f32>,
    // rgb: ozone absorption at the layer's peak; w: unused.
    ozone: vec4<f32>,
    // The ozone tent: density 0 at x, 1 at y, 0 at z (km above the ground).
    ozone_tent: vec4<f32>,
    // rgb: ground albedo.
    ground_albedo: vec4<f32>,
    // x: the eye's altitude (km); y: the sun's zenith cosine there; z: the aerial
    // perspective's range (km); w: unused.
    eye: vec4<f32>,
    // The camera's clip to world (reversed Z), for the aerial perspective's rays.
    inv_view_proj: mat4x4<f32>,
    // xyz: the camera (m).
    camera_pos: vec4<f32>,
    // xyz: toward the sun (world, y up).
    sun_dir: vec4<f32>,
};

@group(0) @binding(0) var<uniform> atmo: AtmosphereParams;
@group(0) @binding(1) var lut_sampler: sampler;
@group(1) @binding(0) var transmittance_out: texture_storage_2d<rgba16float, write>;
@group(1) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(1) @binding(2) var multiple_out: texture_storage_2d<rgba16float, write>;
@group(1) @binding(3) var multiple_lut: texture_2d<f32>;
@group(1) @binding(4) var sky_view_out: texture_storage_2d<rgba16float, write>;
@group(1) @binding(5) var aerial_out: texture_storage_3d<rgba16float, write>;

const TRANSMITTANCE_STEPS: u32 = 64u;
const MULTIPLE_DIRECTIONS: u32 = 8u;
const MULTIPLE_STEPS: u32 = 20u;
const SKY_VIEW_STEPS: u32 = 40u;
const AERIAL_SLICES: u32 = 32u;
const AERIAL_STEPS_PER_SLICE: u32 = 2u;

struct Medium {
    rayleigh: vec3<f32>,
    mie: vec3<f32>,
    extinction: vec3<f32>,
};

fn medium_at(h_km: f32) -> Medium {
    let h = max(h_km, 0.0);
    let rd = exp(-h / atmo.shell.z);
    let md = exp(-h / atmo.shell.w);
    let t = atmo.ozone_tent;
    let ozone = select(clamp((t.z - h) / (t.z - t.y), 0.0, 1.0), clamp((h - t.x) / (t.y - t.x), 0.0, 1.0), h < t.y);
    let rayleigh = atmo.rayleigh.rgb * rd;
    let mie = atmo.mie_scattering.rgb * md;
    return Medium(rayleigh, mie, rayleigh + atmo.mie_extinction.rgb * md + atmo.ozone.rgb * ozone);
}

fn bottom() -> f32 {
    return atmo.shell.x;
}

fn top() -> f32 {
    return atmo.shell.y;
}

// Transmittance to the top from the table; 0 where the ray meets the ground.
fn to_top(at: Place, mu: f32) -> vec3<f32> {
    let uv = texel_centres(transmittance_coords(bottom(), top(), at, mu), vec2<f32>(textureDimensions(transmittance_lut)));
    let t = textureSampleLevel(transmittance_lut, lut_sampler, uv, 0.0).rgb;
    return select(t, vec3<f32>(0.0), atmo_to_ground(bottom(), at, mu) >= 0.0);
}

fn multiple_at(at: Place, mu_s: f32) -> vec3<f32> {
    let x = vec2<f32>(0.5 + 0.5 * mu_s, at.h / (top() - bottom()));
    let uv = texel_centres(clamp(x, vec2<f32>(0.0), vec2<f32>(1.0)), vec2<f32>(textureDimensions(multiple_lut)));
    return textureSampleLevel(multiple_lut, lut_sampler, uv, 0.0).rgb;
}

struct March {
    radiance: vec3<f32>,
    transfer: vec3<f32>,
    transmittance: vec3<f32>,
};

// One ray from `at` (on the y axis) along `view`: the sun's first scattering (isotropic
// for the multiple-scattering table, which has no `multiple` yet), Hillaire's
// σ_s·Ψ_ms after it, and the sunlit ground where the ray ends on it. Each step's
// source is integrated over the step's own transmittance. Steps at t = d·u² toward the
// top, uniform toward the ground. As `Luts::march`.
fn march(at: Place, view: vec3<f32>, sun: vec3<f32>, steps: u32, isotropic: bool) -> March {
    let ground = atmo_to_ground(bottom(), at, view.y);
    let hits = ground >= 0.0;
    let d = select(atmo_to_top(bottom(), top(), at, view.y), ground, hits);
    let nu = dot(view, sun);
    let g = atmo.rayleigh.w;
    var m = March(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(1.0));
    var t0 = 0.0;
    for (var i = 0u; i < steps; i++) {
        let u1 = f32(i + 1u) / f32(steps);
        let t1 = select(d * u1 * u1, d * u1, hits);
        let t = 0.5 * (t0 + t1);
        let p = atmo_along(bottom(), at, view.y, t);
        let medium = medium_at(p.h);
        let mu_s = (at.r * sun.y + t * nu) / p.r;
        let scattering = medium.rayleigh + medium.mie;
        let phase = select(medium.rayleigh * rayleigh_phase(nu) + medium.mie * hg_phase(nu, g), scattering / (4.0 * PI), isotropic);
        let higher = select(scattering * multiple_at(p, mu_s), vec3<f32>(0.0), isotropic);
        let source = to_top(p, mu_s) * phase + higher;
        let ext = max(medium.extinction, vec3<f32>(1e-9));
        let step_t = exp(-ext * (t1 - t0));
        let through = m.transmittance * (1.0 - step_t) / ext;
        m.radiance += through * source;
        m.transfer += through * scattering;
        m.transmittance *= step_t;
        t0 = t1;
    }
    if (hits) {
        let mu_s = (at.r * sun.y + d * nu) / bottom();
        let sunlit = to_top(Place(bottom(), 0.0), mu_s) * max(mu_s, 0.0);
        m.radiance += m.transmittance * atmo.ground_albedo.rgb / PI * sunlit;
    }
    return m;
}

fn eye_place() -> Place {
    return Place(bottom() + atmo.eye.x, atmo.eye.x);
}

// The sun's direction in a table's local frame: zenith cosine `mu_s`, azimuth 0.
fn local_sun(mu_s: f32) -> vec3<f32> {
    return vec3<f32>(sqrt(max(1.0 - mu_s * mu_s, 0.0)), mu_s, 0.0);
}

// A texel's coordinates in [0, 1], the end texels' centres at 0 and 1.
fn texel_unit(id: vec2<u32>, size: vec2<u32>) -> vec2<f32> {
    return vec2<f32>(id) / vec2<f32>(max(size, vec2<u32>(2u)) - 1u);
}

@compute @workgroup_size(8, 8, 1)
fn transmittance_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(transmittance_out);
    if (any(id.xy >= size)) {
        return;
    }
    let ray = transmittance_ray(bottom(), top(), texel_unit(id.xy, size));
    let at = Place(ray.x, ray.y);
    let d = atmo_to_top(bottom(), top(), at, ray.z);
    var depth = vec3<f32>(0.0);
    let du = 1.0 / f32(TRANSMITTANCE_STEPS);
    for (var i = 0u; i < TRANSMITTANCE_STEPS; i++) {
        let u = (f32(i) + 0.5) * du;
        let p = atmo_along(bottom(), at, ray.z, d * u * u);
        depth += medium_at(p.h).extinction * (2.0 * d * u * du);
    }
    textureStore(transmittance_out, id.xy, vec4<f32>(exp(-depth), 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn multiple_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(multiple_out);
    if (any(id.xy >= size)) {
        return;
    }
    let x = texel_unit(id.xy, size);
    let h = x.y * (top() - bottom());
    let at = Place(bottom() + h, h);
    let sun = local_sun(2.0 * x.x - 1.0);
    var second = vec3<f32>(0.0);
    var f_ms = vec3<f32>(0.0);
    let n = MULTIPLE_DIRECTIONS;
    for (var k = 0u; k < n * n; k++) {
        let mu = 1.0 - 2.0 * (f32(k / n) + 0.5) / f32(n);
        let phi = 2.0 * PI * (f32(k % n) + 0.5) / f32(n);
        let s = sqrt(max(1.0 - mu * mu, 0.0));
        let m = march(at, vec3<f32>(s * cos(phi), mu, s * sin(phi)), sun, MULTIPLE_STEPS, true);
        second += m.radiance;
        f_ms += m.transfer;
    }
    let count = f32(n * n);
    textureStore(multiple_out, id.xy, vec4<f32>((second / count) / (1.0 - f_ms / count), 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn sky_view_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(sky_view_out);
    if (any(id.xy >= size)) {
        return;
    }
    let at = eye_place();
    let angles = sky_view_ray(bottom(), at, texel_unit(id.xy, size));
    let s = sin(angles.x);
    let view = vec3<f32>(s * angles.y, cos(angles.x), s * sqrt(max(1.0 - angles.y * angles.y, 0.0)));
    let m = march(at, view, local_sun(atmo.eye.y), SKY_VIEW_STEPS, false);
    textureStore(sky_view_out, id.xy, vec4<f32>(m.radiance * atmo.mie_scattering.w, 1.0));
}

// One column of the aerial-perspective volume: a camera ray through a 32×32 grid of the
// screen, marched out to the range with each slice's in-scattering (rgb, times the
// sun's illuminance) and mean transmittance (a) stored at distance range·((k + 1)/32)².
@compute @workgroup_size(8, 8, 1)
fn aerial_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(aerial_out);
    if (any(id.xy >= size.xy)) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size.xy);
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    let far = atmo.inv_view_proj * vec4<f32>(ndc, 0.5, 1.0);
    let view = normalize(far.xyz / far.w - atmo.camera_pos.xyz);
    let at = eye_place();
    let sun = atmo.sun_dir.xyz;
    let nu = dot(view, sun);
    let g = atmo.rayleigh.w;
    var inscatter = vec3<f32>(0.0);
    var transmittance = vec3<f32>(1.0);
    var t0 = 0.0;
    let steps = AERIAL_SLICES * AERIAL_STEPS_PER_SLICE;
    for (var i = 0u; i < steps; i++) {
        let slice = f32(i / AERIAL_STEPS_PER_SLICE + 1u) / f32(AERIAL_SLICES);
        let within = f32(i % AERIAL_STEPS_PER_SLICE + 1u) / f32(AERIAL_STEPS_PER_SLICE);
        let before = f32(i / AERIAL_STEPS_PER_SLICE) / f32(AERIAL_SLICES);
        let t1 = atmo.eye.z * mix(before * before, slice * slice, within);
        let t = 0.5 * (t0 + t1);
        let p = atmo_along(bottom(), at, view.y, t);
        let medium = medium_at(p.h);
        let mu_s = (at.r * sun.y + t * nu) / p.r;
        let scattering = medium.rayleigh + medium.mie;
        let phase = medium.rayleigh * rayleigh_phase(nu) + medium.mie * hg_phase(nu, g);
        let source = to_top(p, mu_s) * phase + scattering * multiple_at(p, mu_s);
        let ext = max(medium.extinction, vec3<f32>(1e-9));
        let step_t = exp(-ext * (t1 - t0));
        inscatter += transmittance * (1.0 - step_t) / ext * source;
        transmittance *= step_t;
        t0 = t1;
        if (i % AERIAL_STEPS_PER_SLICE == AERIAL_STEPS_PER_SLICE - 1u) {
            let mean = dot(transmittance, vec3<f32>(1.0 / 3.0));
            textureStore(aerial_out, vec3<u32>(id.xy, i / AERIAL_STEPS_PER_SLICE), vec4<f32>(inscatter * atmo.mie_scattering.w, mean));
        }
    }
}
