// Forward shading into the HDR target: Blinn-Phong with textures, the sun's shadow
// (hard PCF, or the sun's disk: sun_disk.wgsl) with normal offset, sky ambient, and
// light transmitted through leaves.

@group(1) @binding(0) var materials: texture_2d_array<f32>;
@group(1) @binding(1) var material_sampler: sampler;
@group(1) @binding(2) var shadow_map: texture_depth_2d_array;
@group(1) @binding(3) var shadow_sampler: sampler_comparison;
// The same map read as depths (GLSL cannot load from a comparison-sampled texture).
@group(1) @binding(4) var shadow_texels: texture_2d_array<f32>;

// More than one sun cascade: the pick and the band's blend (off, one map's lookup alone).
override CASCADES: bool = false;
// `shadow.softness = sun_disk`: a pipeline constant, so the hard pipeline carries none of
// the disk's loops.
override SUN_DISK: bool = true;
// Whether `fs_foliage` discards the cards' transparent texels itself. The depth pre-pass
// has done it (`fs_foliage_depth`), so the shading pipeline skips it: a shader without a
// discard is depth-tested before it runs, and each pixel is shaded once, not once per
// leaf behind it.
override ALPHA_TEST: bool = true;
// What the frame uses, as pipeline constants so that a frame pays for none of the rest:
// local lights, and a medium that varies (a height profile or fog volumes dim the
// sunlight on the surfaces).
override LIGHTS: bool = true;
override MEDIUM: bool = true;
// `sky.model = physical`: aerial perspective from the atmosphere's volume, not the
// closed form of a homogeneous clear air.
override PHYSICAL_SKY: bool = false;

// With the depth pre-pass the shading pipelines test depth for equality, so every
// pipeline drawing the scene must compute exactly the same position: `@invariant`, on
// the vertex stage's output only (GLSL allows it on no fragment input).
struct SurfaceOut {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) @interpolate(flat) layer: u32,
    @location(4) sky_view: f32,
    @location(5) emissive: vec3<f32>,
};

// What the fragment stages read of it.
struct SurfaceIn {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) @interpolate(flat) layer: u32,
    @location(4) sky_view: f32,
    @location(5) emissive: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> SurfaceOut {
    var out: SurfaceOut;
    let p = wind_offset(v.position, v.sway);
    out.clip = frame.view_proj * vec4<f32>(p, 1.0);
    out.world = p;
    out.normal = v.normal;
    out.uv = v.uv;
    out.layer = v.layer;
    out.sky_view = v.sky_view;
    out.emissive = v.emissive;
    return out;
}

// The position of `world` in cascade `c`'s shadow map, moved off the surface by the
// normal offset (Holbert 2011): a few of that cascade's texels, growing as the surface
// turns away from the light. The constant bias is as many of its texels as cascade 0's.
// The pipeline adds slope-scaled bias on the caster side.
fn shadow_position(world: vec3<f32>, n: vec3<f32>, c: u32) -> vec3<f32> {
    let k = frame.cascades[c];
    let n_dot_l = clamp(dot(n, frame.sun_dir.xyz), 0.0, 1.0);
    let offset = n * k.size.z * frame.shadow.y * (1.0 - 0.5 * n_dot_l);
    let p = frame.light_view_proj * vec4<f32>(world + offset, 1.0);
    let l = to_cascade(vec3<f32>(p.x * 0.5 + 0.5, 0.5 - p.y * 0.5, p.z), c);
    return vec3<f32>(l.xy, l.z - frame.shadow.z * k.scale.w);
}

// `hard`: a tent PCF in cascade `c`. Bilinear compares at half-texel offsets: (2r)² taps
// give a (2r+1)² texel tent, so r = 1 filters like 3×3 PCF at the cost of 4 taps.
fn hard_visibility(uv: vec2<f32>, depth: f32, c: u32) -> f32 {
    let r = i32(frame_branch.shadow.w);
    if (r == 0) {
        return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, c, depth);
    }
    let size = vec2<f32>(textureDimensions(shadow_map));
    var sum = 0.0;
    var count = 0.0;
    for (var y = -r; y < r; y++) {
        for (var x = -r; x < r; x++) {
            let o = (vec2<f32>(f32(x), f32(y)) + 0.5) / size;
            sum += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, c, depth);
            count += 1.0;
        }
    }
    return sum / count;
}

