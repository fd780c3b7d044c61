//! The hierarchical radial blur's tap tables, fitted to Mitchell's loop (CPU only).
//!
//! Mitchell's loop sums the occlusion at sun + (uv − sun)·(1 − u_t), u_t = t·density/samples,
//! with weights decay^(t−1): evenly spaced along the ray. Three passes of m taps, each
//! reading the previous pass's output along the same ray, sum the occlusion at every
//! product of one scale from each pass, with the product of their weights; evenly spaced
//! positions do not factor that way, so the passes cannot repeat Mitchell's taps. They
//! can match his kernel: the distribution of weight along the ray. Here the positions form
//! a geometric grid that tiles without gaps (pass p's taps step m^p fine steps apart, so
//! the m³ products are every step once) and each tap's weight is free; the fine step, the
//! first tap's offset and the 3m weights are fitted (Nelder–Mead) to Mitchell's kernel:
//! its cumulative weight along the ray, and its weight smoothed over 1% and 3% of the ray,
//! so that no stretch of the ray gets too much light and no cluster of taps leaves a gap.
//! The first version spaced the taps geometrically with Mitchell's decay between them:
//! the fit took FLIP against Mitchell's image from 0.04–0.21 to 0.02–0.045
//! (`tests/radial.rs`).

/// Passes of the hierarchical blur (Sousa 2008 uses 3 of 8 taps).
pub const HIERARCHICAL_PASSES: usize = 3;

/// Most taps one pass takes (`MAX_TAPS` in shaders/radial_hierarchical.wgsl): 8³ = 512,
/// the most samples Mitchell's loop takes.
pub const MAX_TAPS: usize = 8;

/// Taps per pass for `samples` of Mitchell's loop: the cube root, rounded up, at least
/// 2, so that the passes reach at least as many samples (taps³).
pub fn hierarchical_taps(samples: u32) -> u32 {
    let mut m = (samples as f64).cbrt().round().max(2.0) as u32;
    while m * m * m < samples {
        m += 1;
    }
    m.min(MAX_TAPS as u32)
}

/// The three passes' tap tables: per pass, (scale of uv − sun, weight) for each of its
/// `taps` taps. The weights of all m³ products sum to Mitchell's, Σ decay^(t−1) over
/// t = 1..samples, so `weight` and `exposure` keep their meaning.
#[derive(Clone, Debug, PartialEq)]
pub struct HierarchicalKernel {
    /// Taps per pass.
    pub taps: usize,
    /// Per pass and tap: [scale, weight].
    pub passes: [[[f64; 2]; MAX_TAPS]; HIERARCHICAL_PASSES],
}

impl HierarchicalKernel {
    /// Every product of one tap per pass: (scale, weight), m³ of them.
    pub fn combined(&self) -> Vec<[f64; 2]> {
        let mut all = vec![[1.0, 1.0]];
        for pass in &self.passes {
            all = all.iter().flat_map(|a| pass[..self.taps].iter().map(move |b| [a[0] * b[0], a[1] * b[1]])).collect();
        }
        all
    }
}

/// Mitchell's kernel: his taps' positions u (fraction of the way to the sun) and weights.
fn mitchell_taps(density: f64, samples: u32, decay: f64) -> impl Iterator<Item = (f64, f64)> + Clone {
    let s = density / samples.max(1) as f64;
    (1..=samples.max(1)).map(move |t| (t as f64 * s, decay.powi(t as i32 - 1)))
}

/// The kernel for Mitchell's `density`, `samples` and `decay` (see the module doc).
/// Deterministic; 50–150 ms on this 2-core machine, so the pass caches it and refits
/// only when `density`, `samples` or `decay` change.
pub fn hierarchical_kernel(density: f32, samples: u32, decay: f32) -> HierarchicalKernel {
    let finite_or_zero = |v: f32| if v.is_finite() { v as f64 } else { 0.0 };
    let (density, decay) = (finite_or_zero(density).clamp(0.0, 2.0), finite_or_zero(decay).clamp(0.0, 1.0));
    let m = hierarchical_taps(samples) as usize;
    let target = KernelFit::new(density, samples, decay);
    let x0 = start(density, samples, decay, m);
    let score = |x: &[f64]| target.error(&tables(x, m), m);
    // A restart from the first result, with smaller steps, escapes the simplex's collapse.
    let x = nelder_mead(score, nelder_mead(score, x0, 0.2, 1500), 0.05, 1000);
    let mut kernel = HierarchicalKernel { taps: m, passes: tables(&x, m) };
    let mitchell: f64 = mitchell_taps(density, samples, decay).map(|t| t.1).sum();
    let total: f64 = kernel.combined().iter().map(|t| t[1]).sum();
    let scale = if total > 0.0 && total.is_finite() { mitchell / total } else { 0.0 };
    for tap in &mut kernel.passes[HIERARCHICAL_PASSES - 1][..m] {
        tap[1] *= scale;
    }
    kernel
}

