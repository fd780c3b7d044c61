//! The sun as a disk (#14), measured on the `pinhole` scene: six square holes in a thin
//! plate 10 m up, each a pinhole camera whose sunfleck is the hole convolved with the
//! sun's projected disk. Each fleck is rendered from straight above with a 4096² shadow
//! map fitted tightly around it (`shadow.max_distance = 5`), its ground positions
//! rebuilt from depth, and its `sun_visibility` compared with the exact convolution's
//! moments (src/scene/sunfleck.rs) and with an f64 Monte Carlo ray cast over the disk.

mod common;

use common::*;
use glam::{DVec2, DVec3, Vec2};
use komorebi::headless::Headless;
use komorebi::scene::pinhole::{ray_passes, HOLE_SIDE, HOLE_X};
use komorebi::scene::sun::Eclipse;
use komorebi::scene::sunfleck::{Fleck, SunDisk};

const HEIGHT: f64 = 10.0;
const SIZE: u32 = 160;
/// The camera's height above the ground: high enough that the 5 m view slice the
/// shadow map is fitted to stays about as wide as the window.
const CAMERA_HEIGHT: f64 = 4.5;

/// A ground sample: (x, z) metres, sun visibility, ground area metres².
type Sample = (DVec2, f64, f64);

fn sun(elevation_deg: f64, eclipse: f64) -> SunDisk {
    let e = elevation_deg.to_radians();
    SunDisk {
        to_sun: DVec3::new(0.0, e.sin(), -e.cos()).normalize(),
        angular_diameter: 0.53f64.to_radians(),
        eclipse: Eclipse { magnitude: eclipse, angle_deg: 45.0 },
    }
}

/// Where hole `i`'s fleck falls (the sun is due north): H·cot β south of the hole.
fn fleck_centre(i: usize, elevation_deg: f64) -> DVec2 {
    DVec2::new(HOLE_X[i] as f64, HEIGHT / elevation_deg.to_radians().tan())
}

/// The side of a square window that holds hole `i`'s whole fleck, with a margin.
fn window_for(i: usize, elevation_deg: f64) -> f64 {
    let b = HEIGHT / elevation_deg.to_radians().sin() * 0.53f64.to_radians();
    1.4 * (HOLE_SIDE[i] as f64 + b / elevation_deg.to_radians().sin())
}

fn overrides(elevation_deg: f64, centre: DVec2, window: f64, extra: &[String]) -> Vec<String> {
    let fov = 2.0 * (0.5 * window / CAMERA_HEIGHT).atan().to_degrees();
    let mut o = vec![
        "scene.kind=pinhole".to_string(),
        "technique=none".into(),
        "shadow.resolution=4096".into(),
        "shadow.max_distance=5".into(),
        "shadow.softness=sun_disk".into(),
        format!("sun.elevation_deg={elevation_deg}"),
        "sun.azimuth_deg=0".into(),
        format!("camera.fov_deg={}", fov.max(5.0)),
        format!("camera.position=[{}, {CAMERA_HEIGHT}, {}]", centre.x, centre.y),
        format!("camera.target=[{}, 0, {}]", centre.x, centre.y),
    ];
    o.extend_from_slice(extra);
    o
}

