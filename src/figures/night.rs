//! The `night` preset (#18): the avenue lit by a car's two shadowed headlights and a
//! lantern, beside the same frame with the headlights' shadow maps off, where their light
//! reaches through the trunks and the dark lanes the trunks cut into the beams are gone.

use super::grid::{compose, Panel};
use super::to_rgba;
use crate::headless::Headless;
use crate::settings::Settings;
use image::RgbaImage;

/// `base` with the `night` preset's sun, atmosphere, lights and exposure.
pub fn night_settings(base: &Settings) -> anyhow::Result<Settings> {
    let night = Settings::load(Some("night"), &[])?;
    let mut s = base.clone();
    s.sun = night.sun;
    s.atmosphere = night.atmosphere;
    s.lights = night.lights;
    s.shading.exposure_ev = night.shading.exposure_ev;
    Ok(s)
}

/// The `night` preset with its headlights shadowed and unshadowed, volumetric, each
/// captioned with the mean light the medium adds (HDR units). Returns the figure and the
/// two means.
pub fn figure(h: &mut Headless, base: &Settings) -> anyhow::Result<(RgbaImage, [f64; 2])> {
    let mut shadowed = night_settings(base)?;
    shadowed.technique = "volumetric".into();
    let mut open = shadowed.clone();
    open.lights.iter_mut().for_each(|l| l.shadows = false);
    let mut panels = Vec::new();
    let mut added = [0.0; 2];
    let cases = [("headlights with shadow maps", shadowed), ("without: light through the trunks", open)];
    for (i, (name, s)) in cases.into_iter().enumerate() {
        h.set_settings(&s)?;
        h.render()?;
        added[i] = mean_added(h);
        let caption = format!("{name}; medium adds {:.3}", added[i]);
        panels.push(Panel { image: to_rgba(&h.read_ldr(), |t| [t[0], t[1], t[2]], false), caption });
    }
    Ok((compose("Night: headlights and a lantern in the mist", &panels, 2), added))
}

/// The mean luminance the technique added over the whole last frame (HDR units).
fn mean_added(h: &Headless) -> f64 {
    let Some(t) = h.renderer.buffer("inscatter") else { return 0.0 };
    let img = crate::gpu::readback::read_texture(&h.ctx.device, &h.ctx.queue, t);
    let sum: f64 =
        img.data.chunks_exact(4).map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64).sum();
    sum / (img.width as f64 * img.height as f64).max(1.0)
}
