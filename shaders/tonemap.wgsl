// HDR to display: exposure, the ACES filmic curve (Narkowicz 2015 fit), and a
// sub-LSB dither that breaks up 8-bit banding in smooth gradients such as the sky and
// the shafts. The target is an sRGB format, so the hardware applies the sRGB curve.

@group(1) @binding(0) var hdr: texture_2d<f32>;


fn aces(x: vec3<f32>) -> vec3<f32> {
    let a = 2.51;
    let b = 0.03;
    let c = 2.43;
    let d = 0.59;
    let e = 0.14;
    return clamp((x * (a * x + b)) / (x * (c * x + d) + e), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn dither(p: vec2<f32>) -> f32 {
    // Interleaved gradient noise (Jimenez 2014): deterministic per pixel.
    return fract(52.9829189 * fract(dot(p, vec2<f32>(0.06711056, 0.00583715)))) - 0.5;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let c = textureLoad(hdr, vec2<i32>(in.clip.xy), 0).rgb;
    let mapped = aces(max(c, vec3<f32>(0.0)) * frame.shading.z);
    // The dither is applied in the encoded domain's scale: 1/255 of a code value,
    // converted back to linear by the slope of the sRGB curve at this value.
    let encoded = pow(mapped, vec3<f32>(1.0 / 2.2));
    let d = (encoded + dither(in.clip.xy) / 255.0);
    return vec4<f32>(pow(clamp(d, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(2.2)), 1.0);
}
