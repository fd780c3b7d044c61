// Froxel injection: for each cell, the sun's visibility V averaged over `taps` shadow
// comparisons spread through the cell (so leaf-scale shadows average instead of
// aliasing), or with PREFILTERED read once from the prefiltered moments map, blended with the cell's reprojected history, and the in-scattering source
//   S = β(θ)·E_sun·(V − c·(1 − V))   (per metre; c the volumetric shadow contrast)
// at the cell's centre direction. Stores rgb = S, a = V; the history is this texture's
// previous frame, read trilinearly where the cell's centre was in the previous view.

@group(1) @binding(1) var shadow_map: texture_depth_2d_array;
@group(1) @binding(2) var shadow_sampler: sampler_comparison;
@group(1) @binding(3) var history: texture_2d_array<f32>;
@group(1) @binding(4) var linear_clamp: sampler;
@group(1) @binding(5) var injected: texture_storage_2d_array<rgba16float, write>;

// Specialisations chosen from the settings, as in the volumetric march: lavapipe pays
// for code that a branch skips. MEDIUM_VARIES: height fog, noise or fog volumes;
// LIGHTS: local lights in the medium.
override MEDIUM_VARIES: bool = false;
override LIGHTS: bool = false;
// `froxel.shadow = prefiltered`: one lookup of the moments map instead of the taps.
override PREFILTERED: bool = false;
// More than one sun cascade: each tap picks its own (off, the single map's taps alone).
override CASCADES: bool = false;

// The taps' Halton points (bases 2, 3, 5), 0..1 per axis, from the CPU
// (`froxel::tap_points`): the radical inverse's integer divisions cost more per tap
// than the comparison they place.
struct TapPoints {
    points: array<vec4<f32>, 64>,
};
@group(1) @binding(6) var<uniform> taps_table: TapPoints;
// The parameters again, for branches and loop bounds (froxel_common.wgsl).
@group(1) @binding(7) var<storage, read> params_branch: FroxelParams;
// The prefiltered map: per texel (z0, m1, m2), shaders/shadow_moments.wgsl.
@group(1) @binding(8) var shadow_moments: texture_2d_array<f32>;

// Chebyshev's upper bound on the lit fraction of warped depths X = −exp(−k·(z − z0))
// with mean −m1 and second moment m2, for a receiver at t (src/passes/shadow_moments.rs,
// `chebyshev`).
fn chebyshev(m1: f32, m2: f32, t: f32) -> f32 {
    let mean = -m1;
    if (t <= mean) {
        return 1.0;
    }
    let variance = max(m2 - m1 * m1, params.moments.w);
    let d = t - mean;
    return variance / (variance + d * d);
}

// One moments texel's lit fraction at depth z (metres): 1 in front of its nearest depth,
// 0 behind its farthest, Chebyshev's bound between (`texel_lit_fraction` on the CPU).
fn texel_lit(m: vec4<f32>, z: f32) -> f32 {
    if (z <= m.x) {
        return 1.0;
    }
    if (z > m.w) {
        return 0.0;
    }
    return chebyshev(m.y, m.z, -exp(-params.moments.z * (z - m.x)));
}

// The lit fraction at a point of cascade 0's map space from the moments map, in the
// layer of cascade `c`: its four nearest texels' lit fractions, filtered bilinearly
// (`lit_fraction` on the CPU); with the least and greatest of the four, to clamp the
// history by. The moments hold metres along the light, the same in every cascade.
fn prefiltered_visible(l: vec3<f32>, c: u32) -> vec3<f32> {
    let m = to_cascade(l, c);
    if (any(m < vec3<f32>(0.0)) || any(m > vec3<f32>(1.0))) {
        return vec3<f32>(1.0);
    }
    let size = vec2<i32>(textureDimensions(shadow_moments));
    let p = m.xy * vec2<f32>(size) - 0.5;
    let base = floor(p);
    let w = p - base;
    let i0 = clamp(vec2<i32>(base), vec2<i32>(0), size - 1);
    let i1 = clamp(vec2<i32>(base) + 1, vec2<i32>(0), size - 1);
    let k = frame.cascades[c];
    let z = params.moments.x * (l.z + params.mapping.w * k.scale.w / k.scale.z) + params.moments.y;
    let v = vec4<f32>(
        texel_lit(textureLoad(shadow_moments, i0, c, 0), z),
        texel_lit(textureLoad(shadow_moments, vec2<i32>(i1.x, i0.y), c, 0), z),
        texel_lit(textureLoad(shadow_moments, vec2<i32>(i0.x, i1.y), c, 0), z),
        texel_lit(textureLoad(shadow_moments, i1, c, 0), z),
    );
    let weights = vec4<f32>((1.0 - w.x) * (1.0 - w.y), w.x * (1.0 - w.y), (1.0 - w.x) * w.y, w.x * w.y);
    let lo = min(min(v.x, v.y), min(v.z, v.w));
    let hi = max(max(v.x, v.y), max(v.z, v.w));
    return vec3<f32>(dot(weights, v), lo, hi);
}