// Lit fraction of the part of the sun's disk the moon leaves visible, from `world`, in
// the cascade its view depth picks. Across the band at a split the next cascade's answer
// crossfades in, so a shadow edge crossing the split has no step. The quad decides
// together whether to look again: a search shared by the quad needs all four lanes.
fn sun_visibility(world: vec3<f32>, n: vec3<f32>, pixel: vec2<f32>, needed: bool) -> f32 {
    if (!CASCADES) {
        return cascade_visibility(world, n, pixel, needed, 0u);
    }
    let pick = cascade_at(view_depth_of(world));
    let c = u32(pick.x);
    let vis = cascade_visibility(world, n, pixel, needed, c);
    let blends = needed && pick.y > 0.0;
    if (!quad_any(blends)) {
        return vis;
    }
    let next = cascade_visibility(world, n, pixel, blends, c + u32(blends));
    return mix(vis, next, pick.y);
}

// The same in cascade `c`: `hard` PCF, or `sun_disk` (sun_disk.wgsl) with its filter
// turned per pixel. Its narrowest filter is the hard tent's half-width, so it is never
// sharper than `hard`. `needed`: whether the fragment uses the answer. With a search
// shared by the quad (quad_shared.wgsl) every fragment of the quad takes its share of the
// search, needed or not, so the search runs in quad-uniform control flow.
fn cascade_visibility(world: vec3<f32>, n: vec3<f32>, pixel: vec2<f32>, needed: bool, c: u32) -> f32 {
    let p = shadow_position(world, n, c);
    let inside = all(p.xy >= vec2<f32>(0.0)) && all(p.xy <= vec2<f32>(1.0)) && p.z <= 1.0;
    let counts_own = needed && inside;
    if (!SUN_DISK || QUAD_LANES == 1u) {
        if (!counts_own) {
            return 1.0;
        }
        if (!SUN_DISK) {
            return hard_visibility(p.xy, p.z, c);
        }
    }
    let r = Receiver(p.xy, p.z, receiver_slope(n, c), c);
    let texel = texel_metres(shadow_map, c);
    let turn = turn_of(pixel_noise(pixel) * 6.2831853);
    let shared_turn = turn_of(pixel_noise(quad_pixel(pixel)) * 6.2831853);
    let gap = blocker_gap(shadow_texels, r, u32(frame_branch.shadow_soft.z), turn, shared_turn, quad_lane(pixel), counts_own);
    if (gap <= 0.0 || !counts_own) {
        return 1.0;
    }
    // A disk image no wider than the hard tent's half-width is filtered as the tent: the
    // same width, in 4 taps where the spiral takes 8 and grain. Under leaves a few metres
    // up that is most of the shade.
    let min_radius = (frame.shadow.w + 0.5) * texel;
    if (gap * frame.sun_disk.x <= min_radius) {
        return hard_visibility(p.xy, p.z, c);
    }
    return disk_filter(shadow_map, shadow_sampler, r, gap, u32(frame_branch.shadow_soft.y), turn, min_radius);
}

// `shading.debug_view = cascades`: the cascade `world` reads, red, green, blue, yellow
// from the nearest, mixed across a split's band.
fn cascade_colour(world: vec3<f32>) -> vec3<f32> {
    let colours = array<vec3<f32>, 4>(vec3<f32>(1.0, 0.2, 0.2), vec3<f32>(0.2, 1.0, 0.2), vec3<f32>(0.2, 0.3, 1.0), vec3<f32>(1.0, 0.9, 0.2));
    let pick = cascade_at(view_depth_of(world));
    let c = u32(pick.x);
    return mix(colours[c], colours[min(c + 1u, 3u)], pick.y);
}