/// Renders the window and returns every ground pixel: its position rebuilt from linear
/// depth (paper eq (1)), its visibility, and its ground area from its neighbours'
/// positions.
fn shoot(h: &mut Headless, o: &[String]) -> Vec<Sample> {
    let s = komorebi::Settings::load(None, o).unwrap_or_else(|e| panic!("{e}"));
    h.set_settings(&s).unwrap();
    h.render().unwrap();
    let (vis, depth) = (h.read_sun_visibility(), h.read_linear_depth());
    assert!(all_finite(&vis) && vis.data.iter().all(|&v| (0.0..=1.0).contains(&v)), "visibility outside 0..1");
    let cam = h.renderer.frame_info().camera;
    let (w, ht) = (vis.width, vis.height);
    let ground = |x: u32, y: u32| {
        let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / ht as f32);
        (cam.position + cam.ray_dir(uv) * depth.at(x, y)[0]).as_dvec3()
    };
    let mut out = Vec::new();
    for y in 1..ht - 1 {
        for x in 1..w - 1 {
            let p = ground(x, y);
            assert!(p.y.abs() < 2e-3, "pixel {x},{y} is not on the ground: {p}");
            let dx = (ground(x + 1, y) - ground(x - 1, y)) * 0.5;
            let dy = (ground(x, y + 1) - ground(x, y - 1)) * 0.5;
            out.push((DVec2::new(p.x, p.z), vis.at(x, y)[0] as f64, dx.cross(dy).length()));
        }
    }
    out
}

fn headless_for(o: &[String]) -> Headless {
    let s = komorebi::Settings::load(None, o).unwrap_or_else(|e| panic!("{e}"));
    common::open(&s, SIZE, SIZE)
}

/// Width of the fully lit core along `u` through the fleck's centre: the run of 12.5 mm
/// bins around the centre whose mean visibility, over a band 3 cm wide, is at least
/// 0.98. Bins average out the kernel's per-pixel rotation, so one pixel whose blocker
/// search missed a thin sliver of blocked disk does not count as fully lit.
fn core_width(samples: &[Sample], centre: DVec2, u: DVec2) -> f64 {
    let across = DVec2::new(-u.y, u.x);
    let bin = 0.0125;
    let mut bins = std::collections::BTreeMap::<i64, (f64, f64)>::new();
    for (p, v, _) in samples {
        let d = *p - centre;
        if d.dot(across).abs() < 0.015 {
            let e = bins.entry((d.dot(u) / bin).round() as i64).or_default();
            e.0 += v;
            e.1 += 1.0;
        }
    }
    let lit = |k: i64| bins.get(&k).is_some_and(|(s, n)| s / n >= 0.98);
    if !lit(0) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0, 0);
    while lit(lo - 1) {
        lo -= 1;
    }
    while lit(hi + 1) {
        hi += 1;
    }
    (hi - lo + 1) as f64 * bin
}

/// The measured fleck's relative errors against the exact convolution.
struct Compared {
    flux: f64,
    across: f64,
    along: f64,
}

fn compare(measured: &Fleck, exact: &Fleck) -> Compared {
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    let (x, z) = (DVec2::X, DVec2::Y);
    Compared {
        flux: rel(measured.flux, exact.flux),
        across: rel(measured.variance_along(x).sqrt(), exact.variance_along(x).sqrt()),
        along: rel(measured.variance_along(z).sqrt(), exact.variance_along(z).sqrt()),
    }
}

