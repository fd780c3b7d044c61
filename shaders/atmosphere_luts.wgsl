// Hillaire's (2020) tables, each an entry point: transmittance, multiple scattering
// (his f_ms = 1/(1 − L_f) series), the sky view and the aerial perspective; and, for
// `sky.multiple_scattering = orders`, Bruneton's iterated orders on a grid (the
// `orders_*` entry points). CPU reference: src/atmosphere/physical/luts.rs and
// orders.rs, the same algorithms in f64.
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
// The iterated orders, each a value per grid ray (point-major, then direction) or per
// sun cosine. `orders_source` is Σ_{n≥2} J_n, to copy into `orders_volume_out` for the
// sky. `orders_ground` holds the last order's irradiance on the ground per sun cosine,
// then their sum.
@group(1) @binding(6) var<storage, read> orders_source: array<vec4<f32>>;
@group(1) @binding(7) var<storage, read> orders_ground: array<vec4<f32>>;
@group(1) @binding(8) var<storage, read_write> orders_field: array<vec4<f32>>;
@group(1) @binding(9) var<storage, read> orders_weights: array<vec2<f32>>;
@group(1) @binding(11) var<storage, read_write> orders_sum: array<vec4<f32>>;
@group(1) @binding(12) var<storage, read_write> orders_ground_out: array<vec4<f32>>;
// What a march reads of a source: the same values as a 3D table (altitude-major
// azimuth, zenith cosine, sun cosine: each axis within 256 texels, the downlevel limit),
// so that the hardware filter does three of its four interpolations.
// Its values are scaled by ORDERS_VOLUME_SCALE (2^18) for f16: J runs from about 1e-3
// km⁻¹ by day down to 1e-8 in deep twilight, below f16's least normal number (6e-5)
// unscaled; scaled, from about 300 down to 3e-3.
@group(1) @binding(13) var orders_volume: texture_3d<f32>;
@group(1) @binding(14) var orders_volume_out: texture_storage_3d<rgba16float, write>;

const TRANSMITTANCE_STEPS: u32 = 64u;
const MULTIPLE_DIRECTIONS: u32 = 8u;
const MULTIPLE_STEPS: u32 = 20u;
const SKY_VIEW_STEPS: u32 = 40u;
const AERIAL_SLICES: u32 = 32u;
const AERIAL_STEPS_PER_SLICE: u32 = 2u;
// The iterated orders' grid, `OrderSizes::GPU` (a test holds them equal): altitudes, sun
// zenith cosines, direction zenith cosines, azimuths from the sun, steps per grid ray.
// Constants, not uniforms: lavapipe recompiles a shader whose loop bound or branch
// comes from a uniform buffer at every dispatch.
const ORDERS_ALTITUDES: u32 = 20u;
const ORDERS_SUNS: u32 = 33u;
const ORDERS_ZENITHS: u32 = 32u;
const ORDERS_AZIMUTHS: u32 = 12u;
const ORDERS_STEPS: u32 = 32u;
const ORDERS_DIRECTIONS: u32 = ORDERS_ZENITHS * ORDERS_AZIMUTHS;
const ORDERS_VOLUME_SCALE: f32 = 262144.0;
// Whether the sky view and the aerial perspective read the iterated orders
// (`sky.multiple_scattering = orders`) rather than Hillaire's Ψ_ms.
override ORDERS_SKY: bool = false;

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

// What a march integrates after the sun's first scattering (`Luts::march`'s `Sources`).
// Hillaire's Ψ_ms table's first order: isotropic, nothing after it.
const SOURCES_ISOTROPIC: u32 = 0u;
// The sun's first scattering, Hillaire's σ_s·Ψ_ms after it.
const SOURCES_HILLAIRE: u32 = 1u;
// The first scattering alone: order 1 of the iterated orders.
const SOURCES_SINGLE: u32 = 2u;
// One order above the first: its source J_n and the ground lit by the order before; no sun.
const SOURCES_ORDER: u32 = 3u;
// The first scattering, Σ_{n≥2} J_n and the ground lit by every order.
const SOURCES_ALL_ORDERS: u32 = 4u;

