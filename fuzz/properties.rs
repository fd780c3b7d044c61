#![allow(dead_code)] // each fuzz target uses one of these
//! The properties the fuzz targets check, shared with `tests/fuzz_regressions.rs`, which
//! runs the committed corpus and every crash found through them without libFuzzer.

use komorebi::scene::gltf_file::{load_bytes, FileLimits};
use komorebi::Settings;

/// The preset parser on arbitrary bytes: no panic, and settings it accepts save and
/// load back unchanged.
pub fn preset(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(settings) = Settings::from_preset_text("fuzz.toml", text) {
        let saved = settings.to_toml();
        let again = Settings::from_preset_text("saved.toml", &saved)
            .unwrap_or_else(|e| panic!("accepted settings do not load back: {e}\n{saved}"));
        assert!(again == settings, "settings changed on a save and load:\n{saved}");
    }
}

/// The glTF loader on arbitrary bytes (JSON glTF and GLB): no panic, and a scene it
/// accepts stays within its limits with finite bounds. A base directory that does not
/// exist (under the temporary directory) keeps external URIs unreadable.
pub fn gltf(data: &[u8]) {
    let limits = FileLimits { max_buffer_bytes: 1 << 24, max_layers: 16 };
    if let Ok((scene, _info)) =
        load_bytes(data, "fuzz.glb", &std::env::temp_dir().join("komorebi-fuzz-no-such-dir"), &limits)
    {
        let vertex = std::mem::size_of::<komorebi::scene::Vertex>() as u64;
        for mesh in [&scene.opaque, &scene.foliage] {
            let bytes = mesh.vertices.len() as u64 * vertex;
            assert!(bytes <= limits.max_buffer_bytes, "{bytes} vertex bytes beyond the limit");
        }
        // The bounds as `Scene::build` takes them: finite, or the frame's shadow fit breaks.
        let bounds = scene.opaque.bounds().union(&scene.foliage.bounds());
        assert!(bounds.min.is_finite() && bounds.max.is_finite(), "non-finite bounds {bounds:?}");
    }
}
