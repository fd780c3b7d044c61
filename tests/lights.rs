//! Local lights (#18): their single scattering against the f64 quadrature of
//! `atmosphere::local_light`, the spot's cone on the ground against its CPU function,
//! flicker near a light, and no NaN or Inf in odd places.

mod common;

use common::*;
use glam::{DVec3, Vec2, Vec3};
use komorebi::atmosphere::local_light::{inscatter_quadrature, LocalLight};
use komorebi::atmosphere::Coefficients;
use komorebi::gpu::readback::{read_texture, Image};
use komorebi::headless::Headless;

/// Open ground at night (the sun 10° below the horizon, so only the lights scatter),
/// the exact march: no jitter, no blur, full resolution, 512 samples for every light.
const NIGHT_EXACT: [&str; 9] = [
    "scene.kind=open",
    "technique=volumetric",
    "sun.elevation_deg=-10",
    "volumetric.jitter=none",
    "volumetric.blur=none",
    "volumetric.resolution_scale=1",
    "volumetric.shadow_contrast=0",
    "volumetric.light_samples=512",
    "atmosphere.haze=0.01",
];

/// `lights=[…]` for one light table each.
fn lights(list: &[String]) -> String {
    format!("lights=[{}]", list.join(", "))
}

fn point(position: Vec3, intensity_cd: f32) -> String {
    format!(
        "{{kind=\"point\", position={:?}, intensity_cd={intensity_cd}, range_m=300, color=[1, 1, 1]}}",
        position.to_array()
    )
}

/// A spot of 2·10⁶ cd: bright enough that its in-scatter sits well inside f16's normal
/// range (the march's target), where its relative precision is 5·10⁻⁴.
fn spot(position: Vec3, direction: Vec3, inner: f32, outer: f32) -> String {
    format!(
        "{{kind=\"spot\", position={:?}, direction={:?}, intensity_cd=2e6, range_m=300, inner_deg={inner}, outer_deg={outer}, color=[1, 1, 1]}}",
        position.to_array(),
        direction.to_array()
    )
}

