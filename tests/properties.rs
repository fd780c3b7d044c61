//! Property tests (#16): arbitrary `--set` strings and TOML presets, random and mutated
//! from the real ones, never panic, and every error names the offending key or file.
//! (The CLI's argument vectors are in `src/main.rs`'s own tests.)

use komorebi::Settings;
use proptest::prelude::*;

fn config() -> ProptestConfig {
    ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() }
}

/// A settings key: a real one, a real one mangled, or anything.
fn key() -> impl Strategy<Value = String> {
    let real: Vec<String> = komorebi::settings::RANGES
        .iter()
        .map(|r| r.key.to_string())
        .chain(komorebi::settings::choice_keys().map(String::from))
        .chain(["scene.path", "shadow.cache", "volumetric.temporal", "camera.position"].map(String::from))
        .collect();
    prop_oneof![
        proptest::sample::select(real.clone()),
        (proptest::sample::select(real), "[a-z._]{0,6}").prop_map(|(k, junk)| format!("{k}{junk}")),
        "[a-zA-Z0-9_.\\[\\]\"= -]{0,24}",
    ]
}

/// A value: numbers at and past the ranges, NaN and infinities, names, arrays, junk.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("[1, 2]".to_string()),
        Just("[nan, 0, 0]".to_string()),
        Just("true".to_string()),
        "[a-z_]{0,12}",
        "\\PC{0,16}",
    ]
}

fn names_the_key(err: &str, key: &str) -> bool {
    err.contains(key.trim()) || err.contains("key=value") || key.trim().is_empty()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_overrides_never_panic_and_errors_name_the_key(k in key(), v in value()) {
        let text = format!("{k}={v}");
        if let Err(e) = Settings::load(None, std::slice::from_ref(&text)) {
            let err = e.to_string();
            // The key is what precedes the first `=`, as the parser splits it.
            let k = text.split_once('=').map_or("", |(k, _)| k);
            // Cross-field rules name the key they check, which may be another one.
            let cross = err.contains("must be greater") || err.contains("must differ") || err.contains("needs a file");
            prop_assert!(names_the_key(&err, k) || cross, "`{text}`: {err}");
        }
    }

    #[test]
    fn overrides_without_an_equals_sign_say_the_form(s in "[^=]{0,30}") {
        let err = Settings::load(None, std::slice::from_ref(&s)).unwrap_err().to_string();
        prop_assert!(err.contains("key=value"), "`{s}`: {err}");
    }
}

/// The built-in presets' text.
fn presets() -> Vec<String> {
    ["day", "sunset", "eclipse"]
        .iter()
        .map(|p| std::fs::read_to_string(format!("{}/presets/{p}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap())
        .collect()
}

fn load_text(text: &str) -> Result<Settings, String> {
    let dir = std::env::temp_dir().join(format!("komorebi-props-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("p{}.toml", rand_suffix(text)));
    std::fs::write(&path, text).unwrap();
    let r = Settings::load(Some(path.to_str().unwrap()), &[]).map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&path);
    r
}

fn rand_suffix(text: &str) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    std::thread::current().id().hash(&mut h);
    h.finish()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_presets_never_panic_and_errors_name_the_file_or_key(text in "\\PC{0,200}") {
        if let Err(err) = load_text(&text) {
            prop_assert!(err.contains("preset") || err.contains('`'), "{err}");
        }
    }

    #[test]
    fn mutated_presets_never_panic(which in 0usize..3, cut in any::<prop::sample::Index>(), insert in "\\PC{0,12}", drop in 0usize..20) {
        let text = &presets()[which];
        let at = cut.index(text.len() + 1);
        let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
        let end = (at + drop).min(text.len());
        let end = (end..=text.len()).find(|&i| text.is_char_boundary(i)).unwrap_or(text.len());
        let mutated = format!("{}{}{}", &text[..at], insert, &text[end..]);
        if let Err(err) = load_text(&mutated) {
            prop_assert!(err.contains("preset") || err.contains('`'), "{err}");
        }
    }
}
