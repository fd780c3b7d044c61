//! Local lights (#18): their single scattering against the f64 quadrature of
//! `atmosphere::local_light`, the spot's cone on the ground against its CPU function,
//! flicker near a light, and no NaN or Inf in odd places.

mod common;

use common::*;
use glam::{DVec3, Vec2, Vec3};
use komorebi::atmosphere::local_light::{inscatter_quadrature, inscatter_quadrature_visible, LocalLight};
use komorebi::atmosphere::Coefficients;
use komorebi::gpu::readback::{read_texture, Image};
use komorebi::headless::Headless;
use komorebi::scene::window_room::{ROOM_MIN, WALL, WINDOW_X, WINDOW_Y};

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

/// The same light table with a shadow map.
fn shadowed(light: &str) -> String {
    format!("{}, shadows=true}}", light.trim_end_matches('}'))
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
/// from every ray. Beneath the accumulation, each frame's own march (its jitter advanced)
/// changes no more beside the light than far from it: the equiangular samples take the
/// 1/d² peak out (evenly spaced samples make the near light's frames 3× as noisy as the
/// far one's). The accumulated in-scatter's relative change is printed for both.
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
        let (a, a_ldr, a_raw) = (buffer(&h, "inscatter"), h.read_ldr(), buffer(&h, "inscatter_raw"));
        h.render_frames(1).unwrap();
        let (b, b_ldr, b_raw) = (buffer(&h, "inscatter"), h.read_ldr(), buffer(&h, "inscatter_raw"));
        let change: f32 = a.data.iter().zip(&b.data).map(|(x, y)| (x - y).abs()).sum();
        let total: f32 = a.data.iter().sum();
        let levels = a_ldr.data.iter().zip(&b_ldr.data).map(|(x, y)| (x - y).abs() * 255.0).fold(0.0f32, f32::max);
        // The raw march's colour channels (alpha holds depth).
        let rgb = |img: &komorebi::gpu::readback::Image| -> Vec<f32> {
            img.data.chunks(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
        };
        let (ra, rb) = (rgb(&a_raw), rgb(&b_raw));
        let raw = ra.iter().zip(&rb).map(|(x, y)| (x - y).abs()).sum::<f32>() / ra.iter().sum::<f32>();
        (change / total, levels, total, raw)
    };
    let (near, near_levels, near_total, near_raw) = flicker(eye + forward * 12.0 + side * 0.2);
    let (far, far_levels, far_total, far_raw) = flicker(eye + forward * 40.0 + side * 15.0 + Vec3::Y * 6.0);
    println!(
        "frame-to-frame change of the in-scatter: light 0.2 m from the ray {near:.2e}, far from it {far:.2e}; \
         of each frame's own march {near_raw:.3} and {far_raw:.3}; \
         largest change on screen {near_levels:.2} and {far_levels:.2} levels of 255"
    );
    assert!(near_total > 0.0 && far_total > 0.0, "both lights scatter");
    // One level is a value on a rounding boundary; more would be visible flicker.
    assert!(near_levels <= 1.001 && far_levels <= 1.001, "flicker on screen: {near_levels} and {far_levels} levels");
    assert!(near < 1e-3, "the in-scatter beside the light changes by {near} per frame");
    assert!(
        near_raw <= 1.5 * far_raw,
        "each frame's march beside the light changes by {near_raw}, far from it {far_raw}"
    );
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
                shadowed(&spot(Vec3::new(0.0, 2.5, i as f32), Vec3::NEG_Y, 10.0, 30.0))
            }
        })
        .collect();
    let cases = [
        // Inside the north wall (its inner face at z = 4, 0.3 m thick), beside the window.
        lights(&[point(Vec3::new(3.0, 1.0, 3.85), 1e5)]),
        lights(&[point(eye, 1e5), shadowed(&spot(eye, Vec3::Z, 5.0, 10.0))]),
        // A shadowed spot inside the wall, looking into the room through the wall's inside.
        lights(&[shadowed(&spot(Vec3::new(3.0, 1.0, 3.85), Vec3::Z, 20.0, 40.0))]),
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

/// Whether the segment from `p` to `light` gets through a wall slab (`axis` 0 for x, 2
/// for z, between `slab.0` and `slab.1`) by its rectangular opening, `u` and `v` the
/// opening's ranges in the other two axes (x or z, then y), shrunk by `margin` metres (a
/// negative margin grows it). A segment that does not cross the slab gets through.
fn through_opening(
    p: Vec3,
    light: Vec3,
    axis: usize,
    slab: (f32, f32),
    u: (f32, f32),
    v: (f32, f32),
    margin: f32,
) -> bool {
    let other = 2 - axis;
    [slab.0, slab.1].iter().all(|&c| {
        let (a, b) = (p[axis] - c, light[axis] - c);
        if a * b > 0.0 {
            return true;
        }
        let x = p + (light - p) * (a / (a - b));
        let inside = |w: f32, r: (f32, f32)| w > r.0 + margin && w < r.1 - margin;
        inside(x[other], u) && inside(x.y, v)
    })
}

/// Whether a point inside the window room sees a light outside it through the window.
fn through_window(p: Vec3, light: Vec3, margin: f32) -> bool {
    let slab = (ROOM_MIN.z - WALL, ROOM_MIN.z);
    through_opening(p, light, 2, slab, WINDOW_X, WINDOW_Y, margin)
}

/// The share of a light that reaches each pixel's surface, from three forward-shaded
/// frames (`technique=none`, no ambient): without the light, with it unshadowed, with it
/// shadowed. Pixels the unshadowed light adds under 1% to are left out (`None`). Returns
/// the shares, the world position per pixel, and the size.
fn light_share(base: &[&str], light: &str, w: u32, h: u32) -> (Vec<Option<f32>>, Vec<Vec3>) {
    let frame = |extra: Option<String>| {
        let l = extra.map(|l| lights(&[l]));
        let o: Vec<&str> = base.iter().copied().chain(l.as_deref()).collect();
        let mut hl = headless(&o, w, h);
        hl.render().unwrap();
        (hl.read_hdr(), hl.read_linear_depth(), hl.last.clone().unwrap())
    };
    let (dark, depth, info) = frame(None);
    let (open, _, _) = frame(Some(light.to_string()));
    let (shut, _, _) = frame(Some(shadowed(light)));
    let mut shares = Vec::new();
    let mut points = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
            points.push(info.camera.position + info.camera.ray_dir(uv) * depth.at(x, y)[0]);
            let (d, o, s) = (luminance(dark.at(x, y)), luminance(open.at(x, y)), luminance(shut.at(x, y)));
            shares.push((o - d > 0.01 * o.max(1e-6) && o > 1e-4).then(|| (s - d) / (o - d)));
        }
    }
    (shares, points)
}

