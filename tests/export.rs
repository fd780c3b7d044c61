//! `komorebi export-shaders`: every shader converts to every language; the GLSL passes
//! glslangValidator and the SPIR-V passes spirv-val (Debian's glslang-tools and
//! spirv-tools, which CI installs); bad arguments fail cleanly.

use komorebi::shaders::export::{export, ShaderLang};
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("komorebi-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every entry point of every module, once per specialisation.
fn expected_count() -> usize {
    komorebi::shaders::MODULES
        .iter()
        .map(|(name, _)| {
            let module = naga::front::wgsl::parse_str(&komorebi::shaders::source(name)).unwrap();
            module.entry_points.len() * komorebi::shaders::specializations(name).len()
        })
        .sum()
}

fn tool(name: &str, package: &str, args: &[&str], file: &Path) -> std::process::Output {
    Command::new(name)
        .args(args)
        .arg(file)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {name} ({e}): sudo apt-get install {package}"))
}

#[test]
fn every_shader_converts_to_every_language_and_the_tools_accept_it() {
    for lang in [ShaderLang::Glsl, ShaderLang::Hlsl, ShaderLang::Msl, ShaderLang::Spirv, ShaderLang::Wgsl] {
        let dir = temp_dir(&format!("{lang:?}"));
        let index = export(lang, &dir).unwrap_or_else(|e| panic!("{lang:?}: {e}"));
        assert_eq!(index.len(), expected_count(), "{lang:?}: one file per entry point and specialisation");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("index.json")).unwrap()).unwrap();
        assert_eq!(json.as_array().unwrap().len(), index.len());
        for shader in &index {
            let path = dir.join(&shader.file);
            assert!(std::fs::metadata(&path).unwrap().len() > 0, "{} is empty", shader.file);
            assert!(["vertex", "fragment", "compute"].contains(&shader.stage.as_str()), "{}", shader.file);
            assert!(!shader.sources.is_empty());
            // Only the quad-shared forward pass needs subgroups, and the index says so.
            let quad = shader.module == "forward_quad";
            assert_eq!(shader.requires == ["subgroups"], quad, "{}: requires {:?}", shader.file, shader.requires);
            assert!(quad || shader.requires.is_empty(), "{}", shader.file);
            match lang {
                ShaderLang::Glsl => {
                    let o = tool("glslangValidator", "glslang-tools", &[], &path);
                    assert!(o.status.success(), "{}: {}", shader.file, String::from_utf8_lossy(&o.stdout));
                }
                ShaderLang::Spirv => {
                    let o = tool("spirv-val", "spirv-tools", &[], &path);
                    assert!(o.status.success(), "{}: {}", shader.file, String::from_utf8_lossy(&o.stderr));
                }
                _ => {}
            }
        }
        // The march reads the frame, the linear depth, the shadow map and its parameters.
        let march = index.iter().find(|s| s.module == "volumetric" && s.stage == "fragment").unwrap();
        assert!(march.bindings.iter().any(|b| b.group == 0 && b.name == "frame"), "{:?}", march.bindings);
        assert!(march.bindings.iter().any(|b| b.name == "shadow_map" && b.kind.contains("Depth")));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn an_unknown_language_or_an_unwritable_folder_fails_cleanly() {
    let dir = temp_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let run =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_komorebi")).arg("export-shaders").args(args).output().unwrap();
    let out = dir.join("out");
    let o = run(&["--lang", "cobol", "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cobol") && err.contains("glsl") && err.contains("spirv"), "{err}");
    // A folder below a regular file can never be created, not even by root.
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let below = file.join("shaders");
    let o = run(&["--lang", "wgsl", "--out", below.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write shaders") && err.contains("a-file"), "{err}");
    assert!(!err.contains("panicked"));
}
