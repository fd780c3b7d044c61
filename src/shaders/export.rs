//! `komorebi export-shaders`: every pass's shaders through naga's back ends, one file
//! per entry point (and per specialisation of `override` constants), with an
//! `index.json` listing each file's stage, bindings and source module. This is the
//! paper's portability point: the same WGSL as GLSL, HLSL, MSL, SPIR-V or WGSL.

use super::{source, specializations, Specialization, MODULES};
use naga::back::{glsl, hlsl, msl, spv, wgsl};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A language naga can write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShaderLang {
    /// GLSL ES 3.10 (the version with storage buffers), `.vert`/`.frag`/`.comp`.
    Glsl,
    /// HLSL shader model 5.1, `.hlsl`.
    Hlsl,
    /// Metal Shading Language 2.0, `.metal`.
    Msl,
    /// SPIR-V 1.0 binaries, `.spv`.
    Spirv,
    /// WGSL, `.wgsl` (one self-contained file per entry point).
    Wgsl,
}

/// Why exporting the shaders failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Creating the directory or writing a file in it failed.
    #[error("cannot write shaders into `{path}`: {message}")]
    Io {
        /// The directory or file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// A module failed to parse, validate or specialise.
    #[error("shader module `{module}` does not validate: {message}")]
    Invalid {
        /// The module's name in [`MODULES`].
        module: String,
        /// naga's diagnostic.
        message: String,
    },
    /// naga could not write an entry point in the language asked for.
    #[error("cannot translate `{module}::{entry_point}` to {lang:?}: {message}")]
    Translate {
        /// The module's name in [`MODULES`].
        module: String,
        /// The entry point's name.
        entry_point: String,
        /// The language asked for.
        lang: ShaderLang,
        /// naga's error.
        message: String,
    },
}

/// One resource an entry point uses.
#[derive(Clone, Debug, Serialize)]
pub struct BindingInfo {
    /// Bind group index (`@group`).
    pub group: u32,
    /// Binding index within the group (`@binding`).
    pub binding: u32,
    /// The variable's name in the WGSL (empty if it has none).
    pub name: String,
    /// `uniform`, `storage`, `storage_read_write`, `texture`, `sampler`, ….
    pub kind: String,
}

/// One exported file, as `index.json` lists it.
#[derive(Clone, Debug, Serialize)]
pub struct ExportedShader {
    /// File name within the export directory.
    pub file: String,
    /// The module's name in [`MODULES`].
    pub module: String,
    /// The entry point's name.
    pub entry_point: String,
    /// The pipeline stage: `vertex`, `fragment` or `compute`.
    pub stage: String,
    /// The name of the specialisation this file was built with ([`Specialization::name`]);
    /// empty for a module without `override` constants.
    pub specialization: String,
    /// The `override` constants this file was specialised with, by name.
    pub constants: std::collections::BTreeMap<String, f64>,
    /// The resources the entry point uses, by group, then binding.
    pub bindings: Vec<BindingInfo>,
    /// The WGSL files the module concatenates.
    pub sources: Vec<String>,
    /// What the device must have beyond the baseline: `subgroups` for the forward pass's
    /// quad-shared variant (`forward_quad`); empty for every other shader.
    pub requires: Vec<String>,
}

fn validate(module: &naga::Module) -> Result<naga::valid::ModuleInfo, String> {
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(module)
        .map_err(|e| e.emit_to_string(""))
}

/// Writes every shader in `lang` into `dir` (created if missing) and `dir/index.json`.
pub fn export(lang: ShaderLang, dir: &Path) -> Result<Vec<ExportedShader>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|e| ExportError::Io { path: dir.into(), message: e.to_string() })?;
    let mut index = Vec::new();
    for (name, files) in MODULES {
        let text = source(name);
        let parsed = naga::front::wgsl::parse_str(&text)
            .map_err(|e| ExportError::Invalid { module: name.to_string(), message: e.emit_to_string(&text) })?;
        let info = validate(&parsed).map_err(|message| ExportError::Invalid { module: name.to_string(), message })?;
        for spec in specializations(name) {
            let constants = spec.constants.iter().map(|(k, v)| (k.to_string(), *v)).collect();
            let (module, _) = naga::back::pipeline_constants::process_overrides(&parsed, &info, None, &constants)
                .map_err(|e| ExportError::Invalid { module: name.to_string(), message: e.to_string() })?;
            for ep in &module.entry_points {
                let shader = export_entry_point(lang, name, files, spec, &module, &ep.name, dir)?;
                index.push(shader);
            }
        }
    }
    let json = serde_json::to_string_pretty(&index).expect("the index serializes");
    let path = dir.join("index.json");
    crate::output::write_atomic(&path, |tmp| std::fs::write(tmp, json).map_err(|e| e.to_string()))
        .map_err(|e| ExportError::Io { path, message: e.to_string() })?;
    Ok(index)
}

