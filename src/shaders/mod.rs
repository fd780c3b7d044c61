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
    wgsl!("sun_disk.wgsl"),
    wgsl!("quad_single.wgsl"),
    wgsl!("quad_shared.wgsl"),
    wgsl!("fullscreen.wgsl"),
    wgsl!("phase.wgsl"),
    wgsl!("atmosphere.wgsl"),
    wgsl!("atmosphere_luts.wgsl"),
    wgsl!("sky_model.wgsl"),
    wgsl!("occlusion.wgsl"),
    wgsl!("radial_blur.wgsl"),
    wgsl!("radial_hierarchical.wgsl"),
    wgsl!("radial_lights.wgsl"),
    wgsl!("gauss5.wgsl"),
    wgsl!("volumetric.wgsl"),
    wgsl!("bilateral.wgsl"),
    wgsl!("temporal.wgsl"),
    wgsl!("froxel_common.wgsl"),
    wgsl!("froxel_inject.wgsl"),
    wgsl!("froxel_integrate.wgsl"),
    wgsl!("froxel_apply.wgsl"),
    wgsl!("shadow_moments.wgsl"),
    wgsl!("mesh.wgsl"),
    wgsl!("shadow.wgsl"),
    wgsl!("forward.wgsl"),
    wgsl!("sky.wgsl"),
    wgsl!("resolve.wgsl"),
    wgsl!("linear_depth.wgsl"),
    wgsl!("depth_copy.wgsl"),
    wgsl!("epipolar_common.wgsl"),
    wgsl!("epipolar_endpoints.wgsl"),
    wgsl!("epipolar_coords.wgsl"),
    wgsl!("epipolar_coarse.wgsl"),
    wgsl!("epipolar_refine.wgsl"),
    wgsl!("epipolar_split.wgsl"),
    wgsl!("epipolar_minmax.wgsl"),
    wgsl!("epipolar_compact.wgsl"),
    wgsl!("epipolar_march.wgsl"),
    wgsl!("epipolar_interpolate.wgsl"),
    wgsl!("epipolar_unwarp.wgsl"),
];

