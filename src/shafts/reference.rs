//! CPU references in f64: the same algorithms as the shaders, written for clarity.

/// A float image with `channels` values per texel, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageF64 {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Values per texel.
    pub channels: usize,
    /// `channels` values per texel, rows top to bottom.
    pub data: Vec<f64>,
}

impl ImageF64 {
    /// An image of zeros.
    pub fn new(width: usize, height: usize, channels: usize) -> Self {
        ImageF64 { width, height, channels, data: vec![0.0; width * height * channels] }
    }

    /// The values of one texel.
    pub fn at(&self, x: usize, y: usize) -> &[f64] {
        let i = (y * self.width + x) * self.channels;
        &self.data[i..i + self.channels]
    }

    /// The values of one texel, to change.
    pub fn at_mut(&mut self, x: usize, y: usize) -> &mut [f64] {
        let i = (y * self.width + x) * self.channels;
        &mut self.data[i..i + self.channels]
    }

    /// Texel at integer coordinates clamped to the image: clamp-to-edge addressing.
    fn clamped(&self, x: i64, y: i64) -> &[f64] {
        let x = x.clamp(0, self.width as i64 - 1) as usize;
        let y = y.clamp(0, self.height as i64 - 1) as usize;
        self.at(x, y)
    }

    /// Bilinear sample at texture coordinates `uv` (0..1, texel centres at (i+0.5)/n),
    /// clamp-to-edge, as a GPU sampler with linear filtering does.
    pub fn sample_bilinear(&self, u: f64, v: f64, out: &mut [f64]) {
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        for (c, o) in out.iter_mut().enumerate() {
            let t = |dx, dy| self.clamped(x0 + dx, y0 + dy)[c];
            let top = t(0, 0) * (1.0 - fx) + t(1, 0) * fx;
            let bottom = t(0, 1) * (1.0 - fx) + t(1, 1) * fx;
            *o = top * (1.0 - fy) + bottom * fy;
        }
    }
}

/// Mitchell's radial blur parameters (GPU Gems 3, ch. 13).
#[derive(Clone, Copy, Debug)]
pub struct RadialBlurParams {
    /// The sun's screen position, 0..1, y down.
    pub sun_uv: [f64; 2],
    /// Steps of the loop.
    pub samples: u32,
    /// Fraction of the way to the sun the loop reaches.
    pub density: f64,
    /// Weight of each sample.
    pub weight: f64,
    /// Per-step decay of the weight.
    pub decay: f64,
    /// Final scale.
    pub exposure: f64,
}

/// The radial blur loop, per texel, exactly as in shaders/radial_blur.wgsl.
pub fn radial_blur(occlusion: &ImageF64, p: &RadialBlurParams) -> ImageF64 {
    let mut out = ImageF64::new(occlusion.width, occlusion.height, occlusion.channels);
    let mut s = vec![0.0; occlusion.channels];
    for y in 0..occlusion.height {
        for x in 0..occlusion.width {
            let mut uv = [(x as f64 + 0.5) / occlusion.width as f64, (y as f64 + 0.5) / occlusion.height as f64];
            let n = p.samples as f64;
            let delta = [(uv[0] - p.sun_uv[0]) * p.density / n, (uv[1] - p.sun_uv[1]) * p.density / n];
            let mut color = vec![0.0; occlusion.channels];
            occlusion.sample_bilinear(uv[0], uv[1], &mut color);
            let mut decay_acc = 1.0;
            for _ in 0..p.samples {
                uv = [uv[0] - delta[0], uv[1] - delta[1]];
                occlusion.sample_bilinear(uv[0], uv[1], &mut s);
                for (c, v) in color.iter_mut().zip(&s) {
                    *c += v * decay_acc * p.weight;
                }
                decay_acc *= p.decay;
            }
            for (o, c) in out.at_mut(x, y).iter_mut().zip(&color) {
                *o = c * p.exposure;
            }
        }
    }
    out
}

/// The local lights' radial blur exactly as shaders/radial_lights.wgsl, on an output of
/// `width`×`height`: per texel and glow, Mitchell's loop over that glow's own occlusion
/// image, read analytically at each sample: the glow's disk (a one-texel ramp at its
/// rim) where `depth` (linear view depth, any resolution, nearest texel) lies beyond the
/// light and the sample is on screen; `camera` gives the view ray through each sample.
pub fn light_streaks(
    width: usize,
    height: usize,
    depth: &ImageF64,
    camera: &crate::scene::Camera,
    glows: &[crate::passes::radial_lights::LightGlow],
    p: &RadialBlurParams,
) -> ImageF64 {
    let glow = |g: &crate::passes::radial_lights::LightGlow, uv: [f64; 2]| -> [f64; 3] {
        if uv.iter().any(|&c| !(0.0..1.0).contains(&c)) {
            return [0.0; 3];
        }
        let x = ((uv[0] * depth.width as f64) as usize).min(depth.width - 1);
        let y = ((uv[1] * depth.height as f64) as usize).min(depth.height - 1);
        if depth.at(x, y)[0] <= g.place[2] as f64 {
            return [0.0; 3];
        }
        let ray = camera.ray_dir(glam::Vec2::new(uv[0] as f32, uv[1] as f32)).as_dvec3().normalize();
        let axis = glam::DVec3::new(g.dir[0] as f64, g.dir[1] as f64, g.dir[2] as f64);
        let angle = ray.dot(axis).clamp(-1.0, 1.0).acos();
        let cover = ((g.place[3] as f64 - angle) / g.radiance[3] as f64 + 0.5).clamp(0.0, 1.0);
        [0, 1, 2].map(|c| g.radiance[c] as f64 * cover)
    };
    let mut out = ImageF64::new(width, height, 3);
    for y in 0..height {
        for x in 0..width {
            let mut total = [0.0; 3];
            for g in glows {
                let mut uv = [(x as f64 + 0.5) / width as f64, (y as f64 + 0.5) / height as f64];
                let n = p.samples.max(1) as f64;
                let delta = [(uv[0] - g.place[0] as f64) * p.density / n, (uv[1] - g.place[1] as f64) * p.density / n];
                let mut color = glow(g, uv);
                let mut decay_acc = 1.0;
                for _ in 0..p.samples.max(1) {
                    uv = [uv[0] - delta[0], uv[1] - delta[1]];
                    let s = glow(g, uv);
                    for c in 0..3 {
                        color[c] += s[c] * decay_acc * p.weight;
                    }
                    decay_acc *= p.decay;
                }
                for c in 0..3 {
                    total[c] += color[c];
                }
            }
            for (o, t) in out.at_mut(x, y).iter_mut().zip(total) {
                *o = t * p.exposure;
            }
        }
    }
    out
}

