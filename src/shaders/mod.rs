//! WGSL sources. WGSL has no includes, so each pipeline's module is the concatenation
//! of shared files and its own file; [`MODULES`] lists them all, and a test validates
//! every one with naga.

macro_rules! wgsl {
    ($name:literal) => {
        ($name, include_str!(concat!("../../shaders/", $name)))
    };
}

const FILES: &[(&str, &str)] = &[
    wgsl!("common.wgsl"),
    wgsl!("fullscreen.wgsl"),
    wgsl!("sky_model.wgsl"),
    wgsl!("occlusion.wgsl"),
    wgsl!("radial_blur.wgsl"),
    wgsl!("gauss5.wgsl"),
    wgsl!("volumetric.wgsl"),
    wgsl!("bilateral.wgsl"),
    wgsl!("mesh.wgsl"),
    wgsl!("shadow.wgsl"),
    wgsl!("forward.wgsl"),
    wgsl!("sky.wgsl"),
    wgsl!("resolve.wgsl"),
    wgsl!("linear_depth.wgsl"),
];

/// Each shader module: its name and the files it is made of, in order.
pub const MODULES: &[(&str, &[&str])] = &[
    ("shadow", &["common.wgsl", "mesh.wgsl", "shadow.wgsl"]),
    ("forward", &["common.wgsl", "mesh.wgsl", "forward.wgsl"]),
    ("sky", &["common.wgsl", "fullscreen.wgsl", "sky_model.wgsl", "sky.wgsl"]),
    ("resolve", &["common.wgsl", "fullscreen.wgsl", "resolve.wgsl"]),
    ("linear_depth", &["common.wgsl", "fullscreen.wgsl", "linear_depth.wgsl"]),
    ("occlusion", &["common.wgsl", "fullscreen.wgsl", "sky_model.wgsl", "occlusion.wgsl"]),
    ("radial_blur", &["fullscreen.wgsl", "radial_blur.wgsl"]),
    ("gauss5", &["fullscreen.wgsl", "gauss5.wgsl"]),
    ("volumetric", &["common.wgsl", "fullscreen.wgsl", "volumetric.wgsl"]),
    ("bilateral", &["fullscreen.wgsl", "bilateral.wgsl"]),
];

/// One specialisation of a module's `override` constants, as the renderer builds it.
#[derive(Clone, Copy, Debug)]
pub struct Specialization {
    /// Appended to exported file names; empty for a module without overrides.
    pub name: &'static str,
    /// The `override` constants' values, by name.
    pub constants: &'static [(&'static str, f64)],
}

/// The specialisations each module with `override` constants is built in. Modules not
/// listed have none.
pub const SPECIALIZATIONS: &[(&str, &[Specialization])] = &[(
    "resolve",
    &[
        Specialization { name: "plain", constants: &[("UPSAMPLE", 0.0), ("TRANSMITTANCE", 0.0)] },
        Specialization { name: "bilinear", constants: &[("UPSAMPLE", 1.0), ("TRANSMITTANCE", 0.0)] },
        Specialization { name: "depth_aware", constants: &[("UPSAMPLE", 2.0), ("TRANSMITTANCE", 1.0)] },
        Specialization { name: "image", constants: &[("UPSAMPLE", 1.0), ("TRANSMITTANCE", 2.0)] },
    ],
)];

/// The specialisations of a module (one with no constants if it has no overrides).
pub fn specializations(module: &str) -> &'static [Specialization] {
    const NONE: &[Specialization] = &[Specialization { name: "", constants: &[] }];
    SPECIALIZATIONS.iter().find(|(m, _)| *m == module).map_or(NONE, |(_, s)| s)
}

/// The concatenated source of one module.
pub fn source(module: &str) -> String {
    let (_, files) =
        MODULES.iter().find(|(m, _)| *m == module).unwrap_or_else(|| panic!("unknown shader module {module}"));
    files
        .iter()
        .map(|f| FILES.iter().find(|(n, _)| n == f).unwrap_or_else(|| panic!("unknown shader file {f}")).1)
        .collect::<Vec<_>>()
        .join("\n")
}

/// All shader file names, for the test that every file is used by some module.
pub fn files() -> impl Iterator<Item = &'static str> {
    FILES.iter().map(|(n, _)| *n)
}

/// Compiles `module` (a name in [`MODULES`]) on `device`, labelled with its name; panics on
/// an unknown name.
pub fn create(device: &wgpu::Device, module: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(module),
        source: wgpu::ShaderSource::Wgsl(source(module).into()),
    })
}

pub mod export;
