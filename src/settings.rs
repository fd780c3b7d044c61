//! Every tunable parameter of Komorebi lives in [`Settings`].
//!
//! Settings are layered: built-in defaults, then a preset (TOML, partial), then
//! `--set key=value` overrides addressed by dotted path. Every layer goes through
//! the same per-key type check and the same range table ([`RANGES`]), so a bad value
//! is reported with its key and valid range no matter where it came from.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors a user can cause through presets and overrides. Each names the key.
#[allow(missing_docs)] // The fields are the message's parts.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// A key no settings group has.
    #[error("unknown settings key `{key}`; valid keys under `{parent}` are: {valid}")]
    UnknownKey { key: String, parent: String, valid: String },
    /// A value of the wrong kind (text for a number, …).
    #[error("`{key}` expects {expected}, got `{got}`")]
    WrongType { key: String, expected: String, got: String },
    /// A number outside its range in [`RANGES`].
    #[error("`{key}` = {value} is out of range; valid range is {min} to {max} {unit}")]
    OutOfRange { key: String, value: String, min: f64, max: f64, unit: &'static str },
    /// NaN or infinity.
    #[error("`{key}` must be a finite number (got {value}); valid range is {min} to {max} {unit}")]
    NotFinite { key: String, value: String, min: f64, max: f64, unit: &'static str },
    /// A rule between keys (far beyond near, …) or an unknown name.
    #[error("`{key}`: {message}")]
    Invalid { key: String, message: String },
    /// A `--set` without `=`.
    #[error("override `{0}` must have the form key=value, e.g. sun.elevation_deg=12")]
    BadOverride(String),
    /// A key in a preset file that is unknown or of the wrong type.
    #[error("in preset `{path}`: {source}")]
    InPreset { path: String, source: Box<SettingsError> },
    /// A preset file that cannot be read.
    #[error("cannot read preset `{path}`: {source}")]
    UnreadablePreset { path: String, source: std::io::Error },
    /// A preset file that is not TOML.
    #[error("preset `{path}` is not valid TOML: {message}")]
    BadPresetToml { path: String, message: String },
    /// A preset name that is neither built in nor a path.
    #[error("unknown preset `{0}`; built-in presets are: {names}, or give a path to a .toml file", names = builtin_preset_names().join(", "))]
    UnknownPreset(String),
}

impl SettingsError {
    /// The same error about `key` (a range checked under a generic key, reported under
    /// the element's own, such as `atmosphere.volumes[2].density`).
    fn renamed(self, key: &str) -> Self {
        match self {
            SettingsError::OutOfRange { value, min, max, unit, .. } => {
                SettingsError::OutOfRange { key: key.into(), value, min, max, unit }
            }
            SettingsError::NotFinite { value, min, max, unit, .. } => {
                SettingsError::NotFinite { key: key.into(), value, min, max, unit }
            }
            other => other,
        }
    }
}

/// Which procedural scene to build.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// Two rows of trees along a path: the light-shaft showcase.
    #[default]
    Avenue,
    /// A closed dark room with one window and a door gap.
    Window,
    /// A ground plane with no occluders: the analytic test case.
    Open,
    /// A thin opaque 30 m × 30 m plate with six square holes over the ground: the
    /// sunfleck (pinhole image) test case.
    Pinhole,
    /// A glTF 2.0 file: `scene.path`.
    Gltf,
}

impl SceneKind {
    /// The name `scene.kind` takes.
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Avenue => "avenue",
            SceneKind::Window => "window",
            SceneKind::Open => "open",
            SceneKind::Pinhole => "pinhole",
            SceneKind::Gltf => "gltf",
        }
    }
}

/// How the sun's shadow-map lookup filters.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShadowSoftness {
    /// A tent PCF of `shadow.pcf_radius`: the same sharp edge at any blocker distance.
    Hard,
    /// The sun as a disk of `sun.angular_diameter_deg` (PCSS for a light at infinity):
    /// a blocker search, then a disk-shaped filter whose radius on the receiver is
    /// (d_receiver − d_blocker)·tan(α/2). Small gaps cast round images of the sun.
    #[default]
    SunDisk,
}

/// Per-pixel offset of the ray march's first sample along the ray.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Jitter {
    /// Every ray samples at the step midpoints: banding, but no noise.
    None,
    /// Independent random offsets per pixel.
    White,
    /// A blue-noise dither array: noise with no low frequencies, which the blur removes best.
    #[default]
    Blue,
    /// Interleaved sampling (Keller & Heidrich 2001, Tóth 2009): a 4×4 tile of 16 offsets.
    Interleaved,
}

/// Filter that removes the jitter's noise at the march resolution.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Blur {
    /// No blur: the jitter's noise stays.
    None,
    /// Separable Gaussian.
    Gauss,
    /// Separable Gaussian weighted by depth similarity to the centre: edges stay sharp.
    #[default]
    Bilateral,
}

/// How the radial blur sums its samples.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum RadialMode {
    /// Mitchell's loop (GPU Gems 3, ch. 13), `samples` taps per pixel, exactly as the
    /// paper built it.
    Mitchell,
    /// Three passes of ⌈∛samples⌉ taps, each blurring the previous pass along the same
    /// rays (Sousa 2008), with tap tables fitted to Mitchell's kernel for the same five
    /// parameters ([`crate::passes::radial_kernel`]): the default, because its image is
    /// within FLIP 0.05 of Mitchell's (`tests/radial.rs`) at a fraction of the taps.
    #[default]
    Hierarchical,
}

/// The sky model: where the sky's radiance, the sunlight's colour, the aerial
/// perspective and the shafts' clear air come from.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum SkyModel {
    /// Preetham, Shirley & Smits (1999): the paper's analytic fit, with the sunlight
    /// through an air-mass formula and a homogeneous clear air.
    #[default]
    Preetham,
    /// Hillaire (2020): a spherical atmosphere with Rayleigh, Mie and ozone, its
    /// multiple scattering, and tables rebuilt only when the sun or the air change
    /// ([`crate::atmosphere::physical`]).
    Physical,
}

/// Where the physical sky's scattering orders above the first come from.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum MultipleScattering {
    /// Hillaire's (2020) isotropic Ψ_ms table with his f_ms = 1/(1 − L_f) series: what
    /// engines ship, rebuilt in well under a millisecond on a GPU, but up to 10% low in
    /// the low sky opposite a low sun and 10–80% low in twilight.
    #[default]
    Hillaire,
    /// Bruneton's iterated orders (2008) on the reference's grid, with the real phase
    /// functions: the f64 reference's algorithm on the GPU. Iterated only when the air
    /// changes (the grid spans every sun): 3 s on lavapipe, where Hillaire's table takes
    /// 13 ms.
    Orders,
}

/// The sky.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SkySettings {
    /// `preetham` (the paper's) or `physical` (Hillaire's LUTs).
    pub model: SkyModel,
    /// The physical sky's higher orders: `hillaire` (his f_ms approximation) or
    /// `orders` (every order iterated, as the f64 reference does).
    pub multiple_scattering: MultipleScattering,
    /// Lambertian albedo of the ground far away, lighting the physical atmosphere from
    /// below (0.1 is a forest's, and Bruneton's demo's). Range 0 to 1.
    pub ground_albedo: f32,
    /// Height of the scene's ground above the planet's surface (sea level), metres: the
    /// physical atmosphere's air thins and its sky darkens above it. Range 0 to 10000.
    pub altitude_m: f32,
}

impl Default for SkySettings {
    fn default() -> Self {
        SkySettings {
            model: SkyModel::Preetham,
            multiple_scattering: MultipleScattering::Hillaire,
            ground_albedo: 0.1,
            altitude_m: 0.0,
        }
    }
}

/// Optional diagnostic output of the forward pass.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum DebugView {
    /// The shaded frame.
    #[default]
    None,
    /// Sun visibility from the shadow map (1 = lit, 0 = shadowed), on geometry; sky is 1.
    Shadow,
    /// Surface albedo only.
    Albedo,
    /// World-space normals mapped to 0..1.
    Normal,
    /// The sun's shadow cascade each surface reads, as a colour (red, green, blue, yellow
    /// from the nearest), mixed where a split's band blends two.
    Cascades,
}

/// Every parameter of Komorebi, grouped as in presets: `technique`, then one table
/// per part of the frame. Each field documents its unit and range; [`RANGES`] holds the
/// ranges that loading checks.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Light-shaft technique: a name from the registry ([`crate::shafts::registry`]):
    /// `none`, `radial-blur`, `volumetric`, …
    pub technique: String,
    /// Which scene and how it is generated.
    pub scene: SceneSettings,
    /// Where the sun is, and its size.
    pub sun: SunSettings,
    /// The viewpoint.
    pub camera: CameraSettings,
    /// The sun's shadow map.
    pub shadow: ShadowSettings,
    /// Surface shading and exposure.
    pub shading: ShadingSettings,
    /// The sky, sunlight and the medium.
    pub atmosphere: AtmosphereSettings,
    /// Which sky model lights the frame, and the physical model's ground.
    pub sky: SkySettings,
    /// The `radial-blur` technique.
    pub radial: RadialSettings,
    /// The `volumetric` technique.
    pub volumetric: VolumetricSettings,
    /// The `epipolar` technique (it shares the volumetric march's physics).
    pub epipolar: EpipolarSettings,
    /// The `froxel` technique (it shares the volumetric march's physics).
    pub froxel: FroxelSettings,
    /// Animation time and wind, for `render --frames` and `bench`.
    pub animation: AnimationSettings,
    /// Local spot and point lights, `[[lights]]` in a preset: up to [`MAX_LIGHTS`].
    /// Empty by default.
    pub lights: Vec<LightSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            technique: "volumetric".into(),
            scene: Default::default(),
            sun: Default::default(),
            camera: Default::default(),
            shadow: Default::default(),
            shading: Default::default(),
            atmosphere: Default::default(),
            sky: Default::default(),
            radial: Default::default(),
            volumetric: Default::default(),
            epipolar: Default::default(),
            froxel: Default::default(),
            animation: Default::default(),
            lights: Vec::new(),
        }
    }
}

