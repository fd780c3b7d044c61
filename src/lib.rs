#![warn(missing_docs)]
//! Komorebi: sunlight shafts through foliage, on wgpu.
//!
//! The crate is usable four ways: the `komorebi` binary's viewer and headless renderer;
//! [`LightShafts`], which adds the shafts to an application's own wgpu frame;
//! [`Renderer`], the whole renderer on a device of yours; and the passes
//! ([`passes`], [`shafts`]) one by one.

pub mod atmosphere;
pub mod bench;
pub mod figures;
pub mod frame;
pub mod gpu;
pub mod headless;
pub mod library;
pub mod output;
pub mod passes;
pub mod render;
pub mod scene;
pub mod settings;
pub mod shaders;
pub mod shafts;
pub mod viewer;

/// The README's code blocks, compiled as doc tests so its library snippets cannot rot.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

pub use gpu::{GpuContext, GpuError};
pub use library::{
    AppFrame, CameraInput, CascadeInput, Cascades, Haze, LibraryError, LightShafts, Medium, ShadowInput, ShaftOptions,
    SunInput,
};
pub use render::Renderer;
pub use scene::DepthConvention;
pub use settings::Settings;