// The sky's: Hillaire's or every iterated order (`sky.multiple_scattering`).
fn sky_sources() -> u32 {
    return select(SOURCES_HILLAIRE, SOURCES_ALL_ORDERS, ORDERS_SKY);
}

// The lower index along one grid axis of `n` samples and the upper's weight, for the
// continuous index `x` (clamped to the axis): as orders.rs's `axis`.
fn orders_axis(x: f32, n: u32) -> vec2<f32> {
    let c = clamp(x, 0.0, f32(n - 1u));
    let i = min(floor(c), f32(n - 2u));
    return vec2<f32>(i, c - i);
}

// The source in `orders_volume` at place `p`, for a direction of local zenith cosine
// `mu`, the sun's `mu_s`, `nu` between them: multilinear in altitude (square-root
// spaced), the sun's cosine, the direction's cosine and its azimuth from the sun, as
// `Grid::sample`. The zenith axis sits at texel centres and clamps at the edges as its
// axis does, and so does the sun's (from the first texel's centre to the last's); the
// azimuth is clamped to its altitude's 12 texels; the altitude is interpolated here,
// between two filtered reads.
fn orders_sample(p: Place, mu: f32, mu_s: f32, nu: f32) -> vec3<f32> {
    let across = sqrt(max((1.0 - mu * mu) * (1.0 - mu_s * mu_s), 0.0));
    let phi = select(0.0, acos(clamp((nu - mu * mu_s) / across, -1.0, 1.0)), across > 1e-6);
    let h = clamp(p.h / (top() - bottom()), 0.0, 1.0);
    let altitude = orders_axis(sqrt(h) * f32(ORDERS_ALTITUDES - 1u), ORDERS_ALTITUDES);
    let azimuth = clamp(phi / PI * f32(ORDERS_AZIMUTHS) - 0.5, 0.0, f32(ORDERS_AZIMUTHS - 1u));
    let sun = clamp((mu_s + 1.0) * 0.5 * f32(ORDERS_SUNS - 1u), 0.0, f32(ORDERS_SUNS - 1u));
    let width = f32(ORDERS_ALTITUDES * ORDERS_AZIMUTHS);
    let below = (altitude.x * f32(ORDERS_AZIMUTHS) + azimuth + 0.5) / width;
    let above = below + f32(ORDERS_AZIMUTHS) / width;
    let vw = vec2<f32>((mu + 1.0) * 0.5, (sun + 0.5) / f32(ORDERS_SUNS));
    let lo = textureSampleLevel(orders_volume, lut_sampler, vec3<f32>(below, vw), 0.0).rgb;
    let hi = textureSampleLevel(orders_volume, lut_sampler, vec3<f32>(above, vw), 0.0).rgb;
    return mix(lo, hi, altitude.y) * (1.0 / ORDERS_VOLUME_SCALE);
}

// The ground's irradiance from the sky for the sun's cosine `mu_s` there, from the
// entries of `orders_ground` from `offset`. As `Grid::sample_ground`.
fn orders_ground_at(offset: u32, mu_s: f32) -> vec3<f32> {
    let n = ORDERS_SUNS;
    let a = orders_axis((mu_s + 1.0) * 0.5 * f32(n - 1u), n);
    let i = offset + u32(a.x);
    return mix(orders_ground[i].rgb, orders_ground[i + 1u].rgb, a.y);
}

// In-scattered radiance per km at `p` of the orders after the first, for `sources`.
fn higher_orders(sources: u32, p: Place, mu: f32, mu_s: f32, nu: f32, scattering: vec3<f32>) -> vec3<f32> {
    var higher = vec3<f32>(0.0);
    if (sources == SOURCES_HILLAIRE) {
        higher = scattering * multiple_at(p, mu_s);
    } else if (sources == SOURCES_ORDER || sources == SOURCES_ALL_ORDERS) {
        higher = orders_sample(p, mu, mu_s, nu);
    }
    return higher;
}

