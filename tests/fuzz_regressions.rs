//! The fuzz targets' properties (`fuzz/properties.rs`) on the committed corpus and on
//! every input the fuzzers found a crash with (`fuzz/regressions/`), in `cargo test`
//! without libFuzzer or nightly.

#[path = "../fuzz/properties.rs"]
mod properties;

use std::path::Path;

/// Every file under `fuzz/{corpus,regressions}/<target>/`; the corpus must not be empty.
fn inputs(target: &str) -> Vec<(String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut out = Vec::new();
    for kind in ["corpus", "regressions"] {
        let Ok(dir) = std::fs::read_dir(root.join(kind).join(target)) else { continue };
        for entry in dir.flatten().filter(|e| e.file_type().is_ok_and(|t| t.is_file())) {
            let name = format!("{kind}/{target}/{}", entry.file_name().to_string_lossy());
            out.push((name, std::fs::read(entry.path()).unwrap()));
        }
    }
    assert!(out.iter().any(|(n, _)| n.starts_with("corpus")), "no corpus for `{target}`");
    out
}

fn run(target: &str, property: fn(&[u8])) {
    for (name, data) in inputs(target) {
        let outcome = std::panic::catch_unwind(|| property(&data));
        assert!(outcome.is_ok(), "{name}: the `{target}` property failed (see the panic above)");
    }
}

#[test]
fn the_preset_corpus_and_crashes_hold_the_preset_properties() {
    run("preset", properties::preset);
}

#[test]
fn the_gltf_corpus_and_crashes_hold_the_gltf_properties() {
    run("gltf", properties::gltf);
}
