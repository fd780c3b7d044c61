// The resolve pass: one full-screen pass after every technique. It reads the shaded
// frame L₀, the technique's in-scatter L_in (at the technique's own resolution) and the
// transmittance T, and writes
//   L = L₀·T + L_in,
// then exposure, the ACES filmic curve (Narkowicz 2015 fit) and a sub-LSB dither that
// breaks up 8-bit banding in smooth gradients such as the sky and the shafts. Display
// targets are sRGB formats, so the hardware applies the sRGB curve. `fs_hdr` writes L
// itself, for an application that tonemaps on its own.

// The modes are pipeline constants, so each combination compiles to its own pipeline
// with no run-time branch: 0 no in-scatter, 1 bilinear, 2 depth-aware upsampling,
// 3 an image at full resolution (one load).
override UPSAMPLE: u32 = 0u;
// 0 no transmittance (T = 1), 1 homogeneous medium, 2 an image, 3 homogeneous with the
// height fog's and fog volumes' optical depth added (only when they exist: checking for
// them per pixel costs lavapipe a storage load).
override TRANSMITTANCE: u32 = 0u;

struct ResolveParams {
    // rgb: extinction β_ext (1/m) of a homogeneous medium; w: its reach (m).
    extinction: vec4<f32>,
    // x: in-scatter scale; y: relative depth tolerance of the depth-aware upsampling.
    values: vec4<f32>,
    // The pipeline's UPSAMPLE and TRANSMITTANCE, for reference.
    modes: vec4<u32>,
};

@group(1) @binding(0) var hdr: texture_2d<f32>;
@group(1) @binding(1) var linear_depth: texture_2d<u32>;
@group(1) @binding(2) var inscatter: texture_2d<f32>;
@group(1) @binding(3) var linear_clamp: sampler;
@group(1) @binding(4) var transmittance_image: texture_2d<f32>;
@group(1) @binding(5) var<uniform> params: ResolveParams;

// The four nearest low-resolution texels, weighted by bilinear weight times depth
// similarity, so shafts neither halo around leaf edges nor leak onto solid objects in
// front of them. Where no neighbour shares this pixel's depth (a thin leaf or twig in
// front of the sky), the closest in depth is taken rather than an average across the
// edge. `pixel`: this pixel's centre in full-resolution pixels (exact, not interpolated).
fn upsample_depth_aware(pixel: vec2<f32>, z: f32) -> vec3<f32> {
    let low = vec2<f32>(textureDimensions(inscatter));
    let p = pixel * low / vec2<f32>(textureDimensions(linear_depth)) - 0.5;
    let base = vec2<i32>(floor(p));
    let f = p - floor(p);
    let tolerance = max(params.values.y * z, 1e-3);
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    var nearest = vec3<f32>(0.0);
    var nearest_dz = 1e30;
    for (var k = 0; k < 4; k++) {
        let o = vec2<i32>(k & 1, k >> 1u);
        let q = clamp(base + o, vec2<i32>(0), vec2<i32>(low) - 1);
        let s = textureLoad(inscatter, q, 0);
        let bw = mix(1.0 - f.x, f.x, f32(o.x)) * mix(1.0 - f.y, f.y, f32(o.y));
        let dz = abs(s.a - z);
        let w = bw * exp(-dz / tolerance);
        sum += s.rgb * w;
        weight += w;
        if (dz < nearest_dz) {
            nearest_dz = dz;
            nearest = s.rgb;
        }
    }
    return select(nearest, sum / weight, weight > 1e-4);
}

struct Resolved {
    // L₀·T + L_in, what is added, and T.
    color: vec3<f32>,
    added: vec3<f32>,
    transmittance: vec3<f32>,
};

fn resolve(in: FullscreenOut) -> Resolved {
    let texel = vec2<i32>(in.clip.xy);
    let pixel = floor(in.clip.xy) + 0.5;
    let z = load_linear_depth(linear_depth, texel);
    let surface = textureLoad(hdr, texel, 0).rgb;
    var l_in = vec3<f32>(0.0);
    switch UPSAMPLE {
        case 1u: {
            let uv = pixel / vec2<f32>(textureDimensions(linear_depth));
            l_in = textureSampleLevel(inscatter, linear_clamp, uv, 0.0).rgb;
        }
        case 2u: {
            l_in = upsample_depth_aware(pixel, z);
        }
        case 3u: {
            l_in = textureLoad(inscatter, texel, 0).rgb;
        }
        default: {}
    }
    l_in *= params.values.x;
    var t = vec3<f32>(1.0);
    switch TRANSMITTANCE {
        case 1u, 3u: {
            let reach = params.extinction.w;
            let ray = view_ray(in.uv);
            let s = select(min(z * length(ray), reach), reach, is_sky(z));
            var fog = 0.0;
            if (TRANSMITTANCE == 3u) {
                let dir = normalize(ray);
                fog = haze_optical_depth(frame.camera_pos.xyz, dir, s) + volumes_optical_depth(frame.camera_pos.xyz, dir, s);
            }
            t = exp(-params.extinction.rgb * s - fog);
        }
        case 2u: {
            let uv = pixel / vec2<f32>(textureDimensions(linear_depth));
            t = textureSampleLevel(transmittance_image, linear_clamp, uv, 0.0).rgb;
        }
        default: {}
    }
    return Resolved(surface * t + l_in, l_in, t);
}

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

fn display(c: vec3<f32>, p: vec2<f32>) -> vec4<f32> {
    let mapped = aces(max(c, vec3<f32>(0.0)) * frame.shading.z);
    // The dither is applied in the encoded domain's scale: 1/255 of a code value,
    // converted back to linear by the slope of the sRGB curve at this value.
    let encoded = pow(mapped, vec3<f32>(1.0 / 2.2));
    let d = (encoded + dither(p) / 255.0);
    return vec4<f32>(pow(clamp(d, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(2.2)), 1.0);
}

@fragment
fn fs_display(in: FullscreenOut) -> @location(0) vec4<f32> {
    return display(resolve(in).color, in.clip.xy);
}

struct Captured {
    @location(0) display: vec4<f32>,
    @location(1) color: vec4<f32>,
    @location(2) added: vec4<f32>,
    @location(3) transmittance: vec4<f32>,
};

// The same, also writing L, what was added and T at full resolution, for dumps and tests.
@fragment
fn fs_capture(in: FullscreenOut) -> Captured {
    let r = resolve(in);
    return Captured(display(r.color, in.clip.xy), vec4<f32>(r.color, 1.0), vec4<f32>(r.added, 1.0), vec4<f32>(r.transmittance, 1.0));
}

@fragment
fn fs_hdr(in: FullscreenOut) -> @location(0) vec4<f32> {
    return vec4<f32>(resolve(in).color, 1.0);
}
