// Back to the screen: each pixel finds the two slices around it (by where the line from
// the epipole through it leaves the screen), projects itself onto each, and blends the
// two nearest samples on each by position and depth similarity. It blends their
// in-scattering as a fraction of the closed form (`lit_fraction`) and multiplies the
// pixel's own closed form back in, so the change with ray length between a sample and
// the pixel is exact. Where no sample shares
// the pixel's depth (total weight under 0.01), the pixel marches its own ray instead,
// so there are no holes. Out: rgb = L_in, a = linear depth; `fs_capture` also writes
// (total weight, 1 where the pixel fell back, slice position) for dumps and tests.

// Values from the uniform view (the helpers take the block by value, which from storage
// lavapipe loads whole per pixel and lane), the fallback's loop bound from the storage
// view of the same buffer (see common.wgsl's `frame_branch`).
@group(1) @binding(0) var<uniform> params: EpipolarParams;
@group(1) @binding(8) var<storage, read> params_branch: EpipolarParams;
@group(1) @binding(1) var ends_tex: texture_2d<u32>;
// rgb: each sample's lit fraction; a: its depth.
@group(1) @binding(2) var lit: texture_2d<f32>;
@group(1) @binding(3) var linear_depth: texture_2d<u32>;
@group(1) @binding(4) var shadow_map: texture_depth_2d_array;
@group(1) @binding(5) var shadow_sampler: sampler_comparison;
// x: relative depth tolerance of the weights.
@group(1) @binding(6) var<storage, read> unwarp: vec4<f32>;
// The shadow map read as depths, for `volumetric.soft_shadows`' blocker search.
@group(1) @binding(7) var shadow_texels: texture_2d_array<f32>;

// `volumetric.soft_shadows`: a pipeline constant (see epipolar_march.wgsl).
override SOFT_SHADOWS: bool = false;

struct Unwarped {
    @location(0) inscatter: vec4<f32>,
    @location(1) info: vec4<f32>,
};

struct Pixel {
    inscatter: vec4<f32>,
    info: vec4<f32>,
};

// Perimeter position (0..1) where the line from `e` through `q` leaves the screen,
// walked as the endpoint pass walks it.
fn perimeter(e: vec2<f32>, q: vec2<f32>, extent: vec2<f32>) -> f32 {
    var d = q - e;
    if (dot(d, d) < 1e-14) {
        d = vec2<f32>(0.0, -1.0);
    }
    let tx = select((-extent.x - e.x) / d.x, (extent.x - e.x) / d.x, d.x > 0.0);
    let ty = select((-extent.y - e.y) / d.y, (extent.y - e.y) / d.y, d.y > 0.0);
    let use_x = abs(d.x) > 1e-12 && (abs(d.y) <= 1e-12 || tx <= ty);
    let x = e + d * select(ty, tx, use_x);
    if (use_x) {
        if (d.x < 0.0) {
            return (0.0 + (extent.y - x.y) / (2.0 * extent.y)) / 4.0;
        }
        return (2.0 + (x.y + extent.y) / (2.0 * extent.y)) / 4.0;
    }
    if (d.y < 0.0) {
        return (1.0 + (x.x + extent.x) / (2.0 * extent.x)) / 4.0;
    }
    return (3.0 + (extent.x - x.x) / (2.0 * extent.x)) / 4.0;
}

// The soft kernel's rotation (`volumetric.soft_shadows`), per pixel and per step.
var<private> march_phi: f32;

// The sun's visibility at a point of cascade 0's map space, in cascade `c`.
fn visible(l0: vec3<f32>, c: u32) -> f32 {
    let l = to_cascade(l0, c);
    if (any(l < vec3<f32>(0.0)) || any(l > vec3<f32>(1.0))) {
        return 1.0;
    }
    let bias = params.values.w * frame.cascades[c].scale.w;
    if (SOFT_SHADOWS) {
        march_phi += GOLDEN_ANGLE;
        return march_sun_disk(shadow_texels, shadow_map, shadow_sampler, l, l.z + bias, march_phi, c);
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, l.xy, c, l.z + bias);
}

