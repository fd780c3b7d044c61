//! Komorebi: sunlight shafts through foliage, on wgpu.
//!
//! The crate is usable three ways: the `komorebi` binary's viewer and headless
//! renderer, and as a library of passes ([`render::Renderer`], [`passes`]) for any
//! wgpu application.

pub mod atmosphere;
pub mod bench;
pub mod figures;
pub mod frame;
pub mod gpu;
pub mod headless;
pub mod output;
pub mod passes;
pub mod render;
pub mod scene;
pub mod settings;
pub mod shaders;
pub mod shafts;
pub mod viewer;

pub use gpu::{GpuContext, GpuError};
pub use render::Renderer;
pub use settings::Settings;