// The shaded radiance (rgb) and the fraction of the whole sun disk visible (a).
// An opaque surface facing away from the sun hides the disk itself: no lookup.
fn shade(world: vec3<f32>, n: vec3<f32>, albedo: vec3<f32>, translucency: f32, sky_view: f32, pixel: vec2<f32>) -> vec4<f32> {
    let needed = translucency > 0.0 || dot(n, frame.sun_dir.xyz) > 0.0;
    let vis = select(0.0, sun_visibility(world, n, pixel, needed), needed);
    if (u32(frame_branch.shading.w) == 4u) {
        return vec4<f32>(cascade_colour(world), vis);
    }
    return vec4<f32>(shade_lit(world, n, albedo, translucency, sky_view, vis), vis * frame.sun_disk.y);
}

// `vis`: lit fraction of the visible disk; `frame.sun_color` already carries the eclipse.
fn shade_lit(world: vec3<f32>, n: vec3<f32>, albedo: vec3<f32>, translucency: f32, sky_view: f32, vis: f32) -> vec3<f32> {
    let l = frame.sun_dir.xyz;
    let v = normalize(frame.camera_pos.xyz - world);
    let debug = u32(frame_branch.shading.w);
    if (debug == 1u) {
        return vec3<f32>(vis * frame.sun_disk.y);
    }
    if (debug == 2u) {
        return albedo;
    }
    if (debug == 3u) {
        return n * 0.5 + 0.5;
    }
    // Sunlight dimmed by the height fog above the surface (none when the haze is
    // homogeneous) and by the fog volumes toward the sun.
    var sun = frame.sun_color.rgb * vis;
    if (MEDIUM) {
        sun *= haze_sun_transmittance(world.y) * volumes_sun_transmittance(world);
    }
    let n_dot_l = max(dot(n, l), 0.0);
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), frame.shading.y) * 0.04 * (frame.shading.y + 8.0) / (8.0 * PI);
    var c = sun * (albedo / PI * n_dot_l + spec * step(0.0, dot(n, l)));
    // Light through a thin leaf: the back-lit glow that makes canopies read as foliage.
    c += sun * albedo / PI * translucency * max(dot(-n, l), 0.0);
    // The local lights, each through its shadow map if it has one.
    if (LIGHTS) {
        c += lights_on_surface(world, n, v, albedo);
    }
    // Hemisphere ambient from the sky above and the ground below.
    let sky_up = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, 0.5);
    let ground = frame.sky_horizon.rgb * 0.25;
    let ambient = mix(ground, sky_up, n.y * 0.5 + 0.5) * frame.shading.x * sky_view;
    c += albedo * ambient;
    return c;
}

// Aerial perspective (Hoffman & Preetham 2002) over the clear air from
// `aerial_rayleigh.w` metres to the surface: L = L0·F_ex + L_in, closed form, unshadowed.
// The volumetric technique covers the near part itself, with shadows and haze.
fn aerial_perspective(color: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let to_surface = world - frame.camera_pos.xyz;
    let s = length(to_surface);
    let a = frame.aerial_rayleigh.w;
    if (s <= a || u32(frame_branch.shading.w) != 0u) {
        return color; // near the camera, or a diagnostic view
    }
    if (PHYSICAL_SKY) {
        return physical_aerial_perspective(color, world, s, a);
    }
    let br = frame.aerial_rayleigh.rgb;
    let bm = frame.aerial_mie.rgb;
    let ext = br + bm;
    let c = dot(to_surface / s, frame.sun_dir.xyz);
    let beta = br * rayleigh_phase(c) + bm * hg_phase(c, frame.aerial_mie.w);
    let f_ex = exp(-ext * (s - a));
    let l_in = select(beta * frame.sun_color.rgb * (s - a), beta / ext * frame.sun_color.rgb * (1.0 - f_ex), ext > vec3<f32>(0.0));
    return color * f_ex + l_in;
}