/// Every hole at one sun elevation: flux, second moments, the small holes' ellipse,
/// the big hole's core, and the Monte Carlo reference at ~110 pixels per hole.
fn check_elevation(elevation_deg: f64) {
    let disk = sun(elevation_deg, 0.0);
    let (sin_b, alpha) = (elevation_deg.to_radians().sin(), disk.angular_diameter);
    let l_alpha = HEIGHT / sin_b * alpha;
    let mut h = headless_for(&overrides(elevation_deg, fleck_centre(0, elevation_deg), 1.0, &[]));
    let (mut mc_error, mut mc_points) = (0.0, 0usize);
    for i in 0..HOLE_X.len() {
        let (centre, window) = (fleck_centre(i, elevation_deg), window_for(i, elevation_deg));
        let samples = shoot(&mut h, &overrides(elevation_deg, centre, window, &[]));
        let measured = Fleck::measure(samples.iter().copied());
        let side = HOLE_SIDE[i] as f64;
        let exact = disk.square_gap_fleck(DVec2::new(HOLE_X[i] as f64, 0.0), side, HEIGHT, 20_000);
        let c = compare(&measured, &exact);
        println!(
            "β={elevation_deg:>2} hole {side:.2} m: flux {:.2e} vs {:.2e} ({:+.1}%), σ across {:.1}%, σ along {:.1}%",
            measured.flux,
            exact.flux,
            (measured.flux / exact.flux - 1.0) * 100.0,
            c.across * 100.0,
            c.along * 100.0
        );
        assert!(c.flux < 0.10, "β={elevation_deg} hole {side}: flux off by {:.1}%", c.flux * 100.0);
        assert!(c.across < 0.10 && c.along < 0.10, "β={elevation_deg} hole {side}: moments off");
        assert!(
            (measured.centroid - exact.centroid).length() < 0.1 * l_alpha,
            "β={elevation_deg} hole {side}: centroid"
        );
        if side < 0.25 * l_alpha {
            // Much smaller than Lα: the ellipse of the sun's image, b = Lα, a = Lα / sin β.
            let b = 4.0 * measured.variance_along(DVec2::X).sqrt();
            let a = 4.0 * measured.variance_along(DVec2::Y).sqrt();
            assert!((b / l_alpha - 1.0).abs() < 0.1, "β={elevation_deg} hole {side}: minor axis {b} vs Lα {l_alpha}");
            assert!((a / (l_alpha / sin_b) - 1.0).abs() < 0.1, "β={elevation_deg} hole {side}: major axis {a}");
        }
        if side >= 0.5 {
            // A gap much wider than Lα: a fully lit core G − Lα across.
            let core = core_width(&samples, exact.centroid, DVec2::X);
            let expected = side - l_alpha;
            println!("β={elevation_deg:>2} hole {side:.2} m: core {core:.3} m vs G − Lα = {expected:.3} m");
            assert!((core / expected - 1.0).abs() < 0.1, "β={elevation_deg}: core {core} vs {expected}");
        }
        // The Monte Carlo reference at every 1/110th of the window's pixels.
        let stride = samples.len() / 110;
        for (p, v, _) in samples.iter().step_by(stride) {
            let reference = disk.visibility(DVec3::new(p.x, 0.0, p.y), 2048, |q, d| ray_passes(q, d, HEIGHT));
            mc_error += (reference - v).abs();
            mc_points += 1;
        }
    }
    let mean = mc_error / mc_points as f64;
    println!("β={elevation_deg:>2}: mean |visibility − Monte Carlo| over {mc_points} points = {mean:.4}");
    assert!(mean < 0.05, "β={elevation_deg}: mean visibility error {mean}");
}

#[test]
fn pinhole_flecks_at_30_degrees_match_the_exact_convolution() {
    check_elevation(30.0);
}

#[test]
fn pinhole_flecks_at_60_degrees_match_the_exact_convolution() {
    check_elevation(60.0);
}

#[test]
fn pinhole_flecks_at_90_degrees_match_the_exact_convolution() {
    check_elevation(90.0);
}

#[test]
fn an_eclipse_turns_small_flecks_into_crescents() {
    // β = 60°: Lα = 10.7 cm. The 2 cm and 5 cm holes are small enough to image the disk.
    let el = 60.0;
    let eclipsed = sun(el, 0.6);
    let fraction = eclipsed.eclipse.visible_fraction();
    let mut h = headless_for(&overrides(el, fleck_centre(1, el), 1.0, &[]));
    for i in [1, 2] {
        let (centre, window) = (fleck_centre(i, el), window_for(i, el));
        let clear = Fleck::measure(shoot(&mut h, &overrides(el, centre, window, &[])).into_iter());
        let extra = ["sun.eclipse=0.6".to_string(), "sun.eclipse_angle_deg=45".into()];
        let crescent = Fleck::measure(shoot(&mut h, &overrides(el, centre, window, &extra)).into_iter());
        let side = HOLE_SIDE[i] as f64;
        let exact = eclipsed.square_gap_fleck(DVec2::new(HOLE_X[i] as f64, 0.0), side, HEIGHT, 50_000);
        let ratio = crescent.flux / clear.flux;
        println!("hole {side}: eclipsed flux ratio {ratio:.3} (visible fraction {fraction:.3})");
        assert!((ratio / fraction - 1.0).abs() < 0.1, "hole {side}: flux ratio {ratio} vs {fraction}");
        // The crescent's centroid moves away from the moon's side of the (inverted) image,
        // as far as the exact convolution says.
        let moved = crescent.centroid - clear.centroid;
        let expected = exact.centroid
            - sun(el, 0.0).square_gap_fleck(DVec2::new(HOLE_X[i] as f64, 0.0), side, HEIGHT, 50_000).centroid;
        println!("hole {side}: centroid moved {moved} (exact {expected})");
        assert!(moved.dot(expected) > 0.0, "hole {side}: centroid moved {moved}, toward the moon's side");
        assert!((moved - expected).length() < 0.25 * expected.length(), "hole {side}: moved {moved} vs {expected}");
    }
}

