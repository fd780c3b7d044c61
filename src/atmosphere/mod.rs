//! Scattering physics in f64: coefficients, phase functions and the single-scattering
//! integral. These are the references the shaders are tested against; the GPU gets
//! their values as uniforms, computed once per frame here.

pub mod coefficients;
pub mod height_fog;
pub mod local_light;
pub mod noise;
pub mod phase;
pub mod physical;
pub mod preetham;
pub mod scattering;
pub mod sunlight;
pub mod volumes;

pub use coefficients::Coefficients;
pub use height_fog::HeightFog;

/// Whether the medium varies in space: a height fog (falloff or noise) or fog volumes.
/// The shaders then take their heterogeneous paths; the resolve adds the fog's optical
/// depth to a homogeneous transmittance only then (its pipeline constant, as the check
/// costs lavapipe a per-pixel storage load).
pub fn medium_varies(a: &crate::settings::AtmosphereSettings) -> bool {
    HeightFog::from_settings(a).is_some() || !a.volumes.is_empty()
}
