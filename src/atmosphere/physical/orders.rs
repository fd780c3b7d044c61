//! Multiple scattering by iterated orders, Bruneton's method in f64: the reference that
//! measures Hillaire's f_ms approximation instead of assuming it.
//!
//! Order n's radiance field L_n(x, ω) is kept on a grid of points (altitude, sun zenith
//! cosine) and directions (zenith cosine, azimuth from the sun). Each order:
//! - scatters L_n into the next order's source J_{n+1}(x, ω) = σ_R·∫P_R·L_n dω' +
//!   σ_M·∫P_M·L_n dω' (real phase functions, each quadrature normalised so it keeps
//!   energy), and L_n's irradiance on the ground into its reflection;
//! - marches J_{n+1} and the reflected ground along every grid ray into L_{n+1}.
//!
//! The sky an eye sees is then the first scattering, marched exactly, plus Σ_{n≥2} J_n
//! and the ground's Σ_{n≥1} reflection marched along its ray.

use super::luts::{sun_direction, Luts, March, Sources};
use super::{local_angles, par_map, Atmosphere};
use crate::atmosphere::phase::{henyey_greenstein, rayleigh};
use glam::DVec3;
use std::f64::consts::PI;

/// The reference's grid and sample counts.
#[derive(Clone, Copy, Debug)]
pub struct OrderSizes {
    /// Altitudes, squared toward the ground.
    pub altitudes: usize,
    /// Sun zenith cosines, uniform over [−1, 1].
    pub suns: usize,
    /// Direction zenith cosines (equal-area midpoints).
    pub zeniths: usize,
    /// Direction azimuths from the sun over [0, π] (the field is symmetric about the
    /// sun's vertical plane).
    pub azimuths: usize,
    /// Steps along each grid ray.
    pub steps: usize,
    /// Scattering orders summed (the first included).
    pub orders: usize,
}

impl OrderSizes {
    /// The grid the tests use: about 30 s on two cores, within 0.5% of a grid twice as
    /// fine in luminance (28 altitudes, 49 suns, 64 × 16 directions, 48 steps).
    pub const TEST: OrderSizes =
        OrderSizes { altitudes: 20, suns: 33, zeniths: 32, azimuths: 12, steps: 32, orders: 8 };

    /// The GPU's (`sky.multiple_scattering = orders`): the same grid, so that the GPU
    /// iterates what the reference iterates and a test can hold one to the other.
    pub const GPU: OrderSizes = OrderSizes::TEST;

    /// Directions per grid point.
    pub fn directions(&self) -> usize {
        self.zeniths * self.azimuths
    }

    /// Grid points (altitudes × sun cosines).
    pub fn points(&self) -> usize {
        self.altitudes * self.suns
    }
}

/// The scattering step's weights for the GPU, in f32: for each pair (out direction o,
/// in direction q), row-major in o, Rayleigh's and Mie's shares of q's radiance (and its
/// mirror's) that scatter toward o, each row normalised as the reference's is.
pub fn phase_weights(atm: &Atmosphere, sizes: OrderSizes) -> Vec<[f32; 2]> {
    let (r, m) = Grid::new(atm, sizes).phase_weights(atm.mie_g);
    r.iter().zip(&m).map(|(&r, &m)| [r as f32, m as f32]).collect()
}

/// The higher orders of one atmosphere, ready to light any ray.
pub struct Orders {
    sizes: OrderSizes,
    /// Σ_{n≥2} J_n on the grid, km⁻¹ per unit of the sun's illuminance.
    source: Vec<DVec3>,
    /// Σ_{n≥1} of the ground's irradiance from the sky, per sun cosine.
    ground: Vec<DVec3>,
    /// Each order's share of the sky's luminance at the ground grid point with the sun
    /// 30° up, averaged over the grid's directions (order 1 first).
    pub order_luminance: Vec<f64>,
}

impl Orders {
    /// Iterates `sizes.orders` orders through `luts`' transmittance.
    pub fn new(luts: &Luts, sizes: OrderSizes) -> Self {
        let grid = Grid::new(&luts.atm, sizes);
        let (weights_r, weights_m) = grid.phase_weights(luts.atm.mie_g);
        let mut field = grid.single(luts);
        let mut source = vec![DVec3::ZERO; field.len()];
        let mut ground = vec![DVec3::ZERO; sizes.suns];
        let mut order_luminance = vec![grid.probe(&field)];
        for _ in 1..sizes.orders {
            let irradiance = grid.ground_irradiance(&field);
            let next = grid.scatter(luts, &field, &weights_r, &weights_m);
            for (s, j) in source.iter_mut().zip(&next) {
                *s += *j;
            }
            let order = OrderSources { grid: &grid, source: &next, ground: &irradiance };
            field = grid.march_all(luts, &order);
            order_luminance.push(grid.probe(&field));
            for (g, e) in ground.iter_mut().zip(&irradiance) {
                *g += *e;
            }
        }
        Orders { sizes, source, ground, order_luminance }
    }