/// The fit's start: Mitchell's step near the pixel, his decay between taps.
fn start(density: f64, samples: u32, decay: f64, m: usize) -> Vec<f64> {
    let s = (density / samples.max(1) as f64).max(1e-4);
    let mut x0 = vec![s, 1.0];
    for pass in 0..HIERARCHICAL_PASSES {
        x0.extend((0..m).map(|q| decay.max(1e-6).ln() * (q * m.pow(pass as u32)) as f64));
    }
    x0
}

/// The tables for parameters x = [fine step, first tap's offset in steps, 3m log-weights].
fn tables(x: &[f64], m: usize) -> [[[f64; 2]; MAX_TAPS]; HIERARCHICAL_PASSES] {
    let step = x[0].abs().clamp(1e-5, 1.0);
    let first = x[1].clamp(0.0, 1.0);
    let mut passes = [[[0.0; 2]; MAX_TAPS]; HIERARCHICAL_PASSES];
    for (pass, table) in passes.iter_mut().enumerate() {
        let span = m.pow(pass as u32) as f64;
        let offset = if pass == 0 { first } else { 0.0 };
        for (q, tap) in table.iter_mut().take(m).enumerate() {
            let log_weight = x[2 + pass * m + q].clamp(-60.0, 10.0);
            *tap = [(-(q as f64 + offset) * step * span).exp(), log_weight.exp()];
        }
    }
    passes
}

/// Bin width along the ray, as a fraction of the way to the sun.
const BIN: f64 = 0.0025;

/// Mitchell's kernel binned along the ray, and the scratch to score candidates against it.
struct KernelFit {
    /// Mitchell's normalised weight per bin.
    target: Vec<f64>,
    /// Gaussian smoothing kernels (1% and 3% of the ray), in bins.
    smooth: [Vec<f64>; 2],
    /// The candidate's bins, reused.
    scratch: std::cell::RefCell<Vec<f64>>,
    /// The same with zeros either side, as wide as the widest smoothing kernel, reused.
    padded: std::cell::RefCell<Vec<f64>>,
}

impl KernelFit {
    fn new(density: f64, samples: u32, decay: f64) -> Self {
        let bins = ((density.max(0.05) + 0.1) / BIN).ceil() as usize;
        let mut target = vec![0.0; bins];
        deposit(&mut target, mitchell_taps(density, samples, decay));
        let smooth: [Vec<f64>; 2] = [0.01, 0.03].map(|h: f64| {
            let r = (3.0 * h / BIN).ceil() as i64;
            (-r..=r).map(|i| (-0.5 * (i as f64 * BIN / h).powi(2)).exp()).collect()
        });
        let pad = smooth[1].len() / 2;
        KernelFit {
            target,
            smooth,
            scratch: std::cell::RefCell::new(vec![0.0; bins]),
            padded: std::cell::RefCell::new(vec![0.0; bins + 2 * pad]),
        }
    }

    /// The distance between a candidate's kernel and Mitchell's: the RMS difference of
    /// their cumulative weights plus 0.5× that of their weights smoothed over 1% and 3%
    /// of the ray.
    fn error(&self, passes: &[[[f64; 2]; MAX_TAPS]; HIERARCHICAL_PASSES], m: usize) -> f64 {
        let mut diff = self.scratch.borrow_mut();
        diff.iter_mut().for_each(|b| *b = 0.0);
        let [a, b, c] = passes;
        let taps = a[..m].iter().flat_map(|p| {
            b[..m].iter().flat_map(move |q| c[..m].iter().map(move |r| (1.0 - p[0] * q[0] * r[0], p[1] * q[1] * r[1])))
        });
        deposit(&mut diff, taps);
        diff.iter_mut().zip(&self.target).for_each(|(d, t)| *d -= t);
        let n = diff.len() as f64;
        let mut cumulative = 0.0;
        let cdf = diff.iter().map(|d| {
            cumulative += d;
            cumulative * cumulative
        });
        let mut e = (cdf.sum::<f64>() / n).sqrt();
        let mut padded = self.padded.borrow_mut();
        let pad = (padded.len() - diff.len()) / 2;
        padded[pad..pad + diff.len()].copy_from_slice(&diff);
        for kernel in &self.smooth {
            let r = kernel.len() / 2;
            let smoothed = (0..diff.len()).step_by(2).map(|i| {
                let window = &padded[pad + i - r..pad + i + r + 1];
                let s: f64 = window.iter().zip(kernel).map(|(d, w)| d * w).sum();
                s * s
            });
            e += 0.5 * (smoothed.sum::<f64>() / (n / 2.0)).sqrt();
        }
        if e.is_finite() {
            e
        } else {
            f64::MAX
        }
    }
}

