// Epipolar sampling (Engelhardt & Dachsbacher 2010, Yusov 2013): what every epipolar pass
// shares. Slices are lines from the sun's screen position (the epipole) to the screen
// border; samples lie along them. Screen positions are NDC (y up). Precise values live
// in integer textures as f32 bits: R32Float-class formats are not renderable on GLES 3.0.
// CPU reference of the slice geometry: src/shafts/epipolar/geometry.rs.

struct EpipolarParams {
    // x: slices N; y: samples per slice M; z: initial step; w: 1 if the min/max tree is on.
    counts: vec4<u32>,
    // x: refinement threshold; y: max distance (m); z: shadow contrast; w: shadow bias,
    // the signed offset toward the sun added to a sample's stored-depth reference.
    values: vec4<f32>,
    // xy: the epipole (NDC, clamped to ±100); z: 1 if the sun is in front of the camera;
    // w: 1 if the shadow map is reversed (1 nearest the sun, as Bevy's are).
    epipole: vec4<f32>,
    // x: shadow-map resolution; y: most steps per ray (0: one per texel); z: the trees'
    // coarse level L (2^L = max_tree_step); w: fallback steps.
    march: vec4<u32>,
    // rgb: Rayleigh β (1/m); w: Mie g.
    beta_rayleigh: vec4<f32>,
    // rgb: Mie β (1/m).
    beta_mie: vec4<f32>,
    // xy: screen size in pixels; z: the stochastic march's jitter offset this frame
    // (mod 1; 0 on a frame with no history).
    screen: vec4<f32>,
    // The stochastic march: x: samples per ray; y: jitter mode (0 none, 1 white,
    // 2 blue, 3 interleaved); z: 1 to keep the sun's in-scatter signed (accumulated).
    stochastic: vec4<u32>,
};

// The ray-marched samples: `count` of them, each j | i << 16.
struct MarchList {
    count: atomic<u32>,
    items: array<u32>,
};

// The same list, read by the march.
struct MarchItems {
    count: u32,
    items: array<u32>,
};

// Invocations per workgroup of the march.
const MARCH_GROUP: u32 = 64u;
// Workgroups per row of a 1D job dispatched as 2D: WebGPU allows at most 65535 groups
// along each axis, fewer than slices × samples / MARCH_GROUP at the largest settings.
const MARCH_ROW: u32 = 65535u;

// The flat index of an invocation of a 1D job laid out in rows of MARCH_ROW groups.
fn flat_index(id: vec3<u32>) -> u32 {
    return id.x + id.y * (MARCH_ROW * MARCH_GROUP);
}

// The sources of a sample that does not exist (outside the screen, or an invalid slice).
const NO_SAMPLE: u32 = 0xffffu;
// "No occluder": off-map texels and padding in the min/max trees.
const FAR_DEPTH: f32 = 1e30;

// A stored or reference shadow depth in the standard convention (0 nearest the sun),
// which the min/max trees hold and the march compares them in: an orthographic map
// written reversed stores 1 − d. `reversed` is `map_reversed(params)`, read once per
// invocation: params is a storage buffer, which lavapipe loads per lane and per call
// (read per texel, it cost the trees 2 ms at 640×360).
fn standard_depth(d: f32, reversed: bool) -> f32 {
    return select(d, 1.0 - d, reversed);
}

// Whether the shadow map is reversed (1 nearest the sun).
fn map_reversed(p: EpipolarParams) -> bool {
    return p.epipole.w == 1.0;
}
// log2 of the sections per leaf of the min/max trees (when max_tree_step allows).
const FINE_LEVEL: u32 = 4u;

// The trees' leaf level: 2^fine_level sections per leaf.
fn fine_level(p: EpipolarParams) -> u32 {
    return min(FINE_LEVEL, p.march.z);
}

fn unpack4(v: vec4<u32>) -> vec4<f32> {
    return bitcast<vec4<f32>>(v);
}

fn pack4(v: vec4<f32>) -> vec4<u32> {
    return bitcast<vec4<u32>>(v);
}

// The screen rectangle through the outermost pixel centres, in NDC.
fn screen_extent(p: EpipolarParams) -> vec2<f32> {
    return vec2<f32>(1.0) - vec2<f32>(1.0) / p.screen.xy;
}

fn inside_screen(q: vec2<f32>, extent: vec2<f32>) -> bool {
    return all(abs(q) <= extent + vec2<f32>(1e-5));
}

