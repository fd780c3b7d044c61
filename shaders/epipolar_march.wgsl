// The ray march at the ray-marched epipolar samples (a compute pass over their list), with the volumetric march's
// integrand: Σ β(θ)·E_sun·w·∫exp(−β_ext·t)dt over sections of the ray, where w is the
// sun visibility v made contrastier by the paper's shadow emphasis, v − c·(1 − v).
//
// The ray lies in its slice's plane, so in the shadow map it runs along the slice's line:
// section k is the k-th texel step along it. With the min/max tree on, a node whose
// depth range the ray's reference depth clears at both ends is lit (or shadowed) for
// every section below it, and is integrated in one piece; only mixed leaves take a
// comparison sample. The two end sections, which the ray only partly covers, always
// take theirs, in the middle of the covered part. The tree only decides what every one of those samples would have
// said, so the result is the same with it off. One step per texel the ray crosses
// (`max_samples_on_ray` 0); rays with fewer than 10 texel steps, or more than a set
// `max_samples_on_ray`, march in even steps in t instead, without the tree.
//
// `epipolar.march = stochastic` (the STOCHASTIC pipeline constant): every ray takes
// `epipolar.samples` lookups in even steps over its part inside the shadow map, each at
// the same jittered offset in its step, as the volumetric march's samples are; the
// temporal pass accumulates the unwarped image over frames.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var coords: texture_2d<u32>;
@group(1) @binding(2) var<storage, read> list: MarchItems;
@group(1) @binding(3) var slice_uv: texture_2d<u32>;
@group(1) @binding(4) var tree_fine: texture_2d<u32>;
@group(1) @binding(5) var tree_coarse: texture_2d<u32>;
@group(1) @binding(6) var shadow_map: texture_depth_2d_array;
@group(1) @binding(7) var shadow_sampler: sampler_comparison;
@group(1) @binding(8) var marched: texture_storage_2d<rgba32float, write>;
// The shadow map read as depths, for `volumetric.soft_shadows`' blocker search.
@group(1) @binding(9) var shadow_texels: texture_2d_array<f32>;

// The frame's shadow lookups, counted for `bench`'s work counts (src/passes/work.rs): a
// 64-bit sum in two words, each invocation adding its own count once, so the atomics
// cost one add per ray against the ray's hundreds of taps. A word that wraps carries.
struct WorkCounts {
    taps_low: atomic<u32>,
    taps_high: atomic<u32>,
    rays: atomic<u32>,
};
@group(1) @binding(10) var<storage, read_write> work: WorkCounts;

// This invocation's shadow lookups so far.
var<private> lookups: u32;

fn count_lookups() {
    let before = atomicAdd(&work.taps_low, lookups);
    if (before + lookups < before) {
        atomicAdd(&work.taps_high, 1u);
    }
    atomicAdd(&work.rays, 1u);
}

// The volumetric march's jitter noise (white, blue, interleaved layers), for the
// stochastic march.
@group(1) @binding(11) var noise: texture_2d_array<f32>;

// `volumetric.soft_shadows`: a pipeline constant, so the hard march carries none of the
// disk's loops.
override SOFT_SHADOWS: bool = false;
// `epipolar.march = stochastic`: a pipeline constant, so neither march pays for the
// other's code.
override STOCHASTIC: bool = false;

// This invocation's jitter: the offset of the stochastic march's lookups in their steps.
var<private> march_jitter: f32;

// The volumetric march's start offset (`start_offset` in volumetric.wgsl) for sample j
// of slice i: the step midpoint without jitter, else the noise at (j, i), advanced by
// this frame's golden-ratio offset; frame 0 samples as a march with no history does.
fn jitter_at(j: u32, i: u32) -> f32 {
    let mode = params.stochastic.y;
    var x = 0.5;
    if (mode != 0u) {
        let size = textureDimensions(noise).xy;
        x = textureLoad(noise, vec2<u32>(j, i) % size, mode - 1u, 0).r;
    }
    let offset = params.screen.z;
    return select(x, fract(x + offset), offset != 0.0);
}

// The kernel's rotation for this invocation's sample, advanced by the golden angle at
// every soft lookup (`volumetric.soft_shadows`), so successive samples differ.
var<private> march_phi: f32;