/// The volumetric ray march (Tóth & Umenhoffer 2009) as the paper's main method.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VolumetricSettings {
    /// Samples per ray. Range 1 to 16384.
    pub samples: u32,
    /// Length of rays that hit nothing (sky), and the longest any ray marches, metres. Range 1 to 5000.
    pub max_distance: f32,
    /// March buffer size relative to the frame; depth-aware upsampling restores edges. Range 0.1 to 1.
    pub resolution_scale: f32,
    /// Start offset per pixel: none, white, blue, interleaved.
    pub jitter: Jitter,
    /// Noise removal: none, gauss, bilateral.
    pub blur: Blur,
    /// Blur radius in march-resolution texels (taps = 2r+1 per axis). Range 0 to 8.
    pub blur_radius: u32,
    /// Bilateral depth tolerance, relative: weights fall off over this fraction of the
    /// centre's depth. Range 0.001 to 1.
    pub depth_sigma: f32,
    /// Extra weight of shadowed samples (the paper's trick to make shafts stand out):
    /// each sample adds (v − c·(1 − v)) instead of v. 0 is the physical integral. Range 0 to 1.
    pub shadow_contrast: f32,
    /// Accumulate the march over frames: the jitter advances every frame (a golden-ratio
    /// offset on the noise), and the history, reprojected from depth with the previous
    /// view-projection, is blended in unless depth says it was disoccluded; it is clamped
    /// to the current frame's neighbourhood so moving shadows do not ghost. A frame with
    /// no history (the first, or after a camera cut) equals the non-temporal march.
    pub temporal: bool,
    /// Weight of the reprojected history in the temporal blend. Range 0 to 0.99.
    pub history_weight: f32,
    /// Relative depth difference beyond which a reprojected history tap counts as
    /// disoccluded and is dropped (0.05: 5% of the surface's distance). Large values
    /// keep every tap, which trails old light behind a moving edge. Range 0.001 to 1000.
    pub disocclusion_tolerance: f32,
    /// Light each march sample through the sun's disk (a few-tap version of
    /// `shadow.softness = sun_disk`, its taps rotated per pixel and per step): a shaft
    /// under a small gap widens by L·α and dims as the fleck it lands on does. Also
    /// used by `epipolar`, whose min/max trees then only skip sections lit or shadowed
    /// over the whole disk.
    pub soft_shadows: bool,
    /// Shadow-map comparisons per march sample with `soft_shadows` (the blocker search
    /// takes as many reads). Range 1 to 32.
    pub soft_shadow_taps: u32,
    /// Equiangular samples per ray for each local light's scattering (`[[lights]]`).
    /// Range 1 to 1024.
    pub light_samples: u32,
}

impl Default for VolumetricSettings {
    fn default() -> Self {
        Self {
            samples: 32,
            max_distance: 150.0,
            resolution_scale: 0.5,
            jitter: Jitter::Blue,
            blur: Blur::Bilateral,
            blur_radius: 3,
            depth_sigma: 0.05,
            shadow_contrast: 0.15,
            temporal: true,
            history_weight: 0.9,
            disocclusion_tolerance: 0.05,
            soft_shadows: false,
            soft_shadow_taps: 4,
            light_samples: 16,
        }
    }
}

/// How a froxel column integrates its slices.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum FroxelIntegration {
    /// Hillaire 2015: each slice adds ∫₀ᵈ S·e^(−σt·x) dx = S·(1 − e^(−σt·d))/σt, exact
    /// for constant S and σt, so thick slices never add energy.
    #[default]
    Analytic,
    /// S·d per slice: overshoots wherever σt·d is large (kept for comparison).
    Naive,
}

/// How froxel cells see the sun.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum FroxelShadow {
    /// `froxel.shadow_taps` bilinear comparisons of the sun's map spread through each
    /// cell.
    #[default]
    Taps,
    /// One lookup per cell of a downsampled copy of the sun's map holding exponentially
    /// warped depth moments, made when the map is redrawn: Chebyshev's bound on the
    /// moments gives the lit fraction of the texels the lookup covers
    /// ([`crate::passes::shadow_moments`]).
    Prefiltered,
}

/// Froxel volumetric fog (Wronski 2014, Hillaire 2015): the sun's in-scattering is
/// injected into a view-aligned grid of cells, integrated front to back per column, and
/// read by each pixel at its own depth. It uses the volumetric march's coefficients,
/// phase functions and `volumetric.shadow_contrast`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FroxelSettings {
    /// Cells across, down and in depth. Each 1 to 1024 (depth 1 to 512) and within the
    /// device's 3D texture limit.
    pub grid: [u32; 3],
    /// The grid's reach along the view axis, and the longest any ray integrates, metres;
    /// 0 uses `volumetric.max_distance`. Range 0 to 5000.
    pub max_distance: f32,
    /// Unreal's depth distribution scale S: slice k of Z starts at view depth
    /// z = (2^(k/S) − O)/B, with O and B placing slice 0 at the near plane and slice Z at
    /// `max_distance`. Small values put more slices near the camera; large ones tend to
    /// uniform slices. Range 1 to 1024.
    pub depth_distribution: f32,
    /// Shadow-map comparisons per cell, spread over the cell's extent, so that leaf-scale
    /// shadow detail is averaged instead of aliasing into flicker. Range 1 to 64.
    pub shadow_taps: u32,
    /// How a cell sees the sun: `taps` comparisons of the sun's map, or one lookup of a
    /// prefiltered copy (`prefiltered`).
    pub shadow: FroxelShadow,
    /// `prefiltered`: the sun's map texels per side averaged into one texel of the
    /// volume's map (a 2048² map and 2 give 1024²). Under a canopy a larger footprint
    /// mixes more leaf layers, whose moments' bound then overstates the light. Range 1
    /// to 16.
    pub shadow_downsample: u32,
    /// `prefiltered`: the exponential warp's rate k, per metre along the sun's rays.
    /// Visibility falls by e^(−k·d) in its moments d metres behind an occluder, so
    /// larger values leak less light just behind leaves and walls, and smaller ones keep
    /// more of the filtering's smoothness. Range 0.1 to 100.
    pub shadow_exponent: f32,
    /// Slice integration: analytic or naive.
    pub integration: FroxelIntegration,
    /// Jitter the sample inside each cell every frame and blend the reprojected history.
    pub temporal: bool,
    /// Weight of the reprojected history in each cell. Range 0 to 0.99.
    pub history_weight: f32,
}

impl Default for FroxelSettings {
    fn default() -> Self {
        Self {
            grid: [160, 90, 64],
            max_distance: 0.0,
            depth_distribution: 32.0,
            shadow_taps: 8,
            shadow: FroxelShadow::Taps,
            shadow_downsample: 2,
            shadow_exponent: 4.0,
            integration: FroxelIntegration::Analytic,
            temporal: true,
            history_weight: 0.9,
        }
    }
}

impl FroxelSettings {
    /// The grid's reach in metres: `max_distance`, or the volumetric march's if 0.
    pub fn reach(&self, volumetric: &VolumetricSettings) -> f32 {
        if self.max_distance > 0.0 {
            self.max_distance
        } else {
            volumetric.max_distance
        }
    }
}

/// Animation for multi-frame renders (`render --frames`, `bench`); the viewer runs its own clock.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AnimationSettings {
    /// Seconds of animation time at the first frame. Range 0 to 1e6.
    pub time_s: f32,
    /// Wind strength that sways the leaves (0 still, 1 the viewer's breeze). Range 0 to 4.
    pub wind: f32,
    /// Frames per second of animation time in multi-frame renders. Range 1 to 1000.
    pub frame_rate: f32,
}

impl Default for AnimationSettings {
    fn default() -> Self {
        Self { time_s: 0.0, wind: 0.0, frame_rate: 30.0 }
    }
}

/// Epipolar sampling with 1D min/max shadow trees (Engelhardt & Dachsbacher 2010, Yusov
/// 2013): the volumetric march's integral, evaluated at samples along lines through
/// the sun's screen position and interpolated back to pixels. It uses
/// `volumetric.max_distance` and `volumetric.shadow_contrast`, so the two techniques
/// differ only in where they sample.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EpipolarSettings {
    /// Lines from the sun's screen position to the screen border. Range 4 to 4096.
    pub slices: u32,
    /// Samples along each line. Range 8 to 4096.
    pub samples_per_slice: u32,
    /// Ray-marched samples every this many along a slice (halved near the sun), before
    /// refinement. Range 1 to 256.
    pub initial_step: u32,
    /// Relative change of the marched in-scattering (as a fraction of its unshadowed
    /// closed form) between two ray-marched samples of a slice that gets the run between
    /// them split, its middle sample marched, until runs are one sample long. Depth
    /// jumps of 25% between neighbours always get both sides marched. Range 0.001 to 1.
    pub refinement_threshold: f32,
    /// Skip whole lit or shadowed sections of a ray with the slice's 1D min/max tree.
    pub min_max: bool,
    /// Longest section one tree node covers, in shadow-map texels (a power of two). The
    /// march reads two levels: 16-texel leaves and nodes of this length. Range 2 to 1024.
    pub max_tree_step: u32,
    /// Most march steps a ray takes; 0 is one per shadow-map texel the ray crosses, its
    /// resolution along the ray (fewer alias into moiré). Range 0 to 16384.
    pub max_samples_on_ray: u32,
    /// Steps of the per-pixel march for pixels no slice sample matches in depth.
    /// Range 1 to 1024.
    pub fallback_samples: u32,
    /// The march at each ray-marched epipolar sample: `exact` (one lookup per shadow-map
    /// texel the ray crosses, with the min/max trees) or `stochastic` (`samples` jittered
    /// lookups, accumulated over frames per screen pixel).
    pub march: EpipolarMarch,
    /// Jittered shadow lookups per ray-marched epipolar sample of the `stochastic` march,
    /// spread evenly over the part of the ray inside the shadow map. Range 1 to 4096
    /// samples.
    pub samples: u32,
}

