// Volumetric light shafts: per pixel, march from the camera to the surface rebuilt from
// depth (paper eqs (1)-(3)), testing sun visibility in the shadow map at each sample and
// summing single scattering as a Riemann integral:
//   L_in = Σ β(θ)·E_sun·V(t_i)·exp(−β_ext·t_i)·Δt,   t_i = (i + j)·Δt
// with β(θ) = β_R·P_R(θ) + β_M·P_HG(θ). j is 0.5 (midpoint rule) without jitter, else a
// per-pixel noise value. CPU reference: src/atmosphere/scattering.rs. With
// `volumetric.soft_shadows`, V is the lit fraction of the sun's disk (sun_disk.wgsl).

struct VolumetricParams {
    beta_rayleigh: vec4<f32>,
    beta_mie: vec4<f32>,
    // x: mie g; y: max distance (m); z: shadow contrast; w: shadow bias, the offset toward
    // the sun added to each sample's stored-depth reference (its sign follows the map's convention).
    medium: vec4<f32>,
    // x: samples; y: jitter mode (0 none, 1 white, 2 blue, 3 interleaved); zw: march target size.
    march: vec4<u32>,
    // x: this frame's jitter offset (mod 1), advancing by the golden ratio per frame when
    // the march accumulates over frames; 0 otherwise. y: 1 when it accumulates, so the
    // sun's in-scatter is written with its sign and clamped after accumulation.
    temporal: vec4<f32>,
    // x: equiangular samples per local light.
    lights: vec4<u32>,
};

@group(1) @binding(0) var linear_depth: texture_2d<u32>;
@group(1) @binding(1) var shadow_map: texture_depth_2d_array;
@group(1) @binding(2) var shadow_sampler: sampler_comparison;
@group(1) @binding(3) var noise: texture_2d_array<f32>;
// Two views of one buffer, as the frame's (common.wgsl): values from the uniform, the
// loop bounds and the jitter mode from the storage view.
@group(1) @binding(4) var<uniform> params: VolumetricParams;
@group(1) @binding(6) var<storage, read> params_branch: VolumetricParams;
// The shadow map read as depths, for the sun disk's blocker search.
@group(1) @binding(5) var shadow_texels: texture_2d_array<f32>;

// `volumetric.soft_shadows`: a pipeline constant, so the hard march carries none of the
// disk's loops.
override SOFT_SHADOWS: bool = false;
// Pipeline constants for the varying medium's path and the local lights' scattering:
// off, their code is left out (lavapipe pays for code a branch skips).
override MEDIUM_VARIES: bool = false;
override LIGHTS: bool = false;
// More than one sun cascade: each sample picks its own.
override CASCADES: bool = false;

// World point to cascade 0's shadow-map space (uv with y down, depth). The sun's projection is
// orthographic, so this is affine and a ray maps to a straight line.
fn to_shadow_space(p: vec3<f32>) -> vec3<f32> {
    let l = frame.light_view_proj * vec4<f32>(p, 1.0);
    return vec3<f32>(l.x * 0.5 + 0.5, 0.5 - l.y * 0.5, l.z);
}

fn start_offset(pixel: vec2<u32>) -> f32 {
    let mode = params_branch.march.y;
    var j = 0.5;
    if (mode != 0u) {
        let size = textureDimensions(noise).xy;
        j = textureLoad(noise, pixel % size, mode - 1u, 0).r;
    }
    // Frame 0 of an accumulation samples exactly as a single frame does.
    let offset = params.temporal.x;
    return select(j, fract(j + offset), offset != 0.0);
}

struct MarchOut {
    // rgb: in-scattered radiance; a: linear view depth of the sample used (m), for the
    // depth-aware blur and upsampling.
    @location(0) inscatter: vec4<f32>,
};

// The sun's visibility at march sample i, at view depth `depth` and position `l` in
// cascade 0's map: hard, or the disk, in the cascade the depth picks (across a split's
// band, the next one with the band's weight, the pick jittered per pixel, step and frame).
fn march_visibility(l: vec3<f32>, depth: f32, i: u32, turn: f32) -> f32 {
    let c = cascade_pick(depth, fract(turn + f32(i) * 0.618034));
    return cascade_sample_visibility(to_cascade(l, c), params.medium.w * frame.cascades[c].scale.w, i, turn, c);
}

