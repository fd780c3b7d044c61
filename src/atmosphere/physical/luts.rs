//! Hillaire's (2020) tables in f64, with the parameterisations `shaders/atmosphere.wgsl`
//! uses, and the sky's radiance marched through them. Each table here is built by the
//! same algorithm as its GPU twin, at any resolution and sample count, so a test can hold
//! the GPU to it and a finer one can hold both to the integral.

use super::{par_map, Atmosphere};
use crate::atmosphere::phase::{henyey_greenstein, rayleigh};
use glam::DVec3;
use std::f64::consts::PI;

/// The GPU's table sizes and sample counts (Hillaire's, but 64 steps along a
/// transmittance ray, so that the table is exact against the closed forms).
pub mod gpu {
    /// Transmittance table, (x_μ, x_r).
    pub const TRANSMITTANCE: (u32, u32) = (256, 64);
    /// Steps along each transmittance ray.
    pub const TRANSMITTANCE_STEPS: u32 = 64;
    /// Multiple-scattering table, (μ_s, altitude).
    pub const MULTIPLE: (u32, u32) = (32, 32);
    /// Directions per multiple-scattering texel: an 8×8 equal-area grid on the sphere.
    pub const MULTIPLE_DIRECTIONS: u32 = 8;
    /// Steps along each of those directions.
    pub const MULTIPLE_STEPS: u32 = 20;
    /// Sky-view table, (azimuth from the sun, zenith angle).
    pub const SKY_VIEW: (u32, u32) = (192, 108);
    /// Steps along each sky-view ray.
    pub const SKY_VIEW_STEPS: u32 = 40;
    /// Aerial-perspective volume: 32 × 32 texels of the screen, 32 depth slices.
    pub const AERIAL: u32 = 32;
}

/// A table over two coordinates in [0, 1], each sampled at both ends (texel centres at
/// 0 and 1, as `textureSampleLevel` with the sub-texel mapping reads them).
#[derive(Clone, Debug)]
pub struct Table {
    /// Texels along the first coordinate.
    pub width: usize,
    /// Texels along the second coordinate.
    pub height: usize,
    /// Row-major values.
    pub data: Vec<DVec3>,
}

impl Table {
    /// Each texel's value from its coordinates.
    pub fn build(width: usize, height: usize, f: impl Fn(f64, f64) -> DVec3 + Sync) -> Self {
        let data = par_map(width * height, |i| {
            let (x, y) = (i % width, i / width);
            f(x as f64 / (width - 1) as f64, y as f64 / (height - 1) as f64)
        });
        Table { width, height, data }
    }

    /// Bilinear interpolation, clamped to the edges.
    pub fn sample(&self, u: f64, v: f64) -> DVec3 {
        let fx = u.clamp(0.0, 1.0) * (self.width - 1) as f64;
        let fy = v.clamp(0.0, 1.0) * (self.height - 1) as f64;
        let (x0, y0) = ((fx as usize).min(self.width - 2), (fy as usize).min(self.height - 2));
        let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
        let at = |x: usize, y: usize| self.data[y * self.width + x];
        let top = at(x0, y0).lerp(at(x0 + 1, y0), ax);
        let bottom = at(x0, y0 + 1).lerp(at(x0 + 1, y0 + 1), ax);
        top.lerp(bottom, ay)
    }
}

/// Bruneton's transmittance coordinates of (r, μ) for a ray that reaches the top: x_μ
/// from the distance to the top between its least and its largest at this radius, x_r
/// from the distance to the horizon.
pub fn transmittance_coords(atm: &Atmosphere, r: f64, mu: f64) -> (f64, f64) {
    let h = (atm.top_km * atm.top_km - atm.bottom_km * atm.bottom_km).sqrt();
    let rho = (r * r - atm.bottom_km * atm.bottom_km).max(0.0).sqrt();
    let d = atm.distance_to_top(r, mu);
    let (d_min, d_max) = (atm.top_km - r, rho + h);
    ((d - d_min) / (d_max - d_min).max(1e-12), rho / h)
}

/// The inverse of [`transmittance_coords`].
pub fn transmittance_ray(atm: &Atmosphere, x_mu: f64, x_r: f64) -> (f64, f64) {
    let h = (atm.top_km * atm.top_km - atm.bottom_km * atm.bottom_km).sqrt();
    let rho = h * x_r;
    let r = (rho * rho + atm.bottom_km * atm.bottom_km).sqrt();
    let (d_min, d_max) = (atm.top_km - r, rho + h);
    let d = d_min + x_mu * (d_max - d_min);
    let mu = if d <= 0.0 { 1.0 } else { (h * h - rho * rho - d * d) / (2.0 * r * d) };
    (r, mu.clamp(-1.0, 1.0))
}

