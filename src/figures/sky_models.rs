//! Preetham's sky against the physical atmosphere (#35) at day, sunset and twilight: the
//! open scene looking toward the sun under each model, and the sky's luminance along the
//! vertical through the sun (from the models' CPU references, which the GPU is tested
//! against), from the horizon under the sun over the zenith to the opposite horizon.

use super::grid::{compose, Panel};
use super::text::{draw_text, fill};
use super::to_rgba;
use crate::atmosphere::physical::PhysicalSky;
use crate::atmosphere::preetham::PreethamSky;
use crate::bench::sweep::apply;
use crate::headless::Headless;
use crate::settings::Settings;
use glam::DVec3;
use image::RgbaImage;

/// The three times of day: caption and sun elevation, degrees.
const TIMES: [(&str, f32); 3] = [("day", 40.0), ("sunset", 2.0), ("twilight", -4.0)];

/// Luminance of the two models along the vertical through the sun at `elevation`: 181
/// samples, 0° the horizon under the sun, 90° the zenith, 180° the opposite horizon.
pub fn profiles(base: &Settings, elevation: f32) -> anyhow::Result<[Vec<f64>; 2]> {
    let s = apply(base, &[("sky.model", "physical"), ("sun.elevation_deg", &elevation.to_string())])?;
    let physical = PhysicalSky::from_settings(&s).expect("the physical model");
    let preetham = PreethamSky::new(s.atmosphere.turbidity as f64, elevation as f64);
    let el = (elevation as f64).to_radians();
    let to_sun = DVec3::new(el.cos(), el.sin(), 0.0);
    let lum = |c: DVec3| crate::atmosphere::physical::luminance(c);
    let along = |a: usize| {
        let t = (a as f64).to_radians();
        DVec3::new(t.cos(), t.sin().max(0.01), 0.0).normalize()
    };
    Ok([
        (0..=180).map(|a| lum(preetham.radiance(along(a), to_sun))).collect(),
        (0..=180).map(|a| lum(physical.radiance(along(a), to_sun))).collect(),
    ])
}

/// The figure, and a table (one line per time) of the two models' zenith luminance.
pub fn figure(h: &mut Headless, base: &Settings) -> anyhow::Result<(RgbaImage, Vec<String>)> {
    let view = [
        ("scene.kind", "open"),
        ("technique", "none"),
        ("camera.fov_deg", "80"),
        ("camera.position", "[0, 1.7, 0]"),
        ("sun.azimuth_deg", "0"),
    ];
    let base = apply(base, &view)?;
    let mut panels = Vec::new();
    let mut table = Vec::new();
    let mut day_mean = None;
    for (caption, elevation) in TIMES {
        // The camera looks along the sun's azimuth, 20° up.
        let sun =
            crate::scene::Sun::from_settings(&apply(&base, &[("sun.elevation_deg", &elevation.to_string())])?.sun);
        let d = sun.direction();
        let flat = glam::Vec3::new(d.x, 0.0, d.z).normalize();
        let target = glam::Vec3::new(0.0, 1.7, 0.0)
            + (flat * 20f32.to_radians().cos() + glam::Vec3::Y * 20f32.to_radians().sin()) * 10.0;
        let target = format!("[{}, {}, {}]", target.x, target.y, target.z);
        let row = apply(&base, &[("sun.elevation_deg", &elevation.to_string()), ("camera.target", &target)])?;
        // One exposure per row, from the physical frame's mean: each row as bright as the day's.
        let mean = mean_luminance(h, &apply(&row, &[("sky.model", "physical")])?)?;
        let day = *day_mean.get_or_insert(mean);
        let ev = row.shading.exposure_ev + (day / mean.max(1e-9)).log2() as f32;
        for model in ["preetham", "physical"] {
            let s = apply(&row, &[("sky.model", model), ("shading.exposure_ev", &ev.to_string())])?;
            h.set_settings(&s)?;
            h.render()?;
            let image = to_rgba(&h.read_ldr(), |t| [t[0], t[1], t[2]], false);
            panels.push(Panel { image, caption: format!("{model}, {caption} (sun {elevation}°, {ev:+.1} EV)") });
        }
        let (w, ht) = panels[0].image.dimensions();
        let [p, q] = profiles(&base, elevation)?;
        panels.push(Panel {
            image: profile_plot(w, ht, &p, &q),
            caption: format!("luminance through the sun, {caption}"),
        });
        table.push(format!(
            "{caption} (sun {elevation}°): zenith luminance Preetham {:.3} kcd/m², physical {:.3} kcd/m²",
            p[90], q[90]
        ));
    }
    Ok((compose("Preetham against the physical atmosphere (Hillaire 2020)", &panels, 3), table))
}

