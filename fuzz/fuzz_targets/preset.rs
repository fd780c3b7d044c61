//! The preset parser on arbitrary text (see `properties::preset`).
#![no_main]

#[path = "../properties.rs"]
mod properties;

libfuzzer_sys::fuzz_target!(|data: &[u8]| properties::preset(data));