/// Hillaire's sky-view coordinates of a direction seen from radius `r`: u from the
/// cosine of its azimuth from the sun's (u = sqrt((1 − cos)/2), dense toward the sun),
/// v from its zenith angle, the upper half above the horizon and the lower half below,
/// each squared toward the horizon where the sky changes fastest.
pub fn sky_view_coords(atm: &Atmosphere, r: f64, zenith_angle: f64, azimuth_cos: f64) -> (f64, f64) {
    let (horizon, beta) = horizon_angles(atm, r);
    let v = if zenith_angle < horizon {
        let c = 1.0 - (1.0 - zenith_angle / horizon).max(0.0).sqrt();
        0.5 * c
    } else {
        0.5 + 0.5 * ((zenith_angle - horizon) / beta).clamp(0.0, 1.0).sqrt()
    };
    (((1.0 - azimuth_cos) * 0.5).clamp(0.0, 1.0).sqrt(), v)
}

/// The inverse of [`sky_view_coords`]: (zenith angle, cosine of the azimuth from the sun).
pub fn sky_view_ray(atm: &Atmosphere, r: f64, u: f64, v: f64) -> (f64, f64) {
    let (horizon, beta) = horizon_angles(atm, r);
    let zenith = if v < 0.5 {
        let c = 1.0 - 2.0 * v;
        horizon * (1.0 - c * c)
    } else {
        let c = 2.0 * v - 1.0;
        horizon + beta * c * c
    };
    (zenith, 1.0 - 2.0 * u * u)
}

/// The horizon's zenith angle from radius `r` and the angle β below it to the nadir.
fn horizon_angles(atm: &Atmosphere, r: f64) -> (f64, f64) {
    let cos_beta = ((r * r - atm.bottom_km * atm.bottom_km).max(0.0).sqrt() / r).clamp(0.0, 1.0);
    let beta = cos_beta.acos();
    (PI - beta, beta)
}

/// A direction in the local frame of an eye on the y axis, the sun in the xy plane.
pub fn direction(zenith_angle: f64, azimuth_cos: f64) -> DVec3 {
    let s = zenith_angle.sin();
    let az_sin = (1.0 - azimuth_cos * azimuth_cos).max(0.0).sqrt();
    DVec3::new(s * azimuth_cos, zenith_angle.cos(), s * az_sin)
}

/// The unit vector toward a sun of zenith cosine `mu_s` in that frame.
pub fn sun_direction(mu_s: f64) -> DVec3 {
    DVec3::new((1.0 - mu_s * mu_s).max(0.0).sqrt(), mu_s, 0.0)
}

/// Single scattering alone: nothing after the first.
pub struct SingleOnly;

/// Hillaire's tables for one atmosphere: transmittance and multiple scattering.
pub struct Luts {
    /// The atmosphere they describe.
    pub atm: Atmosphere,
    /// Transmittance to the top, over [`transmittance_coords`].
    pub transmittance: Table,
    /// Ψ_ms over (0.5 + 0.5·μ_s, altitude / thickness): the isotropic radiance of every
    /// order above the first, per unit of the sun's illuminance.
    pub multiple: Table,
}

/// Resolutions and sample counts of [`Luts`].
#[derive(Clone, Copy, Debug)]
pub struct LutSizes {
    /// Transmittance table size.
    pub transmittance: (usize, usize),
    /// Steps per transmittance ray.
    pub transmittance_steps: usize,
    /// Multiple-scattering table size.
    pub multiple: (usize, usize),
    /// Directions per axis of the multiple-scattering sphere grid.
    pub multiple_directions: usize,
    /// Steps per multiple-scattering direction.
    pub multiple_steps: usize,
}

impl LutSizes {
    /// The GPU's.
    pub const GPU: LutSizes = LutSizes {
        transmittance: (gpu::TRANSMITTANCE.0 as usize, gpu::TRANSMITTANCE.1 as usize),
        transmittance_steps: gpu::TRANSMITTANCE_STEPS as usize,
        multiple: (gpu::MULTIPLE.0 as usize, gpu::MULTIPLE.1 as usize),
        multiple_directions: gpu::MULTIPLE_DIRECTIONS as usize,
        multiple_steps: gpu::MULTIPLE_STEPS as usize,
    };
    /// Fine enough that the tables' own error is far below the approximation's.
    pub const REFERENCE: LutSizes = LutSizes {
        transmittance: (512, 256),
        transmittance_steps: 512,
        multiple: (64, 64),
        multiple_directions: 32,
        multiple_steps: 128,
    };
}

