//! The benchmark sweep: every technique over a range of quality settings, each timed
//! per pass and scored against the converged reference; plus a resolution sweep.

use super::stability::{self, StabilityOptions};
use super::{metrics, time_frames, Timings};
use crate::gpu::GpuContext;
use crate::headless::Headless;
use crate::passes::work::{short_count, PassWork};
use crate::settings::{Settings, SettingsError};
use crate::shafts::registry::{self, REGISTRY};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The converged reference: the same physics as `volumetric`, brute force, with four
/// cascades of 4096²: on the avenue their texels are 2.6× (the farthest) to 5.2× (the
/// nearest) finer than the default single 2048² map's, so the map's own error is well
/// below any technique's.
pub const REFERENCE_OVERRIDES: &[(&str, &str)] = &[
    ("technique", "volumetric"),
    ("volumetric.samples", "1024"),
    ("volumetric.jitter", "none"),
    ("volumetric.blur", "none"),
    ("volumetric.resolution_scale", "1"),
    ("shadow.cascades", "4"),
    ("shadow.resolution", "4096"),
];

/// The brute force each configuration is also scored against: the per-pixel march at
/// full resolution, 1024 samples, no jitter, no blur, no history, with the
/// configuration's own shadow map (the reference's cascades, [`REFERENCE_OVERRIDES`], differ
/// from a 2048² map by more than most techniques' own error).
pub const SAME_SHADOW_OVERRIDES: &[(&str, &str)] = &[
    ("technique", "volumetric"),
    ("volumetric.samples", "1024"),
    ("volumetric.jitter", "none"),
    ("volumetric.blur", "none"),
    ("volumetric.resolution_scale", "1"),
    ("volumetric.temporal", "false"),
];

/// One configuration of the sweep: a technique and the keys that differ from the preset.
#[derive(Clone, Debug)]
pub struct Config {
    /// The technique's registered name.
    pub technique: &'static str,
    /// Its settings in short, for tables and the plot.
    pub label: String,
    /// `--set` overrides: the technique, then the rung's keys.
    pub overrides: Vec<(String, String)>,
}

/// A rung's settings in short: `key=value` by the key's last part, or `default`.
pub fn rung_label(pairs: &[(&str, String)]) -> String {
    if pairs.is_empty() {
        return "default".to_string();
    }
    pairs.iter().map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k))).collect::<Vec<_>>().join(" ")
}

/// The milliseconds of a technique's own passes: everything but the shared base
/// frame's ([`super::single::BASE_PASSES`]) and the total.
pub fn own_passes_ms(gpu_ms: &BTreeMap<String, f64>) -> f64 {
    gpu_ms
        .iter()
        .filter(|(k, _)| k.as_str() != "total" && !super::single::BASE_PASSES.contains(&k.as_str()))
        .map(|(_, v)| v)
        .sum::<f64>()
        + 0.0 // an empty f64 sum is -0.0
}

/// A configuration of `technique` with `pairs` overrides, labelled by them.
pub fn config(technique: &'static str, pairs: &[(&str, String)]) -> Config {
    let label = rung_label(pairs);
    let mut overrides = vec![("technique".to_string(), technique.to_string())];
    overrides.extend(pairs.iter().map(|(k, v)| (k.to_string(), v.clone())));
    Config { technique, label, overrides }
}

/// The sweep: every registered technique over its own quality ladder; `quick` keeps a
/// few rungs of each.
pub fn configs(quick: bool) -> Vec<Config> {
    REGISTRY.iter().flat_map(|e| (e.ladder)(quick).into_iter().map(move |rung| config(e.name, &rung))).collect()
}

/// `base` with `(key, value)` overrides applied in order.
pub fn apply(base: &Settings, overrides: &[(impl AsRef<str>, impl AsRef<str>)]) -> Result<Settings, SettingsError> {
    overrides.iter().try_fold(base.clone(), |s, (k, v)| s.with_override(k.as_ref(), v.as_ref()))
}

/// The device a report was measured on.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DeviceInfo {
    /// Adapter name.
    pub adapter: String,
    /// Backend (Vulkan, Gl, …).
    pub backend: String,
    /// Cpu, DiscreteGpu, ….
    pub device_type: String,
    /// Driver name and version.
    pub driver: String,
}