    /// The radiance an eye at radius `r` sees along `view` (local frame, y up), every
    /// order summed; per unit of the sun's illuminance. No sun disk.
    pub fn sky(&self, luts: &Luts, r: f64, view: DVec3, sun: DVec3, steps: usize) -> DVec3 {
        self.march(luts, r, view, sun, steps, f64::INFINITY).radiance
    }

    /// [`Luts::march`] out to `max_km` with every order: the aerial perspective's
    /// reference.
    pub fn march(&self, luts: &Luts, r: f64, view: DVec3, sun: DVec3, steps: usize, max_km: f64) -> March {
        let grid = Grid::new(&luts.atm, self.sizes);
        let all = AllOrders(OrderSources { grid: &grid, source: &self.source, ground: &self.ground });
        luts.march(r, view, sun, steps, max_km, &all)
    }
}

/// The grid's coordinates and quadrature.
struct Grid {
    atm: Atmosphere,
    sizes: OrderSizes,
    /// Each direction's (zenith cosine, azimuth, quadrature weight of it and its mirror).
    directions: Vec<(f64, f64, f64)>,
}

impl Grid {
    fn new(atm: &Atmosphere, sizes: OrderSizes) -> Self {
        let (nz, na) = (sizes.zeniths, sizes.azimuths);
        let weight = 2.0 * (2.0 / nz as f64) * (PI / na as f64);
        let directions = (0..nz * na)
            .map(|q| {
                let mu = -1.0 + ((q / na) as f64 + 0.5) * 2.0 / nz as f64;
                let phi = ((q % na) as f64 + 0.5) * PI / na as f64;
                (mu, phi, weight)
            })
            .collect();
        Grid { atm: *atm, sizes, directions }
    }

    fn points(&self) -> usize {
        self.sizes.points()
    }

    /// Grid point `g`'s radius and sun zenith cosine.
    fn point(&self, g: usize) -> (f64, f64) {
        let (i, s) = (g / self.sizes.suns, g % self.sizes.suns);
        let x = i as f64 / (self.sizes.altitudes - 1) as f64;
        let r = self.atm.bottom_km + (self.atm.top_km - self.atm.bottom_km) * x * x;
        (r.min(self.atm.top_km - 1e-6), -1.0 + 2.0 * s as f64 / (self.sizes.suns - 1) as f64)
    }

    fn direction(&self, q: usize) -> DVec3 {
        let (mu, phi, _) = self.directions[q];
        let s = (1.0 - mu * mu).max(0.0).sqrt();
        DVec3::new(s * phi.cos(), mu, s * phi.sin())
    }

    /// W[o][q] for each phase function: the share of direction q's radiance (and its
    /// mirror's) scattered toward direction o, normalised over q.
    fn phase_weights(&self, g: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.directions.len();
        let mirror = |d: DVec3| DVec3::new(d.x, d.y, -d.z);
        let build = |p: &dyn Fn(f64) -> f64| {
            let mut w = vec![0.0; n * n];
            for o in 0..n {
                let out = self.direction(o);
                let row = &mut w[o * n..(o + 1) * n];
                for (q, cell) in row.iter_mut().enumerate() {
                    let d = self.direction(q);
                    *cell = 0.5 * self.directions[q].2 * (p(out.dot(d)) + p(out.dot(mirror(d))));
                }
                let sum: f64 = row.iter().sum();
                row.iter_mut().for_each(|c| *c /= sum);
            }
            w
        };
        (build(&rayleigh), build(&|c| henyey_greenstein(c, g)))
    }

    /// L_1 on the grid: the first scattering and the sunlit ground, marched.
    fn single(&self, luts: &Luts) -> Vec<DVec3> {
        self.march_all(luts, &super::luts::SingleOnly)
    }

    /// Every grid ray marched through `sources`.
    fn march_all(&self, luts: &Luts, sources: &dyn Sources) -> Vec<DVec3> {
        let nq = self.directions.len();
        let rows = par_map(self.points(), |g| {
            let (r, mu_s) = self.point(g);
            let sun = sun_direction(mu_s);
            (0..nq)
                .map(|q| luts.march(r, self.direction(q), sun, self.sizes.steps, f64::INFINITY, sources).radiance)
                .collect::<Vec<_>>()
        });
        rows.concat()
    }

    /// J_{n+1} from L_n at every grid point.
    fn scatter(&self, luts: &Luts, field: &[DVec3], wr: &[f64], wm: &[f64]) -> Vec<DVec3> {
        let nq = self.directions.len();
        let rows = par_map(self.points(), |g| {
            let medium = luts.atm.medium_at(self.point(g).0);
            let l = &field[g * nq..(g + 1) * nq];
            (0..nq)
                .map(|o| {
                    let (row_r, row_m) = (&wr[o * nq..(o + 1) * nq], &wm[o * nq..(o + 1) * nq]);
                    let (mut sr, mut sm) = (DVec3::ZERO, DVec3::ZERO);
                    for q in 0..nq {
                        sr += l[q] * row_r[q];
                        sm += l[q] * row_m[q];
                    }
                    medium.rayleigh * sr + medium.mie * sm
                })
                .collect::<Vec<_>>()
        });
        rows.concat()
    }