impl Luts {
    /// Both tables, the second built from the first.
    pub fn new(atm: Atmosphere, sizes: LutSizes) -> Self {
        let (tw, th) = sizes.transmittance;
        let transmittance = Table::build(tw, th, |x_mu, x_r| {
            let (r, mu) = transmittance_ray(&atm, x_mu, x_r);
            (-atm.optical_depth(r, mu, atm.distance_to_top(r, mu), sizes.transmittance_steps)).exp()
        });
        let mut luts = Luts { atm, transmittance, multiple: Table { width: 2, height: 2, data: vec![DVec3::ZERO; 4] } };
        let (mw, mh) = sizes.multiple;
        luts.multiple = Table::build(mw, mh, |u, v| {
            let r = atm.bottom_km + v * (atm.top_km - atm.bottom_km);
            luts.multiple_scattering(r, 2.0 * u - 1.0, sizes.multiple_directions, sizes.multiple_steps)
        });
        luts
    }

    /// Transmittance from radius `r` to the top along zenith cosine `mu`; 0 where the
    /// ray meets the ground.
    pub fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        if self.atm.distance_to_ground(r, mu).is_some() {
            return DVec3::ZERO;
        }
        let (u, v) = transmittance_coords(&self.atm, r, mu);
        self.transmittance.sample(u, v)
    }

    /// Hillaire's Ψ_ms at (r, μ_s): the second order from an isotropic first
    /// scattering, L₂ = ∫ L(ω)·(1/4π) dω, times 1/(1 − f_ms) for every order after it,
    /// f_ms = ∫ L_f(ω)·(1/4π) dω the fraction of an isotropic radiance the air around
    /// scatters back. `n`×`n` equal-area directions, `steps` along each.
    pub fn multiple_scattering(&self, r: f64, mu_s: f64, n: usize, steps: usize) -> DVec3 {
        let sun = sun_direction(mu_s);
        let mut second = DVec3::ZERO;
        let mut f_ms = DVec3::ZERO;
        for i in 0..n {
            for j in 0..n {
                let mu = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let phi = 2.0 * PI * (j as f64 + 0.5) / n as f64;
                let s = (1.0 - mu * mu).max(0.0).sqrt();
                let dir = DVec3::new(s * phi.cos(), mu, s * phi.sin());
                let m = self.march(r, dir, sun, steps, f64::INFINITY, &Isotropic);
                second += m.radiance;
                f_ms += m.transfer;
            }
        }
        let count = (n * n) as f64;
        (second / count) / (DVec3::ONE - f_ms / count)
    }

    /// Ψ_ms from the table.
    pub fn multiple_at(&self, r: f64, mu_s: f64) -> DVec3 {
        let v = (r - self.atm.bottom_km) / (self.atm.top_km - self.atm.bottom_km);
        self.multiple.sample(0.5 + 0.5 * mu_s, v)
    }

    /// The radiance an eye at radius `r` sees along `view` (local frame, y up), the sun
    /// along `sun`, out to `max_km`, with Hillaire's multiple scattering; per unit of
    /// the sun's illuminance. No sun disk.
    pub fn sky(&self, r: f64, view: DVec3, sun: DVec3, steps: usize) -> DVec3 {
        self.march(r, view, sun, steps, f64::INFINITY, &HillaireOrders(self)).radiance
    }

    /// One ray through the air from radius `r` along `view`: first scattering of the
    /// sun by the real phase functions (isotropic for [`Isotropic`]'s table) plus
    /// `higher`'s, and the sunlit ground where the ray ends on it, each step's source
    /// integrated in closed form over the step's transmittance (Hillaire's
    /// energy-conserving step). Steps are at t = d·u² for a ray to the top, uniform
    /// for one that meets the ground.
    pub fn march(&self, r: f64, view: DVec3, sun: DVec3, steps: usize, max_km: f64, higher: &dyn Sources) -> March {
        let atm = &self.atm;
        let (length, ground) = atm.ray_length(r, view.y);
        let d = length.min(max_km);
        let eye = DVec3::new(0.0, r, 0.0);
        let nu = view.dot(sun);
        let mut m = March { radiance: DVec3::ZERO, transfer: DVec3::ZERO, transmittance: DVec3::ONE };
        let mut t0 = 0.0;
        for i in 0..steps {
            let u1 = (i + 1) as f64 / steps as f64;
            let t1 = if ground { d * u1 } else { d * u1 * u1 };
            let t = 0.5 * (t0 + t1);
            let p = eye + view * t;
            let rp = p.length();
            let medium = atm.medium_at(rp);
            let mu_s = p.dot(sun) / rp;
            let direct = if higher.direct() {
                self.to_top(rp, mu_s) * higher.phase(medium.rayleigh, medium.mie, nu, atm.mie_g)
            } else {
                DVec3::ZERO
            };
            let source = direct + higher.inscatter(self, p, view, sun);
            let ext = medium.extinction.max(DVec3::splat(1e-12));
            let step_t = (-ext * (t1 - t0)).exp();
            let through = m.transmittance * (DVec3::ONE - step_t) / ext;
            m.radiance += through * source;
            m.transfer += through * medium.scattering();
            m.transmittance *= step_t;
            t0 = t1;
        }
        if ground && d >= length {
            let p = eye + view * length;
            let up = p.normalize();
            let mu_s = up.dot(sun);
            let sunlit = self.to_top(atm.bottom_km, mu_s) * mu_s.max(0.0) * higher.direct() as u32 as f64;
            let e = sunlit + higher.ground_irradiance(self, p, sun);
            m.radiance += m.transmittance * atm.ground_albedo / PI * e;
        }
        m
    }
}

