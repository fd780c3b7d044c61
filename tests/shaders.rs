//! Every WGSL module parses and validates with naga, and every file is used.

#[test]
fn every_shader_module_validates() {
    for (name, _) in komorebi::shaders::MODULES {
        let src = komorebi::shaders::source(name);
        let module =
            naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
    }
}

#[test]
fn every_shader_file_is_in_a_module() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().to_string();
        if !name.ends_with(".wgsl") {
            continue;
        }
        assert!(komorebi::shaders::files().any(|f| f == name), "{name} is not registered in src/shaders.rs");
        assert!(
            komorebi::shaders::MODULES.iter().any(|(_, files)| files.contains(&name.as_str())),
            "{name} is in no module"
        );
    }
}

/// Pass parameters live in read-only storage buffers: lavapipe recompiles (and leaks)
/// shaders whose loop bounds or branches read uniform buffers (see `passes::targets::Params`).
#[test]
fn no_shader_reads_a_uniform_buffer() {
    for (name, _) in komorebi::shaders::MODULES {
        let module = naga::front::wgsl::parse_str(&komorebi::shaders::source(name)).unwrap();
        for (_, var) in module.global_variables.iter() {
            assert_ne!(
                var.space,
                naga::AddressSpace::Uniform,
                "{name}: `{}` is a uniform buffer; use var<storage, read>",
                var.name.as_deref().unwrap_or("?")
            );
        }
    }
}