/// How the epipolar technique marches a ray-marched sample.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum EpipolarMarch {
    /// One comparison per shadow-map texel the ray crosses (its resolution along the
    /// ray), whole lit or shadowed runs skipped with the min/max trees: texel-exact.
    #[default]
    Exact,
    /// `epipolar.samples` lookups in even steps, offset by the volumetric march's jitter
    /// (`volumetric.jitter`, advanced every frame by the golden ratio), and the unwarped
    /// image accumulated over frames by the volumetric march's temporal pass
    /// (`volumetric.history_weight`, `volumetric.disocclusion_tolerance`).
    Stochastic,
}

impl Default for EpipolarSettings {
    fn default() -> Self {
        Self {
            slices: 512,
            samples_per_slice: 256,
            initial_step: 16,
            refinement_threshold: 0.03,
            min_max: true,
            max_tree_step: 256,
            max_samples_on_ray: 0,
            fallback_samples: 32,
            march: EpipolarMarch::Exact,
            samples: 16,
        }
    }
}

/// Radial blur (Mitchell 2007) as the paper built it, plus the fade that keeps it
/// stable when the sun leaves the screen.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RadialSettings {
    /// The blur: `mitchell` (the paper's loop of `samples` taps) or `hierarchical`
    /// (three passes of ∛samples taps with the same five parameters: Sousa 2008).
    pub mode: RadialMode,
    /// Occlusion and blur buffers' size relative to the frame. Range 0.1 to 1.
    pub resolution_scale: f32,
    /// The occlusion image's sun disk, as a multiple of the sun's angular size. Range 1 to 50.
    pub sun_scale: f32,
    /// Radiance of that white disk in the occlusion image, HDR units. Range 0 to 1000.
    pub sun_brightness: f32,
    /// Steps of the blur loop toward the sun. Range 1 to 512.
    pub samples: u32,
    /// Fraction of the way to the sun the loop reaches: the ray length. Range 0 to 2.
    pub density: f32,
    /// Weight of each sample. Range 0 to 100.
    pub weight: f32,
    /// Per-step decay of the weight. Range 0 to 1.
    pub decay: f32,
    /// Final scale of the loop's sum. Range 0 to 10.
    pub exposure: f32,
    /// The paper's 5×5 Gaussian (integers over 273) after the loop.
    pub gauss: bool,
    /// Angle between view direction and sun where the effect starts to fade, degrees. Range 0 to 90.
    pub fade_start_deg: f32,
    /// Angle where it has faded to zero, degrees; at most 90, so a sun behind the camera gives none. Range 0 to 90.
    pub fade_end_deg: f32,
    /// Width of the occlusion image's border over which it fades to black, as a fraction of
    /// the image: samples past the edge then read zero instead of smearing the border. Range 0 to 0.5.
    pub edge_fade: f32,
    /// Distance from the screen border, as a fraction of the screen, over which the sun
    /// disk fades out as it approaches the border, so the shafts it feeds never pop. Range 0 to 0.5.
    pub disk_fade: f32,
    /// Angular radius of a local light's glow in its occlusion image, degrees: the light
    /// streaks with the radiance of its illuminance at the eye spread over this disk.
    /// Range 0.05 to 10.
    pub light_radius_deg: f32,
    /// Scale on that radiance, as `sun_brightness` is the sun disk's own: radial blur is
    /// a look, and a lamp at its physical radiance floods the blur. Range 0 to 100.
    pub light_gain: f32,
}

impl Default for RadialSettings {
    fn default() -> Self {
        Self {
            mode: RadialMode::Hierarchical,
            resolution_scale: 0.5,
            sun_scale: 6.0,
            sun_brightness: 40.0,
            samples: 64,
            density: 0.9,
            weight: 0.6,
            decay: 0.96,
            exposure: 0.02,
            gauss: true,
            fade_start_deg: 30.0,
            fade_end_deg: 75.0,
            edge_fade: 0.06,
            disk_fade: 0.2,
            light_radius_deg: 1.0,
            light_gain: 0.1,
        }
    }
}

/// The scene.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SceneSettings {
    /// Which scene to build: `avenue`, `window`, `open`, `pinhole`, or `gltf` (the file `path`).
    pub kind: SceneKind,
    /// Seed of the procedural generator; same seed, same trees. Range 0 to 2^31-1.
    pub seed: u32,
    /// Trees in each of the avenue's two rows. Range 2 to 32.
    pub trees_per_row: u32,
    /// Leaf cards per tree; 0 leaves bare trunks and branches. Range 0 to 20000.
    pub leaves_per_tree: u32,
    /// Height of the `pinhole` scene's plate above the ground, metres. Range 0.5 to 100.
    pub pinhole_height: f32,
    /// The glTF 2.0 file (`.gltf` or `.glb`) that `kind = gltf` loads; `--scene FILE` sets both.
    pub path: String,
}

/// The sun.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SunSettings {
    /// Degrees above the horizon; negative is below it (no direct light). Range -90 to 90.
    pub elevation_deg: f32,
    /// Degrees clockwise from north (-Z) seen from above; east is +X. Range -360 to 360.
    pub azimuth_deg: f32,
    /// Apparent diameter of the sun disk in degrees. Range 0.1 to 20.
    pub angular_diameter_deg: f32,
    /// Partial eclipse: the fraction of the sun's diameter the moon covers (the
    /// eclipse's magnitude), the moon's disk taken as large as the sun's. 0 is no
    /// eclipse, 1 total. Range 0 to 1.
    pub eclipse: f32,
    /// Where the moon sits on the disk, as seen looking at the sun: degrees clockwise
    /// from the top of the disk (toward the zenith). Range -360 to 360.
    pub eclipse_angle_deg: f32,
}

/// The camera.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSettings {
    /// Eye position in metres, world space (y up). Each component -1000 to 1000.
    pub position: [f32; 3],
    /// Point looked at, metres. Each component -1000 to 1000. Must differ from `position`.
    pub target: [f32; 3],
    /// Vertical field of view in degrees. Range 5 to 150.
    pub fov_deg: f32,
    /// Near clip plane in metres. Range 0.01 to 10.
    pub near: f32,
    /// Far clip plane in metres; sky pixels sit here. Range 10 to 20000, above `near`.
    pub far: f32,
}

/// The sun's shadow map.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowSettings {
    /// Shadow map width and height in texels. Range 256 to 16384 (and the device limit).
    pub resolution: u32,
    /// How far from the camera the shadow map covers, in metres. Range 5 to 2000.
    pub max_distance: f32,
    /// Cascades the view out to `max_distance` is split into, each a `resolution`² layer
    /// of one map array fitted to its slice: near slices get small texels, so leaves near
    /// the eye stay sharp. 1 is a single map over the whole range. Range 1 to 4.
    pub cascades: u32,
    /// Where the cascades split: 0 spaces the splits uniformly in view depth, 1
    /// logarithmically, values between blend the two (the practical split scheme, Zhang
    /// et al. 2006). Range 0 to 1.
    pub split_lambda: f32,
    /// The band at each split, as a fraction of the nearer cascade's depth span, across
    /// which a reader crossfades into the next cascade (surfaces blend the two lookups,
    /// marches pick one per sample with the band's probability), so a shadow edge that
    /// crosses a split has no step. Range 0 to 0.5.
    pub cascade_blend: f32,
    /// Slope-scaled depth bias (rasterizer units). Range 0 to 16.
    pub slope_bias: f32,
    /// Constant depth bias in shadow-map texels of depth. Range 0 to 16.
    pub constant_bias: f32,
    /// Normal offset (Holbert 2011) in shadow-map texels. Range 0 to 8.
    pub normal_offset: f32,
    /// PCF radius in texels: (2r)² bilinear compares filter a (2r+1)² texel tent; 0 is one tap. Range 0 to 3.
    /// Used by `hard`; `sun_disk` never filters narrower than it.
    pub pcf_radius: u32,
    /// Shadow filter: `hard` or `sun_disk`.
    pub softness: ShadowSoftness,
    /// Bilinear comparisons of the `sun_disk` filter, on a rotated Vogel spiral over the
    /// visible part of the disk. Range 4 to 256.
    pub sun_disk_taps: u32,
    /// Shadow-map reads of the `sun_disk` blocker search. Range 4 to 128.
    pub blocker_taps: u32,
    /// Share the `sun_disk` blocker search among the four pixels of each 2×2 quad: each
    /// makes a quarter of `blocker_taps` reads and all four use the quad's mean blocker
    /// depth (the filter stays per pixel). Needs subgroup operations
    /// (`wgpu::Features::SUBGROUP`); without them, or false, each pixel searches alone.
    pub shared_search: bool,
    /// Reuse the last frame's map while nothing it depends on changed (the sun, the
    /// scene, these settings, swaying leaves, a fit that moved by a texel), the
    /// shadowed spots' maps while their lights and the leaves stay, and the shaded
    /// surfaces (the forward pass) while those maps and the view stay too, and the
    /// physical sky's tables while the sun, the air and the view stay; false redraws
    /// them every frame.
    pub cache: bool,
    /// Width and height in texels of each shadowed spot light's perspective map (one
    /// layer of an array per light with `shadows = true`). Range 128 to 8192 (and the
    /// device limit).
    pub light_resolution: u32,
}

/// Surface shading.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ShadingSettings {
    /// Exposure compensation in stops applied before the tonemap. Range -16 to 16.
    pub exposure_ev: f32,
    /// Scale of the sky's ambient (hemisphere) light. Range 0 to 10.
    pub ambient: f32,
    /// Blinn-Phong specular exponent. Range 1 to 1024.
    pub shininess: f32,
    /// Diagnostic output instead of the shaded frame: none, shadow, albedo, normal.
    pub debug_view: DebugView,
}

