// The sun as a disk in the shadow map: PCSS (Fernando 2005) for a light at infinity of
// angular radius α/2 (../shared/briefs/sunflecks.md). A blocker search finds how far
// above the receiver, along the light, the blockers that can hide part of the disk sit;
// a filter over a disk of radius gap·tan(α/2) on the map then counts the lit part of
// the disk. The filter's taps are a rotated Vogel spiral over the part of the disk the
// moon leaves visible, so a gap smaller than the disk's image casts that image: round,
// or a crescent in an eclipse. CPU reference: src/scene/sunfleck.rs.
// Includers pass the map twice: as `texture_2d_array<f32>` for the search's loads and as
// `texture_depth_2d_array` with a comparison sampler for the filter (GLSL cannot do both
// through one binding). A receiver names its cascade, whose layer it reads and whose
// texel size and depth scale turn metres into map units.

const GOLDEN_ANGLE: f32 = 2.39996323;

// cos and sin of the golden angle: a spiral's next direction is its last turned by it.
const GOLDEN_TURN: vec2<f32> = vec2<f32>(-0.73736887, 0.67549029);

// The direction `d` turned by the golden angle. The loops below step their taps' angles
// i·golden + phi by this rotation instead of a cos and a sin per tap: on lavapipe each is
// a polynomial of tens of instructions, and two of them cost a tap as much as its fetch.
// Over 256 taps the rotation's rounding moves a direction by about 1e-5 radians.
fn golden_turn(d: vec2<f32>) -> vec2<f32> {
    return turn_by(d, GOLDEN_TURN);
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

// The turn of angle `phi` radians: the spirals' first direction, as its cos and sin.
fn turn_of(phi: f32) -> vec2<f32> {
    return vec2<f32>(cos(phi), sin(phi));
}

// Whether the moon hides the disk point `s` (sun radii along the map's axes).
fn moon_hides(s: vec2<f32>) -> bool {
    let d = s - frame.sun_disk.zw;
    return dot(d, d) < 1.0;
}

// A receiver in the shadow map: uv, map depth (biased), and the slope of its plane in
// map depth per metre along the map's x and y, so taps away from the centre compare
// against the receiver's own plane (receiver-plane bias) instead of acne; and the
// cascade whose layer all of these are in.
struct Receiver {
    uv: vec2<f32>,
    depth: f32,
    slope: vec2<f32>,
    cascade: u32,
};

// Metres along the light per unit of cascade `c`'s map depth.
fn depth_metres(c: u32) -> f32 {
    return frame.shadow_depth.x / frame.cascades[c].scale.z;
}

// Cascade `c`'s map depth of the casters' top.
fn caster_top(c: u32) -> f32 {
    return frame.shadow_depth.y * frame.cascades[c].scale.z + frame.cascades[c].offset.z;
}

// The slope of the plane with world normal `n` through the receiver. A plane seen
// edge-on by the sun would need unbounded bias: its slope is capped at 4 m/m.
fn receiver_slope(n: vec3<f32>, c: u32) -> vec2<f32> {
    let nx = dot(n, frame.shadow_x.xyz);
    let ny = dot(n, frame.shadow_y.xyz);
    let nz = dot(n, frame.sun_dir.xyz);
    let nz_safe = select(-1.0, 1.0, nz >= 0.0) * max(abs(nz), 0.25);
    return vec2<f32>(nx, ny) / nz_safe / depth_metres(c);
}

// Cascade `c`'s texel in metres, along its wider axis.
fn texel_metres(map: texture_depth_2d_array, c: u32) -> f32 {
    let size = frame.cascades[c].size;
    return max(size.x, size.y) / f32(textureDimensions(map).x);
}

// Cascade `c`'s uv offset of a lateral offset `o` in metres along the map's axes (v runs down).
fn metres_to_uv(o: vec2<f32>, c: u32) -> vec2<f32> {
    let size = frame.cascades[c].size;
    return vec2<f32>(o.x / size.x, -o.y / size.y);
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
// `QUAD_LANES` invocations may share the search's rest (quad_shared.wgsl): each makes its
// own scouts, turned by `turn`, but of the rest lane `lane` makes taps lane,
// lane + QUAD_LANES, … of one spiral turned by `shared_turn`, and each sums all lanes'
// finds. The scouts stay each pixel's own because they decide, for that pixel alone,
// whether anything is above it at all: where a pixel is wider than the blockers' cones
// (the canopy seen from afar), a neighbour's scouts say nothing of it. A lane with
// `counts_own` false still takes its share of the reads, for its neighbours, but counts
// nothing of its own.
fn blocker_gap(texels: texture_2d_array<f32>, r: Receiver, taps: u32, turn: vec2<f32>, shared_turn: vec2<f32>, lane: u32, counts_own: bool) -> f32 {
    let tan_radius = frame.sun_disk.x;
    var reach = max((r.depth - caster_top(r.cascade)) * depth_metres(r.cascade), 0.0) * tan_radius;
    let map = map_texels(texels, r, counts_own);
    // A quarter of the taps, at least one (none of none).
    let scout = min(max(taps / 4u, 1u), taps);
    var dir = turn;
    var own = Blockers(0.0, 0.0, 0.0);
    // Of four or more scouts the first reads the centre; the others spread evenly over the
    // area.
    for (var i = 0u; i < scout; i++) {
        let radius = select(sqrt((f32(i) + 0.5) / f32(scout)), 0.0, i == 0u && scout >= 4u);
        own = add_blocker(own, texels, map, dir, radius * reach);
        dir = golden_turn(dir);
    }
    // Nothing at all above the receiver anywhere four or more scouts looked: lit open
    // ground, which is most of a sunny frame, stops here, where every lane of the quad
    // does; a lane alone in that still reads its share of the rest for the others.
    let found = quad_blockers(own);
    let alone_lit = own.highest <= 0.0 && scout >= 4u;
    if (found.highest <= 0.0 && scout >= 4u) {
        return 0.0;
    }
    if (found.highest > 0.0) {
        reach = min(reach, found.highest * tan_radius);
    }
    // After the scouts every fourth tap crowds toward the centre, for low blockers and
    // their narrow cones.
    let rest = taps - scout;
    let rest_share = (rest + QUAD_LANES - 1u) / QUAD_LANES;
    dir = spiral_start(shared_turn, lane);
    var more = Blockers(0.0, 0.0, 0.0);
    for (var j = 0u; j < rest_share; j++) {
        let k = j * QUAD_LANES + lane;
        let u = (f32(k) + 0.5) / f32(rest_share * QUAD_LANES);
        let radius = select(sqrt(u), u * u, k % 4u == 0u);
        more = add_blocker(more, texels, map, dir, radius * reach);
        dir = turn_by(dir, QUAD_TURN);
    }
    more = quad_blockers(more);
    let sum = found.sum + more.sum;
    let count = found.count + more.count;
    return select(0.0, sum / max(count, 1.0), count > 0.0 && !alone_lit);
}

// The spiral's direction for tap `lane`, the first of that lane's share: `turn` turned
// `lane` golden angles.
fn spiral_start(turn: vec2<f32>, lane: u32) -> vec2<f32> {
    var dir = turn;
    for (var i = 0u; i < lane; i++) {
        dir = golden_turn(dir);
    }
    return dir;
}

// `d` turned by the angle whose cos and sin are `by`.
fn turn_by(d: vec2<f32>, by: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(d.x * by.x - d.y * by.y, d.x * by.y + d.y * by.x);
}

// What a blocker search has found so far: the highest gap read, and the sum and count of
// the gaps inside their cones.
struct Blockers {
    highest: f32,
    sum: f32,
    count: f32,
};

// `found` with the tap `distance` metres from the receiver along the unit `dir`.
fn add_blocker(found: Blockers, texels: texture_2d_array<f32>, map: MapTexels, dir: vec2<f32>, distance: f32) -> Blockers {
    let gap = map_height(texels, map, dir * distance);
    let counts = map.counts_own && gap > 0.0 && distance <= gap * frame.sun_disk.x;
    let highest = select(found.highest, max(found.highest, gap), map.counts_own);
    return Blockers(highest, found.sum + select(0.0, gap, counts), found.count + select(0.0, 1.0, counts));
}

// A receiver's place on the map in texels, and the map's texels per metre along its axes
// (v runs down): what every search tap needs, worked out once.
struct MapTexels {
    receiver: Receiver,
    centre: vec2<f32>,
    per_metre: vec2<f32>,
    size: vec2<i32>,
    // Whether the receiver's finds count (a lane that only reads for its quad's others).
    counts_own: bool,
};

fn map_texels(texels: texture_2d_array<f32>, r: Receiver, counts_own: bool) -> MapTexels {
    let size = vec2<i32>(textureDimensions(texels));
    let s = vec2<f32>(size);
    return MapTexels(r, r.uv * s, s * metres_to_uv(vec2<f32>(1.0), r.cascade), size, counts_own);
}

// How far above the receiver's plane, along the light, the map's surface lies at
// lateral offset `o` metres (negative below it).
fn map_height(texels: texture_2d_array<f32>, map: MapTexels, o: vec2<f32>) -> f32 {
    let texel = clamp(vec2<i32>(floor(map.centre + o * map.per_metre)), vec2<i32>(0), map.size - 1);
    let r = map.receiver;
    return (r.depth + dot(r.slope, o) - textureLoad(texels, texel, r.cascade, 0).r) * depth_metres(r.cascade);
}

// A bilinear comparison averages about a texel of the map, so a disk image of area A
// texels² is measured as well by about A·`DISK_TAPS_PER_TEXEL` taps as by more. Below
// `MIN_DISK_TAPS` the per-pixel turn of the spiral shows as grain.
const DISK_TAPS_PER_TEXEL: f32 = 1.0;
const MIN_DISK_TAPS: u32 = 8u;

// The taps a disk image `radius` metres wide needs on `map`, at most `taps`: under leaves
// close above the ground the image is a texel or two wide and a handful of taps measure
// it; a pinhole's wide image takes all of them.
fn disk_taps(map: texture_depth_2d_array, radius: f32, taps: u32, c: u32) -> u32 {
    let r = radius / texel_metres(map, c);
    let wanted = u32(ceil(min(DISK_TAPS_PER_TEXEL * PI * r * r, f32(taps))));
    return clamp(wanted, min(MIN_DISK_TAPS, taps), taps);
}

// Lit fraction of the visible disk for blockers `gap` metres above: `taps` bilinear
// comparisons over the visible disk's image, at least `min_radius` metres wide. Not
// shared by a quad like the search: four receivers' taps together blur the image by the
// quad's width and correlate its grain, which moves a centimetre pinhole's fleck by
// more than the sunfleck tests allow.
fn disk_filter(map: texture_depth_2d_array, cmp: sampler_comparison, r: Receiver, gap: f32, taps: u32, turn: vec2<f32>, min_radius: f32) -> f32 {
    let radius = max(gap * frame.sun_disk.x, min_radius);
    let used = disk_taps(map, radius, taps, r.cascade);
    // Enough candidates that about `used` of them fall outside the moon.
    let candidates = min(u32(ceil(f32(used) / max(frame_branch.sun_disk.y, 0.25))), 4u * used);
    var lit = 0.0;
    var seen = 0.0;
    // Vogel's spiral, uniform over the unit disk: point i of n at radius sqrt((i+½)/n),
    // angle i·golden + phi.
    var dir = turn;
    let per_tap = 1.0 / f32(candidates);
    // A unit-disk point s lands at uv + s·uv_step, receiver depth + s·depth_step.
    let uv_step = metres_to_uv(vec2<f32>(radius), r.cascade);
    let depth_step = r.slope * radius;
    for (var i = 0u; i < candidates; i++) {
        let s = sqrt((f32(i) + 0.5) * per_tap) * dir;
        dir = golden_turn(dir);
        if (moon_hides(s)) {
            continue;
        }
        lit += textureSampleCompareLevel(map, cmp, r.uv + s * uv_step, r.cascade, r.depth + dot(depth_step, s));
        seen += 1.0;
    }
    return select(1.0, lit / seen, seen > 0.0);
}

// Lit fraction of the part of the sun's disk the moon leaves visible, seen from the
// receiver: `blocker_taps` reads, then (if any blocker counts) `taps` comparisons, by
// one invocation alone. Multiply by `frame.sun_disk.y` for the fraction of the whole disk.
fn sun_disk_lit(texels: texture_2d_array<f32>, map: texture_depth_2d_array, cmp: sampler_comparison, r: Receiver, blocker_taps: u32, taps: u32, turn: vec2<f32>, min_radius: f32) -> f32 {
    let gap = blocker_gap(texels, r, blocker_taps, turn, turn, 0u, true);
    if (gap <= 0.0) {
        return 1.0;
    }
    return disk_filter(map, cmp, r, gap, taps, turn, min_radius);
}

// A march sample's lit fraction with `volumetric.soft_shadows`: the same disk with
// `frame.shadow_soft.w` reads and comparisons, turned by `phi` (per pixel and per step,
// so the blur and the temporal history average the few taps). A point in the air has
// no plane, so its depth is compared as is. `l`: the sample in cascade `c`'s map;
// `depth`: its biased map depth.
fn march_sun_disk(texels: texture_2d_array<f32>, map: texture_depth_2d_array, cmp: sampler_comparison, l: vec3<f32>, depth: f32, phi: f32, c: u32) -> f32 {
    if (any(l < vec3<f32>(0.0)) || any(l > vec3<f32>(1.0))) {
        return 1.0;
    }
    let taps = u32(frame_branch.shadow_soft.w);
    let texel = texel_metres(map, c);
    return sun_disk_lit(texels, map, cmp, Receiver(l.xy, depth, vec2<f32>(0.0), c), taps, taps, turn_of(phi), texel);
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