struct March {
    radiance: vec3<f32>,
    transfer: vec3<f32>,
    transmittance: vec3<f32>,
};

// One ray from `at` (on the y axis) along `view`: the sun's first scattering (isotropic
// for the multiple-scattering table, which has no `multiple` yet; none for an iterated
// order above the first), the higher orders of `sources` after it, and the lit ground
// where the ray ends on it. Each step's source is integrated over the step's own
// transmittance. Steps at t = d·u² toward the top, uniform toward the ground. As
// `Luts::march`.
fn march(at: Place, view: vec3<f32>, sun: vec3<f32>, steps: u32, sources: u32) -> March {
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
        var source = higher_orders(sources, p, (at.r * view.y + t) / p.r, mu_s, nu, scattering);
        if (sources != SOURCES_ORDER) {
            let isotropic = sources == SOURCES_ISOTROPIC;
            let phase = select(medium.rayleigh * rayleigh_phase(nu) + medium.mie * hg_phase(nu, g), scattering / (4.0 * PI), isotropic);
            source += to_top(p, mu_s) * phase;
        }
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
        var lit = vec3<f32>(0.0);
        if (sources == SOURCES_ORDER) {
            lit = orders_ground_at(0u, mu_s);
        } else {
            lit = to_top(Place(bottom(), 0.0), mu_s) * max(mu_s, 0.0);
        }
        if (sources == SOURCES_ALL_ORDERS) {
            lit += orders_ground_at(ORDERS_SUNS, mu_s);
        }
        m.radiance += m.transmittance * atmo.ground_albedo.rgb / PI * lit;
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
        let m = march(at, vec3<f32>(s * cos(phi), mu, s * sin(phi)), sun, MULTIPLE_STEPS, SOURCES_ISOTROPIC);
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
    let m = march(at, view, local_sun(atmo.eye.y), SKY_VIEW_STEPS, sky_sources());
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
        let higher = higher_orders(sky_sources(), p, (at.r * view.y + t) / p.r, mu_s, nu, scattering);
        let source = to_top(p, mu_s) * phase + higher;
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

// Grid ray `index` of the iterated orders (point-major, then direction), as orders.rs's
// `Grid::point` and `Grid::direction`: its start, its direction and the sun in its
// local frame.
struct GridRay {
    at: Place,
    view: vec3<f32>,
    sun: vec3<f32>,
};

const GRID_RAYS: u32 = ORDERS_ALTITUDES * ORDERS_SUNS * ORDERS_DIRECTIONS;

// The altitude of grid point `g`'s row, km: squared toward the ground.
fn grid_altitude(g: u32) -> f32 {
    let x = f32(g / ORDERS_SUNS) / f32(ORDERS_ALTITUDES - 1u);
    return (top() - bottom()) * x * x;
}

// Direction `q`'s zenith cosine (equal-area midpoints).
fn grid_zenith(q: u32) -> f32 {
    return -1.0 + (f32(q / ORDERS_AZIMUTHS) + 0.5) * 2.0 / f32(ORDERS_ZENITHS);
}

fn grid_ray(index: u32) -> GridRay {
    let g = index / ORDERS_DIRECTIONS;
    let q = index % ORDERS_DIRECTIONS;
    let h = grid_altitude(g);
    let mu_s = -1.0 + 2.0 * f32(g % ORDERS_SUNS) / f32(ORDERS_SUNS - 1u);
    let mu = grid_zenith(q);
    let phi = (f32(q % ORDERS_AZIMUTHS) + 0.5) * PI / f32(ORDERS_AZIMUTHS);
    let s = sqrt(max(1.0 - mu * mu, 0.0));
    return GridRay(Place(bottom() + h, h), vec3<f32>(s * cos(phi), mu, s * sin(phi)), local_sun(mu_s));
}

// Grid ray `index` marched through `sources` into the field.
fn march_grid_ray(index: u32, sources: u32) {
    if (index < GRID_RAYS) {
        let ray = grid_ray(index);
        orders_field[index] = vec4<f32>(march(ray.at, ray.view, ray.sun, ORDERS_STEPS, sources).radiance, 0.0);
    }
}

// L_1 on the grid: the sun's first scattering and the sunlit ground.
@compute @workgroup_size(64, 1, 1)
fn orders_single_main(@builtin(global_invocation_id) id: vec3<u32>) {
    march_grid_ray(id.x, SOURCES_SINGLE);
}

// L_{n+1} on the grid: J_{n+1} (`orders_volume`) and the ground lit by L_n marched.
@compute @workgroup_size(64, 1, 1)
fn orders_march_main(@builtin(global_invocation_id) id: vec3<u32>) {
    march_grid_ray(id.x, SOURCES_ORDER);
}

// The irradiance L_n casts on the ground (the grid's lowest row), per sun cosine; and
// its running sum after the suns' entries.
@compute @workgroup_size(64, 1, 1)
fn orders_ground_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= ORDERS_SUNS) {
        return;
    }
    var e = vec3<f32>(0.0);
    // The upper half of the directions, zenith cosine above 0.
    for (var q = ORDERS_DIRECTIONS / 2u; q < ORDERS_DIRECTIONS; q++) {
        e += orders_field[id.x * ORDERS_DIRECTIONS + q].rgb * grid_zenith(q);
    }
    e *= 2.0 * (2.0 / f32(ORDERS_ZENITHS)) * (PI / f32(ORDERS_AZIMUTHS));
    orders_ground_out[id.x] = vec4<f32>(e, 0.0);
    orders_ground_out[ORDERS_SUNS + id.x] += vec4<f32>(e, 0.0);
}