const NIGHT_SURFACES: [&str; 4] =
    ["technique=none", "sun.elevation_deg=-10", "shading.ambient=0", "shadow.light_resolution=1024"];

/// #18, shadow acne: a shadowed spot grazing open ground (nothing to cast a shadow) at
/// 8° must light it exactly as the unshadowed spot does, near it and 30 m away, where
/// a perspective map's texels are widest and a bias too small shows as acne.
#[test]
fn a_shadowed_spot_grazing_open_ground_shows_no_acne() {
    let light = spot(Vec3::new(0.0, 1.5, 12.0), Vec3::new(0.0, -0.14, -1.0).normalize(), 20.0, 30.0);
    let camera = ["camera.position=[2, 2.5, 16]", "camera.target=[0, 0, -6]"];
    let base: Vec<&str> = ["scene.kind=open"].iter().chain(&NIGHT_SURFACES).chain(&camera).copied().collect();
    let (shares, _) = light_share(&base, &light, 160, 90);
    let lit: Vec<f32> = shares.iter().flatten().copied().collect();
    let worst = lit.iter().copied().fold(1.0f32, f32::min);
    let dimmed = lit.iter().filter(|&&v| v < 0.98).count();
    println!("grazing spot on open ground: {} lit pixels, least share {worst:.4}, {dimmed} below 0.98", lit.len());
    assert!(lit.len() > 1000, "{} lit pixels", lit.len());
    assert_eq!(dimmed, 0, "acne: {dimmed} pixels of open ground dimmed by the light's own map (least share {worst})");
}

