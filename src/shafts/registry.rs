//! The one list of techniques. `--technique`, the viewer's menu and keys 1–9, `bench`'s
//! sweep, `compare` and the library entry point all read it; adding a technique is its
//! module plus one line here.

use super::{ShaftTechnique, TechniqueGpu};

/// One rung of a quality ladder: `--set` overrides (key, value).
pub type Rung = Vec<(&'static str, String)>;

/// One registered technique.
pub struct TechniqueEntry {
    /// The name `--technique` and presets use.
    pub name: &'static str,
    /// One line for menus and `--help`.
    pub summary: &'static str,
    /// Builds the technique's pipelines.
    pub create: fn(&TechniqueGpu) -> Box<dyn ShaftTechnique>,
    /// The quality ladder `bench` sweeps: each rung is a set of `--set` overrides
    /// (empty: the defaults). `quick` keeps a few rungs.
    pub ladder: fn(quick: bool) -> Vec<Rung>,
    /// Whether [`crate::LightShafts`] offers it for an application's own frame.
    pub library: bool,
    /// The brute-force method it approximates, as `--set` overrides of the given
    /// settings: `bench --speedup` times both and scores both against the reference.
    pub brute_force: Option<fn(&crate::settings::Settings) -> Rung>,
}

/// Every technique, in menu order.
pub const REGISTRY: &[TechniqueEntry] =
    &[super::none::ENTRY, super::radial::ENTRY, super::volumetric::ENTRY, super::epipolar::ENTRY, super::froxel::ENTRY];

/// The registered names, in order.
pub fn names() -> impl Iterator<Item = &'static str> {
    REGISTRY.iter().map(|e| e.name)
}

/// The registry index of a technique name.
pub fn index_of(name: &str) -> Option<usize> {
    REGISTRY.iter().position(|e| e.name == name)
}

/// The entry of a technique name.
pub fn entry(name: &str) -> Option<&'static TechniqueEntry> {
    REGISTRY.iter().find(|e| e.name == name)
}
