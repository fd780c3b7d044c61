//! The paper's comparison figures, rebuilt from Komorebi's own renders as labelled PNG
//! grids: Fig. 5 (depth and shadow map), Fig. 8 (radial blur against volumetric), Fig. 9
//! (volumetric at 10 samples, four ways), Fig. 10 (day against sunset); and the sun as
//! a disk: the avenue's sunflecks, the pinhole row and eclipse crescents.

pub mod grid;
pub mod mist;
pub mod night;
pub mod plot;
pub mod sky_models;
mod sunflecks;
pub mod text;

use crate::bench::sweep::apply;
use crate::gpu::readback::Image;
use crate::headless::Headless;
use crate::settings::Settings;
use crate::shafts::registry::REGISTRY;
use grid::{compose, Panel};
use image::RgbaImage;
use std::path::{Path, PathBuf};

fn to_rgba(img: &Image, map: impl Fn(&[f32]) -> [f32; 3], encode_srgb: bool) -> RgbaImage {
    let mut out = RgbaImage::new(img.width, img.height);
    for (p, t) in out.pixels_mut().zip(img.texels()) {
        let c = map(t);
        let q = |v: f32| {
            let v = v.clamp(0.0, 1.0);
            ((if encode_srgb { v.powf(1.0 / 2.2) } else { v }) * 255.0).round() as u8
        };
        *p = image::Rgba([q(c[0]), q(c[1]), q(c[2]), 255]);
    }
    out
}

fn frame(h: &mut Headless, base: &Settings, overrides: &[(&str, &str)]) -> anyhow::Result<RgbaImage> {
    h.set_settings(&apply(base, overrides)?)?;
    h.render()?;
    Ok(to_rgba(&h.read_ldr(), |t| [t[0], t[1], t[2]], false))
}

/// Fig. 5: the linear depth (log-scaled grey) and the sun's shadow map, letterboxed.
fn fig5(h: &mut Headless, base: &Settings) -> anyhow::Result<RgbaImage> {
    h.set_settings(&apply(base, &[("technique", "none")])?)?;
    h.render()?;
    let far = h.renderer.settings.camera.far;
    let depth = to_rgba(&h.read_linear_depth(), |t| [(t[0].max(0.1).ln() / far.ln()).clamp(0.0, 1.0); 3], false);
    let (w, ht) = depth.dimensions();
    let sm = h.read_shadow_map();
    let (lo, hi) = crate::output::depth_range(&sm);
    let shadow = to_rgba(&sm, |t| [((t[0] - lo) / (hi - lo).max(1e-9)).clamp(0.0, 1.0); 3], false);
    let side = ht.min(w);
    let small = image::imageops::resize(&shadow, side, side, image::imageops::FilterType::Triangle);
    let mut letterbox = RgbaImage::from_pixel(w, ht, image::Rgba([0, 0, 0, 255]));
    image::imageops::overlay(&mut letterbox, &small, ((w - side) / 2) as i64, 0);
    Ok(compose(
        "Fig. 5: depth map and shadow map",
        &[
            Panel { image: depth, caption: format!("linear depth, log scale, 0.1 m to {far} m") },
            Panel { image: letterbox, caption: format!("shadow map from the sun, {}²", sm.width) },
        ],
        2,
    ))
}