/// The sun disk in the sky and in the radial blur's occlusion image: the eclipse leaves
/// the visible fraction of their area, on the side away from the moon.
#[test]
fn the_sky_and_the_radial_blur_show_the_same_crescent() {
    let view = |eclipse: f64| {
        vec![
            "scene.kind=open".to_string(),
            "technique=radial-blur".into(),
            "sun.elevation_deg=30".into(),
            "sun.azimuth_deg=0".into(),
            "camera.position=[0, 1.7, 0]".into(),
            format!("camera.target=[0, {}, {}]", 1.7 + 30f64.to_radians().sin(), -30f64.to_radians().cos()),
            "camera.fov_deg=5".into(),
            "radial.sun_scale=1".into(),
            "radial.resolution_scale=1".into(),
            format!("sun.eclipse={eclipse}"),
            "sun.eclipse_angle_deg=90".into(),
        ]
    };
    let mut h = headless_for(&view(0.0));
    // (area, centroid) of the pixels brighter than half the brightest one: the disk
    // stands far above the sky around it in both images.
    let disk = |img: &komorebi::gpu::readback::Image| {
        let threshold = 0.5 * img.texels().map(|t| t[0]).fold(0.0, f32::max);
        let (mut n, mut c) = (0.0f64, DVec2::ZERO);
        for y in 0..img.height {
            for x in 0..img.width {
                if img.at(x, y)[0] > threshold {
                    n += 1.0;
                    c += DVec2::new(x as f64, y as f64);
                }
            }
        }
        (n, c / n.max(1.0))
    };
    let mut shots = Vec::new();
    for eclipse in [0.0, 0.6] {
        let s = komorebi::Settings::load(None, &view(eclipse)).unwrap();
        h.set_settings(&s).unwrap();
        h.render().unwrap();
        let sky = disk(&h.read_hdr());
        let occlusion = disk(&buffer(&h, "occlusion"));
        shots.push((sky, occlusion));
    }
    let fraction = Eclipse { magnitude: 0.6, angle_deg: 90.0 }.visible_fraction();
    for (name, clear, crescent) in [("sky", shots[0].0, shots[1].0), ("occlusion", shots[0].1, shots[1].1)] {
        println!("{name}: disk {} px, crescent {} px, centroid moved {}", clear.0, crescent.0, crescent.1 - clear.1);
        assert!(clear.0 > 100.0, "{name}: the disk is {} pixels", clear.0);
        assert!((crescent.0 / clear.0 / fraction - 1.0).abs() < 0.15, "{name}: area ratio {}", crescent.0 / clear.0);
        // The moon sits 90° clockwise from the top (to the right as seen): the crescent
        // is the disk's left part.
        let moved = crescent.1 - clear.1;
        assert!(moved.x < -0.2 * clear.0.sqrt() && moved.y.abs() < 0.1 * clear.0.sqrt(), "{name}: moved {moved}");
    }
}