/// Per-ray relative errors of the march's in-scatter against the quadrature, every
/// third pixel of a 96×54 frame (every pixel for a spot, whose cone fills less of it).
fn errors_against_quadrature(h: &mut Headless) -> Vec<f64> {
    h.render().unwrap();
    let raw = buffer(h, "inscatter_raw");
    let info = h.last.clone().unwrap();
    let c = Coefficients::from_settings(&h.renderer.settings.atmosphere);
    let light = LocalLight::from_settings(&h.renderer.settings.lights[0]);
    let origin = info.camera.position.as_dvec3();
    let max_d = h.renderer.settings.volumetric.max_distance as f64;
    let mut errors = Vec::new();
    let step = if light.kind == komorebi::settings::LightKind::Spot { 1 } else { 3 };
    for y in (0..raw.height).step_by(step) {
        for x in (0..raw.width).step_by(step) {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / raw.width as f32, (y as f32 + 0.5) / raw.height as f32);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = t[3] as f64;
            let s = if z >= info.camera.far as f64 * 0.999 { max_d } else { (z * ray.length()).min(max_d) };
            let expect = inscatter_quadrature(&c, &light, origin, ray.normalize(), s, 40_000);
            let got = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            // Values deep in f16's subnormals (the target's format) have no relative
            // precision left: rays that graze a spot's cone.
            if expect.min_element() > 1e-6 {
                errors.push(((got - expect).abs() / expect).max_element());
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    errors
}

fn median_p95(errors: &[f64]) -> (f64, f64) {
    (errors[errors.len() / 2], errors[errors.len() * 95 / 100])
}

#[test]
fn the_night_sky_adds_no_sunlight_to_the_medium() {
    let mut h = headless(&NIGHT_EXACT, 48, 27);
    h.render().unwrap();
    let raw = buffer(&h, "inscatter_raw");
    assert!(raw.data.chunks_exact(4).all(|t| t[..3] == [0.0; 3]), "the tests below see the lights alone");
}

/// #18: a point light's single scattering per pixel against the f64 quadrature of
/// ∫ σs·p·I/d²·exp(−σt·(t + d)) dt: a light in view, and one 0.2 m from the camera's
/// central ray, where the 1/d² peak is sharpest.
#[test]
fn a_point_light_matches_the_f64_quadrature_even_beside_the_ray() {
    let h = headless(&NIGHT_EXACT, 16, 9);
    let info = h.renderer.frame_info();
    let (eye, forward) = (info.camera.position, info.camera.forward());
    let side = forward.cross(Vec3::Y).normalize();
    for (what, position) in
        [("in view", Vec3::new(1.5, 3.0, 6.0)), ("0.2 m from the central ray", eye + forward * 12.0 + side * 0.2)]
    {
        let l = lights(&[point(position, 50_000.0)]);
        let mut h = headless(&[&NIGHT_EXACT[..], &[l.as_str()]].concat(), 96, 54);
        let errors = errors_against_quadrature(&mut h);
        let (median, p95) = median_p95(&errors);
        println!("point light {what}: median {median:.2e}, 95th percentile {p95:.2e} over {} rays", errors.len());
        assert!(errors.len() > 400, "{what}: {} rays", errors.len());
        assert!(median < 0.01 && p95 < 0.03, "{what}: median {median}, 95th percentile {p95}");
    }
}

/// #18: a spot's scattering against the same quadrature (its cone in the reference), and
/// no light at all on rays that never enter the cone.
#[test]
fn a_spot_lights_the_medium_inside_its_cone_and_nowhere_else() {
    let position = Vec3::new(0.5, 4.0, 10.0);
    let axis = Vec3::new(0.1, -1.0, -0.6).normalize();
    let l = lights(&[spot(position, axis, 20.0, 30.0)]);
    let mut h = headless(&[&NIGHT_EXACT[..], &[l.as_str()]].concat(), 96, 54);
    let errors = errors_against_quadrature(&mut h);
    let (median, p95) = median_p95(&errors);
    println!("spot: median {median:.2e}, 95th percentile {p95:.2e} over {} lit rays", errors.len());
    assert!(median < 0.01 && p95 < 0.03, "median {median}, 95th percentile {p95}");
    // Rays that stay outside the outer cone by a margin, checked densely on the CPU.
    let raw = buffer(&h, "inscatter_raw");
    let info = h.last.clone().unwrap();
    let light = LocalLight::from_settings(&h.renderer.settings.lights[0]);
    let outer = (30.0f64 + 1.0).to_radians().cos();
    let (mut dark, mut outside) = (0, 0);
    for y in 0..raw.height {
        for x in 0..raw.width {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / raw.width as f32, (y as f32 + 0.5) / raw.height as f32);
            let dir = info.camera.ray_dir(uv).normalize().as_dvec3();
            let s = (t[3] as f64 * info.camera.ray_dir(uv).length() as f64).min(150.0);
            let enters = (0..2000).any(|i| {
                let p = info.camera.position.as_dvec3() + dir * (s * i as f64 / 2000.0);
                (p - light.position).normalize().dot(light.axis) > outer
            });
            if !enters {
                outside += 1;
                dark += (t[..3] == [0.0; 3]) as u32;
            }
        }
    }
    println!("{outside} rays never enter the cone; {dark} of them got no light");
    assert!(outside > 500 && dark == outside, "{} of {outside} rays outside the cone got light", outside - dark);
}

/// #18: the spot's cone on the ground, read off the GPU as the ratio of the spot's image
/// to that of a point light at the same place (everything else cancels), against the CPU
/// cone function: 0 outside the outer angle, 1 inside the inner, smoothstep between.
#[test]
fn the_spots_cone_on_the_ground_matches_its_cpu_function() {
    let position = Vec3::new(0.0, 5.0, 8.0);
    let axis = Vec3::new(0.0, -1.0, -0.3).normalize();
    let base = ["scene.kind=open", "technique=none", "sun.elevation_deg=-10", "shading.ambient=0"];
    let image = |light: String| {
        let l = lights(&[light]);
        let mut h = headless(&[&base[..], &[l.as_str()]].concat(), 160, 90);
        h.render().unwrap();
        (h.read_hdr(), h.read_linear_depth(), h.last.clone().unwrap())
    };
    let (spot_img, depth, info) = image(spot(position, axis, 25.0, 35.0));
    let (point_img, _, _) = image(point(position, 2e6));
    let cone = LocalLight::from_settings(&komorebi::settings::LightSettings {
        kind: komorebi::settings::LightKind::Spot,
        position: position.to_array(),
        direction: axis.to_array(),
        inner_deg: 25.0,
        outer_deg: 35.0,
        ..Default::default()
    });
    let (mut worst, mut inside, mut outside, mut between) = (0.0f64, 0, 0, 0);
    for y in 0..90 {
        for x in 0..160 {
            let z = depth.at(x, y)[0];
            let lit = luminance(point_img.at(x, y)) as f64;
            if z >= info.camera.far * 0.999 || lit < 1e-4 {
                continue;
            }
            let uv = Vec2::new((x as f32 + 0.5) / 160.0, (y as f32 + 0.5) / 90.0);
            let ground = info.camera.position + info.camera.ray_dir(uv) * z;
            let expect = cone.cone((ground.as_dvec3() - cone.position).normalize());
            let got = luminance(spot_img.at(x, y)) as f64 / lit;
            worst = worst.max((got - expect).abs());
            match expect {
                1.0 => inside += 1,
                0.0 => {
                    outside += 1;
                    assert_eq!(luminance(spot_img.at(x, y)), 0.0, "light outside the outer cone at ({x}, {y})");
                }
                _ => between += 1,
            }
        }
    }
    println!(
        "cone on the ground: {inside} px inside, {between} between, {outside} outside; worst |GPU − CPU| {worst:.2e}"
    );
    assert!(inside > 100 && between > 100 && outside > 1000, "{inside} {between} {outside}");
    assert!(worst < 0.02, "the GPU's cone departs from the CPU's by {worst}");
}

/// #18: with temporal accumulation, once converged, a light 0.2 m from the central ray
/// (where the 1/d² peak is sharpest) does not flicker on screen: no pixel of the
/// displayed frame changes by a level from one frame to the next, as with a light far
/// from every ray. The in-scatter's own relative change is printed for both: the
/// equiangular samples take the 1/d² peak out, the phase function's forward peak stays.
#[test]
fn a_light_beside_the_ray_flickers_no_more_than_one_far_away() {
    let h = headless(&["scene.kind=open"], 16, 9);
    let info = h.renderer.frame_info();
    let (eye, forward) = (info.camera.position, info.camera.forward());
    let side = forward.cross(Vec3::Y).normalize();
    let flicker = |position: Vec3| {
        let l = lights(&[point(position, 50_000.0)]);
        let o = ["scene.kind=open", "technique=volumetric", "sun.elevation_deg=-10", "volumetric.temporal=true", &l];
        let mut h = headless(&o, 96, 54);
        h.render_frames(24).unwrap();
        let (a, a_ldr) = (buffer(&h, "inscatter"), h.read_ldr());
        h.render_frames(1).unwrap();
        let (b, b_ldr) = (buffer(&h, "inscatter"), h.read_ldr());
        let change: f32 = a.data.iter().zip(&b.data).map(|(x, y)| (x - y).abs()).sum();
        let total: f32 = a.data.iter().sum();
        let levels = a_ldr.data.iter().zip(&b_ldr.data).map(|(x, y)| (x - y).abs() * 255.0).fold(0.0f32, f32::max);
        (change / total, levels, total)
    };
    let (near, near_levels, near_total) = flicker(eye + forward * 12.0 + side * 0.2);
    let (far, far_levels, far_total) = flicker(eye + forward * 40.0 + side * 15.0 + Vec3::Y * 6.0);
    println!(
        "frame-to-frame change of the in-scatter: light 0.2 m from the ray {near:.2e}, far from it {far:.2e}; \
         largest change on screen {near_levels:.2} and {far_levels:.2} levels of 255"
    );
    assert!(near_total > 0.0 && far_total > 0.0, "both lights scatter");
    // One level is a value on a rounding boundary; more would be visible flicker.
    assert!(near_levels <= 1.001 && far_levels <= 1.001, "flicker on screen: {near_levels} and {far_levels} levels");
    assert!(near < 1e-3, "the in-scatter beside the light changes by {near} per frame");
}

/// #18: no NaN or Inf with a light inside a wall, at the camera, with zero intensity, and
/// with eight lights, in every buffer of every technique.
#[test]
fn no_nan_or_inf_with_lights_in_odd_places() {
    let base = Headless::new(&settings(&["scene.kind=window"]), 16, 9).unwrap();
    let eye = base.renderer.frame_info().camera.position;
    drop(base);
    let eight: Vec<String> = (0..8)
        .map(|i| {
            if i % 2 == 0 {
                point(Vec3::new(i as f32 - 4.0, 2.0, 0.0), 500.0)
            } else {
                spot(Vec3::new(0.0, 2.5, i as f32), Vec3::NEG_Y, 10.0, 30.0)
            }
        })
        .collect();
    let cases = [
        // Inside the north wall (its inner face at z = 4, 0.3 m thick), beside the window.
        lights(&[point(Vec3::new(3.0, 1.0, 3.85), 1e5)]),
        lights(&[point(eye, 1e5), spot(eye, Vec3::Z, 5.0, 10.0)]),
        lights(&[point(Vec3::new(0.0, 2.0, 0.0), 0.0)]),
        lights(&eight),
    ];
    for technique in techniques() {
        for case in &cases {
            let t = format!("technique={technique}");
            let o = ["scene.kind=window", "shadow.resolution=512", "sun.elevation_deg=30", t.as_str(), case.as_str()];
            let mut h = headless(&o, 48, 27);
            h.render().unwrap();
            for (name, texture) in h.renderer.buffers() {
                let img: Image = read_texture(&h.ctx.device, &h.ctx.queue, texture);
                assert!(all_finite(&img), "{technique} {case}: {name} has NaN or Inf");
            }
            assert!(all_finite(&h.read_hdr()), "{technique} {case}: the composited frame");
        }
    }
}