/// What [`Luts::march`] integrates along a ray.
#[derive(Clone, Copy, Debug)]
pub struct March {
    /// In-scattered radiance (and the lit ground's, where the ray ends on it).
    pub radiance: DVec3,
    /// ∫ T·σ_s dt: the radiance of a unit isotropic illumination scattered toward the eye.
    pub transfer: DVec3,
    /// Transmittance from the eye to the ray's end.
    pub transmittance: DVec3,
}

/// The sources of one march: the phase of the first scattering and everything else.
pub trait Sources: Sync {
    /// Whether the sun lights the air and the ground directly (false for an order above
    /// the first of the iterated-order reference).
    fn direct(&self) -> bool {
        true
    }
    /// β_R·P_R(ν) + β_M·P_M(ν) for the sun's first scattering.
    fn phase(&self, rayleigh_beta: DVec3, mie_beta: DVec3, nu: f64, g: f64) -> DVec3 {
        rayleigh_beta * rayleigh(nu) + mie_beta * henyey_greenstein(nu, g)
    }
    /// In-scattered radiance per km at `p` of the higher orders.
    fn inscatter(&self, luts: &Luts, p: DVec3, view: DVec3, sun: DVec3) -> DVec3;
    /// Irradiance on the ground at `p` beyond the direct sun's.
    fn ground_irradiance(&self, luts: &Luts, p: DVec3, sun: DVec3) -> DVec3;
}

/// Hillaire's multiple-scattering table's first scattering: isotropic, nothing after it.
pub struct Isotropic;

impl Sources for Isotropic {
    fn phase(&self, rayleigh_beta: DVec3, mie_beta: DVec3, _: f64, _: f64) -> DVec3 {
        (rayleigh_beta + mie_beta) / (4.0 * PI)
    }
    fn inscatter(&self, _: &Luts, _: DVec3, _: DVec3, _: DVec3) -> DVec3 {
        DVec3::ZERO
    }
    fn ground_irradiance(&self, _: &Luts, _: DVec3, _: DVec3) -> DVec3 {
        DVec3::ZERO
    }
}

/// The first scattering alone.
impl Sources for SingleOnly {
    fn inscatter(&self, _: &Luts, _: DVec3, _: DVec3, _: DVec3) -> DVec3 {
        DVec3::ZERO
    }
    fn ground_irradiance(&self, _: &Luts, _: DVec3, _: DVec3) -> DVec3 {
        DVec3::ZERO
    }
}

/// Hillaire's higher orders: σ_s·Ψ_ms(r, μ_s), isotropic.
pub struct HillaireOrders<'a>(pub &'a Luts);

impl Sources for HillaireOrders<'_> {
    fn inscatter(&self, luts: &Luts, p: DVec3, _: DVec3, sun: DVec3) -> DVec3 {
        let r = p.length();
        luts.atm.medium_at(r).scattering() * self.0.multiple_at(r, p.dot(sun) / r)
    }
    fn ground_irradiance(&self, _: &Luts, _: DVec3, _: DVec3) -> DVec3 {
        DVec3::ZERO
    }
}