impl DeviceInfo {
    /// The device of a context.
    pub fn of(ctx: &GpuContext) -> Self {
        let a = &ctx.caps.adapter;
        DeviceInfo {
            adapter: a.name.clone(),
            backend: format!("{:?}", a.backend),
            device_type: format!("{:?}", a.device_type),
            driver: format!("{} {}", a.driver, a.driver_info).trim().to_string(),
        }
    }
}

/// The scenes a sweep runs on unless told otherwise: the avenue's leaf-scale shafts under
/// a canopy, and the window room's one broad shaft. A technique's ranking differs
/// between the two: a march's few jittered samples resolve a broad shaft well, and
/// epipolar sampling has few depth edges there to refine.
pub const DEFAULT_SCENES: &[&str] = &["avenue", "window"];

/// The scene reports written before sweeps ran on several: the avenue.
fn default_scene() -> String {
    "avenue".to_string()
}

/// One configuration's measurements.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BenchResult {
    /// The `scene.kind` it ran on.
    #[serde(default = "default_scene")]
    pub scene: String,
    /// Whether it is on its scene's Pareto front of frame time against same-shadow FLIP:
    /// no other configuration on that scene is as fast and more accurate, or faster and
    /// as accurate ([`mark_fronts`]).
    #[serde(default)]
    pub on_front: bool,
    /// The technique's name.
    pub technique: String,
    /// The rung's settings in short.
    pub label: String,
    /// The rung's overrides.
    pub settings: BTreeMap<String, String>,
    /// Median milliseconds per pass, and `total`.
    pub gpu_ms: BTreeMap<String, f64>,
    /// Mean FLIP of the tonemapped frame against the reference (0 = identical).
    pub flip_mean: f64,
    /// Null where the image equals the reference exactly.
    pub psnr_db: f64,
    /// Mean FLIP against the brute-force march with this configuration's own shadow map
    /// ([`SAME_SHADOW_OVERRIDES`]): the shafts' own error, without the shadow map's.
    #[serde(default)]
    pub flip_same_shadow: f64,
    /// Flicker in excess of the brute force's under the same wind (see
    /// [`super::stability::flicker`]): mean |Δ luminance| per frame in the shaft region.
    #[serde(default)]
    pub flicker: f64,
    /// The flicker itself, before subtracting the brute force's.
    #[serde(default)]
    pub flicker_raw: f64,
    /// FLIP of the last frame of a sideways pan against the converged render of its view.
    #[serde(default)]
    pub ghosting: f64,
    /// What each pass of its still frame did ([`crate::passes::work`]): counts that do
    /// not depend on the device.
    #[serde(default)]
    pub work: Vec<PassWork>,
}

impl BenchResult {
    /// The technique's own passes' work: everything but the base frame's passes.
    fn own_work(&self) -> impl Iterator<Item = &PassWork> {
        self.work.iter().filter(|w| !super::single::BASE_PASSES.contains(&w.pass.as_str()))
    }

    /// The technique's shadow taps and its samples (froxels: cells) per frame, each with
    /// "≤" where a pass that contributes to it is counted at a limit.
    pub fn taps_and_samples(&self) -> [String; 2] {
        let column = |count: fn(&PassWork) -> u64| {
            let bound = self.own_work().any(|w| w.bound && count(w) > 0);
            let n: u64 = self.own_work().map(count).sum();
            format!("{}{}", if bound { "≤" } else { "" }, short_count(n))
        };
        [column(|w| w.shadow_taps), column(|w| w.samples + w.cells)]
    }
}

/// One technique's frame time at one size.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ResolutionPoint {
    /// The technique's name.
    pub technique: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Median frame milliseconds.
    pub total_ms: f64,
}

/// A whole benchmark run, as `bench.json` holds it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// Where it ran.
    pub device: DeviceInfo,
    /// The sweep's width in pixels.
    pub width: u32,
    /// The sweep's height in pixels.
    pub height: u32,
    /// Timed frames per configuration.
    pub frames: u32,
    /// `gpu-timestamps` or `cpu-wall`.
    pub timing: String,
    /// Every configuration of every technique.
    pub results: Vec<BenchResult>,
    /// The `none` frame's total: the base the techniques add to.
    pub base_frame_ms: f64,
    /// Default settings at several sizes.
    pub resolution_sweep: Vec<ResolutionPoint>,
}