// The per-pixel fallback: the volumetric integrand in even steps, no jitter; each step in
// the cascade its view depth picks (across a split's band, by the pixel's noise).
fn march_pixel(q: vec2<f32>, z: f32, noise: f32) -> vec3<f32> {
    let r = camera_ray(params, q, z);
    let n = max(params_branch.march.w, 1u);
    let dt = r.w / f32(n);
    let beta = extinction(params);
    let along = dot(r.xyz, frame.camera_fwd.xyz);
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < n; k++) {
        let t = (f32(k) + 0.5) * dt;
        let c = cascade_pick(t * along, fract(noise + f32(k) * 0.618034));
        let v = visible(shadow_space(frame.camera_pos.xyz + r.xyz * t), c);
        sum += exp(-beta * t) * (v - params.values.z * (1.0 - v));
    }
    return max(scattering(params, r.xyz) * frame.sun_color.rgb * sum * dt, vec3<f32>(0.0));
}

fn unwarp_pixel(in: FullscreenOut) -> Pixel {
    let n = params.counts.x;
    let m = params.counts.y;
    let texel = vec2<i32>(in.clip.xy);
    march_phi = pixel_noise(in.clip.xy) * 6.2831853;
    let z = load_linear_depth(linear_depth, texel);
    let q = vec2<f32>(in.clip.x / params.screen.x * 2.0 - 1.0, 1.0 - in.clip.y / params.screen.y * 2.0);
    let extent = screen_extent(params);
    let u = perimeter(params.epipole.xy, q, extent) * f32(n);
    let s0 = floor(u);
    let f = u - s0;
    var sum = vec3<f32>(0.0);
    var total = 0.0;
    let tolerance = max(unwarp.x, 1e-4);
    for (var side = 0u; side < 2u; side++) {
        let slice = (u32(s0) + side) % n;
        let w_slice = select(1.0 - f, f, side == 1u);
        let ends = unpack4(textureLoad(ends_tex, vec2<u32>(slice, 0u), 0));
        if (ends.x < -1e29 || w_slice <= 0.0) {
            continue;
        }
        let d = ends.zw - ends.xy;
        let jf = dot(q - ends.xy, d) / max(dot(d, d), 1e-20) * f32(m - 1u);
        if (jf < -1.0 || jf > f32(m)) {
            continue;
        }
        let j0 = u32(clamp(floor(jf), 0.0, f32(m - 2u)));
        let fr = clamp(jf - f32(j0), 0.0, 1.0);
        for (var tap = 0u; tap < 2u; tap++) {
            let sample = textureLoad(lit, vec2<u32>(j0 + tap, slice), 0);
            if (sample.a < 0.0) {
                continue;
            }
            let w_tap = select(1.0 - fr, fr, tap == 1u);
            let rel = abs(sample.a - z) / max(z, 1e-3);
            let q = clamp(tolerance / max(rel, tolerance), 0.0, 1.0);
            let dw = (q * q) * (q * q);
            let w = w_slice * w_tap * dw;
            sum += sample.rgb * w;
            total += w;
        }
    }
    let fallback = total < 0.01;
    var l_in = sum / max(total, 1e-20) * unshadowed(params, camera_ray(params, q, z));
    if (fallback) {
        l_in = march_pixel(q, z, march_phi / 6.2831853);
    }
    return Pixel(vec4<f32>(l_in, z), vec4<f32>(total, select(0.0, 1.0, fallback), u, 1.0));
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4<f32> {
    return unwarp_pixel(in).inscatter;
}

@fragment
fn fs_capture(in: FullscreenOut) -> Unwarped {
    let p = unwarp_pixel(in);
    return Unwarped(p.inscatter, p.info);
}