// `march_visibility` with one cascade: the single map, read as it was before cascades.
fn single_map_visibility(l: vec3<f32>, i: u32, turn: f32) -> f32 {
    if (SOFT_SHADOWS) {
        return march_sun_disk(shadow_texels, shadow_map, shadow_sampler, l, l.z + params.medium.w, (turn + f32(i) * 0.618034) * 6.2831853, 0u);
    }
    if (any(l < vec3<f32>(0.0)) || any(l > vec3<f32>(1.0))) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, l.xy, 0u, l.z + params.medium.w);
}

// The sample index of a ray's first sample at view depth `depth` or beyond, at most `n`:
// sample i lies at view depth (i + j)·depth_step.
fn first_sample_at(depth: f32, j: f32, depth_step: f32, n: u32) -> u32 {
    return u32(clamp(ceil(depth / max(depth_step, 1e-9) - j), 0.0, f32(n)));
}

// The constant medium's march with cascades, its samples taken in runs: a run of samples
// in one cascade alone steps through that cascade's map by a constant step with its bias
// fixed, as the single map's loop does; only the samples inside a split's band pick their
// cascade each (`march_visibility`; stepping both cascades' positions there instead
// gained nothing). Picking per sample everywhere made the march 2.8× the single map's.
// Returns the shadow-weighted transmittance sum.
fn march_cascaded(n: u32, j: f32, depth_step: f32, l0: vec3<f32>, l_step: vec3<f32>, t0: vec3<f32>, t_step: vec3<f32>, turn: f32) -> vec3<f32> {
    let last = u32(frame_branch.cascade_count.x) - 1u;
    var run = MarchRun(vec3<f32>(0.0), t0, 0u);
    // One call per cascade with a constant index, not a loop over them: lavapipe ran the
    // runs nested in a loop over the cascades 18× slower than the per-sample pick.
    run = march_run(run, 0u, last, n, j, depth_step, l0, l_step, t_step, turn);
    if (last >= 1u) {
        run = march_run(run, 1u, last, n, j, depth_step, l0, l_step, t_step, turn);
    }
    if (last >= 2u) {
        run = march_run(run, 2u, last, n, j, depth_step, l0, l_step, t_step, turn);
    }
    if (last >= 3u) {
        run = march_run(run, 3u, last, n, j, depth_step, l0, l_step, t_step, turn);
    }
    return run.sum;
}

// A cascaded march's state between runs: the shadow-weighted transmittance sum, the
// transmittance, and the next sample.
struct MarchRun {
    sum: vec3<f32>,
    transmittance: vec3<f32>,
    next: u32,
};

// Cascade c's run of `march_cascaded`, then its band's samples.
fn march_run(state: MarchRun, c: u32, last: u32, n: u32, j: f32, depth_step: f32, l0: vec3<f32>, l_step: vec3<f32>, t_step: vec3<f32>, turn: f32) -> MarchRun {
    let contrast = params.medium.z;
    let k = frame.cascades[c];
    var run = state;
    // This cascade alone up to its band (to the ray's end in the last one).
    let alone_end = select(first_sample_at(k.size.w, j, depth_step, n), n, c == last);
    let bias = params.medium.w * k.scale.w;
    let m_step = l_step * k.scale.xyz;
    var m = (l0 + l_step * f32(run.next)) * k.scale.xyz + k.offset.xyz;
    for (var i = run.next; i < alone_end; i++) {
        let v = cascade_sample_visibility(m, bias, i, turn, c);
        // Shadow emphasis: shadowed samples count against the lit ones.
        run.sum += run.transmittance * (v - contrast * (1.0 - v));
        run.transmittance *= t_step;
        m += m_step;
    }
    run.next = max(run.next, alone_end);
    // Its band: each sample picks this cascade or the next.
    let band_end = select(first_sample_at(k.offset.w, j, depth_step, n), n, c == last);
    for (var i = run.next; i < band_end; i++) {
        let v = march_visibility(l0 + l_step * f32(i), (f32(i) + j) * depth_step, i, turn);
        run.sum += run.transmittance * (v - contrast * (1.0 - v));
        run.transmittance *= t_step;
    }
    run.next = max(run.next, band_end);
    return run;
}

