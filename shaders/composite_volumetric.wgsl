// Depth-aware upsampling of the in-scattering and the aerial-perspective composite
//   L = L_surface·F_ex(s) + L_in,   F_ex(s) = exp(−β_ext·s).
// Each full-resolution pixel blends the four nearest march texels by bilinear weight
// times depth similarity, so shafts neither halo around leaf edges nor leak onto
// solid objects in front of them.

struct CompositeParams {
    beta_ext: vec4<f32>,
    // x: max distance (m); y: relative depth tolerance.
    misc: vec4<f32>,
};

@group(1) @binding(0) var hdr: texture_2d<f32>;
@group(1) @binding(1) var linear_depth: texture_2d<u32>;
@group(1) @binding(2) var inscatter: texture_2d<f32>;
@group(1) @binding(3) var<storage, read> params: CompositeParams;

struct Targets {
    @location(0) color: vec4<f32>,
    @location(1) inscatter: vec4<f32>,
    @location(2) transmittance: vec4<f32>,
};

struct Composited {
    l_in: vec3<f32>,
    f_ex: vec3<f32>,
    color: vec3<f32>,
};

// `pixel`: this pixel's centre in full-resolution pixels (exact, not interpolated).
fn upsample(pixel: vec2<f32>, z: f32) -> vec3<f32> {
    let low = vec2<f32>(textureDimensions(inscatter));
    let p = pixel * low / vec2<f32>(textureDimensions(linear_depth)) - 0.5;
    let base = vec2<i32>(floor(p));
    let f = p - floor(p);
    let tolerance = max(params.misc.y * z, 1e-3);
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
    // Where no neighbour shares this pixel's depth (a thin leaf or twig in front of
    // the sky), take the closest in depth rather than an average across the edge.
    return select(nearest, sum / weight, weight > 1e-4);
}

fn composite(in: FullscreenOut) -> Composited {
    let texel = vec2<i32>(in.clip.xy);
    let z = load_linear_depth(linear_depth, texel);
    let ray = view_ray(in.uv);
    let s = select(min(z * length(ray), params.misc.x), params.misc.x, is_sky(z));
    let l_in = upsample(floor(in.clip.xy) + 0.5, z);
    let f_ex = exp(-params.beta_ext.rgb * s);
    let surface = textureLoad(hdr, texel, 0).rgb;
    return Composited(l_in, f_ex, surface * f_ex + l_in);
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    return vec4<f32>(composite(in).color, 1.0);
}

// The same, also writing what was added and the transmittance, for dumps and tests.
@fragment
fn fs_capture(in: FullscreenOut) -> Targets {
    let c = composite(in);
    var out: Targets;
    out.color = vec4<f32>(c.color, 1.0);
    out.inscatter = vec4<f32>(c.l_in, 1.0);
    out.transmittance = vec4<f32>(c.f_ex, 1.0);
    return out;
}
