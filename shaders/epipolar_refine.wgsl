// Refinement, first round: which samples are ray-marched and which interpolate. Every
// `initial_step` samples (half that near the epipole) and the slice's last valid sample
// are marched. Between two of them, wherever the depth breaks between neighbours, both
// neighbours are marched too. Every other sample takes the nearest marched samples on
// each side as its interpolation sources. The unshadowed light needs no samples of its
// own: interpolation carries the lit fraction (`lit_fraction`), exact for it. Where
// shadows make the light break, the split rounds add samples (epipolar_split.wgsl).
//
// Out: (left, right) sample indices, left = right = j for a marched sample,
// (NO_SAMPLE, NO_SAMPLE) for a sample that does not exist.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var coords: texture_2d<u32>;
@group(1) @binding(2) var coarse: texture_2d<f32>;
@group(1) @binding(3) var ends_tex: texture_2d<u32>;

// A relative depth jump between neighbours that marks an edge.
const DEPTH_JUMP: f32 = 0.25;
// Samples marched on each side of an edge.
const BREAK_GUARD: u32 = 1u;

fn valid(j: u32, i: u32) -> bool {
    return unpack4(textureLoad(coords, vec2<u32>(j, i), 0)).w != 0.0;
}

// The initial grid: every `initial_step` samples, and every half step in a dense prefix
// (the first 5% of the slice and within 0.1 NDC of the epipole, where the light changes
// fastest), rounded up to a whole step so both grids agree. Returns the grid points
// around sample j: (k0 ≤ j, k1 > j).
fn grid(j: u32, i: u32) -> vec2<u32> {
    let m = params.counts.y;
    let step = max(params.counts.z, 1u);
    let half = max(step / 2u, 1u);
    let ends = unpack4(textureLoad(ends_tex, vec2<u32>(i, 0u), 0));
    let len = max(distance(ends.xy, ends.zw), 1e-9);
    let near_epipole = (0.1 - distance(ends.xy, params.epipole.xy)) / len * f32(m - 1u);
    let dense = max(u32(ceil(0.05 * f32(m))), u32(ceil(max(near_epipole, 0.0))));
    let dense_end = (dense + step - 1u) / step * step;
    let g = select(step, half, j < dense_end);
    let k0 = j - j % g;
    return vec2<u32>(k0, k0 + g);
}

// Whether the depth jumps between samples s and s + 1 (an object's edge): both sides
// are then marched.
fn depth_break(s: u32, i: u32) -> bool {
    let a = textureLoad(coarse, vec2<u32>(s, i), 0).a;
    let b = textureLoad(coarse, vec2<u32>(s + 1u, i), 0).a;
    return abs(a - b) / max(max(a, b), 1e-3) >= DEPTH_JUMP;
}

// The last valid sample of slice i (samples past the screen edge are invalid).
fn last_valid(i: u32) -> u32 {
    var lo = 0u;
    var hi = params.counts.y - 1u;
    if (valid(hi, i)) {
        return hi;
    }
    // Valid samples are a prefix: bisect for its end.
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (valid(mid, i)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec2<u32> {
    let j = u32(in.clip.x);
    let i = u32(in.clip.y);
    if (!valid(j, i)) {
        return vec2<u32>(NO_SAMPLE);
    }
    let last = last_valid(i);
    let g = grid(j, i);
    let k0 = g.x;
    let k1 = min(g.y, last);
    if (j == k0 || j == last) {
        return vec2<u32>(j);
    }
    // Edges split the run: BREAK_GUARD samples on each side of each are marched (edges
    // just outside the run count for their guard samples inside it). What the shadows
    // do between marched samples, the split rounds find (epipolar_split.wgsl).
    var left = k0;
    var right = k1;
    let scan_from = max(k0, BREAK_GUARD - 1u) - (BREAK_GUARD - 1u);
    let scan_to = min(k1 + BREAK_GUARD - 1u, last);
    for (var s = scan_from; s < scan_to; s++) {
        if (depth_break(s, i)) {
            if (j + BREAK_GUARD > s && j <= s + BREAK_GUARD) {
                return vec2<u32>(j);
            }
            if (s < j) {
                left = max(left, s + BREAK_GUARD);
            } else {
                right = min(right, s + 1u - BREAK_GUARD);
            }
        }
    }
    let lo = left;
    let hi = right;
    if (j == lo || j == hi) {
        return vec2<u32>(j);
    }
    return vec2<u32>(lo, hi);
}