// The sun's visibility at march sample i, at `m` in cascade `c`'s map (uv, depth), with
// that cascade's `bias`: hard (lit off the map), or the disk.
fn cascade_sample_visibility(m: vec3<f32>, bias: f32, i: u32, turn: f32, c: u32) -> f32 {
    if (SOFT_SHADOWS) {
        return march_sun_disk(shadow_texels, shadow_map, shadow_sampler, m, m.z + bias, (turn + f32(i) * 0.618034) * 6.2831853, c);
    }
    if (any(m < vec3<f32>(0.0)) || any(m > vec3<f32>(1.0))) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, m.xy, c, m.z + bias);
}

// The march through a medium that varies (height fog, noise, fog volumes): each
// sample's transmittance from the height fog's closed form plus the noise's and the
// volumes' share summed along the ray, its sunlight dimmed by the haze above it and the
// volumes toward the sun, and the haze's own scattering weighted by its density there.
// Returns the sums for the constant coefficients and for the haze.
fn march_haze(dir: vec3<f32>, ext: vec3<f32>, n: u32, j: f32, dt: f32, l0: vec3<f32>, l_step: vec3<f32>, turn: f32) -> array<vec3<f32>, 2> {
    let origin = frame.camera_pos.xyz;
    let contrast = params.medium.z;
    var sum = vec3<f32>(0.0);
    var sum_haze = vec3<f32>(0.0);
    var summed_depth = 0.0;
    // Each volume's stretch of this ray, so that samples outside it skip the volume.
    let volume_count = frame_branch.volume_count.x;
    var reach: array<vec2<f32>, 8>;
    for (var k = 0u; k < volume_count; k++) {
        reach[k] = volume_reach(frame.volumes[k], origin, dir);
    }
    let along = dot(dir, frame.camera_fwd.xyz);
    for (var i = 0u; i < n; i++) {
        let t = (f32(i) + j) * dt;
        var v = single_map_visibility(l0 + l_step * f32(i), i, turn);
        if (CASCADES) {
            v = march_visibility(l0 + l_step * f32(i), t * along, i, turn);
        }
        let w = v - contrast * (1.0 - v);
        let p = origin + dir * t;
        let haze = haze_density(p.y);
        var volumes = vec2<f32>(0.0);
        for (var k = 0u; k < volume_count; k++) {
            if (t >= reach[k].x && t <= reach[k].y) {
                volumes += volume_at(frame.volumes[k], p);
            }
        }
        let local = volumes.x;
        let noise = haze_noise_factor(p);
        // The noise's and the volumes' share up to this sample: the steps before it,
        // and its own from its step's start (the midpoint rule's half without jitter).
        let excess = haze * (noise - 1.0) + local * noise;
        let depth = haze_optical_depth(origin, dir, t) + summed_depth + excess * (j * dt);
        let sun = haze_sun_transmittance(p.y) * exp(-volumes.y);
        let lit = exp(-ext * t - depth) * (w * sun);
        sum += lit;
        sum_haze += lit * ((haze + local) * noise);
        summed_depth += excess * dt;
    }
    return array<vec3<f32>, 2>(sum, sum_haze);
}