/// The atmosphere: sky, sunlight and the medium the shafts scatter in.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AtmosphereSettings {
    /// Sun illuminance E_sun above the atmosphere, klx. HDR radiance is in kcd/m² (the
    /// Preetham sky's unit), so a white Lambertian surface facing the sun reflects
    /// E_sun·T/π HDR units, T the atmosphere's transmittance. Range 0 to 1000.
    pub sun_intensity: f32,
    /// Preetham turbidity T: 2 is clear, 10 hazy. Drives the clear-air Mie coefficient. Range 1.7 to 10.
    pub turbidity: f32,
    /// Henyey–Greenstein asymmetry g of Mie scattering. Range -0.99 to 0.99.
    pub mie_g: f32,
    /// Multiplier of the clear-air Rayleigh coefficients (eq (8)). Range 0 to 10000.
    pub rayleigh_scale: f32,
    /// Multiplier of the clear-air Mie coefficients (eq (6), scaled to clear air). Range 0 to 10000.
    pub mie_scale: f32,
    /// Grey Mie scattering of forest haze added on top, m⁻¹; morning mist is 1e-3 to 1e-2.
    /// With `haze_height_m` set, this is the density at and below `haze_base_m`. Range 0 to 0.5.
    pub haze: f32,
    /// Scale height H of the haze, metres: its density falls as exp(−(h − base)/H) above
    /// `haze_base_m`, and sunlight reaching the air and the ground is dimmed by the haze
    /// above it. 0 (the default) keeps it homogeneous, as it always was. Range 0 to 100000.
    pub haze_height_m: f32,
    /// Height below which the haze keeps its full density, metres. Range -1000 to 10000.
    pub haze_base_m: f32,
    /// Amplitude of the drifting 3D noise on the haze's density: each point's density is
    /// scaled by 1 + a·(2n − 1), n the noise (0..1). 0 (the default) is off. With wind
    /// (`animation.wind`) it drifts along +x at the wind's strength in m/s. Range 0 to 1.
    pub noise: f32,
    /// Size of the noise's tile, metres (its largest features are a quarter of it). Range 0.5 to 1000.
    pub noise_scale_m: f32,
    /// Local fog volumes, `[[atmosphere.volumes]]` in a preset: up to
    /// [`MAX_FOG_VOLUMES`] boxes and ellipsoids of mist on top of the haze (the noise
    /// modulates them too). Empty by default.
    pub volumes: Vec<FogVolume>,
}

/// The most fog volumes a scene may hold: the shaders loop over them at every sample.
pub const MAX_FOG_VOLUMES: usize = 8;

/// The dotted key of the fog-volume list.
pub const VOLUMES_KEY: &str = "atmosphere.volumes";

/// A local fog volume: an axis-aligned box or ellipsoid of grey Mie mist whose density
/// rises from 0 at its surface to `density` at `edge_m` inside it
/// ([`crate::atmosphere::volumes`] has the formulas).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FogVolume {
    /// `box` or `ellipsoid`.
    pub shape: VolumeShape,
    /// Centre, metres. Range -1000 to 1000.
    pub center: [f32; 3],
    /// Full extent along x, y and z, metres (a box's edges, an ellipsoid's diameters). Range 0.1 to 2000.
    pub size: [f32; 3],
    /// Density (scattering = extinction) inside, m⁻¹. Range 0 to 0.5.
    pub density: f32,
    /// Width of the soft edge over which the density rises from 0, metres; at most half
    /// the smallest size. Range 0 to 1000.
    pub edge_m: f32,
}

/// The shape of a fog volume.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum VolumeShape {
    /// An axis-aligned box.
    Box,
    /// An axis-aligned ellipsoid.
    #[default]
    Ellipsoid,
}

impl Default for FogVolume {
    /// A pool of mist 12 m across and 3 m deep, resting on the ground.
    fn default() -> Self {
        FogVolume {
            shape: VolumeShape::Ellipsoid,
            center: [0.0, 0.0, 0.0],
            size: [12.0, 3.0, 12.0],
            density: 0.02,
            edge_m: 1.0,
        }
    }
}

/// The most local lights a scene may hold.
pub const MAX_LIGHTS: usize = 8;

/// The dotted key of the light list.
pub const LIGHTS_KEY: &str = "lights";

/// A local light, `[[lights]]` in a preset ([`crate::atmosphere::local_light`] has the
/// formulas): it lights the surfaces and, in `volumetric` (and its temporal
/// accumulation), the medium.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LightSettings {
    /// `spot` or `point`.
    pub kind: LightKind,
    /// Position, metres. Range -1000 to 1000.
    pub position: [f32; 3],
    /// A spot's axis (normalised on use; must not be zero). Range -1 to 1 per component.
    pub direction: [f32; 3],
    /// Luminous intensity along the axis, candela (1 HDR unit is 1 kcd/m²). Range 0 to 10000000.
    pub intensity_cd: f32,
    /// Linear RGB colour, normalised to unit luminance on use. Range 0 to 1.
    pub color: [f32; 3],
    /// A spot's inner half-angle: full intensity inside it, degrees. Range 0 to 89.
    pub inner_deg: f32,
    /// A spot's outer half-angle: no light outside it (smoothstep between), degrees. Range 0.1 to 89.9.
    pub outer_deg: f32,
    /// Distance where the light's smooth window (1 − (d/range)⁴)² reaches 0, metres. Range 0.1 to 10000.
    pub range_m: f32,
    /// A perspective shadow map of `shadow.light_resolution`² for a spot, with the sun's
    /// biases (`shadow.slope_bias`, `constant_bias`, `normal_offset`). Spots only, with
    /// `outer_deg` at most 80 (the map's field of view is twice it); a point light's
    /// cube map is not built, and `true` on one is refused.
    pub shadows: bool,
}

/// The kind of a local light.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum LightKind {
    /// A cone of light along `direction`.
    Spot,
    /// Light in every direction.
    #[default]
    Point,
}

impl Default for LightSettings {
    /// A warm 800 cd lantern 3 m up.
    fn default() -> Self {
        LightSettings {
            kind: LightKind::Point,
            position: [0.0, 3.0, 0.0],
            direction: [0.0, -1.0, 0.0],
            intensity_cd: 800.0,
            color: [1.0, 0.8, 0.55],
            inner_deg: 20.0,
            outer_deg: 30.0,
            range_m: 40.0,
            shadows: false,
        }
    }
}

/// The widest outer half-angle of a shadowed spot, degrees: its perspective shadow map's
/// field of view is twice it, and nearer 180° a perspective map spends its texels badly.
pub const MAX_SHADOWED_OUTER_DEG: f32 = 80.0;

/// The ranges of a light's numbers, keyed `lights.<field>`.
pub const LIGHT_RANGES: &[KeyRange] = &[
    r("lights.position", -1000.0, 1000.0, "metres"),
    r("lights.direction", -1.0, 1.0, ""),
    r("lights.intensity_cd", 0.0, 1e7, "cd"),
    r("lights.color", 0.0, 1.0, ""),
    r("lights.inner_deg", 0.0, 89.0, "degrees"),
    r("lights.outer_deg", 0.1, 89.9, "degrees"),
    r("lights.range_m", 0.1, 10000.0, "metres"),
];

impl ListItem for LightSettings {
    const KEY: &'static str = LIGHTS_KEY;
    const MAX: usize = MAX_LIGHTS;
    const NOUN: &'static str = "lights";
    const EXAMPLE: &'static str = "lights=[{kind=\"spot\", position=[0, 2, 10], direction=[0, -0.2, -1]}]";

    /// The ranges, a colour and an axis that are not zero, and inner < outer.
    fn validate(&self, key: &str) -> Result<(), SettingsError> {
        let named = |field: &str| format!("{key}.{field}");
        let values: [(&str, &[f32]); 7] = [
            ("position", &self.position),
            ("direction", &self.direction),
            ("intensity_cd", &[self.intensity_cd]),
            ("color", &self.color),
            ("inner_deg", &[self.inner_deg]),
            ("outer_deg", &[self.outer_deg]),
            ("range_m", &[self.range_m]),
        ];
        check_item_ranges(key, &values, LIGHT_RANGES)?;
        let invalid = |field: &str, message: String| SettingsError::Invalid { key: named(field), message };
        if glam::Vec3::from(self.color).max_element() <= 0.0 {
            return Err(invalid("color", "must not be black: set intensity_cd = 0 to put a light out".into()));
        }
        if glam::Vec3::from(self.direction).length() < 1e-3 {
            return Err(invalid("direction", "must not be zero: give the way the light points".into()));
        }
        if self.shadows && self.kind == LightKind::Point {
            return Err(invalid(
                "shadows",
                "point lights have no shadow maps (cube maps are not built): set shadows = false, or make it a spot"
                    .into(),
            ));
        }
        if self.shadows && self.outer_deg > MAX_SHADOWED_OUTER_DEG {
            return Err(invalid(
                "outer_deg",
                format!(
                    "a shadowed spot's cone must be at most {MAX_SHADOWED_OUTER_DEG} degrees (its perspective map sees twice it): narrow it, or set shadows = false"
                ),
            ));
        }
        if self.kind == LightKind::Spot && self.inner_deg >= self.outer_deg {
            return Err(invalid("inner_deg", format!("must be less than outer_deg ({})", self.outer_deg)));
        }
        Ok(())
    }
}

/// A list of lights as the right-hand side of a `lights=…` override.
pub fn lights_override(list: &[LightSettings]) -> String {
    toml::Value::try_from(list).expect("lights serialize").to_string()
}

/// A fog-volume list as the right-hand side of an `atmosphere.volumes=…` override
/// (inline TOML), as the viewer's edits carry it.
pub fn volumes_override(list: &[FogVolume]) -> String {
    toml::Value::try_from(list).expect("volumes serialize").to_string()
}

/// The ranges of a fog volume's numbers, keyed `atmosphere.volumes.<field>`.
pub const VOLUME_RANGES: &[KeyRange] = &[
    r("atmosphere.volumes.center", -1000.0, 1000.0, "metres"),
    r("atmosphere.volumes.size", 0.1, 2000.0, "metres"),
    r("atmosphere.volumes.density", 0.0, 0.5, "1/m"),
    r("atmosphere.volumes.edge_m", 0.0, 1000.0, "metres"),
];