/// Penumbra widths on the avenue's ground beside a trunk (the first tree of the west
/// row; leaves off, so one edge stands alone): at ground distance d from the trunk the
/// edge is cast from L metres up the sun ray, and its width grows as L·α. Returns
/// (L, measured width) per distance.
fn trunk_penumbrae(softness: &str) -> Vec<(f64, f64)> {
    let (el, az) = (30.0f64, 90.0f64); // sun in the east: the shadow falls west
    let base = vec![
        "scene.kind=avenue".to_string(),
        "scene.leaves_per_tree=0".into(),
        "technique=none".into(),
        "shadow.resolution=4096".into(),
        "shadow.max_distance=5".into(),
        format!("shadow.softness={softness}"),
        format!("sun.elevation_deg={el}"),
        format!("sun.azimuth_deg={az}"),
    ];
    let settings = komorebi::Settings::load(None, &base).unwrap();
    let scene = komorebi::scene::Scene::build(&settings.scene).unwrap();
    let trunk = scene.capsules[0];
    let to_sun = komorebi::scene::Sun::from_settings(&settings.sun).direction().as_dvec3();
    let mut h = headless_for(&base);
    let window = 0.8;
    let mut out = Vec::new();
    for d in [1.0f64, 2.0, 3.0, 4.0] {
        let centre = DVec2::new(trunk.a.x as f64 - d, trunk.a.z as f64);
        let fov = 2.0 * (0.5 * window / CAMERA_HEIGHT).atan().to_degrees();
        let mut o = base.clone();
        o.extend([
            format!("camera.fov_deg={}", fov.max(5.0)),
            format!("camera.position=[{}, {CAMERA_HEIGHT}, {}]", centre.x, centre.y),
            format!("camera.target=[{}, 0, {}]", centre.x, centre.y),
        ]);
        let samples = shoot(&mut h, &o);
        // The profile across the shadow band (along z), in pixel-wide bins of the rows
        // within 2 cm of the distance.
        let bin = window / SIZE as f64;
        let mut bins = std::collections::BTreeMap::<i64, (f64, f64)>::new();
        for (p, v, _) in samples.iter().filter(|(p, _, _)| (p.x - centre.x).abs() < 0.02) {
            let e = bins.entry(((p.y - centre.y) / bin).floor() as i64).or_default();
            e.0 += v;
            e.1 += 1.0;
        }
        let profile: Vec<(f64, f64)> = bins.iter().map(|(k, (s, n))| ((*k as f64 + 0.5) * bin, s / n)).collect();
        // The edge's width from the spread of the profile's slope: an edge convolved
        // with a disk of diameter D has a slope distributed as the disk's chords, of
        // standard deviation D/4. The trunk's band begins at the profile's first
        // half-visibility crossing (its far side meets branch shadows); the edge is
        // measured within 6 cm of it.
        let crossings: Vec<f64> = profile
            .windows(2)
            .filter(|w| (w[0].1 - 0.5) * (w[1].1 - 0.5) <= 0.0)
            .map(|w| 0.5 * (w[0].0 + w[1].0))
            .collect();
        assert!(!crossings.is_empty(), "d {d}: no shadow edge in the window");
        let edge = crossings[0];
        let slopes: Vec<(f64, f64)> = profile
            .windows(2)
            .map(|w| (0.5 * (w[0].0 + w[1].0), (w[1].1 - w[0].1).abs() / (w[1].0 - w[0].0)))
            .filter(|s| (s.0 - edge).abs() < 0.06)
            .collect();
        let total: f64 = slopes.iter().map(|s| s.1).sum();
        let mean = slopes.iter().map(|s| s.0 * s.1).sum::<f64>() / total;
        let pixel = window / SIZE as f64;
        let var = slopes.iter().map(|s| (s.0 - mean).powi(2) * s.1).sum::<f64>() / total - pixel * pixel / 12.0;
        let width = 4.0 * var.max(0.0).sqrt();
        // L: from the edge's ground point up the sun ray to its closest approach to the
        // trunk's axis.
        let p = DVec3::new(centre.x, 0.0, centre.y + mean);
        let (a, b) = (trunk.a.as_dvec3(), trunk.b.as_dvec3());
        let (u, w0) = (b - a, p - a);
        let (bb, dd, ee) = (to_sun.dot(u), to_sun.dot(w0), u.dot(w0));
        let l = (bb * ee - u.length_squared() * dd) / (u.length_squared() - bb * bb);
        let l_alpha = l * 0.53f64.to_radians();
        println!("{softness}: d {d} m: L {l:.2} m, edge width {:.1} mm (Lα {:.1} mm)", width * 1e3, l_alpha * 1e3);
        out.push((l, width));
    }
    out
}

