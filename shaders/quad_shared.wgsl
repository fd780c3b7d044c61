// The sun disk's blocker search shared by the four fragments of a 2×2 pixel quad: each
// makes a quarter of the reads, and the four add up what they found with quad swaps, so
// each fragment's blocker depth is the quad's mean over all the taps at a quarter of the
// reads. The four fragments of a quad shade one primitive, so their receivers lie on one
// plane, a pixel or two apart, and each tap compares against its own fragment's plane: a
// tap read by a neighbour counts the same blockers it would count for this fragment. The
// filter that follows stays per fragment, so shadows stay as sharp as before. Needs
// `wgpu::Features::SUBGROUP` (naga takes the quad swaps without an `enable`); quad_single.wgsl is the fallback, with the same functions.

const QUAD_LANES: u32 = 4u;

// The direction a lane's spiral steps by between its taps: four golden turns, the taps
// between being its neighbours'.
const QUAD_TURN: vec2<f32> = vec2<f32>(-0.98471349, -0.17418195);

// This fragment's place in its quad: 0 top left, 1 top right, 2 bottom left, 3 bottom
// right (quads are aligned to even pixels, and quadSwapX/Y swap along x and y).
fn quad_lane(pixel: vec2<f32>) -> u32 {
    let p = vec2<u32>(pixel);
    return (p.x & 1u) | ((p.y & 1u) << 1u);
}

// The pixel whose noise turns the search's spiral: the quad's, so that its four shares are
// parts of one spiral.
fn quad_pixel(pixel: vec2<f32>) -> vec2<f32> {
    return floor(pixel * 0.5);
}

// What the whole quad's reads found: the highest gap, and the sums and counts added up.
// Every fragment of the quad must call it (quad-uniform control flow).
fn quad_blockers(b: Blockers) -> Blockers {
    let x = quad_join(b, quadSwapX(vec3<f32>(b.highest, b.sum, b.count)));
    return quad_join(x, quadSwapY(vec3<f32>(x.highest, x.sum, x.count)));
}

fn quad_join(b: Blockers, other: vec3<f32>) -> Blockers {
    return Blockers(max(b.highest, other.x), b.sum + other.y, b.count + other.z);
}

// Whether `b` holds for any fragment of the quad. Every fragment must call it.
fn quad_any(b: bool) -> bool {
    let x = f32(b) + quadSwapX(f32(b));
    return x + quadSwapY(x) > 0.0;
}