/// Median ms per pass by name, and `total`.
pub fn gpu_ms(t: &Timings) -> BTreeMap<String, f64> {
    let mut m: BTreeMap<String, f64> = t.passes.iter().map(|p| (p.pass.clone(), p.median_ms)).collect();
    m.insert("total".into(), t.total_ms);
    m
}

/// Renders the reference's tonemapped frame at the headless renderer's size.
pub fn reference_image(h: &mut Headless, base: &Settings) -> anyhow::Result<crate::gpu::readback::Image> {
    h.set_settings(&apply(base, REFERENCE_OVERRIDES)?)?;
    h.render()?;
    Ok(h.read_ldr())
}

/// What a sweep covers.
pub struct SweepOptions {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Timed frames per configuration.
    pub frames: u32,
    /// A few rungs per technique only.
    pub quick: bool,
    /// Sizes of the resolution sweep (on the first scene).
    pub resolutions: Vec<(u32, u32)>,
    /// The `scene.kind` values to sweep, each with the whole ladder; none: the base
    /// settings' own scene (a glTF file, say).
    pub scenes: Vec<String>,
    /// Frame counts of the steady-state, flicker and ghosting measurements.
    pub stability: StabilityOptions,
}

/// The brute force with one shadow map ([`SAME_SHADOW_OVERRIDES`]): its still image, the
/// shaft region of its wind animation, and that animation's flicker. Configurations
/// with the same shadow settings share one.
pub struct SameShadow {
    /// Its still image, tonemapped.
    pub image: crate::gpu::readback::Image,
    /// The shaft region: where its added light is above the median.
    pub mask: Vec<bool>,
    /// Its own flicker under wind over `mask`.
    pub flicker: f64,
}

/// The brute force for `settings`' shadow map.
pub fn same_shadow(h: &mut Headless, settings: &Settings, o: &StabilityOptions) -> anyhow::Result<SameShadow> {
    h.set_settings(&apply(settings, SAME_SHADOW_OVERRIDES)?)?;
    let image = stability::steady_image(h, &StabilityOptions { steady: 1, ..*o })?;
    let (ldr, added) = stability::wind_animation(h, o)?;
    let mean = stability::mean_image(&added).ok_or_else(|| anyhow::anyhow!("the brute force added no light image"))?;
    let mask = stability::shaft_mask(&mean);
    let flicker = stability::flicker(&ldr, &mask);
    Ok(SameShadow { image, mask, flicker })
}

/// One configuration timed over `frames` and scored: FLIP and PSNR against `reference`
/// at steady state, FLIP against its brute force `brute`, flicker in excess of the
/// brute force's over its shaft region, and ghosting.
pub fn score(
    h: &mut Headless,
    c: &Config,
    settings: &Settings,
    reference: &crate::gpu::readback::Image,
    brute: &SameShadow,
    frames: u32,
    so: &StabilityOptions,
) -> anyhow::Result<(BenchResult, &'static str)> {
    h.set_settings(settings)?;
    let t = time_frames(h, 2, frames)?;
    h.renderer.capture_buffers = true;
    // Temporal techniques are scored at steady state; the others' frames are all alike.
    let image = stability::steady_image(h, so)?;
    let work = h.renderer.work(&h.ctx);
    let (ldr, _) = stability::wind_animation(h, so)?;
    let flicker_raw = stability::flicker(&ldr, &brute.mask);
    let ghosting = stability::ghosting(h, settings, so)?;
    let result = BenchResult {
        scene: settings.scene.kind.name().to_string(),
        on_front: false,
        flip_same_shadow: metrics::flip_mean(&brute.image, &image),
        flicker: flicker_raw - brute.flicker,
        flicker_raw,
        ghosting,
        technique: c.technique.to_string(),
        label: c.label.clone(),
        settings: c.overrides.iter().skip(1).cloned().collect(),
        gpu_ms: gpu_ms(&t),
        flip_mean: metrics::flip_mean(reference, &image),
        psnr_db: metrics::psnr_db(reference, &image),
        work,
    };
    Ok((result, t.source))
}