/// One entry point alone: the module with only it, compacted, so each file holds what
/// its stage uses and nothing else.
fn export_entry_point(
    lang: ShaderLang,
    name: &str,
    files: &[&str],
    spec: &Specialization,
    module: &naga::Module,
    entry_point: &str,
    dir: &Path,
) -> Result<ExportedShader, ExportError> {
    let mut single = module.clone();
    single.entry_points.retain(|e| e.name == entry_point);
    naga::compact::compact(&mut single, naga::compact::KeepUnused::No);
    let fail = |message: String| ExportError::Translate {
        module: name.into(),
        entry_point: entry_point.into(),
        lang,
        message,
    };
    let info = validate(&single).map_err(fail)?;
    let stage = single.entry_points[0].stage;
    let subgroups = files.contains(&SUBGROUP_FILE);
    let (bytes, ext) = translate(lang, &single, &info, stage, entry_point, subgroups).map_err(fail)?;
    let spec_part = if spec.name.is_empty() { String::new() } else { format!(".{}", spec.name) };
    let file = format!("{name}.{entry_point}{spec_part}.{ext}");
    let path = dir.join(&file);
    crate::output::write_atomic(&path, |tmp| std::fs::write(tmp, &bytes).map_err(|e| e.to_string()))
        .map_err(|e| ExportError::Io { path, message: e.to_string() })?;
    Ok(ExportedShader {
        file,
        module: name.into(),
        entry_point: entry_point.into(),
        stage: stage_name(stage).into(),
        specialization: spec.name.into(),
        constants: spec.constants.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        bindings: bindings(&single),
        sources: files.iter().map(|f| format!("shaders/{f}")).collect(),
        requires: if subgroups { vec!["subgroups".into()] } else { Vec::new() },
    })
}

/// The file whose modules use quad operations: they need subgroup support, and the
/// languages' versions that have it (SPIR-V 1.3, HLSL shader model 6.0, GLSL's
/// `GL_KHR_shader_subgroup_quad`).
const SUBGROUP_FILE: &str = "quad_shared.wgsl";

fn stage_name(stage: naga::ShaderStage) -> &'static str {
    match stage {
        naga::ShaderStage::Vertex => "vertex",
        naga::ShaderStage::Fragment => "fragment",
        naga::ShaderStage::Compute => "compute",
        _ => "other",
    }
}

fn translate(
    lang: ShaderLang,
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    stage: naga::ShaderStage,
    entry_point: &str,
    subgroups: bool,
) -> Result<(Vec<u8>, &'static str), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    match lang {
        ShaderLang::Glsl => {
            let options = glsl::Options { version: glsl::Version::new_gles(310), ..Default::default() };
            let pipeline =
                glsl::PipelineOptions { shader_stage: stage, entry_point: entry_point.into(), multiview: None };
            let mut out = String::new();
            let policies = naga::proc::BoundsCheckPolicies::default();
            glsl::Writer::new(&mut out, module, info, &options, &pipeline, policies)
                .and_then(|mut w| w.write())
                .map_err(|x| e(&x))?;
            let ext = match stage {
                naga::ShaderStage::Vertex => "vert",
                naga::ShaderStage::Compute => "comp",
                _ => "frag",
            };
            Ok((out.into_bytes(), ext))
        }
        ShaderLang::Hlsl => {
            let shader_model = if subgroups { hlsl::ShaderModel::V6_0 } else { hlsl::ShaderModel::V5_1 };
            let options = hlsl::Options { shader_model, ..Default::default() };
            let pipeline = hlsl::PipelineOptions { entry_point: Some((stage, entry_point.into())) };
            let mut out = String::new();
            hlsl::Writer::new(&mut out, &options, &pipeline).write(module, info, None).map_err(|x| e(&x))?;
            Ok((out.into_bytes(), "hlsl"))
        }
        ShaderLang::Msl => {
            // 2.1: the forward pass's position is `invariant` (its depth pre-pass).
            let options = msl::Options { lang_version: (2, 1), fake_missing_bindings: true, ..Default::default() };
            let pipeline =
                msl::PipelineOptions { entry_point: Some((stage, entry_point.into())), ..Default::default() };
            let (out, _) = msl::write_string(module, info, &options, &pipeline).map_err(|x| e(&x))?;
            Ok((out.into_bytes(), "metal"))
        }
        ShaderLang::Spirv => {
            let lang_version = if subgroups { (1, 3) } else { (1, 0) };
            let options = spv::Options { lang_version, ..Default::default() };
            let pipeline = spv::PipelineOptions { shader_stage: stage, entry_point: entry_point.into() };
            let words = spv::write_vec(module, info, &options, Some(&pipeline)).map_err(|x| e(&x))?;
            Ok((words.iter().flat_map(|w| w.to_le_bytes()).collect(), "spv"))
        }
        ShaderLang::Wgsl => {
            let out = wgsl::write_string(module, info, wgsl::WriterFlags::empty()).map_err(|x| e(&x))?;
            Ok((out.into_bytes(), "wgsl"))
        }
    }
}

/// The resources a single-entry-point module declares (all used, after compaction).
fn bindings(module: &naga::Module) -> Vec<BindingInfo> {
    let mut out: Vec<BindingInfo> = module
        .global_variables
        .iter()
        .filter_map(|(_, var)| {
            let binding = var.binding.as_ref()?;
            let kind = match (var.space, &module.types[var.ty].inner) {
                (naga::AddressSpace::Uniform, _) => "uniform".to_string(),
                (naga::AddressSpace::Storage { access }, _) if access.contains(naga::StorageAccess::STORE) => {
                    "storage_read_write".to_string()
                }
                (naga::AddressSpace::Storage { .. }, _) => "storage".to_string(),
                (_, naga::TypeInner::Image { dim, class, .. }) => format!("texture {dim:?} {class:?}"),
                (_, naga::TypeInner::Sampler { comparison }) => {
                    if *comparison { "sampler_comparison" } else { "sampler" }.to_string()
                }
                (space, _) => format!("{space:?}"),
            };
            Some(BindingInfo {
                group: binding.group,
                binding: binding.binding,
                name: var.name.clone().unwrap_or_default(),
                kind,
            })
        })
        .collect();
    out.sort_by_key(|b| (b.group, b.binding));
    out
}
