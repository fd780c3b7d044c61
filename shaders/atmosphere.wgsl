// The physical atmosphere's geometry and its tables' coordinates (Hillaire 2020, with
// Bruneton's transmittance mapping). Kilometres throughout. Needs phase.wgsl's PI. CPU reference:
// src/atmosphere/physical/mod.rs and luts.rs, which hold the same mappings in f64.
//
// Near the ground r² − R² cancels in f32 (r² is 4e7 km², its ulp 4 km²), so every
// function takes the altitude h above the ground radius R as well, and forms r² − R² as
// h·(2R + h).

// A place in the shell: its radius and its altitude above the ground (the same point).
struct Place {
    r: f32,
    h: f32,
};

// Distance from `at` along zenith cosine `mu` to the top radius `top`, from inside.
fn atmo_to_top(bottom: f32, top: f32, at: Place, mu: f32) -> f32 {
    let below_top = (top - bottom - at.h) * (top + at.r);
    let disc = at.r * at.r * mu * mu + below_top;
    return max(-at.r * mu + sqrt(max(disc, 0.0)), 0.0);
}

// Distance from `at` along `mu` to the ground; negative where the ray misses it.
fn atmo_to_ground(bottom: f32, at: Place, mu: f32) -> f32 {
    let disc = at.r * at.r * mu * mu - at.h * (2.0 * bottom + at.h);
    return select(-1.0, max(-at.r * mu - sqrt(max(disc, 0.0)), 0.0), mu < 0.0 && disc >= 0.0);
}

// The place at distance `t` along `mu` from `at`, its altitude without cancellation.
fn atmo_along(bottom: f32, at: Place, mu: f32, t: f32) -> Place {
    let above = t * t + 2.0 * at.r * mu * t + at.h * (2.0 * bottom + at.h);
    let r = sqrt(max(above + bottom * bottom, 0.0));
    return Place(r, above / (r + bottom));
}

// Transmittance coordinates (x_mu, x_r) in [0, 1] of a ray that reaches the top.
fn transmittance_coords(bottom: f32, top: f32, at: Place, mu: f32) -> vec2<f32> {
    let h_max = sqrt((top - bottom) * (top + bottom));
    let rho = sqrt(max(at.h * (2.0 * bottom + at.h), 0.0));
    let d = atmo_to_top(bottom, top, at, mu);
    let d_min = top - bottom - at.h;
    let d_max = rho + h_max;
    return vec2<f32>((d - d_min) / max(d_max - d_min, 1e-6), rho / h_max);
}

// The ray of transmittance coordinates `x`: its place and zenith cosine.
fn transmittance_ray(bottom: f32, top: f32, x: vec2<f32>) -> vec3<f32> {
    let h_max = sqrt((top - bottom) * (top + bottom));
    let rho = h_max * x.y;
    let r = sqrt(rho * rho + bottom * bottom);
    let h = rho * rho / (r + bottom);
    let d_min = top - bottom - h;
    let d = d_min + x.x * (rho + h_max - d_min);
    let mu = select((h_max * h_max - rho * rho - d * d) / (2.0 * r * d), 1.0, d <= 0.0);
    return vec3<f32>(r, h, clamp(mu, -1.0, 1.0));
}

// The horizon's zenith angle seen from `at`, and the angle β from it to the nadir.
fn atmo_horizon(bottom: f32, at: Place) -> vec2<f32> {
    let cos_beta = clamp(sqrt(max(at.h * (2.0 * bottom + at.h), 0.0)) / at.r, 0.0, 1.0);
    let beta = acos(cos_beta);
    return vec2<f32>(PI - beta, beta);
}

// Sky-view coordinates of a zenith angle and the cosine of the azimuth from the sun.
fn sky_view_coords(bottom: f32, at: Place, zenith_angle: f32, azimuth_cos: f32) -> vec2<f32> {
    let hb = atmo_horizon(bottom, at);
    let above = 0.5 * (1.0 - sqrt(max(1.0 - zenith_angle / hb.x, 0.0)));
    let below = 0.5 + 0.5 * sqrt(clamp((zenith_angle - hb.x) / hb.y, 0.0, 1.0));
    let v = select(below, above, zenith_angle < hb.x);
    return vec2<f32>(sqrt(clamp((1.0 - azimuth_cos) * 0.5, 0.0, 1.0)), v);
}

// The inverse: (zenith angle, cosine of the azimuth from the sun).
fn sky_view_ray(bottom: f32, at: Place, uv: vec2<f32>) -> vec2<f32> {
    let hb = atmo_horizon(bottom, at);
    let c_above = 1.0 - 2.0 * uv.y;
    let c_below = 2.0 * uv.y - 1.0;
    let zenith = select(hb.x + hb.y * c_below * c_below, hb.x * (1.0 - c_above * c_above), uv.y < 0.5);
    return vec2<f32>(zenith, 1.0 - 2.0 * uv.x * uv.x);
}

// A table's texture coordinate of `x` in [0, 1], its end texels' centres at 0 and 1.
fn texel_centres(x: vec2<f32>, size: vec2<f32>) -> vec2<f32> {
    return (x * (size - 1.0) + 0.5) / size;
}

// A world direction's zenith angle and the cosine of its azimuth from the sun's (world y up).
fn sky_angles(dir: vec3<f32>, to_sun: vec3<f32>) -> vec2<f32> {
    let flat_dir = vec2<f32>(dir.x, dir.z);
    let flat_sun = vec2<f32>(to_sun.x, to_sun.z);
    let lengths = length(flat_dir) * length(flat_sun);
    let az = select(1.0, clamp(dot(flat_dir, flat_sun) / lengths, -1.0, 1.0), lengths > 1e-8);
    return vec2<f32>(acos(clamp(dir.y, -1.0, 1.0)), az);
}
