// The sun's shadow map prefiltered for the froxel volume (src/passes/shadow_moments.rs,
// whose `prefilter` is the CPU reference): one thread per output texel and cascade, over its
// footprint of `size.x`² map texels, stores (z0, m1, m2, z1): z0 and z1 the depths
// nearest and farthest from the sun (metres along its rays), mj = mean(exp(−j·k·(z − z0))).

struct MomentsParams {
    // z: k (1/m).
    affine: vec4<f32>,
    // x: footprint side; y, z: the output's size; w: layers (cascades).
    size: vec4<u32>,
    // Per cascade: z = x·d + y metres for depth d stored in its layer.
    layers: array<vec4<f32>, 4>,
};

// A storage view: its values bound the loops (lavapipe inlines uniform-only bounds).
@group(1) @binding(0) var<storage, read> mp: MomentsParams;
// The sun's map read as floats (a depth texture may be bound so; GLSL cannot load from
// one bound as depth).
@group(1) @binding(1) var shadow_map: texture_2d_array<f32>;
@group(1) @binding(2) var moments: texture_storage_2d_array<rgba32float, write>;
// Metres along the sun's rays of the 2×2 texels at p + (0, 1), (1, 1), (1, 0), (0, 0), each
// clamped to the map's edge. Texels beyond the footprint's `f`×`f` come back as OUTSIDE,
// so they set no minimum and the sums leave them out.
fn quad(p: vec2<u32>, origin: vec2<u32>, f: u32, layer: u32) -> vec4<f32> {
    let last = textureDimensions(shadow_map) - vec2<u32>(1u);
    let d = vec4<f32>(
        textureLoad(shadow_map, min(p + vec2<u32>(0u, 1u), last), layer, 0).x,
        textureLoad(shadow_map, min(p + vec2<u32>(1u, 1u), last), layer, 0).x,
        textureLoad(shadow_map, min(p + vec2<u32>(1u, 0u), last), layer, 0).x,
        textureLoad(shadow_map, min(p, last), layer, 0).x,
    );
    let z = mp.layers[layer].x * d + mp.layers[layer].y;
    let inside_x = p.x + 1u < origin.x + f;
    let inside_y = p.y + 1u < origin.y + f;
    let keep = vec4<bool>(inside_y, inside_x && inside_y, inside_x, true);
    return select(vec4<f32>(OUTSIDE), z, keep);
}

const OUTSIDE: f32 = 3.4e38;

// One sweep over the footprint, 2×2 texels a step: the sums are kept about the nearest
// depth so far, and rescaled by exp(−j·k·Δ) when a step brings a nearer one, so each
// texel is loaded once.
@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id.xy >= mp.size.yz) || id.z >= mp.size.w) {
        return;
    }
    let f = max(mp.size.x, 1u);
    let k = mp.affine.z;
    let origin = id.xy * f;
    var z0 = OUTSIDE;
    var z1 = -OUTSIDE;
    var m1 = 0.0;
    var m2 = 0.0;
    for (var y = 0u; y < f; y += 2u) {
        for (var x = 0u; x < f; x += 2u) {
            let z = quad(origin + vec2<u32>(x, y), origin, f, id.z);
            let inside = z < vec4<f32>(OUTSIDE);
            let nearest = min(min(z.x, z.y), min(z.z, z.w));
            if (nearest < z0) {
                // The first step always lands here, with nothing to rescale (m = 0).
                let r = select(exp(-k * (z0 - nearest)), 0.0, z0 == OUTSIDE);
                m1 *= r;
                m2 *= r * r;
                z0 = nearest;
            }
            let kept = select(vec4<f32>(-OUTSIDE), z, inside);
            z1 = max(z1, max(max(kept.x, kept.y), max(kept.z, kept.w)));
            let e = select(vec4<f32>(0.0), exp(-k * (z - z0)), inside);
            m1 += dot(e, vec4<f32>(1.0));
            m2 += dot(e, e);
        }
    }
    let n = f32(f * f);
    textureStore(moments, id.xy, id.z, vec4<f32>(z0, m1 / n, m2 / n, z1));
}
