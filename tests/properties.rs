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

/// The keys an error names between backticks.
fn named_keys(err: &str) -> Vec<&str> {
    err.split('`').skip(1).step_by(2).collect()
}

/// Whether `err` names one of the `changed` dotted keys: the key itself, a table on its
/// path (an unknown group), a list item under it (`lights[2].position`), or, for a rule
/// between keys, the changed key in the rule's text.
fn names_a_changed_key(err: &str, changed: &[String]) -> bool {
    let named = named_keys(err);
    changed.iter().any(|c| {
        err.contains(c.as_str())
            || named.iter().any(|k| {
                !k.is_empty() && (c.starts_with(&format!("{k}.")) || k.starts_with(&format!("{c}[")) || *k == c)
            })
    })
}

/// Every leaf's dotted key in a TOML table (arrays, and lists of tables, are leaves).
fn leaves(table: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => leaves(t, &key, out),
            _ => out.push((key, v.clone())),
        }
    }
}

/// The dotted keys whose values differ between two presets, or that only one has.
fn changed_keys(before: &toml::Table, after: &toml::Table) -> Vec<String> {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    leaves(before, "", &mut a);
    leaves(after, "", &mut b);
    let differs = |x: &[(String, toml::Value)], y: &[(String, toml::Value)]| -> Vec<String> {
        x.iter().filter(|(k, v)| !y.iter().any(|(k2, v2)| k == k2 && v == v2)).map(|(k, _)| k.clone()).collect()
    };
    let mut out = differs(&b, &a);
    out.extend(differs(&a, &b));
    out
}

/// What an error about a preset file must say: a file that is not TOML is named by its
/// path; otherwise the error names a key the text changed (against `original`, the
/// empty preset for random text).
fn check_preset_error(text: &str, original: &toml::Table, path: &str, err: &str) -> Result<(), TestCaseError> {
    match toml::from_str::<toml::Table>(text) {
        Err(_) => prop_assert!(err.contains(path) && err.contains("not valid TOML"), "not TOML, but: {err}"),
        Ok(parsed) => {
            let changed = changed_keys(original, &parsed);
            prop_assert!(names_a_changed_key(err, &changed), "changed {changed:?}, but: {err}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_overrides_never_panic_and_errors_name_the_key(k in key(), v in value()) {
        let text = format!("{k}={v}");
        if let Err(e) = Settings::load(None, std::slice::from_ref(&text)) {
            let err = e.to_string();
            // The key is what precedes the first `=`, as the parser splits it. A rule
            // between keys is reported under the key it checks, and names this one in
            // its text.
            let k = text.split_once('=').map_or("", |(k, _)| k).trim();
            prop_assert!(err.contains(k), "`{text}`: {err}");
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

/// Loads `text` as a preset file; on error, the message and the file's path.
fn load_text(text: &str) -> Result<Settings, (String, String)> {
    let dir = std::env::temp_dir().join(format!("komorebi-props-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("p{}.toml", rand_suffix(text)));
    std::fs::write(&path, text).unwrap();
    let path = path.to_str().unwrap().to_string();
    let r = Settings::load(Some(&path), &[]).map_err(|e| (e.to_string(), path.clone()));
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
        if let Err((err, path)) = load_text(&text) {
            check_preset_error(&text, &toml::Table::new(), &path, &err)?;
        }
    }

    /// Valid TOML with keys drawn from the real ones and values from anywhere, so that the
    /// range and type checks, not only the parser, answer.
    #[test]
    fn presets_of_real_keys_name_the_key_they_break(entries in prop::collection::vec((key(), value()), 1..4)) {
        let mut text = String::new();
        for (k, v) in &entries {
            // A value TOML cannot read is written as a string: a wrong type, not a syntax error.
            let v = if toml::from_str::<toml::Table>(&format!("x = {v}")).is_ok() { v.clone() } else { toml::Value::String(v.clone()).to_string() };
            text += &format!("{k} = {v}\n");
        }
        if let Err((err, path)) = load_text(&text) {
            check_preset_error(&text, &toml::Table::new(), &path, &err)?;
        }
    }

    #[test]
    fn mutated_presets_never_panic_and_errors_name_the_changed_key(which in 0usize..3, cut in any::<prop::sample::Index>(), insert in "\\PC{0,12}", drop in 0usize..20) {
        let text = &presets()[which];
        let at = cut.index(text.len() + 1);
        let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
        let end = (at + drop).min(text.len());
        let end = (end..=text.len()).find(|&i| text.is_char_boundary(i)).unwrap_or(text.len());
        let mutated = format!("{}{}{}", &text[..at], insert, &text[end..]);
        if let Err((err, path)) = load_text(&mutated) {
            check_preset_error(&mutated, &toml::from_str(text).unwrap(), &path, &err)?;
        }
    }
}