// J_{n+1} = σ_R·∫P_R·L_n + σ_M·∫P_M·L_n at each grid point and direction, by the
// normalised quadrature weights, into the volume the next order's march reads; and its
// running sum.
@compute @workgroup_size(64, 1, 1)
fn orders_scatter_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= GRID_RAYS) {
        return;
    }
    let directions = ORDERS_DIRECTIONS;
    let g = id.x / directions;
    let o = id.x % directions;
    var sr = vec3<f32>(0.0);
    var sm = vec3<f32>(0.0);
    for (var q = 0u; q < directions; q++) {
        let l = orders_field[g * directions + q].rgb;
        let w = orders_weights[o * directions + q];
        sr += l * w.x;
        sm += l * w.y;
    }
    let medium = medium_at(grid_altitude(g));
    let j = medium.rayleigh * sr + medium.mie * sm;
    store_volume(id.x, vec4<f32>(j, 0.0));
    orders_sum[id.x] += vec4<f32>(j, 0.0);
}

// Grid ray `index`'s source into `orders_volume_out`, in the layout and scale
// `orders_sample` reads.
fn store_volume(index: u32, source: vec4<f32>) {
    let q = index % ORDERS_DIRECTIONS;
    let g = index / ORDERS_DIRECTIONS;
    let texel = vec3<u32>(g / ORDERS_SUNS * ORDERS_AZIMUTHS + q % ORDERS_AZIMUTHS, q / ORDERS_AZIMUTHS, g % ORDERS_SUNS);
    textureStore(orders_volume_out, texel, source * ORDERS_VOLUME_SCALE);
}

// Σ_{n≥2} J_n from `orders_source` into the sky's volume.
@compute @workgroup_size(64, 1, 1)
fn orders_volume_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x < GRID_RAYS) {
        store_volume(id.x, orders_source[id.x]);
    }
}