@fragment
fn fs_main(in: FullscreenOut) -> MarchOut {
    let full = vec2<f32>(textureDimensions(linear_depth));
    // The full-resolution texel under this march texel's centre, from the exact pixel
    // position rather than the interpolated uv, so that every backend picks the same one.
    let ratio = full / vec2<f32>(params.march.zw);
    let texel = vec2<i32>(min(floor((floor(in.clip.xy) + 0.5) * ratio), full - 1.0));
    let z = load_linear_depth(linear_depth, texel);
    // The ray through this full-resolution texel's centre, so upsampling can compare depths.
    let uv = (vec2<f32>(texel) + 0.5) / full;
    let ray = view_ray(uv);
    let max_distance = params.medium.y;
    let s = select(min(z * length(ray), max_distance), max_distance, is_sky(z));
    let dir = normalize(ray);
    let cos_theta = dot(dir, frame.sun_dir.xyz);
    let beta = params.beta_rayleigh.rgb * rayleigh_phase(cos_theta) + params.beta_mie.rgb * hg_phase(cos_theta, params.medium.x);
    let ext = params.beta_rayleigh.rgb + params.beta_mie.rgb;
    let n = max(params_branch.march.x, 1u);
    let dt = s / f32(n);
    let j = start_offset(vec2<u32>(in.clip.xy));
    let contrast = params.medium.z;
    // Both the shadow-space position and the transmittance advance by a constant step:
    // no matrix product and no exp() inside the loop.
    let l0 = to_shadow_space(frame.camera_pos.xyz + dir * (j * dt));
    let l_step = to_shadow_space(frame.camera_pos.xyz + dir * ((j + 1.0) * dt)) - l0;
    var transmittance = exp(-ext * (j * dt));
    let t_step = exp(-ext * dt);
    // The disk kernel's turn: per pixel, per step and (through the temporal offset) per frame.
    let turn = pixel_noise(in.clip.xy) + params.temporal.x;
    var sum = vec3<f32>(0.0);
    var sum_haze = vec3<f32>(0.0);
    // A uniform branch around two loops, not one inside the loop: the plain medium's
    // loop stays as lean as it was (in-loop, lavapipe ran it 3× slower).
    if (MEDIUM_VARIES && medium_varies()) {
        let sums = march_haze(dir, ext, n, j, dt, l0, l_step, turn);
        sum = sums[0];
        sum_haze = sums[1];
    } else if (CASCADES) {
        // Cascades (a pipeline constant, so a single map's loop carries none of it).
        sum = march_cascaded(n, j, dt * dot(dir, frame.camera_fwd.xyz), l0, l_step, transmittance, t_step, turn);
    } else {
        for (var i = 0u; i < n; i++) {
            let v = single_map_visibility(l0 + l_step * f32(i), i, turn);
            sum += transmittance * (v - contrast * (1.0 - v));
            transmittance *= t_step;
        }
    }
    let haze_beta = hg_phase(cos_theta, params.medium.x) * sum_haze;
    // `shadow_contrast` can make a shadowed ray's sum negative. A single frame clamps it
    // to 0; an accumulation keeps the sign and clamps the mean (temporal.wgsl): the mean
    // of clamped noisy frames is biased bright, most where the steps are few.
    let signed = (beta * sum + haze_beta) * frame.sun_color.rgb * dt;
    var l_in = select(max(signed, vec3<f32>(0.0)), signed, params.temporal.y > 0.5);
    if (LIGHTS && lights_on()) {
        l_in += lights_inscatter(dir, s, j);
    }
    var out: MarchOut;
    out.inscatter = vec4<f32>(l_in, z);
    return out;
}