// A world point (w = 1) or direction (w = 0) in cascade 0's shadow-map space: uv with y down, and
// stored depth. The sun's projection is orthographic, so the map is affine in p.
fn shadow_space(p: vec4<f32>) -> vec3<f32> {
    let c = frame.light_view_proj * p;
    return vec3<f32>(0.5 * (c.x + p.w), 0.5 * (p.w - c.y), c.z);
}

// The sun's visibility at a point of cascade 0's map space, in cascade `c`; lit off the map.
fn sun_visible(l: vec3<f32>, c: u32) -> f32 {
    if (!CASCADES) {
        if (any(l < vec3<f32>(0.0)) || any(l > vec3<f32>(1.0))) {
            return 1.0;
        }
        return textureSampleCompareLevel(shadow_map, shadow_sampler, l.xy, 0u, l.z + params.mapping.w);
    }
    let m = to_cascade(l, c);
    if (any(m < vec3<f32>(0.0)) || any(m > vec3<f32>(1.0))) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, m.xy, c, m.z + params.mapping.w * frame.cascades[c].scale.w);
}

// The cascade a tap at view depth `depth` reads, at the cell's fractions `o`: across a
// split's band the next one, with the band's weight, decided by a number spread evenly
// over the taps and frames (the Halton point folded to one dimension).
fn tap_cascade(depth: f32, o: vec3<f32>) -> u32 {
    if (!CASCADES) {
        return 0u;
    }
    return cascade_pick(depth, fract(dot(o, vec3<f32>(0.7548777, 0.5698403, 0.618034))));
}

// The cascade that alone covers every view depth of slice `z` (outside every split's
// band), so that its taps read it with no pick each; −1 where the slice reaches into a
// band. Slices are the same for every column, so the branch on it is uniform: picking per
// tap everywhere made the injection 1.55× the single map's.
fn slice_cascade(z: f32) -> i32 {
    if (!CASCADES) {
        return 0;
    }
    let near = cascade_at(slice_depth(z));
    let far = cascade_at(slice_depth(z + 1.0));
    return select(-1, i32(near.x), near.x == far.x && near.y == 0.0 && far.y == 0.0);
}

// A point of the cell (x, y, slice) at fractions o in 0..1 of its extent.
fn cell_point(cell: vec3<f32>, o: vec3<f32>) -> vec3<f32> {
    let uv = (cell.xy + o.xy) / vec2<f32>(params.size.xy);
    return frame.camera_pos.xyz + view_ray(uv) * slice_depth(cell.z + o.z);
}

// The history of the cell whose centre is `centre`; w = 0 outside the previous grid.
fn reprojected(centre: vec3<f32>) -> vec2<f32> {
    let c = params.previous_view_proj * vec4<f32>(centre, 1.0);
    if (c.w <= 1e-4) {
        return vec2<f32>(0.0);
    }
    let uv = vec2<f32>(c.x / c.w * 0.5 + 0.5, 0.5 - c.y / c.w * 0.5);
    let z = dot(centre - params.previous_pos.xyz, params.previous_fwd.xyz);
    let w = depth_slice(z);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || w < 0.0 || w > f32(params.size.z)) {
        return vec2<f32>(0.0);
    }
    return vec2<f32>(sample_volume(history, linear_clamp, uv, w).a, 1.0);
}

// What every cell of a column shares: the ray through its centre at unit view depth; in
// shadow-map space the eye, the ray through its corner and the ray's steps across the
// cell; and the view direction and in-scattering phase along its centre.
struct Column {
    centre_ray: vec3<f32>,
    l_eye: vec3<f32>,
    l_ray: vec3<f32>,
    l_x: vec3<f32>,
    l_y: vec3<f32>,
    dir: vec3<f32>,
    cos_theta: f32,
    phase: vec3<f32>,
};

fn column_at(xy: vec2<f32>) -> Column {
    let size = vec2<f32>(params.size.xy);
    let ray0 = view_ray(xy / size);
    let ray_x = view_ray((xy + vec2<f32>(1.0, 0.0)) / size) - ray0;
    let ray_y = view_ray((xy + vec2<f32>(0.0, 1.0)) / size) - ray0;
    let centre_ray = ray0 + 0.5 * (ray_x + ray_y);
    let dir = normalize(centre_ray);
    let cos_theta = dot(dir, frame.sun_dir.xyz);
    return Column(
        centre_ray,
        shadow_space(vec4<f32>(frame.camera_pos.xyz, 1.0)),
        shadow_space(vec4<f32>(ray0, 0.0)),
        shadow_space(vec4<f32>(ray_x, 0.0)),
        shadow_space(vec4<f32>(ray_y, 0.0)),
        dir,
        cos_theta,
        scattering(cos_theta),
    );
}

// One thread per column of cells, front to back through its slices: the column's rays,
// shadow-space steps and phase are worked out once instead of once a cell (on lavapipe
// they cost more than a tap). A workgroup is 8 × 8 columns, so neighbouring lanes tap
// neighbouring texels of the shadow map, where a 4 × 4 × 4 block of cells spread its lanes
// over four slices' depths and their taps over the map.
@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id.xy >= params_branch.size.xy)) {
        return;
    }
    let column = column_at(vec2<f32>(id.xy));
    for (var z = 0u; z < params_branch.size.z; z++) {
        inject_cell(column, vec3<u32>(id.xy, z));
    }
}