/// Least-squares slope of y against x.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn avenue_penumbrae_widen_with_blocker_distance_at_the_slope_tan_alpha() {
    let alpha = 0.53f64.to_radians().tan();
    let soft = slope(&trunk_penumbrae("sun_disk"));
    println!("sun_disk: penumbra slope {soft:.5} (tan α = {alpha:.5})");
    assert!((soft / alpha - 1.0).abs() < 0.2, "slope {soft} vs tan α {alpha}");
    // `hard` filters the same few texels at any distance: the check can fail.
    let hard = slope(&trunk_penumbrae("hard"));
    println!("hard: penumbra slope {hard:.5}");
    assert!(hard.abs() < 0.2 * alpha, "hard shadows widen at {hard}");
}

/// The in-scattering profile across the shaft under the 2 cm hole (the sun overhead),
/// seen from 1 m away at several depths L below the plate: (L, variance of the profile
/// across the shaft in m², its integral across the shaft). The march stops 1 m past the
/// shaft, so every ray stays in the plate's shadow but for the shaft.
fn shaft_profiles(soft: bool) -> Vec<(f64, f64, f64)> {
    // A 5° vertical field of view over 160 × 40 pixels: 0.35 m across at 1 m.
    let (x0, fov, width, height) = (HOLE_X[1] as f64, 5.0f64, 160u32, 40u32);
    let window = 2.0 * (0.5 * fov).to_radians().tan() * width as f64 / height as f64;
    let view = |y: f64| {
        vec![
            "scene.kind=pinhole".to_string(),
            "technique=volumetric".into(),
            "sun.elevation_deg=90".into(),
            "shadow.resolution=4096".into(),
            "shadow.max_distance=5".into(),
            format!("volumetric.soft_shadows={soft}"),
            "volumetric.samples=512".into(),
            "volumetric.max_distance=2".into(),
            "volumetric.resolution_scale=1".into(),
            "volumetric.blur=none".into(),
            "volumetric.jitter=none".into(),
            "volumetric.temporal=false".into(),
            "volumetric.shadow_contrast=0".into(),
            "atmosphere.haze=0.01".into(),
            format!("camera.fov_deg={fov}"),
            format!("camera.position=[{x0}, {y}, 1]"),
            format!("camera.target=[{x0}, {y}, 0]"),
        ]
    };
    let s = komorebi::Settings::load(None, &view(5.0)).unwrap();
    let mut h = common::open(&s, width, height);
    let mut out = Vec::new();
    for y in [8.0, 6.0, 4.0, 2.0] {
        let s = komorebi::Settings::load(None, &view(y)).unwrap();
        h.set_settings(&s).unwrap();
        h.render().unwrap();
        let img = buffer(&h, "inscatter_raw");
        assert!(all_finite(&img));
        // Column sums of luminance over all rows: the profile across the shaft, x in
        // metres at the shaft's distance (1 m).
        let dx = window / width as f64;
        let profile: Vec<(f64, f64)> = (0..img.width)
            .map(|c| {
                let sum: f64 = (0..img.height).map(|r| luminance(img.at(c, r)) as f64).sum();
                ((c as f64 + 0.5) * dx - 0.5 * window, sum / img.height as f64)
            })
            .collect();
        let total: f64 = profile.iter().map(|p| p.1).sum();
        let mean = profile.iter().map(|p| p.0 * p.1).sum::<f64>() / total;
        let var = profile.iter().map(|p| (p.0 - mean).powi(2) * p.1).sum::<f64>() / total;
        out.push((HEIGHT - y, var, total * dx));
    }
    out
}