/// An element of a settings list of tables (`[[atmosphere.volumes]]`, `[[lights]]`):
/// the list is replaced whole, checked item by item, each named by its index.
pub trait ListItem: Serialize + serde::de::DeserializeOwned {
    /// The list's dotted key.
    const KEY: &'static str;
    /// The most items the list may hold.
    const MAX: usize;
    /// What the items are called in messages.
    const NOUN: &'static str;
    /// An override that sets a one-item list, for messages.
    const EXAMPLE: &'static str;
    /// Checks one item; `key` names it (`atmosphere.volumes[2]`) in messages.
    fn validate(&self, key: &str) -> Result<(), SettingsError>;
}

/// Checks a list item's numbers, `(field, values)` in the order of its range table
/// (keyed `<list>.<field>`), naming the item's field on error, e.g. `lights[2].position`.
fn check_item_ranges(key: &str, values: &[(&str, &[f32])], ranges: &[KeyRange]) -> Result<(), SettingsError> {
    for ((field, values), range) in values.iter().zip(ranges) {
        for v in values.iter() {
            check_range(range, *v as f64).map_err(|e| e.renamed(&format!("{key}.{field}")))?;
        }
    }
    Ok(())
}

impl ListItem for FogVolume {
    const KEY: &'static str = VOLUMES_KEY;
    const MAX: usize = MAX_FOG_VOLUMES;
    const NOUN: &'static str = "volumes";
    const EXAMPLE: &'static str = "atmosphere.volumes=[{shape=\"box\", center=[0, 1, 0], size=[10, 2, 10]}]";

    /// The ranges, and that the soft edge fits inside.
    fn validate(&self, key: &str) -> Result<(), SettingsError> {
        let named = |field: &str| format!("{key}.{field}");
        let values: [(&str, &[f32]); 4] =
            [("center", &self.center), ("size", &self.size), ("density", &[self.density]), ("edge_m", &[self.edge_m])];
        check_item_ranges(key, &values, VOLUME_RANGES)?;
        let smallest = self.size.iter().copied().fold(f32::INFINITY, f32::min);
        if self.edge_m > smallest * 0.5 {
            return Err(SettingsError::Invalid {
                key: named("edge_m"),
                message: format!("must be at most half the volume's smallest size ({} m)", smallest * 0.5),
            });
        }
        Ok(())
    }
}

impl Default for SceneSettings {
    fn default() -> Self {
        Self {
            kind: SceneKind::Avenue,
            seed: 7,
            trees_per_row: 8,
            leaves_per_tree: 1300,
            pinhole_height: 10.0,
            path: String::new(),
        }
    }
}

impl Default for SunSettings {
    fn default() -> Self {
        Self {
            elevation_deg: 20.0,
            azimuth_deg: 0.0,
            angular_diameter_deg: 0.53,
            eclipse: 0.0,
            eclipse_angle_deg: 45.0,
        }
    }
}

impl Default for CameraSettings {
    fn default() -> Self {
        Self { position: [0.4, 1.7, 18.0], target: [0.0, 4.5, -20.0], fov_deg: 60.0, near: 0.1, far: 1000.0 }
    }
}

impl Default for ShadowSettings {
    fn default() -> Self {
        Self {
            resolution: 2048,
            max_distance: 70.0,
            cascades: 1,
            split_lambda: 0.75,
            cascade_blend: 0.1,
            slope_bias: 1.5,
            constant_bias: 1.0,
            normal_offset: 1.5,
            pcf_radius: 1,
            softness: ShadowSoftness::SunDisk,
            sun_disk_taps: 32,
            blocker_taps: 24,
            shared_search: true,
            cache: true,
            light_resolution: 1024,
        }
    }
}

impl Default for ShadingSettings {
    fn default() -> Self {
        Self { exposure_ev: -3.0, ambient: 0.4, shininess: 24.0, debug_view: DebugView::None }
    }
}

impl Default for AtmosphereSettings {
    fn default() -> Self {
        Self {
            sun_intensity: 120.0,
            turbidity: 2.5,
            mie_g: 0.76,
            rayleigh_scale: 1.0,
            mie_scale: 1.0,
            haze: 6e-3,
            haze_height_m: 0.0,
            haze_base_m: 0.0,
            noise: 0.0,
            noise_scale_m: 24.0,
            volumes: Vec::new(),
        }
    }
}

/// A numeric key's valid closed range and unit. Arrays are checked element-wise.
#[derive(Clone, Copy, Debug)]
pub struct KeyRange {
    /// The dotted key.
    pub key: &'static str,
    /// Smallest valid value.
    pub min: f64,
    /// Largest valid value.
    pub max: f64,
    /// Unit, for messages and the viewer's sliders.
    pub unit: &'static str,
}

const fn r(key: &'static str, min: f64, max: f64, unit: &'static str) -> KeyRange {
    KeyRange { key, min, max, unit }
}

/// The one table of valid ranges. A test checks that every numeric key has an entry.
pub const RANGES: &[KeyRange] = &[
    r("scene.seed", 0.0, 2147483647.0, ""),
    r("scene.trees_per_row", 2.0, 32.0, "trees"),
    r("scene.leaves_per_tree", 0.0, 20000.0, "leaf cards"),
    r("scene.pinhole_height", 0.5, 100.0, "metres"),
    r("sun.elevation_deg", -90.0, 90.0, "degrees"),
    r("sun.azimuth_deg", -360.0, 360.0, "degrees"),
    r("sun.angular_diameter_deg", 0.1, 20.0, "degrees"),
    r("sun.eclipse", 0.0, 1.0, "of the diameter"),
    r("sun.eclipse_angle_deg", -360.0, 360.0, "degrees"),
    r("camera.position", -1000.0, 1000.0, "metres"),
    r("camera.target", -1000.0, 1000.0, "metres"),
    r("camera.fov_deg", 5.0, 150.0, "degrees"),
    r("camera.near", 0.01, 10.0, "metres"),
    r("camera.far", 10.0, 20000.0, "metres"),
    r("shadow.resolution", 256.0, 16384.0, "texels"),
    r("shadow.max_distance", 5.0, 2000.0, "metres"),
    r("shadow.cascades", 1.0, 4.0, "cascades"),
    r("shadow.split_lambda", 0.0, 1.0, ""),
    r("shadow.cascade_blend", 0.0, 0.5, "of a cascade's span"),
    r("shadow.slope_bias", 0.0, 16.0, ""),
    r("shadow.constant_bias", 0.0, 16.0, "texels"),
    r("shadow.normal_offset", 0.0, 8.0, "texels"),
    r("shadow.pcf_radius", 0.0, 3.0, "texels"),
    r("shadow.sun_disk_taps", 4.0, 256.0, "taps"),
    r("shadow.blocker_taps", 4.0, 128.0, "taps"),
    r("shadow.light_resolution", 128.0, 8192.0, "texels"),
    r("shading.exposure_ev", -16.0, 16.0, "stops"),
    r("shading.ambient", 0.0, 10.0, ""),
    r("shading.shininess", 1.0, 1024.0, ""),
    r("atmosphere.sun_intensity", 0.0, 1000.0, "klx"),
    r("atmosphere.turbidity", 1.7, 10.0, ""),
    r("atmosphere.mie_g", -0.99, 0.99, ""),
    r("atmosphere.rayleigh_scale", 0.0, 10000.0, ""),
    r("atmosphere.mie_scale", 0.0, 10000.0, ""),
    r("atmosphere.haze", 0.0, 0.5, "1/m"),
    r("atmosphere.haze_height_m", 0.0, 100000.0, "metres"),
    r("atmosphere.haze_base_m", -1000.0, 10000.0, "metres"),
    r("atmosphere.noise", 0.0, 1.0, ""),
    r("atmosphere.noise_scale_m", 0.5, 1000.0, "metres"),
    r("sky.ground_albedo", 0.0, 1.0, ""),
    r("sky.altitude_m", 0.0, 10000.0, "metres"),
    r("volumetric.samples", 1.0, 16384.0, "samples"),
    r("volumetric.max_distance", 1.0, 5000.0, "metres"),
    r("volumetric.resolution_scale", 0.1, 1.0, ""),
    r("volumetric.blur_radius", 0.0, 8.0, "texels"),
    r("volumetric.depth_sigma", 0.001, 1.0, ""),
    r("volumetric.shadow_contrast", 0.0, 1.0, ""),
    r("volumetric.history_weight", 0.0, 0.99, ""),
    r("volumetric.disocclusion_tolerance", 0.001, 1000.0, ""),
    r("volumetric.soft_shadow_taps", 1.0, 32.0, "taps"),
    r("volumetric.light_samples", 1.0, 1024.0, "samples"),
    r("froxel.grid", 1.0, 1024.0, "cells"),
    r("froxel.max_distance", 0.0, 5000.0, "metres"),
    r("froxel.depth_distribution", 1.0, 1024.0, ""),
    r("froxel.shadow_taps", 1.0, 64.0, "taps"),
    r("froxel.history_weight", 0.0, 0.99, ""),
    r("froxel.shadow_downsample", 1.0, 16.0, "texels"),
    r("froxel.shadow_exponent", 0.1, 100.0, "1/m"),
    r("animation.time_s", 0.0, 1e6, "seconds"),
    r("animation.wind", 0.0, 4.0, ""),
    r("animation.frame_rate", 1.0, 1000.0, "frames/s"),
    r("epipolar.slices", 4.0, 4096.0, "slices"),
    r("epipolar.samples_per_slice", 8.0, 4096.0, "samples"),
    r("epipolar.initial_step", 1.0, 256.0, "samples"),
    r("epipolar.refinement_threshold", 0.001, 1.0, ""),
    r("epipolar.max_tree_step", 2.0, 1024.0, "texels"),
    r("epipolar.max_samples_on_ray", 0.0, 16384.0, "steps"),
    r("epipolar.fallback_samples", 1.0, 1024.0, "samples"),
    r("epipolar.samples", 1.0, 4096.0, "samples"),
    r("radial.resolution_scale", 0.1, 1.0, ""),
    r("radial.sun_scale", 1.0, 50.0, "sun diameters"),
    r("radial.sun_brightness", 0.0, 1000.0, "HDR units"),
    r("radial.samples", 1.0, 512.0, "steps"),
    r("radial.density", 0.0, 2.0, ""),
    r("radial.weight", 0.0, 100.0, ""),
    r("radial.decay", 0.0, 1.0, ""),
    r("radial.exposure", 0.0, 10.0, ""),
    r("radial.fade_start_deg", 0.0, 90.0, "degrees"),
    r("radial.fade_end_deg", 0.0, 90.0, "degrees"),
    r("radial.edge_fade", 0.0, 0.5, ""),
    r("radial.disk_fade", 0.0, 0.5, ""),
    r("radial.light_radius_deg", 0.05, 10.0, "degrees"),
    r("radial.light_gain", 0.0, 100.0, ""),
];

