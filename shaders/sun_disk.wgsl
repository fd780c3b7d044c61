// The sun as a disk in the shadow map: PCSS (Fernando 2005) for a light at infinity of
// angular radius α/2 (../shared/briefs/sunflecks.md). A blocker search finds how far
// above the receiver, along the light, the blockers that can hide part of the disk sit;
// a filter over a disk of radius gap·tan(α/2) on the map then counts the lit part of
// the disk. The filter's taps are a rotated Vogel spiral over the part of the disk the
// moon leaves visible, so a gap smaller than the disk's image casts that image: round,
// or a crescent in an eclipse. CPU reference: src/scene/sunfleck.rs.
// Includers pass the map twice: as `texture_2d<f32>` for the search's loads and as
// `texture_depth_2d` with a comparison sampler for the filter (GLSL cannot do both
// through one binding).

const GOLDEN_ANGLE: f32 = 2.39996323;

// Point i of n on a Vogel spiral: uniform over the unit disk, turned by `phi` radians.
fn vogel_point(i: u32, n: u32, phi: f32) -> vec2<f32> {
    let r = sqrt((f32(i) + 0.5) / f32(n));
    let t = f32(i) * GOLDEN_ANGLE + phi;
    return r * vec2<f32>(cos(t), sin(t));
}

// A per-pixel value in 0..1 (the PCG hash, Jarzynski & Olano 2020): the kernel's
// rotation, so neighbouring pixels sample different parts of the disk. A hash, not
// interleaved gradient noise: under a tiny gap only a few taps land in it, and that
// noise's regular gradients then show as moiré stripes, where a hash shows grain.
fn pixel_noise(p: vec2<f32>) -> f32 {
    let q = vec2<u32>(p);
    var h = q.x * 747796405u + q.y * 2891336453u + 2891336453u;
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    h = (h >> 22u) ^ h;
    return f32(h) / 4294967296.0;
}

// Whether the moon hides the disk point `s` (sun radii along the map's axes).
fn moon_hides(s: vec2<f32>) -> bool {
    let d = s - frame.sun_disk.zw;
    return dot(d, d) < 1.0;
}

// A receiver in the shadow map: uv, map depth (biased), and the slope of its plane in
// map depth per metre along the map's x and y, so taps away from the centre compare
// against the receiver's own plane (receiver-plane bias) instead of acne.
struct Receiver {
    uv: vec2<f32>,
    depth: f32,
    slope: vec2<f32>,
};

// The slope of the plane with world normal `n` through the receiver. A plane seen
// edge-on by the sun would need unbounded bias: its slope is capped at 4 m/m.
fn receiver_slope(n: vec3<f32>) -> vec2<f32> {
    let nx = dot(n, frame.shadow_x.xyz);
    let ny = dot(n, frame.shadow_y.xyz);
    let nz = dot(n, frame.sun_dir.xyz);
    let nz_safe = select(-1.0, 1.0, nz >= 0.0) * max(abs(nz), 0.25);
    return vec2<f32>(nx, ny) / nz_safe / frame.shadow_depth.x;
}

// Map uv offset of a lateral offset `o` in metres along the map's axes (v runs down).
fn metres_to_uv(o: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(o.x / frame.shadow_x.w, -o.y / frame.shadow_y.w);
}

// Mean distance in metres, along the light, from the receiver up to the blockers that
// can hide part of the disk from it; 0 when there are none. A blocker read at lateral
// offset o counts only if it lies inside the receiver's cone toward the disk,
// |o| ≤ gap·tan(α/2): under a multi-layer canopy, high leaves beside the cone cannot
// shade the receiver, and averaging them in would overestimate the penumbra.
// The search reaches as far as the highest caster could matter. Its first quarter of
// taps (scouts) finds the highest blocker actually near, and the rest search only as
// far as that one's cone: most taps then land where a blocker can count, so the thin
// slivers of blocked disk at a penumbra's inner rim are found. Where the scouts find
// nothing above the receiver at all, the search ends early.
fn blocker_gap(texels: texture_2d<f32>, r: Receiver, taps: u32, phi: f32) -> f32 {
    let metres = frame.shadow_depth.x;
    var reach = max((r.depth - frame.shadow_depth.y) * metres, 0.0) * frame.sun_disk.x;
    let scout = max(taps / 4u, 1u);
    var highest = 0.0;
    var sum = 0.0;
    var count = 0.0;
    for (var i = 0u; i < taps; i++) {
        if (i == scout) {
            // Nothing at all above the receiver anywhere four or more scouts looked: lit
            // open ground, which is most of a sunny frame, stops here.
            if (highest <= 0.0 && scout >= 4u) {
                break;
            }
            if (highest > 0.0) {
                reach = min(reach, highest * frame.sun_disk.x);
            }
        }
        // Of four or more scouts the first reads the centre; scouts spread evenly over the area;
        // after them every fourth tap crowds toward the centre, for low blockers and
        // their narrow cones.
        let k = select(i - scout, i, i < scout);
        let n = select(taps - scout, scout, i < scout);
        let u = (f32(k) + 0.5) / f32(n);
        let t = f32(i) * GOLDEN_ANGLE + phi;
        let radius = select(select(sqrt(u), u * u, i >= scout && k % 4u == 0u), 0.0, i == 0u && scout >= 4u);
        let o = vec2<f32>(cos(t), sin(t)) * (radius * reach);
        let gap = blocker_height(texels, r, o);
        highest = max(highest, gap);
        if (gap > 0.0 && length(o) <= gap * frame.sun_disk.x) {
            sum += gap;
            count += 1.0;
        }
    }
    return select(0.0, sum / max(count, 1.0), count > 0.0);
}