/// Writes fig5.png, fig8.png, fig9.png, fig10.png and the newer figures (sunflecks,
/// pinhole, eclipse, mist, night, sky_models) into `dir`; returns their paths.
pub fn compare(base: &Settings, dir: &Path, width: u32, height: u32) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut h = Headless::new(base, width, height)?;
    let mut written = Vec::new();
    let mut save = |name: &str, img: RgbaImage| -> anyhow::Result<()> {
        let path = dir.join(name);
        crate::output::write_png_rgba8(&path, img.width(), img.height(), img.as_raw())?;
        written.push(path);
        Ok(())
    };
    save("fig5.png", fig5(&mut h, base)?)?;
    // The paper's Fig. 8 set radial blur against volumetric lighting; every registered
    // technique since takes its place beside them.
    let panels = REGISTRY
        .iter()
        .filter(|e| e.name != "none")
        .map(|e| Ok(Panel { image: frame(&mut h, base, &[("technique", e.name)])?, caption: e.name.to_string() }))
        .collect::<anyhow::Result<Vec<_>>>()?;
    save("fig8.png", compose("Fig. 8: the light-shaft techniques side by side", &panels, 2))?;
    let fig9: [(&str, &str, &str); 4] = [
        ("10 samples", "none", "none"),
        ("+ noise (blue-noise jitter)", "blue", "none"),
        ("+ noise + Gauss", "blue", "gauss"),
        ("+ noise + bilateral Gauss", "blue", "bilateral"),
    ];
    let mut panels = Vec::new();
    for (caption, jitter, blur) in fig9 {
        let o = [
            ("technique", "volumetric"),
            ("volumetric.samples", "10"),
            ("volumetric.jitter", jitter),
            ("volumetric.blur", blur),
        ];
        panels.push(Panel { image: frame(&mut h, base, &o)?, caption: caption.to_string() });
    }
    save("fig9.png", compose("Fig. 9: volumetric lighting at 10 samples", &panels, 2))?;
    let mut panels = Vec::new();
    for (caption, preset) in [("day", "day"), ("sunset", "sunset")] {
        // The preset's sun, sky and exposure over the caller's other settings.
        let p = Settings::load(Some(preset), &[])?;
        let (el, az) = (p.sun.elevation_deg.to_string(), p.sun.azimuth_deg.to_string());
        let (t, ev) = (p.atmosphere.turbidity.to_string(), p.shading.exposure_ev.to_string());
        let keys = [
            ("sun.elevation_deg", el.as_str()),
            ("sun.azimuth_deg", az.as_str()),
            ("atmosphere.turbidity", t.as_str()),
            ("shading.exposure_ev", ev.as_str()),
        ];
        h.set_settings(&apply(base, &keys)?)?;
        h.render()?;
        panels.push(Panel { image: to_rgba(&h.read_ldr(), |t| [t[0], t[1], t[2]], false), caption: caption.into() });
    }
    save("fig10.png", compose("Fig. 10: Preetham sky, day and sunset", &panels, 2))?;
    save("sunflecks.png", sunflecks::softness(&mut h, base)?)?;
    save("pinhole.png", sunflecks::pinhole(&mut h, base)?)?;
    save("eclipse.png", sunflecks::eclipse(&mut h, base)?)?;
    let (figure, [default, mist]) = mist::figure(&mut h, base)?;
    save("mist.png", figure)?;
    println!(
        "open field, mean displayed luminance: default {:.3} ({} px), mist {:.3} ({} px); HDR {:.2} and {:.2}",
        default.displayed, default.pixels, mist.displayed, mist.pixels, default.hdr, mist.hdr
    );
    let (figure, [shadowed, open]) = night::figure(&mut h, base)?;
    save("night.png", figure)?;
    println!("night, mean light the medium adds: headlights shadowed {shadowed:.4}, unshadowed {open:.4}");
    let (figure, table) = sky_models::figure(&mut h, base)?;
    save("sky_models.png", figure)?;
    for line in table.iter().chain(&sky_models::illuminance_table(base)?) {
        println!("{line}");
    }
    Ok(written)
}

/// Panel counts and column counts of the figures, for checks: (file, panels, columns).
pub fn figures() -> [(&'static str, u32, u32); 10] {
    let techniques = REGISTRY.iter().filter(|e| e.name != "none").count() as u32;
    let holes = crate::scene::pinhole::HOLE_X.len() as u32;
    [
        ("fig5.png", 2, 2),
        ("fig8.png", techniques, 2),
        ("fig9.png", 4, 2),
        ("fig10.png", 2, 2),
        ("sunflecks.png", 2, 2),
        ("pinhole.png", 2 * holes, holes),
        ("eclipse.png", 2, 2),
        ("mist.png", 2, 2),
        ("night.png", 2, 2),
        ("sky_models.png", 9, 3),
    ]
}
