//! Scattering physics in f64: coefficients, phase functions and the single-scattering
//! integral. These are the references the shaders are tested against; the GPU gets
//! their values as uniforms, computed once per frame here.

pub mod coefficients;
pub mod height_fog;
pub mod local_light;
pub mod noise;
pub mod phase;
pub mod preetham;
pub mod scattering;
pub mod sunlight;
pub mod volumes;

pub use coefficients::Coefficients;
pub use height_fog::HeightFog;