/// Adds taps (u, weight), normalised to a total of 1, into `bins` with linear
/// interpolation between bin centres, so that the score changes smoothly with the taps.
fn deposit(bins: &mut [f64], taps: impl Iterator<Item = (f64, f64)> + Clone) {
    let total: f64 = taps.clone().map(|t| t.1).sum();
    if total <= 0.0 || !total.is_finite() {
        return;
    }
    let last = bins.len() - 1;
    for (u, w) in taps {
        let x = (u / BIN - 0.5).clamp(0.0, last as f64);
        let i = (x.floor() as usize).min(last);
        let f = x - i as f64;
        bins[i] += w / total * (1.0 - f);
        bins[(i + 1).min(last)] += w / total * f;
    }
}

/// Nelder–Mead downhill simplex: minimises `f` from `x0`, with initial steps `scale`,
/// for at most `iterations` iterations. Deterministic.
fn nelder_mead(f: impl Fn(&[f64]) -> f64, x0: Vec<f64>, scale: f64, iterations: usize) -> Vec<f64> {
    let n = x0.len();
    let mut simplex: Vec<Vec<f64>> = (0..=n)
        .map(|i| {
            let mut x = x0.clone();
            if i > 0 {
                x[i - 1] += scale * x[i - 1].abs().max(0.1);
            }
            x
        })
        .collect();
    let mut values: Vec<f64> = simplex.iter().map(|x| f(x)).collect();
    let along = |c: &[f64], x: &[f64], t: f64| -> Vec<f64> { c.iter().zip(x).map(|(c, x)| c + t * (x - c)).collect() };
    for _ in 0..iterations {
        let mut order: Vec<usize> = (0..=n).collect();
        order.sort_by(|a, b| values[*a].total_cmp(&values[*b]));
        simplex = order.iter().map(|&i| simplex[i].clone()).collect();
        values = order.iter().map(|&i| values[i]).collect();
        let centroid: Vec<f64> = (0..n).map(|k| simplex[..n].iter().map(|x| x[k]).sum::<f64>() / n as f64).collect();
        let reflected = along(&centroid, &simplex[n], -1.0);
        let fr = f(&reflected);
        if fr < values[0] {
            let expanded = along(&centroid, &simplex[n], -2.0);
            let fe = f(&expanded);
            (simplex[n], values[n]) = if fe < fr { (expanded, fe) } else { (reflected, fr) };
        } else if fr < values[n - 1] {
            (simplex[n], values[n]) = (reflected, fr);
        } else {
            let contracted = along(&centroid, &simplex[n], 0.5);
            let fc = f(&contracted);
            if fc < values[n] {
                (simplex[n], values[n]) = (contracted, fc);
            } else {
                for i in 1..=n {
                    simplex[i] = along(&simplex[0], &simplex[i], 0.5);
                    values[i] = f(&simplex[i]);
                }
            }
        }
    }
    let best = (0..=n).min_by(|a, b| values[*a].total_cmp(&values[*b])).unwrap_or(0);
    simplex.swap_remove(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_matches_mitchells_kernel_better_than_its_start() {
        for (density, samples, decay) in [(0.9, 64, 0.96), (0.9, 128, 0.96), (0.5, 27, 0.9), (1.5, 200, 0.99)] {
            let m = hierarchical_taps(samples) as usize;
            let fit = KernelFit::new(density, samples, decay);
            let kernel = hierarchical_kernel(density as f32, samples, decay as f32);
            assert_eq!(kernel, hierarchical_kernel(density as f32, samples, decay as f32), "deterministic");
            let (before, after) =
                (fit.error(&tables(&start(density, samples, decay, m), m), m), fit.error(&kernel.passes, m));
            println!("{density}/{samples}/{decay}: {before} → {after}");
            assert!(after < 0.7 * before, "{density}/{samples}/{decay}: {before} → {after}");
            let total: f64 = kernel.combined().iter().map(|t| t[1]).sum();
            let mitchell: f64 = mitchell_taps(density, samples, decay).map(|t| t.1).sum();
            assert!((total / mitchell - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn degenerate_parameters_give_finite_tables() {
        for (density, samples, decay) in
            [(0.0, 64, 0.96), (0.9, 1, 0.96), (0.9, 64, 0.0), (0.9, 64, 1.0), (2.0, 512, 1.0), (f32::NAN, 64, f32::NAN)]
        {
            let kernel = hierarchical_kernel(density, samples, decay);
            assert!(kernel.passes.iter().flatten().flatten().all(|v| v.is_finite() && *v >= 0.0), "{kernel:?}");
        }
    }
}
