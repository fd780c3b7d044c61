//! Stability metrics of animated frames: flicker (frame-to-frame change where the
//! shafts are) and the shaft region itself. Tests and `bench` share them.

use crate::gpu::readback::Image;
use crate::gpu::GpuError;
use crate::headless::Headless;
use crate::settings::Settings;

fn luminance(t: &[f32]) -> f64 {
    0.2126 * t[0] as f64 + 0.7152 * t[1] as f64 + 0.0722 * t[2] as f64
}

/// The shaft region of an image of added light: the pixels whose luminance is above the
/// image's median, where in-scattering is a visible part of the frame.
pub fn shaft_mask(added: &Image) -> Vec<bool> {
    let lum: Vec<f64> = added.texels().map(luminance).collect();
    let median = super::median(lum.clone());
    lum.iter().map(|l| *l > median).collect()
}

/// Flicker: the mean absolute change of luminance between consecutive frames, over the
/// pixels of `mask` (tonemapped frames: sRGB values 0..1, so it is what the eye sees).
/// 0 for fewer than two frames or an empty mask.
pub fn flicker(frames: &[Image], mask: &[bool]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for pair in frames.windows(2) {
        for ((a, b), m) in pair[0].texels().zip(pair[1].texels()).zip(mask) {
            if *m {
                sum += (luminance(a) - luminance(b)).abs();
                n += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The mean luminance of `frames` over the pixels of `mask`.
pub fn masked_mean(frames: &[Image], mask: &[bool]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for f in frames {
        for (t, m) in f.texels().zip(mask) {
            if *m {
                sum += luminance(t);
                n += 1;
            }
        }
    }
    sum / n.max(1) as f64
}

/// The per-pixel mean of equally sized images.
pub fn mean_image(frames: &[Image]) -> Option<Image> {
    let first = frames.first()?;
    let mut out = first.clone();
    for f in &frames[1..] {
        out.data.iter_mut().zip(&f.data).for_each(|(o, v)| *o += v);
    }
    let n = frames.len() as f32;
    out.data.iter_mut().for_each(|o| *o /= n);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(values: &[f32]) -> Image {
        Image {
            width: values.len() as u32,
            height: 1,
            channels: 4,
            data: values.iter().flat_map(|v| [*v, *v, *v, 1.0]).collect(),
        }
    }

    #[test]
    fn flicker_is_the_mean_absolute_change_inside_the_mask() {
        let frames = [image(&[0.0, 1.0, 0.5]), image(&[0.5, 1.0, 0.0]), image(&[0.0, 1.0, 0.5])];
        let mask = [true, true, false];
        assert!((flicker(&frames, &mask) - 0.25).abs() < 1e-9);
        assert_eq!(flicker(&frames[..1], &mask), 0.0);
    }

    #[test]
    fn shaft_mask_keeps_the_brighter_half() {
        assert_eq!(shaft_mask(&image(&[0.1, 0.9, 0.2, 0.8])), vec![false, true, false, true]);
    }
}

/// How the stability measurements run.
#[derive(Clone, Copy, Debug)]
pub struct StabilityOptions {
    /// Frames rendered before measuring (the history fills).
    pub warmup: u32,
    /// Frames measured (16 in the protocol).
    pub frames: u32,
    /// Frames a still view renders before its image counts as steady state (32).
    pub steady: u32,
    /// Sideways camera speed of the ghosting pan, metres per second.
    pub pan_speed_m_s: f32,
    /// Animation frames per second.
    pub frame_rate: f32,
}

impl Default for StabilityOptions {
    fn default() -> Self {
        StabilityOptions { warmup: 8, frames: 16, steady: 32, pan_speed_m_s: 1.0, frame_rate: 30.0 }
    }
}

/// A wind animation of the current settings from a still camera: the tonemapped frames
/// and the light added in each, after `warmup` frames.
pub fn wind_animation(h: &mut Headless, o: &StabilityOptions) -> Result<(Vec<Image>, Vec<Image>), GpuError> {
    h.renderer.cut_history();
    h.renderer.capture_buffers = true;
    h.renderer.wind = 1.0;
    let (mut ldr, mut added) = (Vec::new(), Vec::new());
    for i in 0..o.warmup + o.frames {
        h.renderer.time_s = i as f32 / o.frame_rate;
        h.render()?;
        if i >= o.warmup {
            ldr.push(h.read_ldr());
            if let Some(name) = added_buffer(h) {
                added.push(crate::gpu::readback::try_read_texture(&h.ctx.device, &h.ctx.queue, name)?);
            }
        }
    }
    h.renderer.wind = 0.0;
    h.renderer.time_s = 0.0;
    Ok((ldr, added))
}

fn added_buffer(h: &Headless) -> Option<&wgpu::Texture> {
    ["inscatter", "shafts"].iter().find_map(|n| h.renderer.buffer(n))
}

/// Renders a still view for `o.steady` frames from no history; the last frame's
/// tonemapped image (what a temporal technique converges to, and what any other shows).
pub fn steady_image(h: &mut Headless, o: &StabilityOptions) -> Result<Image, GpuError> {
    h.renderer.cut_history();
    for _ in 0..o.steady.max(1) {
        h.render()?;
    }
    Ok(h.read_ldr())
}

/// Ghosting: the camera pans sideways at `o.pan_speed_m_s` for `o.frames` frames past
/// the trunks beside the path; FLIP of the last frame against the converged,
/// history-free render of the same view at the same settings. 0 for a technique with
/// no history. Restores the settings after.
pub fn ghosting(h: &mut Headless, settings: &Settings, o: &StabilityOptions) -> anyhow::Result<f64> {
    h.set_settings(settings)?;
    steady_image(h, &StabilityOptions { steady: o.warmup, ..*o })?;
    let step = o.pan_speed_m_s / o.frame_rate;
    let mut s = settings.clone();
    for _ in 0..o.frames.max(1) {
        s.camera.position[0] += step;
        s.camera.target[0] += step;
        h.set_settings(&s)?;
        h.render()?;
    }
    let panned = h.read_ldr();
    let converged = steady_image(h, o)?;
    h.set_settings(settings)?;
    Ok(super::metrics::flip_mean(&converged, &panned))
}