/// Each shader module: its name and the files it is made of, in order.
pub const MODULES: &[(&str, &[&str])] = &[
    ("shadow", &["common.wgsl", "phase.wgsl", "mesh.wgsl", "shadow.wgsl"]),
    ("forward", &["common.wgsl", "phase.wgsl", "mesh.wgsl", "sun_disk.wgsl", "quad_single.wgsl", "forward.wgsl"]),
    // The same, its sun-disk search shared by each 2×2 quad: needs `Features::SUBGROUP`.
    ("forward_quad", &["quad_shared.wgsl", "common.wgsl", "phase.wgsl", "mesh.wgsl", "sun_disk.wgsl", "forward.wgsl"]),
    (
        "sky",
        &[
            "common.wgsl",
            "phase.wgsl",
            "fullscreen.wgsl",
            "atmosphere.wgsl",
            "sky_model.wgsl",
            "sun_disk.wgsl",
            "quad_single.wgsl",
            "sky.wgsl",
        ],
    ),
    ("resolve", &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "resolve.wgsl"]),
    ("atmosphere_luts", &["phase.wgsl", "atmosphere.wgsl", "atmosphere_luts.wgsl"]),
    ("temporal", &["common.wgsl", "phase.wgsl", "temporal.wgsl"]),
    ("froxel_inject", &["common.wgsl", "phase.wgsl", "froxel_common.wgsl", "froxel_inject.wgsl"]),
    ("froxel_integrate", &["common.wgsl", "phase.wgsl", "froxel_common.wgsl", "froxel_integrate.wgsl"]),
    ("froxel_apply", &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "froxel_common.wgsl", "froxel_apply.wgsl"]),
    ("shadow_moments", &["shadow_moments.wgsl"]),
    ("linear_depth", &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "linear_depth.wgsl"]),
    ("depth_copy", &["fullscreen.wgsl", "depth_copy.wgsl"]),
    (
        "epipolar_endpoints",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_endpoints.wgsl"],
    ),
    (
        "epipolar_coords",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_coords.wgsl"],
    ),
    (
        "epipolar_coarse",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_coarse.wgsl"],
    ),
    (
        "epipolar_refine",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_refine.wgsl"],
    ),
    (
        "epipolar_split",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_split.wgsl"],
    ),
    (
        "epipolar_minmax",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_minmax.wgsl"],
    ),
    ("epipolar_compact", &["common.wgsl", "phase.wgsl", "epipolar_common.wgsl", "epipolar_compact.wgsl"]),
    (
        "epipolar_march",
        &[
            "common.wgsl",
            "phase.wgsl",
            "sun_disk.wgsl",
            "quad_single.wgsl",
            "epipolar_common.wgsl",
            "epipolar_march.wgsl",
        ],
    ),
    (
        "epipolar_interpolate",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "epipolar_common.wgsl", "epipolar_interpolate.wgsl"],
    ),
    (
        "epipolar_unwarp",
        &[
            "common.wgsl",
            "phase.wgsl",
            "fullscreen.wgsl",
            "sun_disk.wgsl",
            "quad_single.wgsl",
            "epipolar_common.wgsl",
            "epipolar_unwarp.wgsl",
        ],
    ),
    (
        "occlusion",
        &[
            "common.wgsl",
            "phase.wgsl",
            "fullscreen.wgsl",
            "atmosphere.wgsl",
            "sky_model.wgsl",
            "sun_disk.wgsl",
            "quad_single.wgsl",
            "occlusion.wgsl",
        ],
    ),
    ("radial_blur", &["fullscreen.wgsl", "radial_blur.wgsl"]),
    ("radial_hierarchical", &["fullscreen.wgsl", "radial_hierarchical.wgsl"]),
    ("radial_lights", &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "radial_lights.wgsl"]),
    ("gauss5", &["fullscreen.wgsl", "gauss5.wgsl"]),
    (
        "volumetric",
        &["common.wgsl", "phase.wgsl", "fullscreen.wgsl", "sun_disk.wgsl", "quad_single.wgsl", "volumetric.wgsl"],
    ),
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
pub const SPECIALIZATIONS: &[(&str, &[Specialization])] = &[
    (
        "resolve",
        &[
            Specialization { name: "plain", constants: &[("UPSAMPLE", 0.0), ("TRANSMITTANCE", 0.0)] },
            Specialization { name: "bilinear", constants: &[("UPSAMPLE", 1.0), ("TRANSMITTANCE", 0.0)] },
            Specialization { name: "depth_aware", constants: &[("UPSAMPLE", 2.0), ("TRANSMITTANCE", 1.0)] },
            Specialization { name: "image", constants: &[("UPSAMPLE", 1.0), ("TRANSMITTANCE", 2.0)] },
            Specialization { name: "full", constants: &[("UPSAMPLE", 3.0), ("TRANSMITTANCE", 1.0)] },
            Specialization { name: "depth_aware_fog", constants: &[("UPSAMPLE", 2.0), ("TRANSMITTANCE", 3.0)] },
            Specialization { name: "full_fog", constants: &[("UPSAMPLE", 3.0), ("TRANSMITTANCE", 3.0)] },
        ],
    ),
    ("sky", SKY_MODELS),
    ("occlusion", SKY_MODELS),
    ("forward", SHADOW_FILTERS),
    ("forward_quad", SHADOW_FILTERS),
    ("volumetric", SOFT_MARCH),
    ("epipolar_march", EPIPOLAR_MARCH),
    ("epipolar_unwarp", SOFT_MARCH),
];

/// `sky.model`: Preetham's fit and the physical atmosphere's sky-view table.
const SKY_MODELS: &[Specialization] = &[
    Specialization { name: "preetham", constants: &[("PHYSICAL_SKY", 0.0)] },
    Specialization { name: "physical", constants: &[("PHYSICAL_SKY", 1.0)] },
];

/// `shadow.softness`: the forward pass's two shadow filters.
const SHADOW_FILTERS: &[Specialization] = &[
    Specialization { name: "hard", constants: &[("SUN_DISK", 0.0)] },
    Specialization { name: "sun_disk", constants: &[("SUN_DISK", 1.0)] },
];

/// `volumetric.soft_shadows`: the marches with hard and with sun-disk shadows.
const SOFT_MARCH: &[Specialization] = &[
    Specialization { name: "hard", constants: &[("SOFT_SHADOWS", 0.0)] },
    Specialization { name: "soft", constants: &[("SOFT_SHADOWS", 1.0)] },
];

/// The epipolar march: `volumetric.soft_shadows` and `epipolar.march` (exact or stochastic).
const EPIPOLAR_MARCH: &[Specialization] = &[
    Specialization { name: "hard", constants: &[("SOFT_SHADOWS", 0.0), ("STOCHASTIC", 0.0)] },
    Specialization { name: "soft", constants: &[("SOFT_SHADOWS", 1.0), ("STOCHASTIC", 0.0)] },
    Specialization { name: "stochastic", constants: &[("SOFT_SHADOWS", 0.0), ("STOCHASTIC", 1.0)] },
    Specialization { name: "stochastic_soft", constants: &[("SOFT_SHADOWS", 1.0), ("STOCHASTIC", 1.0)] },
];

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