/// The keys that hold a name, and the names each accepts: for menus and for the tests
/// that every name parses. `technique` takes its names from the registry ([`choices`]).
pub const CHOICES: &[(&str, &[&str])] = &[
    ("scene.kind", &["avenue", "window", "open", "pinhole", "gltf"]),
    ("shadow.softness", &["hard", "sun_disk"]),
    ("shading.debug_view", &["none", "shadow", "albedo", "normal", "cascades"]),
    ("sky.model", &["preetham", "physical"]),
    ("sky.multiple_scattering", &["hillaire", "orders"]),
    ("volumetric.jitter", &["none", "white", "blue", "interleaved"]),
    ("volumetric.blur", &["none", "gauss", "bilateral"]),
    ("froxel.integration", &["analytic", "naive"]),
    ("froxel.shadow", &["taps", "prefiltered"]),
    ("radial.mode", &["mitchell", "hierarchical"]),
    ("epipolar.march", &["exact", "stochastic"]),
];

/// The names a key that holds a name accepts (empty for other keys).
pub fn choices(key: &str) -> Vec<&'static str> {
    if key == "technique" {
        return crate::shafts::registry::names().collect();
    }
    CHOICES.iter().find(|(k, _)| *k == key).map(|(_, n)| n.to_vec()).unwrap_or_default()
}

/// Every key that holds a name.
pub fn choice_keys() -> impl Iterator<Item = &'static str> {
    std::iter::once("technique").chain(CHOICES.iter().map(|(k, _)| *k))
}

/// The valid range of a numeric key, if it has one.
pub fn range_of(key: &str) -> Option<&'static KeyRange> {
    RANGES.iter().find(|r| r.key == key)
}

const BUILTIN_PRESETS: &[(&str, &str)] = &[
    ("day", include_str!("../presets/day.toml")),
    ("mist", include_str!("../presets/mist.toml")),
    ("sunset", include_str!("../presets/sunset.toml")),
    ("eclipse", include_str!("../presets/eclipse.toml")),
    ("night", include_str!("../presets/night.toml")),
];

/// The names of the presets built into the binary.
pub fn builtin_preset_names() -> Vec<&'static str> {
    BUILTIN_PRESETS.iter().map(|(n, _)| *n).collect()
}

impl Settings {
    /// Defaults, then the preset (a built-in name or a path to a TOML file), then overrides.
    pub fn load(preset: Option<&str>, overrides: &[String]) -> Result<Self, SettingsError> {
        let mut tree = toml::Value::try_from(Settings::default()).expect("defaults serialize");
        if let Some(preset) = preset {
            let (name, text) = read_preset(preset)?;
            merge_preset(&mut tree, &name, &text)?;
        }
        for ov in overrides {
            let (key, value) = ov.split_once('=').ok_or_else(|| SettingsError::BadOverride(ov.clone()))?;
            set_dotted(&mut tree, key.trim(), parse_override_value(value.trim()))?;
        }
        Self::from_tree(tree)
    }

    /// Defaults, then a preset's TOML `text` (named `name` in messages): the preset
    /// parser on its own, as the fuzz target drives it.
    pub fn from_preset_text(name: &str, text: &str) -> Result<Self, SettingsError> {
        let mut tree = toml::Value::try_from(Settings::default()).expect("defaults serialize");
        merge_preset(&mut tree, name, text)?;
        Self::from_tree(tree)
    }

    /// Applies one `key=value` override to an existing settings value.
    pub fn with_override(&self, key: &str, value: &str) -> Result<Self, SettingsError> {
        let mut tree = toml::Value::try_from(self).expect("settings serialize");
        set_dotted(&mut tree, key, parse_override_value(value))?;
        Self::from_tree(tree)
    }

    fn from_tree(tree: toml::Value) -> Result<Self, SettingsError> {
        let mut settings: Settings = tree.clone().try_into().map_err(|e: toml::de::Error| SettingsError::Invalid {
            key: "settings".into(),
            message: e.message().to_string(),
        })?;
        settings.validate()?;
        settings.place_default_camera();
        Ok(settings)
    }

    /// The `pinhole` scene's default camera: the built-in camera stands on the avenue's
    /// path, so on the pinhole scene an untouched camera is moved under the plate,
    /// looking at the row of sunflecks (where they fall depends on the sun).
    fn place_default_camera(&mut self) {
        if self.scene.kind != SceneKind::Pinhole || self.camera != CameraSettings::default() {
            return;
        }
        let sun = crate::scene::Sun::from_settings(&self.sun).direction();
        let target = crate::scene::pinhole::fleck_row_centre(sun, self.scene.pinhole_height);
        // 3.5 m back from the row and 4 m up, on whichever side stays under the plate.
        let back = if (target.z + 3.5).abs() <= 14.0 { 3.5 } else { -3.5 };
        let position = glam::Vec3::new(target.x, 4.0, (target.z + back).clamp(-14.0, 14.0));
        self.camera.position = position.to_array();
        self.camera.target = target.to_array();
    }

    /// Checks every range in [`RANGES`] plus the cross-field rules.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let tree = toml::Value::try_from(self).expect("settings serialize");
        for range in RANGES {
            let value = lookup(&tree, range.key).expect("RANGES names a real key");
            let values: Vec<f64> = match value {
                toml::Value::Array(a) => a.iter().filter_map(as_f64).collect(),
                v => as_f64(v).into_iter().collect(),
            };
            for v in values {
                check_range(range, v)?;
            }
        }
        validate_list(&self.atmosphere.volumes)?;
        validate_list(&self.lights)?;
        if crate::shafts::registry::index_of(&self.technique).is_none() {
            let names: Vec<&str> = crate::shafts::registry::names().collect();
            return Err(SettingsError::Invalid {
                key: "technique".into(),
                message: format!(
                    "unknown technique `{}`; registered techniques are: {}",
                    self.technique,
                    names.join(", ")
                ),
            });
        }
        if self.scene.kind == SceneKind::Gltf && self.scene.path.is_empty() {
            return Err(SettingsError::Invalid {
                key: "scene.path".into(),
                message: "scene.kind = gltf needs a file: set scene.path, or pass --scene FILE.gltf|FILE.glb".into(),
            });
        }
        if !self.epipolar.max_tree_step.is_power_of_two() {
            return Err(SettingsError::Invalid {
                key: "epipolar.max_tree_step".into(),
                message: format!("must be a power of two (got {})", self.epipolar.max_tree_step),
            });
        }
        if self.froxel.grid[2] > 512 {
            return Err(SettingsError::Invalid {
                key: "froxel.grid".into(),
                message: format!("depth slices must be at most 512 (got {})", self.froxel.grid[2]),
            });
        }
        if self.froxel.grid[2] as f32 / self.froxel.depth_distribution > 64.0 {
            return Err(SettingsError::Invalid {
                key: "froxel.depth_distribution".into(),
                message: format!(
                    "must be at least froxel.grid's depth slices / 64 ({}), or the last slice would be 2^64 times the first",
                    self.froxel.grid[2] as f32 / 64.0
                ),
            });
        }
        if self.radial.fade_end_deg <= self.radial.fade_start_deg {
            return Err(SettingsError::Invalid {
                key: "radial.fade_end_deg".into(),
                message: format!("must be greater than radial.fade_start_deg ({})", self.radial.fade_start_deg),
            });
        }
        let cam = &self.camera;
        if cam.far <= cam.near {
            return Err(SettingsError::Invalid {
                key: "camera.far".into(),
                message: format!("must be greater than camera.near ({})", cam.near),
            });
        }
        let d = glam::Vec3::from(cam.target) - glam::Vec3::from(cam.position);
        if d.length() < 1e-3 {
            return Err(SettingsError::Invalid {
                key: "camera.target".into(),
                message: "must differ from camera.position".into(),
            });
        }
        Ok(())
    }

    /// The effective settings as TOML (what "save preset" writes).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("settings serialize")
    }

    /// The settings as a TOML tree, for generic editors.
    pub fn to_tree(&self) -> toml::Value {
        toml::Value::try_from(self).expect("settings serialize")
    }

    /// Writes the settings as a preset file, atomically.
    pub fn save(&self, path: &Path) -> Result<(), crate::output::OutputError> {
        let text = self.to_toml();
        crate::output::write_atomic(path, |tmp| std::fs::write(tmp, &text).map_err(|e| e.to_string()))
    }
}

/// Merges a preset's TOML text into the settings tree.
fn merge_preset(tree: &mut toml::Value, name: &str, text: &str) -> Result<(), SettingsError> {
    let table: toml::Table = toml::from_str(text)
        .map_err(|e| SettingsError::BadPresetToml { path: name.into(), message: e.message().to_string() })?;
    merge_table(tree, &table, "").map_err(|e| SettingsError::InPreset { path: name.into(), source: Box::new(e) })
}