// A point of the cell at fractions o is eye + ray(o.xy)·depth(o.z), and the ray at unit
// view depth is affine across the cell: each tap costs a few multiply-adds, an exp2 and
// its comparison.
fn inject_cell(c: Column, id: vec3<u32>) {
    let cell = vec3<f32>(id);
    var v = 0.0;
    var lo = 1.0;
    var hi = 0.0;
    if (PREFILTERED) {
        // One lookup at the first tap's point, this frame's jitter from the centre.
        let o = fract(vec3<f32>(0.5) + params.jitter.xyz);
        let depth = slice_depth(cell.z + o.z);
        let f = prefiltered_visible(c.l_eye + (c.l_ray + o.x * c.l_x + o.y * c.l_y) * depth, tap_cascade(depth, o));
        v = f.x;
        lo = f.y;
        hi = f.z;
    } else {
        let taps = max(params_branch.size.w, 1u);
        let alone = slice_cascade(cell.z);
        for (var t = 0u; t < taps; t++) {
            // Taps at Halton points of the cell, the whole set shifted by this frame's jitter.
            let o = fract(taps_table.points[min(t, 63u)].xyz + 0.5 + params.jitter.xyz);
            let depth = slice_depth(cell.z + o.z);
            var cascade = alone;
            if (alone < 0) {
                cascade = i32(tap_cascade(depth, o));
            }
            let s = sun_visible(c.l_eye + (c.l_ray + o.x * c.l_x + o.y * c.l_y) * depth, u32(cascade));
            v += s;
            lo = min(lo, s);
            hi = max(hi, s);
        }
        v /= f32(taps);
    }
    let centre = frame.camera_pos.xyz + c.centre_ray * slice_depth(cell.z + 0.5);
    if (params_branch.mapping.z > 0.0) {
        let h = reprojected(centre);
        if (h.y > 0.0) {
            // Clamped to what this frame's taps saw, so a moved shadow cannot linger.
            let past = select(h.x, clamp(h.x, lo, hi), params.jitter.w > 0.5);
            v = mix(v, past, params.mapping.z);
        }
    }
    let contrast = params.grid.w;
    // Height fog and fog volumes: the haze's own scattering at the cell, and the sunlight
    // they leave there.
    var density = 0.0;
    var sun = frame.sun_color.rgb;
    if (MEDIUM_VARIES && medium_varies()) {
        let volumes = volumes_at(centre);
        density = (haze_density(centre.y) + volumes.x) * haze_noise_factor(centre);
        sun *= haze_sun_transmittance(centre.y) * exp(-volumes.y);
    }
    let haze = density * hg_phase(c.cos_theta, params.beta_mie.w);
    var s = (c.phase + haze) * sun * (v - contrast * (1.0 - v));
    if (LIGHTS && lights_on()) {
        s += lights_source(centre, c.dir, density, cell_radius2(cell));
    }
    textureStore(injected, id.xy, id.z, vec4<f32>(s, v));
}

// Half the largest extent of a cell, squared (m²): across it at its centre's depth, or
// along its slice.
fn cell_radius2(cell: vec3<f32>) -> f32 {
    let across = length(cell_point(cell, vec3<f32>(1.0, 0.5, 0.5)) - cell_point(cell, vec3<f32>(0.0, 0.5, 0.5)));
    let along = slice_depth(cell.z + 1.0) - slice_depth(cell.z);
    let r = 0.5 * max(across, along);
    return max(r * r, LIGHT_MEDIUM_RADIUS * LIGHT_MEDIUM_RADIUS);
}

// The local lights' in-scattering source at a cell's centre p, per metre, for the view
// direction dir: σs(θ)·I·cone·window·V·exp(−σt·d)/d² with the same phase functions as
// the sun (`local` is the haze's and volumes' own density there). d² is kept at least
// the cell's half-size squared, so that a light inside a cell lights it as a sphere of
// that size would instead of spiking as it moves through the grid.
fn lights_source(p: vec3<f32>, dir: vec3<f32>, local: f32, radius2: f32) -> vec3<f32> {
    var total = vec3<f32>(0.0);
    let ext = extinction();
    for (var k = 0u; k < frame_branch.light_count.x; k++) {
        let l = frame.lights[k];
        let to_light = l.position.xyz - p;
        let d2 = dot(to_light, to_light);
        let d = sqrt(d2);
        if (d >= l.position.w) {
            continue;
        }
        let w = to_light / max(d, 1e-6);
        let cos_theta = dot(dir, w);
        let sigma = scattering(cos_theta) + vec3<f32>(local * hg_phase(cos_theta, params.beta_mie.w));
        let tr = exp(-ext * d - vec3<f32>(haze_optical_depth(p, w, d)));
        let v = light_visibility(l, p, vec3<f32>(0.0), false);
        total += sigma * light_intensity_toward(l, -w, d) * tr * (v / max(d2, radius2));
    }
    return total;
}
