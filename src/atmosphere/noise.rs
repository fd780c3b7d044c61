//! The haze's drifting density noise (`atmosphere.noise`): a tiling 3D fBm volume made
//! once at start-up, and the density factor the shaders apply (`haze_noise_factor` in
//! shaders/common.wgsl). Made on the CPU so that it is the same on every backend and
//! every run.

/// Texels along each side of the volume.
pub const SIZE: usize = 64;
/// Lattice cells along each side at the lowest octave; each octave doubles them.
const BASE_CELLS: usize = 4;
/// fBm octaves, each at half the amplitude of the one before.
const OCTAVES: usize = 3;

/// A lattice gradient, a unit vector from a hash of the (wrapped) lattice point.
fn gradient(x: usize, y: usize, z: usize, octave: usize) -> [f32; 3] {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ (octave as u32).wrapping_mul(0x1656_67b1);
    // PCG's output permutation, three times for three coordinates.
    let mut next = || {
        h = h.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
        let w = ((h >> ((h >> 28) + 4)) ^ h).wrapping_mul(277_803_737);
        ((w >> 22) ^ w) as f32 / u32::MAX as f32 * 2.0 - 1.0
    };
    let g = [next(), next(), next()];
    let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt().max(1e-6);
    [g[0] / len, g[1] / len, g[2] / len]
}

fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Perlin gradient noise at `p` (in lattice cells) on a lattice of `cells` per side that
/// wraps, so the volume tiles. About −1..1.
fn perlin(p: [f32; 3], cells: usize, octave: usize) -> f32 {
    let i = p.map(|c| c.floor());
    let f = [p[0] - i[0], p[1] - i[1], p[2] - i[2]];
    let corner = |d: [usize; 3]| {
        let l = [0, 1, 2].map(|k| (i[k] as usize + d[k]) % cells);
        let g = gradient(l[0], l[1], l[2], octave);
        let o = [0, 1, 2].map(|k| f[k] - d[k] as f32);
        g[0] * o[0] + g[1] * o[1] + g[2] * o[2]
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let u = f.map(fade);
    let x00 = lerp(corner([0, 0, 0]), corner([1, 0, 0]), u[0]);
    let x10 = lerp(corner([0, 1, 0]), corner([1, 1, 0]), u[0]);
    let x01 = lerp(corner([0, 0, 1]), corner([1, 0, 1]), u[0]);
    let x11 = lerp(corner([0, 1, 1]), corner([1, 1, 1]), u[0]);
    lerp(lerp(x00, x10, u[1]), lerp(x01, x11, u[1]), u[2])
}

/// fBm at texel (x, y, z), mapped to 0..1 around 0.5.
pub fn fbm(x: usize, y: usize, z: usize) -> f32 {
    let (mut sum, mut amplitude, mut norm) = (0.0, 1.0, 0.0);
    for octave in 0..OCTAVES {
        let cells = BASE_CELLS << octave;
        let scale = cells as f32 / SIZE as f32;
        let p = [x, y, z].map(|c| (c as f32 + 0.5) * scale);
        sum += perlin(p, cells, octave) * amplitude;
        norm += amplitude;
        amplitude *= 0.5;
    }
    (0.5 + 0.75 * sum / norm).clamp(0.0, 1.0)
}

/// The volume, x fastest, as 8-bit values (R8Unorm).
pub fn volume() -> Vec<u8> {
    let mut out = Vec::with_capacity(SIZE * SIZE * SIZE);
    for z in 0..SIZE {
        for y in 0..SIZE {
            for x in 0..SIZE {
                out.push((fbm(x, y, z) * 255.0).round() as u8);
            }
        }
    }
    out
}

/// The factor on the haze's density for a noise value `n` (0..1) at `amplitude`
/// (0..1): 1 + a·(2n − 1), never below 0. Its mean over the volume is near 1, so the
/// noise moves the haze about without adding or removing much of it.
pub fn density_factor(n: f32, amplitude: f32) -> f32 {
    (1.0 + amplitude * (2.0 * n - 1.0)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_volume_tiles_varies_and_averages_near_one_half() {
        let v = volume();
        let at = |x: usize, y: usize, z: usize| v[(z * SIZE + y) * SIZE + x] as f32 / 255.0;
        let mean = v.iter().map(|&b| b as f64 / 255.0).sum::<f64>() / v.len() as f64;
        assert!((mean - 0.5).abs() < 0.05, "mean {mean}");
        let spread = v.iter().map(|&b| (b as f64 / 255.0 - mean).powi(2)).sum::<f64>() / v.len() as f64;
        assert!(spread.sqrt() > 0.05, "standard deviation {}", spread.sqrt());
        // Tiling: the last texel and the first are neighbours, as smooth as any others.
        let step = |a: f32, b: f32| (a - b).abs();
        let mut across = 0.0;
        let mut inside = 0.0;
        for y in 0..SIZE {
            across += step(at(SIZE - 1, y, 7), at(0, y, 7));
            inside += step(at(SIZE / 2 - 1, y, 7), at(SIZE / 2, y, 7));
        }
        assert!(across < 2.0 * inside + 0.5, "a seam at the wrap: {across} against {inside}");
        assert_eq!(volume(), v, "the same on every run");
    }

    #[test]
    fn the_density_factor_is_one_without_noise_and_never_negative() {
        for n in [0.0, 0.3, 0.5, 1.0] {
            assert_eq!(density_factor(n, 0.0), 1.0);
            assert!(density_factor(n, 1.0) >= 0.0);
        }
        assert_eq!(density_factor(0.5, 0.7), 1.0);
    }
}
