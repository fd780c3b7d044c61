// Upsamples the low-resolution shafts bilinearly, scales them by the view-angle fade
// and adds them to the shaded frame, writing the sum and, separately, the `shafts`
// buffer that `--dump-buffers` and the tests read.

struct CompositeParams {
    scale: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
};

@group(0) @binding(0) var shafts_low: texture_2d<f32>;
@group(0) @binding(1) var linear_clamp: sampler;
@group(0) @binding(2) var<storage, read> params: CompositeParams;
@group(0) @binding(3) var hdr: texture_2d<f32>;

struct Targets {
    @location(0) color: vec4<f32>,
    @location(1) shafts: vec4<f32>,
};

@fragment
fn fs_main(in: FullscreenOut) -> Targets {
    let c = textureSampleLevel(shafts_low, linear_clamp, in.uv, 0.0).rgb * params.scale;
    let surface = textureLoad(hdr, vec2<i32>(in.clip.xy), 0).rgb;
    var out: Targets;
    out.color = vec4<f32>(surface + c, 1.0);
    out.shafts = vec4<f32>(c, 1.0);
    return out;
}