/// The hierarchical radial blur, pass by pass exactly as in
/// shaders/radial_hierarchical.wgsl, from the kernel's tables
/// ([`crate::passes::radial_blur::hierarchical_kernel`]): pass p sums its taps, tap q at
/// sun + (uv − sun)·scale with its weight; pass 1 reads the occlusion clamp-to-edge,
/// later passes read 0 outside the image; the last adds exposure·O(uv), its weights
/// times weight·exposure.
pub fn radial_hierarchical(occlusion: &ImageF64, p: &RadialBlurParams) -> ImageF64 {
    use crate::passes::radial_blur::{hierarchical_kernel, HIERARCHICAL_PASSES};
    let kernel = hierarchical_kernel(p.density as f32, p.samples, p.decay as f32);
    let (w, h, ch) = (occlusion.width, occlusion.height, occlusion.channels);
    let mut source = occlusion.clone();
    let mut s = vec![0.0; ch];
    for (pass, table) in kernel.passes.iter().enumerate() {
        let gain = if pass == HIERARCHICAL_PASSES - 1 { p.weight * p.exposure } else { 1.0 };
        let mut out = ImageF64::new(w, h, ch);
        for y in 0..h {
            for x in 0..w {
                let uv = [(x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64];
                let ray = [uv[0] - p.sun_uv[0], uv[1] - p.sun_uv[1]];
                let sum = out.at_mut(x, y);
                for &[f, weight] in &table[..kernel.taps] {
                    let (u, v) = (p.sun_uv[0] + ray[0] * f, p.sun_uv[1] + ray[1] * f);
                    let outside = !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v);
                    if !(pass > 0 && outside) {
                        source.sample_bilinear(u, v, &mut s);
                        sum.iter_mut().zip(&s).for_each(|(a, b)| *a += b * weight * gain);
                    }
                }
            }
        }
        source = out;
    }
    for y in 0..h {
        for x in 0..w {
            let centre = occlusion.at(x, y).to_vec();
            for (o, c) in source.at_mut(x, y).iter_mut().zip(centre) {
                *o += c * p.exposure;
            }
        }
    }
    source
}

/// The paper's 5×5 Gaussian with clamp-to-edge.
pub fn gauss5(img: &ImageF64) -> ImageF64 {
    let k = crate::passes::gauss5::KERNEL_273;
    let mut out = ImageF64::new(img.width, img.height, img.channels);
    for y in 0..img.height {
        for x in 0..img.width {
            for c in 0..img.channels {
                let mut sum = 0.0;
                for (j, row) in k.iter().enumerate() {
                    for (i, &w) in row.iter().enumerate() {
                        sum += img.clamped(x as i64 + i as i64 - 2, y as i64 + j as i64 - 2)[c] * w as f64;
                    }
                }
                out.at_mut(x, y)[c] = sum / 273.0;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_kernel_sums_to_one_and_matches_the_integers() {
        let k = crate::passes::gauss5::KERNEL_273;
        let paper = [[1, 4, 7, 4, 1], [4, 16, 26, 16, 4], [7, 26, 41, 26, 7], [4, 16, 26, 16, 4], [1, 4, 7, 4, 1]];
        assert_eq!(k, paper);
        let sum: u32 = k.iter().flatten().sum();
        assert_eq!(sum, 273);
    }

    #[test]
    fn gauss_preserves_a_constant_image_and_blurs_an_impulse() {
        let mut img = ImageF64::new(9, 9, 1);
        img.data.iter_mut().for_each(|v| *v = 2.5);
        assert!(gauss5(&img).data.iter().all(|v| (v - 2.5).abs() < 1e-12));
        let mut imp = ImageF64::new(9, 9, 1);
        imp.at_mut(4, 4)[0] = 273.0;
        let g = gauss5(&imp);
        assert!((g.at(4, 4)[0] - 41.0).abs() < 1e-12 && (g.at(2, 2)[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn radial_blur_of_constant_image_is_the_geometric_sum() {
        let mut img = ImageF64::new(8, 8, 1);
        img.data.iter_mut().for_each(|v| *v = 1.0);
        let p =
            RadialBlurParams { sun_uv: [0.3, 0.7], samples: 10, density: 0.8, weight: 0.5, decay: 0.9, exposure: 0.2 };
        let expect = (1.0 + 0.5 * (1.0 - 0.9f64.powi(10)) / (1.0 - 0.9)) * 0.2;
        assert!(radial_blur(&img, &p).data.iter().all(|v| (v - expect).abs() < 1e-12));
    }
}