// The segment a -> a + d·t, t in [0, 1], against the rectangle |x| ≤ e: the parameters
// where it enters and leaves (enter > leave when it misses).
fn clip_segment(a: vec2<f32>, d: vec2<f32>, e: vec2<f32>) -> vec2<f32> {
    var t0 = 0.0;
    var t1 = 1.0;
    for (var k = 0; k < 2; k++) {
        if (abs(d[k]) < 1e-12) {
            if (abs(a[k]) > e[k]) {
                return vec2<f32>(1.0, 0.0);
            }
        } else {
            let ta = (-e[k] - a[k]) / d[k];
            let tb = (e[k] - a[k]) / d[k];
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    return vec2<f32>(t0, t1);
}

// Screen position of sample j of a slice (entry.xy, exit.zw).
fn sample_position(ends: vec4<f32>, j: u32, samples: u32) -> vec2<f32> {
    let t = f32(j) / f32(max(samples, 2u) - 1u);
    return mix(ends.xy, ends.zw, t);
}

// NDC (y up) to texture coordinates (y down).
fn ndc_to_uv(q: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(q.x * 0.5 + 0.5, 0.5 - q.y * 0.5);
}

// A slice's shadow-map line through `o` along `d`: its step one texel (`texel` in uv) along
// the longer axis, and an off-map origin slid along it onto the map (if the line reaches
// it). (origin, step) as the `slice_uv` target holds them.
fn map_line(o: vec2<f32>, d: vec2<f32>, texel: f32) -> vec4<f32> {
    let len = max(abs(d.x), abs(d.y));
    let step = select(vec2<f32>(texel, 0.0), d / len * texel, len > 1e-9);
    var origin = o;
    if (any(o < vec2<f32>(0.0)) || any(o > vec2<f32>(1.0))) {
        let t = clip_segment(o - vec2<f32>(0.5), step * 1e6, vec2<f32>(0.5));
        if (t.x <= t.y) {
            origin = o + step * 1e6 * t.x;
        }
    }
    return vec4<f32>(origin, step);
}

// Cascade 0's slice line `line` (the `slice_uv` target) in cascade `c`'s map: the same
// direction through the eye's point there, its step one of that map's texels. A row of
// the trees per slice and cascade follows it, and so does the march's piece in `c`.
fn cascade_line(line: vec4<f32>, c: u32, texel: f32) -> vec4<f32> {
    if (c == 0u) {
        return line;
    }
    let eye = to_cascade(vec3<f32>(eye_in_map(), 0.0), c).xy;
    return map_line(eye, line.zw * frame.cascades[c].scale.xy, texel);
}

// The eye in cascade 0's map (uv), read from the storage view of the frame: `map_line`
// branches on it, and a branch on uniform values alone recompiles on lavapipe
// (tests/shaders.rs).
fn eye_in_map() -> vec2<f32> {
    let l = frame_branch.light_view_proj * vec4<f32>(frame_branch.camera_pos.xyz, 1.0);
    return vec2<f32>(l.x * 0.5 + 0.5, 0.5 - l.y * 0.5);
}

// A world point in cascade 0's shadow-map space (uv with y down, stored depth).
fn shadow_space(p: vec3<f32>) -> vec3<f32> {
    let l = frame.light_view_proj * vec4<f32>(p, 1.0);
    return vec3<f32>(l.x * 0.5 + 0.5, 0.5 - l.y * 0.5, l.z);
}

// The single-scattering coefficient toward the camera along `dir`: β_R·P_R + β_M·P_HG.
fn scattering(p: EpipolarParams, dir: vec3<f32>) -> vec3<f32> {
    let c = dot(dir, frame.sun_dir.xyz);
    return p.beta_rayleigh.rgb * rayleigh_phase(c) + p.beta_mie.rgb * hg_phase(c, p.beta_rayleigh.w);
}

fn extinction(p: EpipolarParams) -> vec3<f32> {
    return p.beta_rayleigh.rgb + p.beta_mie.rgb;
}

// ∫ exp(−β t) dt from 0 to dt, (1 − exp(−β·dt))/β, per channel, without the
// cancellation of 1 − exp(−x) in f32 when x = β·dt is tiny (Rayleigh over a centimetre
// is 1e-7): a series below x = 0.01.
fn span_integral(beta: vec3<f32>, dt: f32) -> vec3<f32> {
    let x = beta * dt;
    let series = dt * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)));
    let closed = (1.0 - exp(-x)) / max(beta, vec3<f32>(1e-30));
    return select(closed, series, x < vec3<f32>(0.01));
}

// ∫ exp(−β t) dt from t0 to t1, per channel.
fn transmittance_integral(beta: vec3<f32>, t0: f32, t1: f32) -> vec3<f32> {
    return exp(-beta * t0) * span_integral(beta, t1 - t0);
}

// The camera ray through an NDC position, with its length to the surface (or the
// medium's reach for sky): (unit direction, length).
fn camera_ray(p: EpipolarParams, q: vec2<f32>, z: f32) -> vec4<f32> {
    let ray = view_ray(ndc_to_uv(q));
    let reach = p.values.y;
    let s = select(min(z * length(ray), reach), reach, is_sky(z));
    return vec4<f32>(normalize(ray), s);
}

// The unshadowed in-scattering along a camera ray (unit direction, length) in closed
// form (paper eq (4)): L = β(θ)·E_sun·(1 − exp(−β_ext·s))/β_ext.
fn unshadowed(p: EpipolarParams, r: vec4<f32>) -> vec3<f32> {
    return scattering(p, r.xyz) * frame.sun_color.rgb * transmittance_integral(extinction(p), 0.0, r.w);
}

// In-scattering as a fraction of its unshadowed closed form, per channel: what the
// interpolation and the unwarp carry between samples. The closed form holds the fast
// change with ray length and angle exactly; shadows vary slowly along and across
// slices. 1 where the closed form vanishes (no air in front of the surface).
fn lit_fraction(l: vec3<f32>, l0: vec3<f32>) -> vec3<f32> {
    return select(vec3<f32>(1.0), l / max(l0, vec3<f32>(1e-30)), l0 > vec3<f32>(1e-30));
}