fn check_range(range: &KeyRange, v: f64) -> Result<(), SettingsError> {
    if !v.is_finite() {
        return Err(SettingsError::NotFinite {
            key: range.key.into(),
            value: v.to_string(),
            min: range.min,
            max: range.max,
            unit: range.unit,
        });
    }
    if v < range.min || v > range.max {
        return Err(SettingsError::OutOfRange {
            key: range.key.into(),
            value: v.to_string(),
            min: range.min,
            max: range.max,
            unit: range.unit,
        });
    }
    Ok(())
}

fn read_preset(preset: &str) -> Result<(String, String), SettingsError> {
    if let Some((_, text)) = BUILTIN_PRESETS.iter().find(|(n, _)| *n == preset) {
        return Ok((preset.to_string(), text.to_string()));
    }
    let path = Path::new(preset);
    let looks_like_path = preset.ends_with(".toml") || preset.contains('/') || path.exists();
    if !looks_like_path {
        return Err(SettingsError::UnknownPreset(preset.to_string()));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|source| SettingsError::UnreadablePreset { path: preset.to_string(), source })?;
    Ok((preset.to_string(), text))
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// The value at a dotted key of a settings tree.
pub fn lookup<'a>(tree: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    key.split('.').try_fold(tree, |node, part| node.get(part))
}

/// Parses an override's right-hand side: integers, floats (NaN and inf included, so
/// they reach the range check), booleans, TOML inline values (arrays), else a string.
fn parse_override_value(text: &str) -> toml::Value {
    if let Ok(i) = text.parse::<i64>() {
        return toml::Value::Integer(i);
    }
    if let Ok(f) = text.parse::<f64>() {
        return toml::Value::Float(f);
    }
    if let Ok(table) = toml::from_str::<toml::Table>(&format!("v = {text}")) {
        if let Some(v) = table.get("v") {
            return v.clone();
        }
    }
    toml::Value::String(text.to_string())
}

fn set_dotted(tree: &mut toml::Value, key: &str, value: toml::Value) -> Result<(), SettingsError> {
    let mut node = tree;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let parent = parts[..i].join(".");
        let table = node.as_table_mut().ok_or_else(|| SettingsError::UnknownKey {
            key: key.into(),
            parent: parent.clone(),
            valid: "(none: this is a value, not a group)".into(),
        })?;
        if !table.contains_key(*part) {
            return Err(SettingsError::UnknownKey {
                key: key.into(),
                valid: table.keys().cloned().collect::<Vec<_>>().join(", "),
                parent: if parent.is_empty() { "(top level)".into() } else { parent },
            });
        }
        node = table.get_mut(*part).expect("checked above");
    }
    if node.is_table() {
        return Err(SettingsError::WrongType {
            key: key.into(),
            expected: "a group; set one of its keys instead".into(),
            got: value.to_string(),
        });
    }
    *node = coerce(key, node, value)?;
    Ok(())
}

fn merge_table(tree: &mut toml::Value, table: &toml::Table, prefix: &str) -> Result<(), SettingsError> {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            // A list of tables is replaced whole, so a single `[atmosphere.volumes]`
            // table reaches its check (and its message) too.
            _ if is_table_list(&key) => set_dotted(tree, &key, v.clone())?,
            toml::Value::Table(sub) => merge_table(tree, sub, &key)?,
            _ => set_dotted(tree, &key, v.clone())?,
        }
    }
    Ok(())
}

fn too_many<T: ListItem>(n: usize) -> SettingsError {
    SettingsError::Invalid {
        key: T::KEY.into(),
        message: format!("{n} {}; at most {} are allowed (merge or remove some)", T::NOUN, T::MAX),
    }
}

/// Whether `key` holds a list of tables ([`ListItem`]).
fn is_table_list(key: &str) -> bool {
    key == VOLUMES_KEY || key == LIGHTS_KEY
}

/// A list of tables, replaced whole: an array of tables, each read as a `T` (unknown
/// keys and wrong types named with the item's index), checked, and written back with
/// every field filled in.
fn table_list<T: ListItem>(value: toml::Value) -> Result<toml::Value, SettingsError> {
    let toml::Value::Array(items) = value else {
        return Err(SettingsError::WrongType {
            key: T::KEY.into(),
            expected: format!("an array of tables: write [[{}]] in a preset, or {}", T::KEY, T::EXAMPLE),
            got: value.to_string(),
        });
    };
    if items.len() > T::MAX {
        return Err(too_many::<T>(items.len()));
    }
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.into_iter().enumerate() {
        let key = format!("{}[{i}]", T::KEY);
        if !item.is_table() {
            return Err(SettingsError::WrongType { key, expected: "a table".into(), got: item.to_string() });
        }
        let value: T = item.try_into().map_err(|e: toml::de::Error| SettingsError::Invalid {
            key: key.clone(),
            message: e.message().to_string(),
        })?;
        value.validate(&key)?;
        out.push(toml::Value::try_from(value).expect("a list item serializes"));
    }
    Ok(toml::Value::Array(out))
}

/// Checks a list held in a settings value.
fn validate_list<T: ListItem>(items: &[T]) -> Result<(), SettingsError> {
    if items.len() > T::MAX {
        return Err(too_many::<T>(items.len()));
    }
    items.iter().enumerate().try_for_each(|(i, v)| v.validate(&format!("{}[{i}]", T::KEY)))
}

/// Makes `new` the same TOML kind as `old` where that is lossless, else names the key.
fn coerce(key: &str, old: &toml::Value, new: toml::Value) -> Result<toml::Value, SettingsError> {
    use toml::Value as V;
    if key == VOLUMES_KEY {
        return table_list::<FogVolume>(new);
    }
    if key == LIGHTS_KEY {
        return table_list::<LightSettings>(new);
    }
    let wrong = |expected: &str, got: &V| SettingsError::WrongType {
        key: key.into(),
        expected: expected.into(),
        got: got.to_string(),
    };
    let value = match (old, new) {
        (V::Float(_), V::Integer(i)) => Ok(V::Float(i as f64)),
        (V::Float(_), v @ V::Float(_)) => Ok(v),
        (V::Integer(_), v @ V::Integer(_)) => Ok(v),
        (V::Integer(_), v @ V::Float(_)) => {
            let f = v.as_float().unwrap();
            if f.fract() == 0.0 && f.is_finite() {
                Ok(V::Integer(f as i64))
            } else {
                Err(wrong("a whole number", &v))
            }
        }
        (V::Boolean(_), v @ V::Boolean(_)) => Ok(v),
        (V::String(_), v @ V::String(_)) => Ok(v),
        (V::Array(a), V::Array(b)) => {
            if a.len() != b.len() {
                return Err(wrong(&format!("an array of {} numbers", a.len()), &V::Array(b)));
            }
            let items = a.iter().zip(b).map(|(o, n)| coerce(key, o, n)).collect::<Result<Vec<_>, _>>()?;
            Ok(V::Array(items))
        }
        (old, v) => Err(wrong(kind_name(old), &v)),
    }?;
    // The range now, before deserialising: a value past the field's type (4294967296 for
    // a u32) would otherwise fail there, in a message that names no key.
    if let (Some(range), Some(v)) = (range_of(key), as_f64(&value)) {
        check_range(range, v)?;
    }
    // Likewise a name: deserialising an unknown one says which names exist, not where.
    if let (V::String(name), Some((_, names))) = (&value, CHOICES.iter().find(|(k, _)| *k == key)) {
        if !names.contains(&name.as_str()) {
            return Err(SettingsError::Invalid {
                key: key.into(),
                message: format!("unknown name `{name}`; valid names are: {}", names.join(", ")),
            });
        }
    }
    Ok(value)
}

fn kind_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "a whole number",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::String(_) => "a name",
        toml::Value::Array(_) => "an array",
        _ => "a value",
    }
}