// The cascade the ray's piece being marched lies in, and the shadow bias there (as many
// of its texels as the parameters' bias is of cascade 0's).
var<private> march_cascade: u32;
var<private> march_bias: f32;
// `map_reversed(params)`, read once per ray.
var<private> march_reversed: bool;

// More than one sun cascade: a piece of each ray per cascade (off, the ray marches in the
// single map alone, its layer and bias constants).
override CASCADES: bool = false;

fn layer() -> u32 {
    return select(0u, march_cascade, CASCADES);
}

fn bias_here() -> f32 {
    return select(params.values.w, march_bias, CASCADES);
}

// One comparison, or with `volumetric.soft_shadows` the lit fraction of the sun's disk.
fn shadow_tap(l: vec3<f32>, bias: f32) -> f32 {
    lookups += 1u;
    if (SOFT_SHADOWS) {
        march_phi += GOLDEN_ANGLE;
        return march_sun_disk(shadow_texels, shadow_map, shadow_sampler, l, l.z + bias, march_phi, layer());
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, l.xy, layer(), l.z + bias);
}

fn visible(l: vec3<f32>) -> f32 {
    if (any(l < vec3<f32>(0.0)) || any(l > vec3<f32>(1.0))) {
        return 1.0;
    }
    return shadow_tap(l, bias_here());
}

fn weight(v: f32) -> f32 {
    return v - params.values.z * (1.0 - v);
}

// (min, max) of node n of the fine (coarse = false) or coarse level; off the tree is
// "no occluder".
fn node(coarse: bool, n: u32, row: u32) -> vec2<f32> {
    let width = select(textureDimensions(tree_fine).x, textureDimensions(tree_coarse).x, coarse);
    if (n >= width) {
        return vec2<f32>(FAR_DEPTH);
    }
    let p = vec2<u32>(n, row);
    let texel = select(textureLoad(tree_fine, p, 0).rg, textureLoad(tree_coarse, p, 0).rg, coarse);
    return bitcast<vec2<f32>>(texel);
}

// The in-map part of a ray in section terms: the index line idx(t) = a + b·t, the
// sections [first, last] it touches, its clipped t range, and the light-space step of
// one section.
struct Sections {
    a: f32,
    inv_b: f32,
    first: u32,
    last: u32,
    clip: vec2<f32>,
    l0: vec3<f32>,
    l_step: vec3<f32>,
    z_step: f32,
    // The slice: the tree's row.
    row: u32,
};

// Light-space position of section k's midpoint: where its comparison sample sits.
fn midpoint(q: Sections, k: u32) -> vec3<f32> {
    return q.l0 + q.l_step * (f32(k) + 0.5 - q.a);
}

// Light-space position in the middle of the part of end section k that the ray covers.
// The whole section's midpoint may lie past the ray's end: behind the wall the ray
// stops at, out in the lit air, where it would let light through the wall.
fn end_midpoint(q: Sections, k: u32) -> vec3<f32> {
    let ua = clamp((f32(k) - q.a) * q.inv_b, q.clip.x, q.clip.y);
    let ub = clamp((f32(k + 1u) - q.a) * q.inv_b, q.clip.x, q.clip.y);
    return q.l0 + q.l_step * (0.5 * (ua + ub) / q.inv_b);
}

// The sun's visibility in section k. The end sections sample the middle of their
// covered part and may reach past the map, where the sun counts as visible; interior
// ones sample their midpoint and skip that test.
fn leaf(q: Sections, k: u32) -> f32 {
    if (k == q.first || k == q.last) {
        return visible(end_midpoint(q, k));
    }
    return shadow_tap(midpoint(q, k), bias_here());
}

// ∫ exp(−β t) dt over sections [k, k + span) clipped to the ray's part in the map;
// `whole` is the unclipped value (transmittance at k times the span's integral).
fn node_integral(q: Sections, beta: vec3<f32>, k: u32, span: u32, whole: vec3<f32>) -> vec3<f32> {
    if (k == q.first || k + span > q.last) {
        let ua = (f32(k) - q.a) * q.inv_b;
        let ub = (f32(k + span) - q.a) * q.inv_b;
        return transmittance_integral(beta, clamp(ua, q.clip.x, q.clip.y), clamp(ub, q.clip.x, q.clip.y));
    }
    return whole;
}

