//! The physical sky of one frame, on the CPU: what the frame's uniforms need of it (the
//! sun's colour at the ground, the ambient sky, the clear air near the ground) from the
//! same tables the GPU builds, made once per atmosphere and shared.

use super::luts::{direction, sun_direction, LutSizes, Luts};
use super::Atmosphere;
use crate::atmosphere::Coefficients;
use crate::settings::{MultipleScattering, Settings, SkyModel};
use glam::DVec3;
use std::sync::{Arc, Mutex};

/// The lowest eye the sky is seen from, km above the ground: at the ground itself every
/// ray below the horizon would end at once.
pub const MIN_EYE_KM: f64 = 0.001;

/// The physical sky for one atmosphere and eye.
#[derive(Clone)]
pub struct PhysicalSky {
    /// The atmosphere.
    pub atm: Atmosphere,
    /// The eye's altitude above the planet's ground, km (`sky.altitude_m`).
    pub eye_km: f64,
    /// The sun's illuminance above the atmosphere, klx.
    pub sun_intensity: f64,
    /// Its tables at the GPU's sizes, shared by every frame of the same atmosphere.
    pub luts: Arc<Luts>,
    /// Where the GPU's sky takes its orders above the first from
    /// (`sky.multiple_scattering`). The CPU's ambient sky ([`PhysicalSky::radiance`])
    /// stays Hillaire's: iterating every order takes the CPU half a minute.
    pub multiple: MultipleScattering,
}

impl std::fmt::Debug for PhysicalSky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhysicalSky").field("atm", &self.atm).field("eye_km", &self.eye_km).finish_non_exhaustive()
    }
}

impl PhysicalSky {
    /// The settings' physical sky, or `None` for Preetham's.
    pub fn from_settings(s: &Settings) -> Option<Self> {
        (s.sky.model == SkyModel::Physical).then(|| {
            let atm = Atmosphere::from_settings(&s.sky, &s.atmosphere);
            let eye_km = (s.sky.altitude_m as f64 / 1000.0).max(MIN_EYE_KM);
            PhysicalSky {
                atm,
                eye_km,
                sun_intensity: s.atmosphere.sun_intensity as f64,
                luts: shared_luts(&atm),
                multiple: s.sky.multiple_scattering,
            }
        })
    }

    fn eye_radius(&self) -> f64 {
        self.atm.bottom_km + self.eye_km
    }

    /// Transmittance of the direct sunlight from the top of the atmosphere to the eye; 0
    /// once the sun's centre is below the horizon.
    pub fn sun_transmittance(&self, to_sun: DVec3) -> DVec3 {
        self.luts.to_top(self.eye_radius(), to_sun.y.clamp(-1.0, 1.0))
    }

    /// The sky's radiance along a world direction (y up), kcd/m², without the sun's
    /// disk: [`Luts::sky`] at the sky view's step count.
    pub fn radiance(&self, dir: DVec3, to_sun: DVec3) -> DVec3 {
        let (view, sun) = to_local(dir, to_sun);
        let steps = super::luts::gpu::SKY_VIEW_STEPS as usize;
        self.luts.sky(self.eye_radius(), view, sun, steps) * self.sun_intensity
    }

    /// The clear air at the eye, m⁻¹, for the shafts: the same Rayleigh and Mie
    /// scattering as the sky's (the aerosols' absorption, 10% of their extinction, is
    /// left out: the techniques' media only scatter).
    pub fn clear_air(&self) -> Coefficients {
        let m = self.atm.medium(self.eye_km);
        Coefficients { beta_rayleigh: m.rayleigh * 1e-3, beta_mie: m.mie * 1e-3, mie_g: self.atm.mie_g }
    }
}

/// A world direction and the sun's (y up) in the tables' frame, where the sun lies in
/// the xy plane: the sky depends on the azimuth between them, not on either's.
pub fn to_local(dir: DVec3, to_sun: DVec3) -> (DVec3, DVec3) {
    let flat = |v: DVec3| DVec3::new(v.x, 0.0, v.z).try_normalize();
    let az = match (flat(dir), flat(to_sun)) {
        (Some(a), Some(b)) => a.dot(b).clamp(-1.0, 1.0),
        _ => 1.0,
    };
    (direction(dir.y.clamp(-1.0, 1.0).acos(), az), sun_direction(to_sun.y.clamp(-1.0, 1.0)))
}

/// The tables of `atm` at the GPU's sizes: built on first use (about 0.1 s) and kept
/// while the atmosphere stays.
fn shared_luts(atm: &Atmosphere) -> Arc<Luts> {
    static LAST: Mutex<Option<(Atmosphere, Arc<Luts>)>> = Mutex::new(None);
    let mut last = LAST.lock().unwrap_or_else(|e| e.into_inner());
    match &*last {
        Some((a, luts)) if a == atm => luts.clone(),
        _ => {
            let luts = Arc::new(Luts::new(*atm, LutSizes::GPU));
            *last = Some((*atm, luts.clone()));
            luts
        }
    }
}