/// Every leaf key of the settings tree with a number in it, for the range-table test.
pub fn numeric_keys() -> Vec<String> {
    fn walk(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, sub) in t {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(sub, &key, out);
                }
            }
            toml::Value::Array(a) if !a.is_empty() && a.iter().all(|x| as_f64(x).is_some()) => out.push(prefix.into()),
            v if as_f64(v).is_some() => out.push(prefix.into()),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(&toml::Value::try_from(Settings::default()).unwrap(), "", &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `SceneKind::name` is the value `scene.kind` reads back as that kind.
    #[test]
    fn scene_kind_names_read_back() {
        for kind in [SceneKind::Avenue, SceneKind::Window, SceneKind::Open, SceneKind::Pinhole] {
            assert_eq!(Settings::default().with_override("scene.kind", kind.name()).unwrap().scene.kind, kind);
        }
        let gltf = Settings::default().with_override("scene.path", "a.glb").unwrap();
        assert_eq!(gltf.with_override("scene.kind", SceneKind::Gltf.name()).unwrap().scene.kind, SceneKind::Gltf);
    }

    #[test]
    fn every_numeric_key_has_a_range_and_defaults_are_valid() {
        for key in numeric_keys() {
            assert!(RANGES.iter().any(|r| r.key == key), "no range for {key}");
        }
        let volume = toml::Value::try_from(FogVolume::default()).unwrap();
        for (field, value) in volume.as_table().unwrap() {
            let key = format!("{VOLUMES_KEY}.{field}");
            assert_eq!(value.is_str(), VOLUME_RANGES.iter().all(|r| r.key != key), "{key}: a range for each number");
        }
        FogVolume::default().validate("default").unwrap();
        Settings::default().validate().unwrap();
    }

    #[test]
    fn builtin_presets_load() {
        for name in builtin_preset_names() {
            Settings::load(Some(name), &[]).unwrap();
        }
        let day = Settings::load(Some("day"), &[]).unwrap();
        let sunset = Settings::load(Some("sunset"), &[]).unwrap();
        assert!(day.sun.elevation_deg > sunset.sun.elevation_deg);
    }

    #[test]
    fn overrides_apply_and_coerce() {
        let s = Settings::load(
            None,
            &[
                "sun.elevation_deg=12".into(),
                "shadow.resolution=4096".into(),
                "camera.position=[1, 2.5, 3]".into(),
                "scene.kind=open".into(),
            ],
        )
        .unwrap();
        assert_eq!(s.sun.elevation_deg, 12.0);
        assert_eq!(s.shadow.resolution, 4096);
        assert_eq!(s.camera.position, [1.0, 2.5, 3.0]);
        assert_eq!(s.scene.kind, SceneKind::Open);
    }

    #[test]
    fn bad_overrides_name_the_key() {
        let cases = [
            ("sun.elevation_deg=NaN", "sun.elevation_deg"),
            ("sun.elevation_deg=95", "sun.elevation_deg"),
            ("sun.elevatio=5", "sun.elevatio"),
            ("shadow.resolution=1.5", "shadow.resolution"),
            ("camera.fov_deg=wide", "camera.fov_deg"),
            ("camera.position=[1,2]", "camera.position"),
            ("camera.far=0.05", "camera.far"),
        ];
        for (ov, key) in cases {
            let err = Settings::load(None, &[ov.into()]).unwrap_err().to_string();
            assert!(err.contains(key), "{ov}: {err}");
        }
        let err = Settings::load(None, &["sun.elevation_deg=95".into()]).unwrap_err().to_string();
        assert!(err.contains("-90") && err.contains("90"), "{err}");
    }

    #[test]
    fn every_choice_parses_and_every_name_key_is_listed() {
        for key in choice_keys() {
            for name in choices(key) {
                // A glTF scene needs its file.
                let base = Settings::default().with_override("scene.path", "scene.glb").unwrap();
                let s = base.with_override(key, name).unwrap_or_else(|e| panic!("{key}={name}: {e}"));
                assert_eq!(lookup(&s.to_tree(), key).unwrap().as_str(), Some(name));
            }
        }
        let err = Settings::default().with_override("technique", "raymarch").unwrap_err().to_string();
        assert!(err.contains("technique") && err.contains("volumetric"), "{err}");
        fn strings(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
            if let toml::Value::Table(t) = v {
                for (k, sub) in t {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    strings(sub, &key, out);
                }
            } else if v.is_str() {
                out.push(prefix.to_string());
            }
        }
        let mut keys = Vec::new();
        strings(&Settings::default().to_tree(), "", &mut keys);
        // `scene.path` is the one free-text key: a file name.
        for k in keys.into_iter().filter(|k| k != "scene.path") {
            assert!(choice_keys().any(|c| c == k), "{k} has no entry in CHOICES");
        }
    }

    #[test]
    fn saving_and_loading_a_preset_round_trips_every_value() {
        let dir = std::env::temp_dir().join(format!("komorebi-roundtrip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("saved.toml");
        let mut s = Settings::load(Some("sunset"), &["volumetric.jitter=interleaved".into()]).unwrap();
        s.camera.position = [1.25, 2.5, -3.125];
        s.atmosphere.haze = 0.0123;
        s.atmosphere.volumes = vec![
            FogVolume { shape: VolumeShape::Box, center: [1.0, 0.5, -2.0], ..Default::default() },
            FogVolume::default(),
        ];
        s.radial.gauss = false;
        s.save(&path).unwrap();
        let back = Settings::load(Some(path.to_str().unwrap()), &[]).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn unknown_preset_key_is_rejected() {
        let dir = std::env::temp_dir().join(format!("komorebi-preset-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, "[sun]\nelevation_deg = 10\nbrightness = 3\n").unwrap();
        let err = Settings::load(Some(path.to_str().unwrap()), &[]).unwrap_err().to_string();
        assert!(err.contains("sun.brightness"), "{err}");
    }

    const TWO_VOLUMES: &str = r#"
[[atmosphere.volumes]]
shape = "box"
center = [0, 1, -10]
size = [4, 2, 30]
density = 0.05

[[atmosphere.volumes]]
center = [5, 0, 0]
edge_m = 0.5
"#;

    #[test]
    fn fog_volumes_parse_from_a_preset_with_defaults_filled_in() {
        let s = Settings::from_preset_text("volumes", TWO_VOLUMES).unwrap();
        let v = &s.atmosphere.volumes;
        assert_eq!(v.len(), 2);
        assert_eq!((v[0].shape, v[0].size, v[0].density), (VolumeShape::Box, [4.0, 2.0, 30.0], 0.05));
        assert_eq!(v[0].edge_m, FogVolume::default().edge_m, "an unset field takes its default");
        assert_eq!((v[1].shape, v[1].center, v[1].edge_m), (VolumeShape::Ellipsoid, [5.0, 0.0, 0.0], 0.5));
        let back = Settings::from_preset_text("saved", &s.to_toml()).unwrap();
        assert_eq!(back, s, "written as [[atmosphere.volumes]] and read back");
        let edited = Settings::default().with_override(VOLUMES_KEY, &volumes_override(v)).unwrap();
        assert_eq!(&edited.atmosphere.volumes, v, "the viewer's edit carries the list whole");
        let set = s.with_override(VOLUMES_KEY, "[]").unwrap();
        assert!(set.atmosphere.volumes.is_empty(), "an override replaces the list whole");
    }

    #[test]
    fn bad_fog_volumes_are_refused_naming_the_volume_and_the_fix() {
        let bad = |text: &str| Settings::from_preset_text("p", text).unwrap_err().to_string();
        let unknown = bad("[[atmosphere.volumes]]\nradius = 3\n");
        assert!(unknown.contains("atmosphere.volumes[0]") && unknown.contains("radius"), "{unknown}");
        let shape = bad("[[atmosphere.volumes]]\n[[atmosphere.volumes]]\nshape = \"sphere\"\n");
        assert!(shape.contains("atmosphere.volumes[1]") && shape.contains("sphere"), "{shape}");
        let range = bad("[[atmosphere.volumes]]\ndensity = 2.0\n");
        assert!(range.contains("atmosphere.volumes[0].density") && range.contains("0 to 0.5"), "{range}");
        let nan = bad("[[atmosphere.volumes]]\ncenter = [0, nan, 0]\n");
        assert!(nan.contains("atmosphere.volumes[0].center") && nan.contains("finite"), "{nan}");
        let edge = bad("[[atmosphere.volumes]]\nsize = [4, 1, 4]\nedge_m = 0.6\n");
        assert!(edge.contains("atmosphere.volumes[0].edge_m") && edge.contains("half"), "{edge}");
        let single = bad("[atmosphere.volumes]\ndensity = 0.1\n");
        assert!(single.contains("[[atmosphere.volumes]]"), "{single}");
        let many = bad(&"[[atmosphere.volumes]]\n".repeat(MAX_FOG_VOLUMES + 1));
        assert!(many.contains("at most 8"), "{many}");
        let not_table = Settings::default().with_override(VOLUMES_KEY, "[1, 2]").unwrap_err().to_string();
        assert!(not_table.contains("atmosphere.volumes[0]") && not_table.contains("a table"), "{not_table}");
        let mut direct = Settings::default();
        direct.atmosphere.volumes = vec![FogVolume { density: f32::NAN, ..Default::default() }];
        assert!(direct.validate().unwrap_err().to_string().contains("atmosphere.volumes[0].density"));
    }

    #[test]
    fn lights_parse_and_bad_ones_are_refused_naming_the_light() {
        let text = "[[lights]]\nkind = \"spot\"\nposition = [0, 2, 10]\ndirection = [0, -0.2, -1]\n\n[[lights]]\n";
        let s = Settings::from_preset_text("lights", text).unwrap();
        assert_eq!(s.lights.len(), 2);
        assert_eq!((s.lights[0].kind, s.lights[1].kind), (LightKind::Spot, LightKind::Point));
        assert_eq!(Settings::from_preset_text("saved", &s.to_toml()).unwrap(), s, "round trip");
        let edited = Settings::default().with_override(LIGHTS_KEY, &lights_override(&s.lights)).unwrap();
        assert_eq!(edited.lights, s.lights, "the viewer's edit carries the list whole");
        let bad = |text: &str| Settings::from_preset_text("p", text).unwrap_err().to_string();
        let cone = bad("[[lights]]\nkind = \"spot\"\ninner_deg = 40\nouter_deg = 30\n");
        assert!(cone.contains("lights[0].inner_deg") && cone.contains("less than outer_deg"), "{cone}");
        let black = bad("[[lights]]\ncolor = [0, 0, 0]\n");
        assert!(black.contains("lights[0].color") && black.contains("black"), "{black}");
        let axis = bad("[[lights]]\n[[lights]]\ndirection = [0, 0, 0]\n");
        assert!(axis.contains("lights[1].direction"), "{axis}");
        let kind = bad("[[lights]]\nkind = \"area\"\n");
        assert!(kind.contains("lights[0]") && kind.contains("area"), "{kind}");
        let nan = bad("[[lights]]\nintensity_cd = nan\n");
        assert!(nan.contains("lights[0].intensity_cd") && nan.contains("finite"), "{nan}");
        let shadows = bad("[[lights]]\nshadows = true\n");
        assert!(shadows.contains("lights[0].shadows") && shadows.contains("cube maps"), "{shadows}");
        let wide = bad("[[lights]]\nkind = \"spot\"\nshadows = true\nouter_deg = 85\n");
        assert!(wide.contains("lights[0].outer_deg") && wide.contains("at most 80"), "{wide}");
        let spot = "[[lights]]\nkind = \"spot\"\nshadows = true\nouter_deg = 80\n";
        assert!(Settings::from_preset_text("p", spot).unwrap().lights[0].shadows, "a shadowed spot is accepted");
        let many = bad(&"[[lights]]\n".repeat(MAX_LIGHTS + 1));
        assert!(many.contains("9 lights; at most 8"), "{many}");
        let light = toml::Value::try_from(LightSettings::default()).unwrap();
        for (field, value) in light.as_table().unwrap() {
            let key = format!("{LIGHTS_KEY}.{field}");
            let numeric = !(value.is_str() || value.is_bool());
            assert_eq!(numeric, LIGHT_RANGES.iter().any(|r| r.key == key), "{key}: a range for each number");
        }
        LightSettings::default().validate("default").unwrap();
    }
}