#[test]
fn soft_shafts_widen_by_l_alpha_and_keep_their_flux() {
    let (g, alpha) = (HOLE_SIDE[1] as f64, 0.53f64.to_radians());
    // The shaft's cross-section is the hole convolved with the disk's image: its
    // variance is G²/12 + (Lα)²/16, so D = 4·√(var − G²/12) is the image's diameter.
    let diameter = |var: f64| 4.0 * (var - g * g / 12.0).max(0.0).sqrt();
    let soft = shaft_profiles(true);
    let flux0 = soft[0].2;
    for &(l, var, flux) in &soft {
        let d = diameter(var);
        println!(
            "soft: L {l} m: widened by {:.1} mm (Lα {:.1} mm), flux {:.3}",
            d * 1e3,
            l * alpha * 1e3,
            flux / flux0
        );
        assert!((d / (l * alpha) - 1.0).abs() < 0.2, "L {l}: the shaft widened by {d}, not Lα = {}", l * alpha);
        assert!((flux / flux0 - 1.0).abs() < 0.1, "L {l}: cross-section integral {flux} vs {flux0}");
    }
    // The hard march keeps the gap's sharp edges at every depth: the check can fail.
    let hard = shaft_profiles(false);
    let (l, var, _) = hard[hard.len() - 1];
    println!("hard: L {l} m: widened by {:.1} mm", diameter(var) * 1e3);
    assert!(diameter(var) < 0.5 * l * alpha, "the hard shaft widened by {}", diameter(var));
}

/// The default avenue's sun visibility with the blocker search shared by each 2×2 quad
/// or searched by every pixel alone.
fn avenue_visibility(shared: bool) -> Vec<f32> {
    let setting = format!("shadow.shared_search={shared}");
    let mut h = headless(&[&setting], 320, 180);
    assert!(
        h.ctx.device.features().contains(wgpu::Features::SUBGROUP),
        "this test compares the quad-shared search with the per-pixel one, and needs an adapter with \
         subgroup operations (lavapipe has them)"
    );
    h.render().unwrap();
    h.read_sun_visibility().data
}

/// The search shared by a quad (quad_shared.wgsl) reads a quarter of its taps after the
/// scouts per pixel: only if the four lanes' finds are added up does it see what each
/// pixel's own full search sees. Per band of 30 rows the mean visibility stays, and
/// pixel by pixel the two differ only where grain does: on lavapipe the bands agree
/// within 0.0017 and 0.22% of the pixels differ by more than a quarter, where lanes that
/// do not add up their finds (each pixel then searches with 11 taps, not 24) move a band
/// by 0.004 and 0.45% of the pixels.
#[test]
fn the_quad_shared_blocker_search_shades_as_each_pixel_searching_alone() {
    let (shared, alone) = (avenue_visibility(true), avenue_visibility(false));
    let band = 320 * 30;
    for (i, (s, a)) in shared.chunks(band).zip(alone.chunks(band)).enumerate() {
        let (s, a) = (mean(s), mean(a));
        println!("rows {}..{}: shared {s:.4}, alone {a:.4}", i * 30, i * 30 + 30);
        assert!((s - a).abs() < 0.003, "rows {}..: shared search {s} against {a} alone", i * 30);
    }
    let differ = shared.iter().zip(&alone).filter(|(s, a)| (*s - *a).abs() > 0.25).count();
    println!("{differ} of {} pixels differ by more than 0.25", shared.len());
    assert!(differ * 1000 < shared.len() * 3, "{differ} pixels differ by more than 0.25");
}