/// `base` on each of `scenes` (`scene.kind` values); `base` itself for none.
pub fn scene_settings(base: &Settings, scenes: &[String]) -> Result<Vec<Settings>, SettingsError> {
    if scenes.is_empty() {
        return Ok(vec![base.clone()]);
    }
    scenes.iter().map(|k| base.with_override("scene.kind", k)).collect()
}

/// Runs the sweep; `progress` is called after each step with (done, total, label).
pub fn run(base: &Settings, o: &SweepOptions, mut progress: impl FnMut(usize, usize, &str)) -> anyhow::Result<Report> {
    let configs = configs(o.quick);
    let techniques: Vec<&str> = registry::names().collect();
    let scenes = scene_settings(base, &o.scenes)?;
    let total = scenes.len() * (configs.len() + 1) + o.resolutions.len() * techniques.len();
    let mut results = Vec::new();
    let mut timing = "gpu-timestamps";
    let mut device = None;
    for scene in &scenes {
        let mut h = Headless::new(scene, o.width, o.height)?;
        device.get_or_insert_with(|| DeviceInfo::of(&h.ctx));
        let name = scene.scene.kind.name();
        let reference = reference_image(&mut h, scene)?;
        progress(results.len() + 1, total, &format!("{name}: reference"));
        let mut brute: BTreeMap<String, SameShadow> = BTreeMap::new();
        for c in &configs {
            let settings = apply(scene, &c.overrides)?;
            let shadow_key = format!("{:?}", settings.shadow);
            if !brute.contains_key(&shadow_key) {
                brute.insert(shadow_key.clone(), same_shadow(&mut h, &settings, &o.stability)?);
            }
            let (result, source) =
                score(&mut h, c, &settings, &reference, &brute[&shadow_key], o.frames, &o.stability)?;
            timing = source;
            results.push(result);
            progress(results.len() + 1, total, &format!("{name}: {}", c.label));
        }
    }
    mark_fronts(&mut results);
    let base_frame_ms = results.iter().find(|r| r.technique == "none").map_or(f64::NAN, |r| r.gpu_ms["total"]);
    let mut resolution_sweep = Vec::new();
    let done = results.len() + scenes.len();
    for (k, &(w, ht)) in o.resolutions.iter().enumerate() {
        let mut hr = Headless::new(&scenes[0], w, ht)?;
        for (j, t) in techniques.iter().enumerate() {
            hr.set_settings(&apply(&scenes[0], &[("technique", *t)])?)?;
            let tm = time_frames(&mut hr, 2, o.frames.min(5))?;
            resolution_sweep.push(ResolutionPoint {
                technique: t.to_string(),
                width: w,
                height: ht,
                total_ms: tm.total_ms,
            });
            progress(done + 1 + k * techniques.len() + j, total, &format!("{t} at {w}x{ht}"));
        }
    }
    Ok(Report {
        device: device.expect("at least one scene"),
        width: o.width,
        height: o.height,
        frames: o.frames,
        timing: timing.to_string(),
        results,
        base_frame_ms,
        resolution_sweep,
    })
}

/// The scenes of a report's results, in the order they ran.
pub fn scenes(r: &Report) -> Vec<&str> {
    scenes_of(&r.results)
}

fn scenes_of(results: &[BenchResult]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for x in results {
        if !out.contains(&x.scene.as_str()) {
            out.push(&x.scene);
        }
    }
    out
}

/// Sets each result's `on_front`: the Pareto front of frame time against same-shadow
/// FLIP among the results of its own scene, the front [`pareto_plot`] draws.
pub fn mark_fronts(results: &mut [BenchResult]) {
    let names: Vec<String> = scenes_of(results).into_iter().map(String::from).collect();
    for scene in &names {
        let members: Vec<usize> = (0..results.len()).filter(|&i| &results[i].scene == scene).collect();
        let points: Vec<_> = members.iter().map(|&i| point(&results[i])).collect();
        let front = crate::figures::plot::pareto_front(&points);
        for (k, &i) in members.iter().enumerate() {
            results[i].on_front = front.contains(&k);
        }
    }
}

