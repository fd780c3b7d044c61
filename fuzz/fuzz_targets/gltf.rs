//! The glTF loader on arbitrary bytes (see `properties::gltf`).
#![no_main]

#[path = "../properties.rs"]
mod properties;

libfuzzer_sys::fuzz_target!(|data: &[u8]| properties::gltf(data));
