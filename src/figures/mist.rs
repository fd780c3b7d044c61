//! The `mist` preset (#17) beside today's default, and the measure of the milky veil: the
//! mean luminance of the sunlit open field beyond the avenue.

use super::grid::{compose, Panel};
use super::to_rgba;
use crate::gpu::readback::read_texture;
use crate::headless::Headless;
use crate::settings::Settings;
use image::RgbaImage;

/// A region of sunlit ground in the last frame: how many pixels, their mean luminance as
/// displayed (0..1, sRGB-encoded) and before the tonemap (HDR units), and the mean
/// light the technique added in front of them (HDR units).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Field {
    /// Pixels in the region.
    pub pixels: usize,
    /// Mean displayed luminance, 0..1 (Rec. 709 weights on the sRGB-encoded output).
    pub displayed: f64,
    /// Mean HDR luminance, kcd/m².
    pub hdr: f64,
    /// Mean in-scattered luminance the technique added, kcd/m².
    pub added: f64,
}

/// Sunlit ground (world height under 0.1 m, over 90% of the disk visible) in the last
/// frame, split in two: `[open field, avenue]`. The open field lies outside the
/// casters' footprint widened by 2 m, where a homogeneous haze veils it in white; the
/// avenue is the sunlit ground under and between the trees, where the shafts are.
pub fn sunlit_ground(h: &Headless) -> [Field; 2] {
    let info = h.last.clone().unwrap_or_else(|| h.renderer.frame_info());
    let (depth, visibility) = (h.read_linear_depth(), h.read_sun_visibility());
    let (ldr, hdr) = (h.read_ldr(), h.read_hdr());
    let added = h.renderer.buffer("inscatter").map(|t| read_texture(&h.ctx.device, &h.ctx.queue, t));
    let casters = h.renderer.scene.casters;
    let (w, ht) = (depth.width, depth.height);
    let luminance = |t: &[f32]| 0.2126 * t[0] as f64 + 0.7152 * t[1] as f64 + 0.0722 * t[2] as f64;
    let mut fields = [Field::default(); 2];
    for y in 0..ht {
        for x in 0..w {
            let z = depth.at(x, y)[0];
            if z >= info.camera.far * 0.999 || visibility.at(x, y)[0] < 0.9 {
                continue;
            }
            let uv = glam::Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / ht as f32);
            let p = info.camera.position + info.camera.ray_dir(uv) * z;
            if p.y > 0.1 {
                continue;
            }
            let near = |v: f32, lo: f32, hi: f32| v > lo - 2.0 && v < hi + 2.0;
            let avenue = near(p.x, casters.min.x, casters.max.x) && near(p.z, casters.min.z, casters.max.z);
            let f = &mut fields[avenue as usize];
            f.pixels += 1;
            f.displayed += luminance(ldr.at(x, y));
            f.hdr += luminance(hdr.at(x, y));
            if let Some(a) = &added {
                let (ax, ay) = (x * a.width / w, y * a.height / ht);
                f.added += luminance(a.at(ax, ay));
            }
        }
    }
    fields.map(|f| {
        let n = f.pixels.max(1) as f64;
        Field { displayed: f.displayed / n, hdr: f.hdr / n, added: f.added / n, ..f }
    })
}

/// The sunlit open field beyond the avenue ([`sunlit_ground`]'s first region).
pub fn open_field(h: &Headless) -> Field {
    sunlit_ground(h)[0]
}

/// `base` with the `mist` preset's sun, atmosphere and exposure.
pub fn mist_settings(base: &Settings) -> anyhow::Result<Settings> {
    let mist = Settings::load(Some("mist"), &[])?;
    let mut s = base.clone();
    s.sun = mist.sun;
    s.atmosphere = mist.atmosphere;
    s.shading.exposure_ev = mist.shading.exposure_ev;
    Ok(s)
}

/// Today's default beside the `mist` preset, volumetric, each captioned with its open
/// field's mean displayed luminance. Returns the figure and both fields.
pub fn figure(h: &mut Headless, base: &Settings) -> anyhow::Result<(RgbaImage, [Field; 2])> {
    let mut panels = Vec::new();
    let mut fields = [Field::default(); 2];
    let mut default = base.clone();
    default.technique = "volumetric".into();
    let mist = mist_settings(&default)?;
    let pools = match mist.atmosphere.volumes.len() {
        0 => String::new(),
        1 => ", a pool on the path".to_string(),
        n => format!(", {n} pools"),
    };
    let mist_name = format!("mist: H = {} m, noise {}{pools}", mist.atmosphere.haze_height_m, mist.atmosphere.noise);
    let panels_settings = [("default: homogeneous haze".to_string(), default), (mist_name, mist)];
    for (i, (name, s)) in panels_settings.into_iter().enumerate() {
        h.set_settings(&s)?;
        h.render()?;
        fields[i] = open_field(h);
        let caption = format!("{name}; open field {:.3}", fields[i].displayed);
        panels.push(Panel { image: to_rgba(&h.read_ldr(), |t| [t[0], t[1], t[2]], false), caption });
    }
    Ok((compose("Ground mist: shafts under the canopy, a clear field beyond", &panels, 2), fields))
}