// The tree off: one comparison sample per section, at its midpoint, in a tight loop
// over the interior sections; the two end sections (clipped, maybe past the map) apart.
fn march_sections(q: Sections, beta: vec3<f32>) -> vec3<f32> {
    let hop = exp(-beta * q.inv_b);
    let unit = span_integral(beta, q.inv_b);
    var t = exp(-beta * ((f32(q.first) - q.a) * q.inv_b));
    var sum = weight(leaf(q, q.first)) * node_integral(q, beta, q.first, 1u, t * unit);
    if (q.last > q.first) {
        let t_last = exp(-beta * ((f32(q.last) - q.a) * q.inv_b));
        sum += weight(leaf(q, q.last)) * node_integral(q, beta, q.last, 1u, t_last * unit);
    }
    t *= hop;
    let bias = bias_here();
    let contrast = params.values.z;
    for (var k = q.first + 1u; k < q.last; k++) {
        let l = midpoint(q, k);
        let v = shadow_tap(l, bias);
        sum += (v - contrast * (1.0 - v)) * (t * unit);
        t *= hop;
    }
    return sum;
}

// Whether node n of `level` is certainly lit (1), certainly shadowed (0), or mixed (−1)
// for every comparison sample below it: the ray's reference depth at both of the node's
// ends clears the node's depth range.
fn decide(q: Sections, level: u32, n: u32) -> f32 {
    let span = 1u << level;
    // The end sections sample off their midpoints, which the tree does not cover.
    if (n * span <= q.first || n * span + span > q.last) {
        return -1.0;
    }
    let m = node(level > fine_level(params), n, q.row);
    // The ray's reference depth at both ends, in the trees' standard convention.
    let z0 = midpoint(q, n * span).z - 0.5 * q.z_step + bias_here();
    let za = standard_depth(z0, march_reversed);
    let zb = standard_depth(z0 + f32(span) * q.z_step, march_reversed);
    if (max(za, zb) > 1.0 || min(za, zb) < 0.0) {
        return -1.0;
    }
    if (max(za, zb) <= m.x) {
        return 1.0;
    }
    if (min(za, zb) > m.y && m.y < FAR_DEPTH) {
        return 0.0;
    }
    return -1.0;
}

// Leaves lo..hi (inclusive) one comparison sample each; t is the transmittance at lo.
fn leaves(q: Sections, beta: vec3<f32>, lo: u32, hi: u32, t_lo: vec3<f32>, hop: vec3<f32>, unit: vec3<f32>) -> vec3<f32> {
    var sum = vec3<f32>(0.0);
    var t = t_lo;
    var k = lo;
    if (k == q.first) {
        sum += weight(leaf(q, k)) * node_integral(q, beta, k, 1u, t * unit);
        t *= hop;
        k += 1u;
    }
    let end = select(hi + 1u, hi, hi == q.last);
    let bias = bias_here();
    let contrast = params.values.z;
    for (; k < end; k++) {
        let l = midpoint(q, k);
        lookups += 1u;
        let v = textureSampleCompareLevel(shadow_map, shadow_sampler, l.xy, layer(), l.z + bias);
        sum += (v - contrast * (1.0 - v)) * (t * unit);
        t *= hop;
    }
    if (hi == q.last && k == q.last) {
        sum += weight(leaf(q, k)) * node_integral(q, beta, k, 1u, t * unit);
    }
    return sum;
}