// Single scattering of the local lights along the ray, each by equiangular sampling
// (Kulla & Fajardo 2012): t = δ + D·tan θ with θ spread evenly between the ray's ends
// as seen from the light, so that the pdf is ∝ 1/d² and the 1/d² of the integrand
// cancels: no spike as the ray passes close to a light. Each sample weighs
//   σs(θ)·I·cone·window·exp(−σt·(t + d))·(θb − θa)/D.
// The scattering sees the whole medium at the sample (haze, profile, noise, volumes);
// the extinction the constant coefficients and the profile's closed form.
fn lights_inscatter(dir: vec3<f32>, s: f32, j: f32) -> vec3<f32> {
    let origin = frame.camera_pos.xyz;
    let ext = params.beta_rayleigh.rgb + params.beta_mie.rgb;
    let n = max(params_branch.lights.x, 1u);
    var total = vec3<f32>(0.0);
    for (var k = 0u; k < frame_branch.light_count.x; k++) {
        let l = frame.lights[k];
        let delta = dot(l.position.xyz - origin, dir);
        let closest = origin + dir * delta;
        let d_ray = max(length(l.position.xyz - closest), LIGHT_MEDIUM_RADIUS);
        // Only the stretch of the ray within the light's range can be lit.
        let r = l.position.w;
        let half_chord = sqrt(max(r * r - d_ray * d_ray, 0.0));
        let cone = spot_interval(l, origin, dir);
        let t_lo = max(max(delta - half_chord, 0.0), cone.x);
        let t_hi = min(min(delta + half_chord, s), cone.y);
        if (t_hi <= t_lo) {
            continue;
        }
        let theta_a = atan2(t_lo - delta, d_ray);
        let theta_b = atan2(t_hi - delta, d_ray);
        let weight = (theta_b - theta_a) / (d_ray * f32(n));
        var sum = vec3<f32>(0.0);
        for (var i = 0u; i < n; i++) {
            let theta = mix(theta_a, theta_b, (f32(i) + j) / f32(n));
            let t = clamp(delta + d_ray * tan(theta), t_lo, t_hi);
            let p = origin + dir * t;
            let x = t - delta;
            let d = sqrt(d_ray * d_ray + x * x);
            let to_light = (l.position.xyz - p) / d;
            let cos_theta = dot(dir, to_light);
            let local = (haze_density(p.y) + volumes_density(p)) * haze_noise_factor(p);
            let sigma = params.beta_rayleigh.rgb * rayleigh_phase(cos_theta) + (params.beta_mie.rgb + vec3<f32>(local)) * hg_phase(cos_theta, params.medium.x);
            let depth = haze_optical_depth(origin, dir, t) + haze_optical_depth(p, to_light, d);
            let tr = exp(-ext * (t + d) - vec3<f32>(depth));
            let v = light_visibility(l, p, vec3<f32>(0.0), false);
            sum += sigma * light_intensity_toward(l, -to_light, d) * (tr * v);
        }
        total += sum * weight;
    }
    return total;
}

// The stretch of the ray o + d·t inside a spot's outer cone (everything for a point
// light), so that the equiangular samples fall where there is light. The cone is
// ((x − P)·a)² ≥ cos²·|x − P|² on the nappe (x − P)·a ≥ 0: a quadratic in t.
fn spot_interval(l: LocalLight, o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let all = vec2<f32>(-3e38, 3e38);
    let c = l.axis.w;
    if (c < -1.5) {
        return all;
    }
    let axis = l.axis.xyz;
    let v = o - l.position.xyz;
    let va = dot(v, axis);
    let da = dot(d, axis);
    let c2 = c * c;
    let qa = da * da - c2;
    let qb = 2.0 * (va * da - c2 * dot(v, d));
    let qc = va * va - c2 * dot(v, v);
    if (abs(qa) < 1e-6) {
        return all;
    }
    let disc = qb * qb - 4.0 * qa * qc;
    // Where the ray crosses the cone's axis plane: the forward nappe is on one side.
    let cross = -va / select(da, 1.0, abs(da) < 1e-9);
    let sloped = select(vec2<f32>(-3e38, cross), vec2<f32>(cross, 3e38), da > 0.0);
    let ahead = select(sloped, select(vec2<f32>(1.0, 0.0), all, va >= 0.0), abs(da) < 1e-9);
    if (disc < 0.0) {
        // Never on the cone's surface: wholly inside (qa > 0) or wholly outside.
        return select(vec2<f32>(1.0, 0.0), ahead, qa > 0.0);
    }
    let root = sqrt(disc);
    let t1 = min((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa));
    let t2 = max((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa));
    var inside = vec2<f32>(t1, t2);
    if (qa > 0.0) {
        // Outside [t1, t2] the ray is in the double cone; keep the forward nappe's part.
        inside = select(vec2<f32>(-3e38, t1), vec2<f32>(t2, 3e38), da > 0.0);
    }
    return vec2<f32>(max(inside.x, ahead.x), min(inside.y, ahead.y));
}
