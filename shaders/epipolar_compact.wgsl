// Compaction: the samples to ray-march that were not marked in the previous round's
// sources (for the first round, a texture cleared to NO_SAMPLE) into one list, so the march runs only on them (as
// Yusov's stencil does). A fragment pass over every sample would keep most SIMD
// lanes idle, waiting on the few that march a long ray.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var sources: texture_2d<u32>;
@group(1) @binding(2) var<storage, read_write> list: MarchList;
@group(1) @binding(3) var<storage, read_write> dispatch: array<u32, 3>;
@group(1) @binding(4) var previous: texture_2d<u32>;

@compute @workgroup_size(MARCH_GROUP)
fn cs_compact(@builtin(global_invocation_id) id: vec3<u32>) {
    let m = params.counts.y;
    let n = params.counts.x;
    let index = flat_index(id);
    if (index >= m * n) {
        return;
    }
    let j = index % m;
    let i = index / m;
    let src = textureLoad(sources, vec2<u32>(j, i), 0).rg;
    let before = textureLoad(previous, vec2<u32>(j, i), 0).rg;
    if (src.x == j && src.y == j && !(before.x == j && before.y == j)) {
        let k = atomicAdd(&list.count, 1u);
        list.items[k] = j | (i << 16u);
    }
}

// The march's indirect dispatch size: one invocation per listed sample, in rows of
// MARCH_ROW workgroups (as `march_grid` lays them out on the CPU).
@compute @workgroup_size(1)
fn cs_args() {
    let groups = (atomicLoad(&list.count) + MARCH_GROUP - 1u) / MARCH_GROUP;
    dispatch[0] = min(groups, MARCH_ROW);
    dispatch[1] = max((groups + MARCH_ROW - 1u) / MARCH_ROW, 1u);
    dispatch[2] = 1u;
}