// The tree on: the same leaves, but a coarse node (up to `max_tree_step` sections) or a
// fine node (16) that is certainly lit or shadowed is integrated whole. Two fixed levels
// keep the loops regular: a full tree descent, branching per lane, cost twice the tree's
// gains under a canopy on lavapipe, where most nodes are mixed.
fn march_tree(q: Sections, beta: vec3<f32>) -> vec3<f32> {
    let coarse = params.march.z;
    let fine = fine_level(params);
    let per = 1u << (coarse - fine);
    let hop = exp(-beta * q.inv_b);
    let unit = span_integral(beta, q.inv_b);
    var sum = vec3<f32>(0.0);
    var n = q.first >> fine;
    let n_last = q.last >> fine;
    for (var turn = 0u; turn <= n_last && n <= n_last; turn++) {
        let k = max(n << fine, q.first);
        let t = exp(-beta * ((f32(k) - q.a) * q.inv_b));
        if (coarse > fine && n % per == 0u) {
            let d = decide(q, coarse, n >> (coarse - fine));
            if (d >= 0.0) {
                let end = min((n + per) << fine, q.last + 1u);
                sum += weight(d) * node_integral(q, beta, k, end - k, t * span_integral(beta, f32(end - k) * q.inv_b));
                n += per;
                continue;
            }
        }
        let end = min((n + 1u) << fine, q.last + 1u);
        let d = select(-1.0, decide(q, fine, n), fine > 0u);
        if (d >= 0.0) {
            sum += weight(d) * node_integral(q, beta, k, end - k, t * span_integral(beta, f32(end - k) * q.inv_b));
        } else {
            sum += leaves(q, beta, k, end - 1u, t, hop, unit);
        }
        n += 1u;
    }
    return sum;
}

// The stochastic march over the ray's part in the map, t in `clip` (0 <= clip.x < clip.y
// <= reach): `epipolar.samples` even steps (with cascades, this piece's share of them), each looked up at the invocation's jitter
// in it and weighted by its exact ∫exp(−β t) dt, advanced by constant factors.
fn march_stochastic(l0: vec3<f32>, l1: vec3<f32>, reach: f32, clip: vec2<f32>, beta: vec3<f32>) -> vec3<f32> {
    // With cascades each piece takes its share of the samples by its length.
    let whole = max(params.stochastic.x, 1u);
    let share = u32(ceil(f32(whole) * (clip.y - clip.x) / max(reach, 1e-6)));
    let n = select(whole, clamp(share, 1u, whole), frame_branch.cascade_count.x > 1.0);
    let dt = (clip.y - clip.x) / f32(n);
    let hop = exp(-beta * dt);
    let unit = span_integral(beta, dt);
    var t = exp(-beta * clip.x);
    let step = (l1 - l0) * (dt / reach);
    var l = mix(l0, l1, clip.x / reach) + step * march_jitter;
    let contrast = params.values.z;
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < n; k++) {
        let v = visible(l);
        sum += (v - contrast * (1.0 - v)) * (t * unit);
        t *= hop;
        l += step;
    }
    return sum;
}