// The physical atmosphere's aerial perspective from `a` to `s` metres: its volume holds
// the in-scattering S(0, d) and mean transmittance T(0, d) from the eye (Hillaire 2020),
// so the part beyond the march is S(a, s) = (S(0, s) − S(0, a))/T(0, a) and
// T(a, s) = T(0, s)/T(0, a).
fn physical_aerial_perspective(color: vec3<f32>, world: vec3<f32>, s: f32, a: f32) -> vec3<f32> {
    let clip = frame.view_proj * vec4<f32>(world, 1.0);
    let uv = vec2<f32>(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5);
    let far = aerial_at(uv, s);
    let near = aerial_at(uv, a);
    let t_near = max(near.a, 1e-6);
    return color * (far.a / t_near) + max(far.rgb - near.rgb, vec3<f32>(0.0)) / t_near;
}

// The aerial-perspective volume at screen `uv` and `d` metres: slice k holds the
// distance range·((k + 1)/32)², and the eye (d = 0) holds nothing.
fn aerial_at(uv: vec2<f32>, d: f32) -> vec4<f32> {
    let slices = f32(textureDimensions(aerial_lut).z);
    let z = sqrt(clamp(d / (frame.sky_physical.z * 1000.0), 0.0, 1.0)) * slices;
    let w = (max(z - 1.0, 0.0) + 0.5) / slices;
    let v = textureSampleLevel(aerial_lut, atmosphere_sampler, vec3<f32>(uv, w), 0.0);
    let fade = clamp(z, 0.0, 1.0);
    return vec4<f32>(v.rgb * fade, mix(1.0, v.a, fade));
}

// The shaded radiance with the sun's visible fraction in alpha (the `sun_visibility`
// dump; nothing blends with it), and the linear view depth (paper eq (3)'s z, exact
// here) that every later pass reads instead of the depth buffer.
struct ForwardOut {
    @location(0) color: vec4<f32>,
    @location(1) linear_depth: u32,
};

// Emitted light adds to the shaded radiance (not in the diagnostic views).
fn with_emission(c: vec4<f32>, emissive: vec3<f32>) -> vec4<f32> {
    let shown = select(vec3<f32>(0.0), emissive, u32(frame.shading.w) == 0u);
    return vec4<f32>(c.rgb + shown, c.a);
}

fn forward_out(c: vec4<f32>, world: vec3<f32>) -> ForwardOut {
    let z = dot(world - frame.camera_pos.xyz, frame.camera_fwd.xyz);
    return ForwardOut(vec4<f32>(aerial_perspective(c.rgb, world), c.a), bitcast<u32>(z));
}

@fragment
fn fs_opaque(in: SurfaceIn) -> ForwardOut {
    let albedo = material_texel(materials, material_sampler, in.uv, in.layer).rgb;
    let c = shade(in.world, normalize(in.normal), albedo, 0.0, in.sky_view, in.clip.xy);
    return forward_out(with_emission(c, in.emissive), in.world);
}

@fragment
fn fs_foliage(in: SurfaceIn, @builtin(front_facing) front: bool) -> ForwardOut {
    let texel = material_texel(materials, material_sampler, in.uv, in.layer);
    if (ALPHA_TEST && texel.a < 0.5) {
        discard;
    }
    let n = normalize(in.normal) * select(-1.0, 1.0, front);
    let c = shade(in.world, n, texel.rgb, 0.6, in.sky_view, in.clip.xy);
    return forward_out(with_emission(c, in.emissive), in.world);
}

// The depth pre-pass: opaque surfaces write depth alone, the foliage cards where their
// texels are solid. Nothing is shaded; the colour targets are not written.
@fragment
fn fs_opaque_depth(in: SurfaceIn) {}

@fragment
fn fs_foliage_depth(in: SurfaceIn) {
    if (material_texel(materials, material_sampler, in.uv, in.layer).a < 0.5) {
        discard;
    }
}