// How far above the receiver's plane, along the light, the map's surface lies at
// lateral offset `o` metres (negative below it).
fn blocker_height(texels: texture_2d<f32>, r: Receiver, o: vec2<f32>) -> f32 {
    let size = vec2<i32>(textureDimensions(texels));
    let uv = r.uv + metres_to_uv(o);
    let texel = clamp(vec2<i32>(floor(uv * vec2<f32>(size))), vec2<i32>(0), size - 1);
    return (r.depth + dot(r.slope, o) - textureLoad(texels, texel, 0).r) * frame.shadow_depth.x;
}

// Lit fraction of the visible disk for blockers `gap` metres above: `taps` bilinear
// comparisons over the visible disk's image, at least `min_radius` metres wide.
fn disk_filter(map: texture_depth_2d, cmp: sampler_comparison, r: Receiver, gap: f32, taps: u32, phi: f32, min_radius: f32) -> f32 {
    let radius = max(gap * frame.sun_disk.x, min_radius);
    // Enough candidates that about `taps` of them fall outside the moon.
    let candidates = min(u32(ceil(f32(taps) / max(frame_branch.sun_disk.y, 0.25))), 4u * taps);
    var lit = 0.0;
    var seen = 0.0;
    for (var i = 0u; i < candidates; i++) {
        let s = vogel_point(i, candidates, phi);
        if (moon_hides(s)) {
            continue;
        }
        let o = s * radius;
        lit += textureSampleCompareLevel(map, cmp, r.uv + metres_to_uv(o), r.depth + dot(r.slope, o));
        seen += 1.0;
    }
    return select(1.0, lit / seen, seen > 0.0);
}

// Lit fraction of the part of the sun's disk the moon leaves visible, seen from the
// receiver: `blocker_taps` reads, then (if any blocker counts) `taps` comparisons.
// Multiply by `frame.sun_disk.y` for the fraction of the whole disk.
fn sun_disk_lit(texels: texture_2d<f32>, map: texture_depth_2d, cmp: sampler_comparison, r: Receiver, blocker_taps: u32, taps: u32, phi: f32, min_radius: f32) -> f32 {
    let gap = blocker_gap(texels, r, blocker_taps, phi);
    if (gap <= 0.0) {
        return 1.0;
    }
    return disk_filter(map, cmp, r, gap, taps, phi, min_radius);
}

// A march sample's lit fraction with `volumetric.soft_shadows`: the same disk with
// `frame.shadow_soft.w` reads and comparisons, turned by `phi` (per pixel and per step,
// so the blur and the temporal history average the few taps). A point in the air has
// no plane, so its depth is compared as is. `depth`: the sample's biased map depth.
fn march_sun_disk(texels: texture_2d<f32>, map: texture_depth_2d, cmp: sampler_comparison, l: vec3<f32>, depth: f32, phi: f32) -> f32 {
    if (any(l < vec3<f32>(0.0)) || any(l > vec3<f32>(1.0))) {
        return 1.0;
    }
    let taps = u32(frame_branch.shadow_soft.w);
    let texel = max(frame.shadow_x.w, frame.shadow_y.w) / f32(textureDimensions(map).x);
    return sun_disk_lit(texels, map, cmp, Receiver(l.xy, depth, vec2<f32>(0.0)), taps, taps, phi, texel);
}

// Where `dir` points on a sun disk of angular radius atan(`tan_radius`), in radii along
// the shadow map's axes: the coordinates `moon_hides` takes. The sky's disk and the
// radial blur's enlarged one use it, so they show the crescent the shadows cast.
fn disk_coordinates(dir: vec3<f32>, tan_radius: f32) -> vec2<f32> {
    let d = frame.sun_dir.xyz;
    let p = dir / max(dot(dir, d), 1e-6) - d;
    return vec2<f32>(dot(p, frame.shadow_x.xyz), dot(p, frame.shadow_y.xyz)) / tan_radius;
}

// 1 where the moon leaves the disk of angular radius `radius` visible at `dir`, 0 where
// it covers it, with a ramp `ramp` radians wide at the moon's rim (antialiasing).
fn moon_clear(dir: vec3<f32>, radius: f32, ramp: f32) -> f32 {
    let s = disk_coordinates(dir, tan(radius));
    let outside = (length(s - frame.sun_disk.zw) - 1.0) * radius;
    return clamp(outside / max(ramp, 1e-9) + 0.5, 0.0, 1.0);
}