// Where the segment a + d·t, t in [0, 1], lies inside the unit box [0, 1]³.
fn clip_unit_box(a: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    var t0 = 0.0;
    var t1 = 1.0;
    for (var k = 0; k < 3; k++) {
        if (abs(d[k]) < 1e-12) {
            if (a[k] < 0.0 || a[k] > 1.0) {
                return vec2<f32>(1.0, 0.0);
            }
        } else {
            let ta = (0.0 - a[k]) / d[k];
            let tb = (1.0 - a[k]) / d[k];
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    return vec2<f32>(t0, t1);
}

// Σ w·∫exp(−β_ext t) dt along the ray, per channel: a piece per cascade, each from where
// the one before ends (in view depth) to where it ends, the last to the ray's end.
fn march(r: vec4<f32>, line: vec4<f32>, row: u32) -> vec3<f32> {
    let beta = extinction(params);
    let origin = frame.camera_pos.xyz;
    let l0 = shadow_space(origin);
    let l1 = shadow_space(origin + r.xyz * r.w);
    if (!CASCADES) {
        return march_piece(r, line, row, l0, l1, vec2<f32>(0.0, r.w), beta);
    }
    let count = u32(frame_branch.cascade_count.x);
    let along = max(dot(r.xyz, frame.camera_fwd.xyz), 1e-6);
    var sum = vec3<f32>(0.0);
    var start = 0.0;
    for (var c = 0u; c < count; c++) {
        let end = select(min(frame.cascades[c].offset.w / along, r.w), r.w, c + 1u == count);
        let span = vec2<f32>(start, max(end, start));
        march_cascade = c;
        march_bias = params.values.w * frame.cascades[c].scale.w;
        let lc = cascade_line(line, c, 1.0 / f32(params.march.x));
        sum += march_piece(r, lc, row + c * params.counts.x, to_cascade(l0, c), to_cascade(l1, c), span, beta);
        start = span.y;
    }
    return sum;
}

// The piece t in `span` of the ray, in the current cascade (`march_cascade`): `l0`, `l1`
// its eye and end points in that cascade's map, `line` and `row` its slice's line and
// tree row there. Outside the map's volume the sun is visible (as `visible` says), so
// only the part inside is marched.
fn march_piece(r: vec4<f32>, line: vec4<f32>, row: u32, l0: vec3<f32>, l1: vec3<f32>, span: vec2<f32>, beta: vec3<f32>) -> vec3<f32> {
    let inside = clip_unit_box(l0, l1 - l0) * r.w;
    let clip = vec2<f32>(max(inside.x, span.x), min(inside.y, span.y));
    if (clip.x >= clip.y) {
        return transmittance_integral(beta, span.x, span.y);
    }
    let outside = transmittance_integral(beta, span.x, clip.x) + transmittance_integral(beta, clip.y, span.y);
    if (STOCHASTIC) {
        return outside + march_stochastic(l0, l1, r.w, clip, beta);
    }
    // Index along the slice's line: idx(t) = a + b·t.
    let dd = dot(line.zw, line.zw);
    let a = dot(l0.xy - line.xy, line.zw) / dd;
    let b = (dot(l1.xy - line.xy, line.zw) / dd - a) / max(r.w, 1e-6);
    let range = b * (clip.y - clip.x);
    let capped = params.march.y != 0u && range > f32(params.march.y);
    if (range < 10.0 || capped || b <= 0.0) {
        // Too few texel steps to follow, or more than allowed: even steps in t, no tree.
        let n = u32(clamp(ceil(range), 10.0, f32(max(params.march.y, 10u))));
        let dt = (clip.y - clip.x) / f32(n);
        var sum = outside;
        for (var k = 0u; k < n; k++) {
            let t0 = clip.x + f32(k) * dt;
            let v = visible(mix(l0, l1, (t0 + 0.5 * dt) / r.w));
            sum += weight(v) * transmittance_integral(beta, t0, t0 + dt);
        }
        return sum;
    }
    var q: Sections;
    q.a = a;
    q.inv_b = 1.0 / b;
    q.first = u32(floor(max(a + b * clip.x, 0.0)));
    q.last = max(u32(ceil(a + b * clip.y)), q.first + 1u) - 1u;
    q.clip = clip;
    q.l0 = l0;
    q.l_step = (l1 - l0) / (b * r.w);
    q.z_step = q.l_step.z;
    q.row = row;
    // The tree knows only the texels on the slice's line; the disk reaches beside it.
    if (params.counts.w == 0u || SOFT_SHADOWS) {
        return outside + march_sections(q, beta);
    }
    return outside + march_tree(q, beta);
}

// One invocation per listed sample (see epipolar_compact.wgsl).
@compute @workgroup_size(MARCH_GROUP)
fn cs_march(@builtin(global_invocation_id) id: vec3<u32>) {
    let index = flat_index(id);
    if (index >= list.count) {
        return;
    }
    let item = list.items[index];
    let j = item & 0xffffu;
    let i = item >> 16u;
    let c = unpack4(textureLoad(coords, vec2<u32>(j, i), 0));
    let r = camera_ray(params, c.xy, c.z);
    march_phi = pixel_noise(vec2<f32>(f32(j), f32(i))) * 6.2831853;
    march_reversed = map_reversed(params);
    if (STOCHASTIC) {
        march_jitter = jitter_at(j, i);
        // The soft kernel turns per frame too, as the volumetric march's does.
        march_phi += params.screen.z * 6.2831853;
    }
    let line = unpack4(textureLoad(slice_uv, vec2<u32>(i, 0u), 0));
    let sum = march(r, line, i);
    // The accumulation keeps the sign that `shadow_contrast` can give the sum and
    // clamps the mean (temporal.wgsl), as the volumetric march's does.
    let signed = scattering(params, r.xyz) * frame.sun_color.rgb * sum;
    let l_in = select(max(signed, vec3<f32>(0.0)), signed, STOCHASTIC && params.stochastic.z != 0u);
    textureStore(marched, vec2<u32>(j, i), vec4<f32>(l_in, c.z));
    count_lookups();
}
