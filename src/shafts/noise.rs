//! Precomputed 2D noise for the ray march's start offsets: white, blue and interleaved.
//! Each is a 64×64 tile of values in [0, 1), tiled over the screen. The tile is fixed,
//! so the pattern does not crawl from frame to frame (no flicker without TAA).

/// Side of the jitter tiles, texels.
pub const SIZE: usize = 64;

/// White noise: a hash of the texel position.
pub fn white() -> Vec<f32> {
    (0..SIZE * SIZE)
        .map(|i| {
            let mut h = (i as u32).wrapping_mul(0x9e3779b9) ^ 0x85ebca6b;
            h ^= h >> 16;
            h = h.wrapping_mul(0x7feb352d);
            h ^= h >> 15;
            h = h.wrapping_mul(0x846ca68b);
            h ^= h >> 16;
            (h >> 8) as f32 / (1u32 << 24) as f32
        })
        .collect()
}

/// Interleaved sampling: a 4×4 tile holding each of 16 offsets once, ordered like a
/// Bayer matrix so that neighbours differ most.
pub fn interleaved() -> Vec<f32> {
    const BAYER4: [[u32; 4]; 4] = [[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]];
    (0..SIZE * SIZE).map(|i| (BAYER4[(i / SIZE) % 4][i % SIZE % 4] as f32 + 0.5) / 16.0).collect()
}

/// Blue noise by Ulichney's void-and-cluster method on a torus, as a dither array:
/// each texel's rank among all texels, divided by their count.
pub fn blue() -> Vec<f32> {
    let n = SIZE * SIZE;
    let sigma = 1.5f32;
    // Toroidal Gaussian energy kernel, indexed by wrapped offset.
    let kernel: Vec<f32> = (0..n)
        .map(|i| {
            let (dx, dy) = ((i % SIZE) as i32, (i / SIZE) as i32);
            let wrap = |d: i32| d.min(SIZE as i32 - d) as f32;
            (-(wrap(dx).powi(2) + wrap(dy).powi(2)) / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let offset = |a: usize, b: usize| {
        let dx = (a % SIZE + SIZE - b % SIZE) % SIZE;
        let dy = (a / SIZE + SIZE - b / SIZE) % SIZE;
        dy * SIZE + dx
    };
    let mut energy = vec![0.0f32; n];
    let mut on = vec![false; n];
    let toggle = |on: &mut Vec<bool>, energy: &mut Vec<f32>, p: usize| {
        let sign = if on[p] { -1.0 } else { 1.0 };
        on[p] = !on[p];
        for (q, e) in energy.iter_mut().enumerate() {
            *e += sign * kernel[offset(q, p)];
        }
    };
    let tightest =
        |on: &[bool], energy: &[f32]| (0..n).filter(|&i| on[i]).max_by(|&a, &b| energy[a].total_cmp(&energy[b]));
    let largest_void =
        |on: &[bool], energy: &[f32]| (0..n).filter(|&i| !on[i]).min_by(|&a, &b| energy[a].total_cmp(&energy[b]));
    // Initial pattern: 10% of texels from white noise, then relaxed until the tightest
    // cluster is also the largest void.
    let white = white();
    for (i, w) in white.iter().enumerate() {
        if *w < 0.1 {
            toggle(&mut on, &mut energy, i);
        }
    }
    for _ in 0..n {
        let c = tightest(&on, &energy).unwrap();
        toggle(&mut on, &mut energy, c);
        let v = largest_void(&on, &energy).unwrap();
        if v == c {
            toggle(&mut on, &mut energy, c);
            break;
        }
        toggle(&mut on, &mut energy, v);
    }
    let initial_on = on.clone();
    let initial_energy = energy.clone();
    let ones = on.iter().filter(|&&b| b).count();
    let mut rank = vec![0usize; n];
    // Phase 1: remove the tightest clusters, ranking downward.
    for r in (0..ones).rev() {
        let c = tightest(&on, &energy).unwrap();
        toggle(&mut on, &mut energy, c);
        rank[c] = r;
    }
    // Phases 2 and 3: from the initial pattern, fill the largest voids, ranking upward.
    let (mut on, mut energy) = (initial_on, initial_energy);
    for r in ones..n {
        let v = largest_void(&on, &energy).unwrap();
        toggle(&mut on, &mut energy, v);
        rank[v] = r;
    }
    rank.iter().map(|&r| (r as f32 + 0.5) / n as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_permutation_of_ranks(v: &[f32]) -> bool {
        let mut r: Vec<usize> = v.iter().map(|x| (x * v.len() as f32) as usize).collect();
        r.sort();
        r.iter().enumerate().all(|(i, &x)| i == x)
    }

    /// Variance of the means of 4×4 blocks: the low-frequency content. For white noise
    /// it is (1/12)/16; blue noise has almost none.
    fn block_mean_variance(v: &[f32]) -> f32 {
        let blocks = SIZE / 4;
        let means: Vec<f32> = (0..blocks * blocks)
            .map(|b| {
                let (bx, by) = (b % blocks * 4, b / blocks * 4);
                (0..16).map(|i| v[(by + i / 4) * SIZE + bx + i % 4]).sum::<f32>() / 16.0
            })
            .collect();
        let m = means.iter().sum::<f32>() / means.len() as f32;
        means.iter().map(|x| (x - m).powi(2)).sum::<f32>() / means.len() as f32
    }

    #[test]
    fn blue_noise_is_a_dither_array_without_low_frequencies() {
        let b = blue();
        assert!(is_permutation_of_ranks(&b));
        let (vb, vw) = (block_mean_variance(&b), block_mean_variance(&white()));
        assert!(vb < 0.2 * vw, "blue {vb} white {vw}");
    }

    #[test]
    fn interleaved_tile_holds_each_offset_once() {
        let t = interleaved();
        let mut tile: Vec<f32> = (0..16).map(|i| t[(i / 4) * SIZE + i % 4]).collect();
        tile.sort_by(f32::total_cmp);
        for (i, v) in tile.iter().enumerate() {
            assert!((v - (i as f32 + 0.5) / 16.0).abs() < 1e-6);
        }
    }
}
