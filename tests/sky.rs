//! The Preetham sky on the GPU against its f64 CPU reference, sunset colours, night.

mod common;

use common::*;
use glam::{DVec3, Vec2};
use komorebi::atmosphere::preetham::PreethamSky;

/// GPU sky radiance against the CPU model, away from the sun disk and its glow.
fn sky_error(overrides: &[&str]) -> (f64, usize) {
    let mut o = vec!["scene.kind=open", "technique=none", "shadow.resolution=256", "camera.fov_deg=100"];
    o.extend_from_slice(overrides);
    let mut h = headless(&o, 96, 54);
    let info = h.render().unwrap().clone();
    let hdr = h.read_hdr();
    let depth = h.read_linear_depth();
    let to_sun = info.sun_direction.as_dvec3();
    let sky = PreethamSky::new(h.renderer.settings.atmosphere.turbidity as f64, info.sun.elevation_deg as f64);
    let night = DVec3::new(0.0004, 0.0006, 0.0012);
    let (mut worst, mut n) = (0.0f64, 0);
    for y in 0..54 {
        for x in 0..96 {
            let uv = Vec2::new((x as f32 + 0.5) / 96.0, (y as f32 + 0.5) / 54.0);
            let dir = info.camera.ray_dir(uv).normalize().as_dvec3();
            if depth.at(x, y)[0] < info.camera.far || dir.dot(to_sun) > 0.99 || dir.y < 0.02 {
                continue;
            }
            let expect = sky.radiance(dir, to_sun) + night;
            let got = DVec3::new(hdr.at(x, y)[0] as f64, hdr.at(x, y)[1] as f64, hdr.at(x, y)[2] as f64);
            worst = worst.max(((got - expect).abs() / expect).max_element());
            n += 1;
        }
    }
    (worst, n)
}

#[test]
fn gpu_sky_matches_the_cpu_preetham_model() {
    for (el, az, t) in [("20", "0", "2.5"), ("60", "90", "2"), ("4", "180", "5")] {
        let (el, az, t) =
            (format!("sun.elevation_deg={el}"), format!("sun.azimuth_deg={az}"), format!("atmosphere.turbidity={t}"));
        let (worst, n) = sky_error(&[&el, &az, &t, "camera.target=[0.4, 12, 10]"]);
        assert!(n > 500, "{n} sky pixels");
        assert!(worst < 0.01, "{el} {az} {t}: worst relative error {worst}");
    }
}

/// Mean R/B of sky pixels, and the sun colour, for a preset.
fn redness(preset: &str) -> (f32, f32) {
    let s = komorebi::Settings::load(Some(preset), &["technique=none".into(), "shadow.resolution=512".into()]).unwrap();
    let mut h = common::open(&s, 160, 90);
    let info = h.render().unwrap().clone();
    let hdr = h.read_hdr();
    let depth = h.read_linear_depth();
    let (mut r, mut b) = (0.0, 0.0);
    for (t, d) in hdr.texels().zip(depth.data.iter()) {
        if *d >= info.camera.far {
            r += t[0];
            b += t[2];
        }
    }
    (r / b, info.sun_transmittance.x / info.sun_transmittance.z)
}

#[test]
fn sunset_is_redder_than_noon() {
    let (sky_day, sun_day) = redness("day");
    let (sky_sunset, sun_sunset) = redness("sunset");
    println!("R/B sky: day {sky_day:.3} sunset {sky_sunset:.3}; sun: day {sun_day:.3} sunset {sun_sunset:.3}");
    assert!(sky_sunset > 1.3 * sky_day, "sky R/B day {sky_day} sunset {sky_sunset}");
    assert!(sun_sunset > 2.0 * sun_day, "sun R/B day {sun_day} sunset {sun_sunset}");
}

#[test]
fn night_is_dark_and_finite_for_every_technique() {
    for el in ["-10", "0", "0.5", "90"] {
        for technique in ["none", "radial-blur", "volumetric"] {
            let o = [
                &format!("sun.elevation_deg={el}")[..],
                &format!("technique={technique}"),
                "shadow.resolution=512",
                "scene.leaves_per_tree=300",
            ];
            let mut h = headless(&o, 96, 54);
            let info = h.render().unwrap().clone();
            let hdr = h.read_hdr();
            assert!(all_finite(&hdr) && all_finite(&h.read_ldr()), "sun {el} {technique}: NaN or Inf");
            if el == "-10" {
                assert_eq!(info.sun_color, glam::Vec3::ZERO, "no direct light below the horizon");
                let m = mean(&hdr.texels().map(luminance).collect::<Vec<_>>());
                assert!(m < 0.01, "night sky too bright: {m}");
            }
        }
    }
}