fn mean_luminance(h: &mut Headless, s: &Settings) -> anyhow::Result<f64> {
    h.set_settings(s)?;
    h.render()?;
    let hdr = h.read_hdr();
    let n = hdr.texels().count().max(1) as f64;
    Ok(hdr.texels().map(|t| 0.2126 * t[0] as f64 + 0.7152 * t[1] as f64 + 0.0722 * t[2] as f64).sum::<f64>() / n)
}

/// Both profiles on log axes: Preetham orange, physical blue, a decade per grid line.
fn profile_plot(w: u32, h: u32, preetham: &[f64], physical: &[f64]) -> RgbaImage {
    let mut img = RgbaImage::new(w, h);
    fill(&mut img, 0, 0, w, h, [255, 255, 255]);
    let all = preetham.iter().chain(physical).filter(|v| **v > 0.0);
    let hi = all.clone().cloned().fold(f64::MIN, f64::max).log10().ceil();
    let lo = all.cloned().fold(f64::MAX, f64::min).log10().floor().max(hi - 6.0);
    let (x0, x1, y0, y1) = (44.0, w as f32 - 8.0, 8.0, h as f32 - 22.0);
    let px = |i: usize| x0 + (x1 - x0) * i as f32 / 180.0;
    let py = |v: f64| y1 - (y1 - y0) * ((v.max(1e-12).log10() - lo) / (hi - lo)).clamp(0.0, 1.0) as f32;
    for decade in lo as i32..=hi as i32 {
        let y = py(10f64.powi(decade));
        fill(&mut img, x0 as u32, y as u32, (x1 - x0) as u32, 1, [225, 225, 225]);
        draw_text(&mut img, 2.0, y - 7.0, 12.0, [90, 90, 90], &format!("1e{decade}"));
    }
    for (deg, label, shift) in [(0, "sun side", 0.0), (90, "zenith", 20.0), (180, "opposite", 52.0)] {
        draw_text(&mut img, px(deg) - shift, y1 + 4.0, 12.0, [90, 90, 90], label);
    }
    for (series, colour) in [(preetham, [230, 120, 20]), (physical, [30, 90, 200])] {
        for i in 0..180 {
            let (a, b) = ((px(i), py(series[i])), (px(i + 1), py(series[i + 1])));
            for k in 0..=8 {
                let t = k as f32 / 8.0;
                let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
                fill(&mut img, x as u32, y as u32, 2, 2, colour);
            }
        }
    }
    draw_text(&mut img, x1 - 150.0, y0, 13.0, [230, 120, 20], "Preetham");
    draw_text(&mut img, x1 - 150.0, y0 + 15.0, 13.0, [30, 90, 200], "physical (kcd/m²)");
    img
}

/// Radiance's `gensky` clear sky (turbidity 2.45), from the atmosphere brief: sun
/// elevation (degrees), zenith luminance (kcd/m²), direct normal illuminance (klx).
const GENSKY: [(f32, f64, f64); 5] =
    [(10.0, 0.66, 27.0), (20.0, 0.95, 65.0), (30.0, 1.28, 77.0), (45.0, 1.94, 85.0), (60.0, 3.08, 88.0)];

/// The physical model's direct normal illuminance at the ground and zenith luminance
/// beside `gensky`'s empirical clear sky, one line per sun elevation: informative (an
/// empirical fit is not ground truth), printed by `compare`.
pub fn illuminance_table(base: &Settings) -> anyhow::Result<Vec<String>> {
    let s = apply(base, &[("sky.model", "physical")])?;
    let sky = PhysicalSky::from_settings(&s).expect("the physical model");
    let lum = crate::atmosphere::physical::luminance;
    Ok(GENSKY
        .iter()
        .map(|&(el, zenith, normal)| {
            let e = (el as f64).to_radians();
            let to_sun = DVec3::new(e.cos(), e.sin(), 0.0);
            let direct = lum(sky.sun_transmittance(to_sun)) * sky.sun_intensity;
            let z = lum(sky.radiance(DVec3::Y, to_sun));
            format!("sun {el:>2}°: direct normal {direct:5.1} klx (gensky {normal} klx), zenith {z:.2} kcd/m² (gensky {zenith})")
        })
        .collect())
}
