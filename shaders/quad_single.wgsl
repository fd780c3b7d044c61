// The sun disk's blocker search without tap sharing: each invocation makes all of its
// search's reads itself. The marches use it (their searches run per step, not in a 2×2
// pixel quad's uniform control flow), and so does the forward pass on an adapter without
// subgroup operations. quad_shared.wgsl is the other side of this interface.

// Invocations that split one search between them.
const QUAD_LANES: u32 = 1u;

// The direction a lane's spiral steps by between its taps: one golden turn.
const QUAD_TURN: vec2<f32> = GOLDEN_TURN;

// This invocation's share of a search: the only one.
fn quad_lane(pixel: vec2<f32>) -> u32 {
    return 0u;
}

// The pixel whose noise turns the search's spiral: its own.
fn quad_pixel(pixel: vec2<f32>) -> vec2<f32> {
    return pixel;
}

// What the search found: this invocation's reads are all of it.
fn quad_blockers(b: Blockers) -> Blockers {
    return b;
}

// Whether `b` holds for the search's invocations: this one is all of them.
fn quad_any(b: bool) -> bool {
    return b;
}