/// A glTF scene in its own temporary directory: open ground with a board 2 cm thick,
/// 2 m wide and 1.5 m tall standing on it across z = 0: a thin caster touching its
/// receiver, where a receiver bias as large as the board is thick lets light through.
fn board_scene() -> std::path::PathBuf {
    use komorebi::scene::{layer, Mesh, Scene};
    let mut m = Mesh::default();
    m.add_box(Vec3::new(-30.0, -0.1, -30.0), Vec3::new(30.0, 0.0, 30.0), 1.0, layer::GRASS);
    m.add_box(Vec3::new(-1.0, 0.0, -BOARD_M / 2.0), Vec3::new(1.0, 1.5, BOARD_M / 2.0), 1.0, layer::WALL);
    let scene = Scene {
        kind: komorebi::settings::SceneKind::Open,
        bounds: m.bounds(),
        casters: m.bounds(),
        opaque: m,
        foliage: Mesh::default(),
        capsules: Vec::new(),
        material_layers: Vec::new(),
    };
    let camera = komorebi::scene::Camera::from_settings(&settings(&[]).camera, 160, 90);
    let dir = std::env::temp_dir().join(format!("komorebi-lights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("board.glb");
    std::fs::write(&path, komorebi::scene::gltf_export::to_glb(&scene, &camera)).unwrap();
    path
}

/// The board's thickness, metres.
const BOARD_M: f32 = 0.02;

/// #18, peter-panning: a shadowed spot 8 m in front of a thin board standing on open
/// ground, 1 m up, throws the board's shadow on the ground behind it. The shadow must
/// start right at the board: ground points a CPU ray test puts in shadow by 4 cm or more
/// (4 texels of the map there) get none of the light, within 25 cm of the board as
/// everywhere, and points it puts in the light by as much get all of it (no acne).
/// Biases of 16 texels fail it.
#[test]
fn a_shadowed_spots_shadow_of_a_thin_board_starts_at_the_board() {
    let path = board_scene();
    let scene = format!("scene.path={}", path.display());
    let position = Vec3::new(0.3, 1.0, 8.0);
    let light = spot(position, Vec3::new(0.0, -0.12, -1.0).normalize(), 25.0, 35.0);
    let view = ["scene.kind=gltf", scene.as_str(), "camera.position=[1.8, 1.6, -3]", "camera.target=[0, 0, -0.5]"];
    let base: Vec<&str> = view.iter().chain(&NIGHT_SURFACES).copied().collect();
    let (shares, points) = light_share(&base, &light, 160, 90);
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    let behind = |p: Vec3, margin: f32| {
        // Where the segment to the light crosses the board's front face, z = +BOARD_M/2.
        let a = (BOARD_M / 2.0 - p.z) / (position.z - p.z);
        let x = p + (position - p) * a;
        p.z < -BOARD_M / 2.0 && x.x > -1.0 + margin && x.x < 1.0 - margin && x.y < 1.5 - margin
    };
    let (mut lit, mut dark, mut at_board) = (Vec::new(), Vec::new(), Vec::new());
    for (share, p) in shares.iter().zip(&points) {
        let Some(share) = share.filter(|_| p.y.abs() < 0.005) else { continue };
        if behind(*p, 0.04) {
            dark.push(share);
            if p.z > -0.25 {
                at_board.push(share);
            }
        } else if !behind(*p, -0.04) {
            lit.push(share);
        }
    }
    let least_lit = lit.iter().copied().fold(1.0f32, f32::min);
    let most_dark = dark.iter().copied().fold(0.0f32, f32::max);
    let most_at_board = at_board.iter().copied().fold(0.0f32, f32::max);
    println!(
        "board: {} lit ground pixels (least share {least_lit:.3}), {} shadowed (most {most_dark:.3}), {} of them within 25 cm of the board (most {most_at_board:.3})",
        lit.len(),
        dark.len(),
        at_board.len()
    );
    assert!(
        lit.len() > 200 && dark.len() > 200 && at_board.len() > 20,
        "{} {} {}",
        lit.len(),
        dark.len(),
        at_board.len()
    );
    assert!(most_at_board < 0.02, "peter-panning: light under the board's shadow by the board ({most_at_board})");
    assert!(most_dark < 0.02, "light in the board's shadow ({most_dark})");
    assert!(least_lit > 0.98, "acne: the lit ground dimmed to {least_lit}");
}

/// #18: a shadowed spot outside the window room shines in through its window. Per pixel,
/// the march's in-scatter against the f64 quadrature with a CPU shadow ray test (the
/// segment to the light through the window's opening): it matches where the air is lit,
/// and rays a grown opening still leaves wholly in shadow get no light at all.
#[test]
fn a_shadowed_spot_through_the_window_lights_the_air_the_cpu_ray_test_lights() {
    let position = Vec3::new(0.5, 4.0, -4.0);
    let light_table = shadowed(&spot(position, Vec3::new(0.0, -0.3, 1.0).normalize(), 15.0, 25.0));
    let l = lights(&[light_table]);
    // From under the ceiling, above the beam, looking down into it and up out of it.
    let view = ["scene.kind=window", "camera.position=[-1, 4.2, 20]", "camera.target=[0.5, 2.4, 4]", l.as_str()];
    let o: Vec<&str> = NIGHT_EXACT.iter().copied().filter(|o| !o.starts_with("scene.")).chain(view).collect();
    let mut h = headless(&o, 96, 54);
    h.render().unwrap();
    let raw = buffer(&h, "inscatter_raw");
    let info = h.last.clone().unwrap();
    let c = Coefficients::from_settings(&h.renderer.settings.atmosphere);
    let light = LocalLight::from_settings(&h.renderer.settings.lights[0]);
    let origin = info.camera.position.as_dvec3();
    let (mut errors, mut lit_sum, mut dark_rays, mut dark_light) = (Vec::new(), 0.0, 0, 0.0f64);
    for y in 0..raw.height {
        for x in 0..raw.width {
            let t = raw.at(x, y);
            let uv = Vec2::new((x as f32 + 0.5) / raw.width as f32, (y as f32 + 0.5) / raw.height as f32);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let s = t[3] as f64 * ray.length();
            let (dir, got) = (ray.normalize(), DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64));
            let quadrature = |margin: f32| {
                let seen = |p: DVec3| through_window(p.as_vec3(), position, margin) as u8 as f64;
                inscatter_quadrature_visible(&c, &light, origin, dir, s, 8000, seen)
            };
            let expect = quadrature(0.0);
            if quadrature(-0.05) == DVec3::ZERO {
                dark_rays += 1;
                dark_light = dark_light.max(got.max_element());
            } else if expect.min_element() > 1e-3 {
                errors.push(((got - expect).abs() / expect).max_element());
                lit_sum += expect.y;
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let (median, p95) = median_p95(&errors);
    let mean_lit = lit_sum / errors.len().max(1) as f64;
    println!(
        "window: {} lit rays, median {median:.2e}, 95th percentile {p95:.2e} (mean in-scatter {mean_lit:.3});          {dark_rays} rays in shadow, most light on one {dark_light:.2e}",
        errors.len()
    );
    assert!(errors.len() > 300 && dark_rays > 300, "{} lit and {dark_rays} shadowed rays", errors.len());
    assert!(median < 0.02 && p95 < 0.1, "median {median}, 95th percentile {p95}");
    assert!(dark_light < 1e-4 * mean_lit, "light leaks into shadowed air: {dark_light} against {mean_lit}");
}

/// #18: the froxel grid adds a point light's single scattering too: per pixel, its
/// in-scatter against the same f64 quadrature, on a grid as fine as the frame (each cell
/// is evaluated at its centre, so a coarse grid blurs the light's 1/d² peak), to the
/// march's tolerance.
#[test]
fn the_froxel_grid_scatters_a_point_light_like_the_quadrature() {
    let l = lights(&[point(Vec3::new(1.5, 3.0, 6.0), 50_000.0)]);
    let o = [
        "scene.kind=open",
        "technique=froxel",
        "sun.elevation_deg=-10",
        "atmosphere.haze=0.01",
        "froxel.grid=[96, 54, 128]",
        "froxel.temporal=false",
        "volumetric.shadow_contrast=0",
        l.as_str(),
    ];
    let mut h = headless(&o, 96, 54);
    h.renderer.capture_buffers = true;
    h.render().unwrap();
    let added = buffer(&h, "inscatter");
    let depth = h.read_linear_depth();
    let info = h.last.clone().unwrap();
    let c = Coefficients::from_settings(&h.renderer.settings.atmosphere);
    let light = LocalLight::from_settings(&h.renderer.settings.lights[0]);
    let st = &h.renderer.settings;
    let reach = if st.froxel.max_distance > 0.0 { st.froxel.max_distance } else { st.volumetric.max_distance } as f64;
    let mut errors = Vec::new();
    for y in (0..54).step_by(2) {
        for x in (0..96).step_by(2) {
            let uv = Vec2::new((x as f32 + 0.5) / 96.0, (y as f32 + 0.5) / 54.0);
            let ray = info.camera.ray_dir(uv).as_dvec3();
            let z = depth.at(x, y)[0] as f64;
            let s = (z * ray.length()).min(reach);
            let expect = inscatter_quadrature(&c, &light, info.camera.position.as_dvec3(), ray.normalize(), s, 20_000);
            let t = added.at(x, y);
            let got = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            if expect.min_element() > 1e-4 {
                errors.push(((got - expect).abs() / expect).max_element());
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let (median, p95) = median_p95(&errors);
    println!("froxel point light: median {median:.2e}, 95th percentile {p95:.2e} over {} rays", errors.len());
    assert!(errors.len() > 300, "{} rays", errors.len());
    assert!(median < 0.01 && p95 < 0.03, "median {median}, 95th percentile {p95}");
}

/// The light a radial-blur frame's local lights added to its loop (`radial_blur`, before
/// the Gaussian): the frame with them less the frame without, which holds the night
/// sky's own streaks.
fn radial_lights_added(base: &[&str], light_list: &str, w: u32, h: u32) -> (Image, Headless) {
    let render = |extra: &[&str]| {
        let o: Vec<&str> = base.iter().chain(extra).copied().collect();
        let mut hl = headless(&o, w, h);
        hl.render().unwrap();
        (buffer(&hl, "radial_blur"), hl)
    };
    let (without, _) = render(&[]);
    let (mut with, hl) = render(&[light_list]);
    for (a, b) in with.data.iter_mut().zip(&without.data) {
        *a -= b;
    }
    (with, hl)
}

const NIGHT_RADIAL: [&str; 4] =
    ["technique=radial-blur", "sun.elevation_deg=-10", "radial.gauss=false", "atmosphere.haze=0.01"];

/// #18: radial blur streaks a local light on screen toward its screen position, over
/// its own glow: the GPU's loop against the f64 reference of the same algorithm
/// (`shafts::reference::light_streaks`), from the same glow and the frame's depth. The
/// glows sit where the camera's basis projects the lights, and the streaks centre there.
#[test]
fn radial_blur_streaks_a_light_on_screen_like_its_cpu_reference() {
    use komorebi::shafts::reference::{light_streaks, ImageF64, RadialBlurParams};
    // A wide view, and a second light near its corner, where the projection stretches
    // the glow most: the loop's bound on the glow must hold there too.
    let base: Vec<&str> = ["scene.kind=open", "camera.fov_deg=100"].iter().chain(&NIGHT_RADIAL).copied().collect();
    let camera = headless(&base, 160, 90).renderer.frame_info().camera;
    let corner = camera.position + camera.ray_dir(Vec2::new(0.9, 0.12)).normalize() * 8.0;
    let l = lights(&[point(Vec3::new(1.5, 3.0, 6.0), 50_000.0), point(corner, 20_000.0)]);
    let (added, h) = radial_lights_added(&base, &l, 160, 90);
    let info = h.last.clone().unwrap();
    let s = &h.renderer.settings;
    let (glows, count) = komorebi::shafts::radial::light_glows(s, &info, (added.width, added.height));
    assert_eq!(count, 2, "both lights are on screen");
    // Where each light is on screen, from the camera's own basis, not its matrices.
    let screen = |p: Vec3| -> Vec2 {
        let c = &s.camera;
        let (eye, target) = (Vec3::from(c.position), Vec3::from(c.target));
        let forward = (target - eye).normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let (d, half) = (p - eye, (c.fov_deg.to_radians() * 0.5).tan());
        let z = d.dot(forward);
        let ndc = Vec2::new(d.dot(right) / (z * half * 160.0 / 90.0), d.dot(up) / (z * half));
        Vec2::new(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y)
    };
    let light_uvs: Vec<Vec2> = s.lights.iter().map(|l| screen(Vec3::from(l.position))).collect();
    for (g, uv) in glows[..2].iter().zip(&light_uvs) {
        let place = Vec2::new(g.place[0], g.place[1]);
        assert!((place - *uv).length() < 1e-4, "the glow is placed at {place}, the light projects to {uv}");
    }
    let depth = h.read_linear_depth();
    let depth64 = ImageF64 {
        width: depth.width as usize,
        height: depth.height as usize,
        channels: 1,
        data: (0..depth.height)
            .flat_map(|y| (0..depth.width).map(move |x| (x, y)))
            .map(|(x, y)| depth.at(x, y)[0] as f64)
            .collect(),
    };
    let r = &s.radial;
    let p = RadialBlurParams {
        sun_uv: [0.0; 2],
        samples: r.samples,
        density: r.density as f64,
        weight: r.weight as f64,
        decay: r.decay as f64,
        exposure: r.exposure as f64,
    };
    let cpu = light_streaks(added.width as usize, added.height as usize, &depth64, &info.camera, &glows[..2], &p);
    let peak = cpu.data.iter().copied().fold(0.0, f64::max);
    let mut errors = Vec::new();
    let (mut centroid, mut weight) = (Vec2::ZERO, 0.0f32);
    for y in 0..added.height {
        for x in 0..added.width {
            let (g, c) = (added.at(x, y), cpu.at(x as usize, y as usize));
            let (gl, cl) = (luminance(g) as f64, 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]);
            if cl > 1e-3 * peak {
                errors.push((gl - cl).abs() / cl);
            }
            let at = Vec2::new((x as f32 + 0.5) / added.width as f32, (y as f32 + 0.5) / added.height as f32);
            if (at - light_uvs[0]).length() < 0.2 {
                centroid += at * luminance(g);
                weight += luminance(g);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let (median, p95) = median_p95(&errors);
    let centroid = centroid / weight;
    let light_uv = light_uvs[0];
    println!(
        "radial lights: median {median:.2e}, 95th percentile {p95:.2e} over {} texels; centroid {centroid:?}, light at {light_uv:?}",
        errors.len()
    );
    assert!(peak > 0.01 && errors.len() > 200, "peak {peak}, {} texels", errors.len());
    assert!(median < 0.01 && p95 < 0.05, "median {median}, 95th percentile {p95}");
    assert!((centroid - light_uv).length() < 0.05, "the streaks centre on {centroid}, the light is at {light_uv}");
}

/// #18: only a light the eye sees streaks: nothing from a lantern behind the window room's
/// solid north wall, nor from a spot shining away from the eye, while the same lantern
/// seen through the window and a spot shining at the eye do streak.
#[test]
fn radial_blur_streaks_only_lights_the_eye_sees() {
    let base: Vec<&str> = ["scene.kind=window"].iter().chain(&NIGHT_RADIAL).copied().collect();
    let most = |list: String| {
        let (added, _) = radial_lights_added(&base, &list, 96, 54);
        added.data.chunks_exact(4).map(luminance).fold(0.0f32, f32::max)
    };
    let eye = headless(&["scene.kind=window"], 16, 9).renderer.frame_info().camera.position;
    let (behind_wall, through_window) = (Vec3::new(3.5, 2.5, 1.0), Vec3::new(0.0, 2.5, 1.0));
    let cases = [
        ("lantern behind the wall", point(behind_wall, 5e4), false),
        ("lantern through the window", point(through_window, 5e4), true),
        ("spot through the window, away from the eye", spot(through_window, Vec3::NEG_Z, 20.0, 30.0), false),
        (
            "spot through the window, at the eye",
            spot(through_window, (eye - through_window).normalize(), 20.0, 30.0),
            true,
        ),
    ];
    for (what, light, streaks) in cases {
        let m = most(lights(&[light]));
        println!("{what}: brightest added texel {m:.3e}");
        if streaks {
            assert!(m > 1e-2, "{what}: no streaks ({m})");
        } else {
            assert_eq!(m, 0.0, "{what}: streaks where the eye cannot see the light");
        }
    }
}

/// With lights, the temporal accumulation's first frame is the single frame: the sun's
/// part of each frame is clamped before the lights' light is added. The accumulation of
/// the signed sun (which `shadow_contrast` makes negative in shadowed air) took the
/// lamp's light under the canopy with it.
#[test]
fn a_lamp_under_the_canopy_keeps_its_light_in_the_accumulation() {
    let h = headless(&[], 16, 9);
    let info = h.renderer.frame_info();
    let lamp = info.camera.position + info.camera.forward() * 10.0 + Vec3::Y * 0.5;
    let l = lights(&[point(lamp, 200_000.0)]);
    let added = |temporal: &str| {
        let o = [
            "technique=volumetric",
            "volumetric.blur=none",
            "volumetric.resolution_scale=1",
            "scene.leaves_per_tree=600",
            temporal,
            &l,
        ];
        let mut h = headless(&o, 96, 54);
        h.render().unwrap();
        buffer(&h, "inscatter")
    };
    let (single, first) = (added("volumetric.temporal=false"), added("volumetric.temporal=true"));
    let brightest = single.data.iter().fold(0.0f32, |m, x| m.max(*x));
    let worst = single.data.iter().zip(&first.data).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    println!("in-scatter: brightest {brightest:.3e}, largest difference of the first accumulated frame {worst:.2e}");
    assert!(brightest > 0.0, "the lamp and the sun light the air");
    assert!(
        worst <= 1e-6 * brightest,
        "the first accumulated frame differs by {worst:.2e} (brightest {brightest:.3e})"
    );
}
