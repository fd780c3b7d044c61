// Each sample's unshadowed in-scattering, in closed form (paper eq (4)):
//   L = β(θ)/β_ext · E_sun · (1 − exp(−β_ext·s)),
// and each sample's depth (a). Yusov (2013) refines on its differences; here it is the
// reference every march result is divided by (`lit_fraction`), so that interpolation
// carries only what shadows do, and the closed form's fast change with ray length and
// angle is put back exactly at each sample and pixel.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;
@group(1) @binding(1) var coords: texture_2d<u32>;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    let c = unpack4(textureLoad(coords, vec2<u32>(in.clip.xy), 0));
    if (c.w == 0.0) {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(unshadowed(params, camera_ray(params, c.xy, c.z)), c.z);
}