/// The table printed on stdout: per scene, every configuration, its front marked.
pub fn table(r: &Report) -> String {
    let mut s = format!(
        "{} ({}, {}), {}x{}, {} frames, medians, {}\n",
        r.device.adapter, r.device.backend, r.device.device_type, r.width, r.height, r.frames, r.timing
    );
    for scene in scenes(r) {
        s += &format!(
            "\nscene {scene}\n{:>3} {:<12} {:<36} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>9} {:>8} {:>5}\n",
            "#",
            "technique",
            "settings",
            "total ms",
            "shafts ms",
            "taps",
            "samples",
            "FLIP",
            "FLIP ss",
            "PSNR dB",
            "flicker+",
            "ghosting",
            "front"
        );
        for (i, x) in r.results.iter().filter(|x| x.scene == scene).enumerate() {
            let shafts = own_passes_ms(&x.gpu_ms);
            let [taps, samples] = x.taps_and_samples();
            s += &format!(
                "{:>3} {:<12} {:<36} {:>9.2} {:>9.2} {:>9} {:>9} {:>8.4} {:>8.4} {:>8.2} {:>9.5} {:>8.4} {:>5}\n",
                i + 1,
                x.technique,
                x.label,
                x.gpu_ms["total"],
                shafts,
                taps,
                samples,
                x.flip_mean,
                x.flip_same_shadow,
                x.psnr_db,
                x.flicker,
                x.ghosting,
                if x.on_front { "*" } else { "" }
            );
        }
    }
    s += "#: the point's number in the scene's Pareto plot; FLIP ss: against the brute force with the same shadow map; \
          flicker+: in excess of the brute force's under wind; front: on the scene's Pareto front of total ms against FLIP ss;\n\
          taps, samples: the technique's own passes' shadow-map taps and marched samples (froxels: cells) per frame, \
          ≤ where a loop that depends on the scene is counted at its limit (per pass in the JSON's `work`)\n";
    if !r.resolution_sweep.is_empty() {
        s += "\nresolution sweep (total ms per frame, default settings)\n";
        for p in &r.resolution_sweep {
            s += &format!("{:<12} {:>5}x{:<5} {:>10.2}\n", p.technique, p.width, p.height, p.total_ms);
        }
    }
    s
}

/// A result as a point of its scene's chart: frame time, same-shadow FLIP (the shafts'
/// own error, which a technique can change), settings in short.
fn point(x: &BenchResult) -> crate::figures::plot::Point {
    crate::figures::plot::Point {
        x_ms: x.gpu_ms["total"],
        y_error: x.flip_same_shadow,
        label: short_label(&x.label),
        series: registry::index_of(&x.technique).unwrap_or(0),
    }
}

/// The chart's points for `scene`, in the report's order.
pub fn pareto_points(r: &Report, scene: &str) -> Vec<crate::figures::plot::Point> {
    r.results.iter().filter(|x| x.scene == scene).map(point).collect()
}

/// A rung's label for the chart: the longest keys abbreviated.
fn short_label(label: &str) -> String {
    [("samples_per_slice=", "per_slice="), ("samples=", "n="), ("resolution_scale=", "s="), ("mode=", "")]
        .iter()
        .fold(label.to_string(), |s, (long, short)| s.replace(long, short))
}

/// The Pareto chart of `scene`: same-shadow FLIP against total frame milliseconds.
pub fn pareto_plot(r: &Report, scene: &str) -> image::RgbaImage {
    let title = format!("Error against frame time, {scene}, {}x{}, {}", r.width, r.height, r.device.adapter);
    let legend: Vec<&str> = registry::names().collect();
    crate::figures::plot::scatter(
        &title,
        "frame time, ms (log)",
        "mean FLIP vs the same-shadow brute force (log)",
        &legend,
        &pareto_points(r, scene),
    )
}

#[cfg(test)]
mod tests {
    /// The committed sweeps' charts can be read: every point labelled or numbered, no
    /// label on another or on a point.
    #[test]
    fn the_committed_sweeps_plot_without_overlaps() {
        for file in ["docs/bench.json", "docs/bench-640x360.json", "docs/bench-320x180.json"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
            let report: super::Report = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
            let legend: Vec<&str> = super::registry::names().collect();
            for scene in super::scenes(&report) {
                let points = super::pareto_points(&report, scene);
                assert!(points.len() >= 30, "{file}, {scene}: {} points", points.len());
                crate::figures::plot::tests::check(&points, &legend);
            }
        }
    }
}
