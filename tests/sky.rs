//! The Preetham sky on the GPU and in its f64 CPU model, both against the paper's own
//! tables (`tests/data/preetham1999.toml`, evaluated here, apart from the code); sunset
//! colours, night.

mod common;

use common::*;
use glam::{DVec3, Vec2};
use komorebi::atmosphere::preetham::PreethamSky;

/// The paper's tables, read from the data file.
struct Published {
    perez: [[[f64; 2]; 5]; 3],
    zenith_luminance: [f64; 4],
    zenith_chromaticity: [[[f64; 4]; 3]; 2],
    srgb: [[f64; 3]; 3],
}

fn published() -> Published {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/preetham1999.toml");
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).unwrap();
    let rows = |v: &toml::Value| -> Vec<Vec<f64>> {
        v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(num).collect()).collect()
    };
    let perez = ["Y", "x", "y"].map(|k| {
        let r = rows(&t["perez"][k]);
        std::array::from_fn(|i| [r[i][0], r[i][1]])
    });
    let z = &t["zenith_luminance"];
    let zc = ["x", "y"].map(|k| {
        let r = rows(&t["zenith_chromaticity"][k]);
        std::array::from_fn(|i| std::array::from_fn(|j| r[i][j]))
    });
    let m = rows(&t["srgb"]["from_xyz"]);
    Published {
        perez,
        zenith_luminance: ["tan_slope", "tan_intercept", "slope", "intercept"].map(|k| num(&z[k])),
        zenith_chromaticity: zc,
        srgb: std::array::from_fn(|i| std::array::from_fn(|j| m[i][j])),
    }
}

impl Published {
    /// Zenith Y (kcd/m²), x, y at turbidity `t` and sun zenith angle `theta_s`.
    fn zenith(&self, t: f64, theta_s: f64) -> [f64; 3] {
        let [a, b, c, d] = self.zenith_luminance;
        let chi = (4.0 / 9.0 - t / 120.0) * (std::f64::consts::PI - 2.0 * theta_s);
        let (tv, sv) = ([t * t, t, 1.0], [theta_s.powi(3), theta_s.powi(2), theta_s, 1.0]);
        let chroma =
            |m: &[[f64; 4]; 3]| -> f64 { (0..3).map(|i| tv[i] * (0..4).map(|j| m[i][j] * sv[j]).sum::<f64>()).sum() };
        [
            (a * t + b) * chi.tan() + c * t + d,
            chroma(&self.zenith_chromaticity[0]),
            chroma(&self.zenith_chromaticity[1]),
        ]
    }

    /// The sky's Yxy toward `dir` (y up) with the sun toward `to_sun`: the Perez
    /// distribution over its value at the zenith, times the zenith value.
    fn yxy(&self, t: f64, dir: DVec3, to_sun: DVec3) -> [f64; 3] {
        let theta_s = to_sun.y.clamp(-1.0, 1.0).acos();
        let gamma = dir.dot(to_sun).clamp(-1.0, 1.0).acos();
        let f = |k: usize, cos_theta: f64, gamma: f64| {
            let [a, b, c, d, e] = self.perez[k].map(|[slope, intercept]| slope * t + intercept);
            (1.0 + a * (b / cos_theta).exp()) * (1.0 + c * (d * gamma).exp() + e * gamma.cos().powi(2))
        };
        let zenith = self.zenith(t, theta_s);
        std::array::from_fn(|k| zenith[k] * f(k, dir.y, gamma) / f(k, 1.0, theta_s))
    }

    /// Linear sRGB radiance (kcd/m²).
    fn radiance(&self, t: f64, dir: DVec3, to_sun: DVec3) -> DVec3 {
        let [lum, x, y] = self.yxy(t, dir, to_sun);
        let xyz = [x / y * lum, lum, (1.0 - x - y) / y * lum];
        let m = &self.srgb;
        DVec3::from(std::array::from_fn::<f64, 3, _>(|i| (0..3).map(|j| m[i][j] * xyz[j]).sum()))
    }
}

/// Komorebi's CPU model holds the paper's tables: its zenith values and its sky in every
/// direction, over turbidity 2–8 and the sun from the horizon to the zenith.
#[test]
fn the_cpu_model_evaluates_the_papers_tables() {
    let p = published();
    let mut worst = 0.0f64;
    for t in [2.0, 2.5, 3.0, 5.0, 8.0] {
        for elevation in [2.0f64, 10.0, 30.0, 60.0, 89.0] {
            let sky = PreethamSky::new(t, elevation);
            let to_sun = DVec3::new(0.0, elevation.to_radians().sin(), -elevation.to_radians().cos());
            let off = |got: [f64; 3], want: [f64; 3]| {
                got.iter().zip(want).map(|(g, w)| (g - w).abs() / w.abs()).fold(0.0, f64::max)
            };
            worst = worst.max(off(sky.zenith, p.zenith(t, (90.0 - elevation).to_radians())));
            for (az, up) in [(0.0f64, 0.05f64), (40.0, 0.2), (120.0, 0.5), (200.0, 0.9), (300.0, 0.3)] {
                let (a, e) = (az.to_radians(), up.asin());
                let dir = DVec3::new(a.sin() * e.cos(), e.sin(), -a.cos() * e.cos());
                worst = worst.max(off(sky.yxy(dir, to_sun), p.yxy(t, dir, to_sun)));
            }
        }
    }
    assert!(worst < 1e-9, "the CPU model departs from the paper's tables by {worst:e}");
}

/// GPU sky radiance against the paper's tables evaluated here, away from the sun disk
/// and its glow: the worst relative error and the pixels compared.
fn sky_error(overrides: &[&str]) -> (f64, usize) {
    let mut o = vec!["scene.kind=open", "technique=none", "shadow.resolution=256", "camera.fov_deg=100"];
    o.extend_from_slice(overrides);
    let mut h = headless(&o, 96, 54);
    let info = h.render().unwrap().clone();
    let hdr = h.read_hdr();
    let depth = h.read_linear_depth();
    let to_sun = info.sun_direction.as_dvec3();
    let (p, t) = (published(), h.renderer.settings.atmosphere.turbidity as f64);
    // Komorebi's own additions: the faint night floor under every sky.
    let night = DVec3::new(0.0004, 0.0006, 0.0012);
    let (mut worst, mut n) = (0.0f64, 0);
    for y in 0..54 {
        for x in 0..96 {
            let uv = Vec2::new((x as f32 + 0.5) / 96.0, (y as f32 + 0.5) / 54.0);
            let dir = info.camera.ray_dir(uv).normalize().as_dvec3();
            if depth.at(x, y)[0] < info.camera.far || dir.dot(to_sun) > 0.99 || dir.y < 0.02 {
                continue;
            }
            let expect = p.radiance(t, dir, to_sun).max(DVec3::ZERO) + night;
            let got = DVec3::new(hdr.at(x, y)[0] as f64, hdr.at(x, y)[1] as f64, hdr.at(x, y)[2] as f64);
            worst = worst.max(((got - expect).abs() / expect).max_element());
            n += 1;
        }
    }
    (worst, n)
}

#[test]
fn gpu_sky_matches_the_papers_model() {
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