    /// The irradiance L_n casts on the ground, per sun cosine.
    fn ground_irradiance(&self, field: &[DVec3]) -> Vec<DVec3> {
        let nq = self.directions.len();
        (0..self.sizes.suns)
            .map(|s| {
                let l = &field[s * nq..(s + 1) * nq];
                (0..nq)
                    .filter(|&q| self.directions[q].0 > 0.0)
                    .map(|q| l[q] * self.directions[q].0 * self.directions[q].2)
                    .sum()
            })
            .collect()
    }

    /// The mean luminance of a field at the ground, the sun 30° up.
    fn probe(&self, field: &[DVec3]) -> f64 {
        let nq = self.directions.len();
        let s = ((0.5f64 + 1.0) * 0.5 * (self.sizes.suns - 1) as f64).round() as usize;
        field[s * nq..(s + 1) * nq].iter().map(|&l| super::luminance(l)).sum::<f64>() / nq as f64
    }

    /// A table over the grid, interpolated at `p` (relative to the planet's centre) for
    /// an eye looking along `view`, the sun along `sun`: multilinear in the four
    /// coordinates.
    fn sample(&self, table: &[DVec3], p: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        let z = &self.sizes;
        let r = p.length();
        let (mu, mu_s, nu) = local_angles(p, view, sun);
        let across = ((1.0 - mu * mu) * (1.0 - mu_s * mu_s)).sqrt();
        let phi = if across > 1e-9 { ((nu - mu * mu_s) / across).clamp(-1.0, 1.0).acos() } else { 0.0 };
        let h = ((r - self.atm.bottom_km) / (self.atm.top_km - self.atm.bottom_km)).clamp(0.0, 1.0);
        let axes = [
            axis(h.sqrt() * (z.altitudes - 1) as f64, z.altitudes),
            axis((mu_s + 1.0) * 0.5 * (z.suns - 1) as f64, z.suns),
            axis((mu + 1.0) * 0.5 * z.zeniths as f64 - 0.5, z.zeniths),
            axis(phi / PI * z.azimuths as f64 - 0.5, z.azimuths),
        ];
        let mut sum = DVec3::ZERO;
        for corner in 0..16 {
            let mut index = 0;
            let mut weight = 1.0;
            for (k, &(i0, a)) in axes.iter().enumerate() {
                let hi = corner >> k & 1 == 1;
                let n = [z.altitudes, z.suns, z.zeniths, z.azimuths][k];
                index = index * n + (i0 + hi as usize).min(n - 1);
                weight *= if hi { a } else { 1.0 - a };
            }
            if weight > 0.0 {
                sum += table[index] * weight;
            }
        }
        sum
    }

    /// The ground's table at `p` for the sun along `sun`.
    fn sample_ground(&self, ground: &[DVec3], p: DVec3, sun: DVec3) -> DVec3 {
        let mu_s = p.normalize().dot(sun);
        let (i0, a) = axis((mu_s + 1.0) * 0.5 * (self.sizes.suns - 1) as f64, self.sizes.suns);
        ground[i0].lerp(ground[(i0 + 1).min(self.sizes.suns - 1)], a)
    }
}

/// The lower index and the weight of the upper along one axis of `n` samples.
fn axis(x: f64, n: usize) -> (usize, f64) {
    let x = x.clamp(0.0, (n - 1) as f64);
    let i = (x as usize).min(n.saturating_sub(2));
    (i, x - i as f64)
}

/// One order above the first: its source and the ground lit by the order before.
struct OrderSources<'a> {
    grid: &'a Grid,
    source: &'a [DVec3],
    ground: &'a [DVec3],
}

impl Sources for OrderSources<'_> {
    fn direct(&self) -> bool {
        false
    }
    fn inscatter(&self, _: &Luts, p: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        self.grid.sample(self.source, p, view, sun)
    }
    fn ground_irradiance(&self, _: &Luts, p: DVec3, sun: DVec3) -> DVec3 {
        self.grid.sample_ground(self.ground, p, sun)
    }
}

/// The sun's first scattering plus every higher order.
struct AllOrders<'a>(OrderSources<'a>);

impl Sources for AllOrders<'_> {
    fn inscatter(&self, luts: &Luts, p: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        self.0.inscatter(luts, p, view, sun)
    }
    fn ground_irradiance(&self, luts: &Luts, p: DVec3, sun: DVec3) -> DVec3 {
        self.0.ground_irradiance(luts, p, sun)
    }
}
