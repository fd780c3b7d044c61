// One layer of a layered depth texture's values as f32 bits in an R32Uint target, for
// readback where the backend cannot copy depth textures to buffers (GL). The depth is
// bound as unfilterable float: GLSL loads from float textures, not from depth ones. The
// whole array is bound, as GL binds it (its layers cannot be viewed one by one).

@group(0) @binding(0) var depth: texture_2d_array<f32>;

// The layer to read.
override LAYER: u32 = 0u;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) u32 {
    return bitcast<u32>(textureLoad(depth, vec2<i32>(in.clip.xy), LAYER, 0).r);
}

// A single-layer depth map drawn as layer 0 of an array (the library on GL, whose
// one-layer textures cannot be bound as arrays): each texel's depth written as it is.
@group(0) @binding(0) var single: texture_2d<f32>;

@fragment
fn fs_to_layer(in: FullscreenOut) -> @builtin(frag_depth) f32 {
    return textureLoad(single, vec2<i32>(in.clip.xy), 0).r;
}
