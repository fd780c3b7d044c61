//! The `komorebi` command: the viewer by default, or headless subcommands.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use komorebi::headless::Headless;
use komorebi::settings::{SceneKind, Settings};
use std::path::PathBuf;
use std::process::ExitCode;

/// Counts the Rust heap, so the viewer's soak tells our allocations from the drivers'.
#[global_allocator]
static ALLOCATOR: komorebi::gpu::memory::CountingAllocator = komorebi::gpu::memory::CountingAllocator;

#[derive(Parser)]
#[command(
    name = "komorebi",
    version,
    about = "Sunlight shafts through foliage: a real-time renderer on wgpu",
    long_about = "Komorebi renders a sunlit avenue of trees with shadow-mapped Phong shading and \
                  an HDR pipeline. With no subcommand it opens the interactive viewer; where no \
                  display is present it renders a still to ./komorebi.png instead."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Render one frame to a PNG file, optionally dumping float buffers.
    Render(RenderArgs),
    /// Open the interactive viewer window (the default with no subcommand).
    View(ViewerArgs),
    /// Sweep every technique and quality setting: GPU ms per pass, FLIP and PSNR against
    /// the converged reference, a table, a JSON report and a Pareto plot.
    Bench(BenchArgs),
    /// Write the paper's comparison figures (fig5, fig8, fig9, fig10) and the sun-disk figures (sunflecks, pinhole, eclipse) as labelled PNG grids.
    Compare(CompareArgs),
    /// Render the converged reference of a view (1024 samples, no jitter, full resolution,
    /// four 4096² shadow cascades) as 32-bit float EXR, with a PNG preview beside it.
    Reference(ReferenceArgs),
    /// Write every pass's shaders as GLSL, HLSL, MSL, SPIR-V or WGSL (naga's back ends),
    /// one file per entry point, with an index.json of stages, bindings and sources.
    ExportShaders(ExportArgs),
    /// Write a built-in scene as binary glTF 2.0 (.glb): meshes, material textures (the
    /// leaves as an alpha-masked material) and the camera, for Blender, three.js and the like.
    ExportScene(ExportSceneArgs),
}

#[derive(Args)]
struct ExportSceneArgs {
    /// Output file (.glb), written atomically.
    #[arg(long, value_name = "FILE.glb")]
    out: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Args)]
struct ExportArgs {
    /// Target language.
    #[arg(long, value_enum)]
    lang: komorebi::shaders::export::ShaderLang,
    /// Folder for the files (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Args)]
struct CompareArgs {
    /// Folder for the figures.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Panel width in pixels.
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(16..=8192))]
    width: u32,
    /// Panel height in pixels.
    #[arg(long, default_value_t = 360, value_parser = clap::value_parser!(u32).range(16..=8192))]
    height: u32,
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Args)]
struct ReferenceArgs {
    /// Output EXR file.
    #[arg(long, value_name = "FILE.exr")]
    out: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(1..=65536))]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720, value_parser = clap::value_parser!(u32).range(1..=65536))]
    height: u32,
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Args)]
struct ViewerArgs {
    /// Scripted mode: exit after this many frames.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    frames: Option<u32>,
    /// Scripted mode: write the last frame to this PNG before exiting (needs --frames).
    #[arg(long, value_name = "FILE.png", requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Start in split screen: --technique on the left, this one right of a draggable divider.
    #[arg(long, value_name = "TECHNIQUE", value_parser = technique_parser())]
    split: Option<String>,
    /// Initial window size in pixels, e.g. 960x540.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Scripted mode: window sizes to step through, e.g. 640x360,0x0,1280x720 (0x0 minimizes).
    #[arg(long, value_name = "WxH,...", value_delimiter = ',', value_parser = parse_size)]
    resize: Vec<(u32, u32)>,
    /// Print each viewer event (technique, panel, screenshot, edits) as a `komorebi-event:`
    /// line on stderr, for tests that drive the window with real input.
    #[arg(long, hide = true)]
    trace_events: bool,
    /// Soak test: drive the window with random events from this seed (resizes down to
    /// 0x0, technique and split switches, settings, teleports, presets, screenshots) and
    /// print memory and wgpu's live objects every --chaos-report-every frames (needs --frames).
    #[arg(long, value_name = "SEED", requires = "frames")]
    chaos: Option<u64>,
    /// Frames between --chaos reports.
    #[arg(long, value_name = "N", default_value_t = 1000, requires = "chaos",
          value_parser = clap::value_parser!(u64).range(10..=1_000_000))]
    chaos_report_every: u64,
    /// Replay a --chaos soak from frame N: after the warm-up, the events of the frames
    /// before N are drawn and dropped, and the run goes on from N to --frames, reporting
    /// where the whole run reports (to chase one report without the hours before it).
    #[arg(long, value_name = "N", requires = "chaos")]
    chaos_from: Option<u64>,
    #[command(flatten)]
    view: ViewArgs,
}

/// `--technique` accepts exactly the registered names.
fn technique_parser() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(
        komorebi::shafts::registry::REGISTRY.iter().map(|e| clap::builder::PossibleValue::new(e.name).help(e.summary)),
    )
}

/// The registry's own `&'static str` for a name clap already checked.
fn registered(name: &str) -> &'static str {
    komorebi::shafts::registry::entry(name).map_or("none", |e| e.name)
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once('x').ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT"))?;
    let p = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("`{s}`: {e}"));
    let (w, h) = (p(w)?, p(h)?);
    if w > 16384 || h > 16384 {
        return Err(format!("`{s}`: at most 16384x16384"));
    }
    Ok((w, h))
}

#[derive(Args)]
struct BenchArgs {
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(1..=65536))]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720, value_parser = clap::value_parser!(u32).range(1..=65536))]
    height: u32,
    /// Timed frames per configuration (after 2 warm-up frames).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10000))]
    frames: u32,
    /// Write the report as JSON here (default bench.json).
    #[arg(long, value_name = "FILE", default_value = "bench.json")]
    json: PathBuf,
    /// Write the Pareto plot here (default: beside the JSON, *-pareto.png).
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// A short sweep: fewer configurations and small resolutions.
    #[arg(long)]
    quick: bool,
    /// Time only the current settings, per pass, without the sweep: the base frame
    /// (technique none) and this frame alternate over --rounds, moving sun and static,
    /// and the technique's cost is its own passes plus its share of the resolve.
    #[arg(long)]
    single: bool,
    /// Rounds of --single (base frame, frame, base frame, ...): each figure is the
    /// median over rounds with its min-max spread.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    rounds: u32,
    /// With --single: another build's komorebi binary, run round by round interleaved
    /// with this one (one process of each per round, the same size, frames and view
    /// options), and per-pass ratios of the two printed.
    #[arg(long, value_name = "PATH", requires = "single")]
    baseline: Option<PathBuf>,
    /// Print the table and draw the plot of a saved report instead of running the sweep.
    #[arg(long, value_name = "FILE.json")]
    from_json: Option<PathBuf>,
    /// Instead of the sweep: each technique that approximates a brute-force method
    /// (epipolar: the full-resolution per-pixel march) against it, at --sizes: GPU ms of
    /// both, the speed-up, and FLIP of both against the reference. JSON to --json.
    #[arg(long, conflicts_with_all = ["single", "from_json"])]
    speedup: bool,
    /// Sizes for --speedup, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "640x360,1280x720", value_parser = parse_size)]
    sizes: Vec<(u32, u32)>,
    /// Frames of the flicker (wind) and ghosting (pan) measurements, after half as many
    /// to warm up.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(2..=1000))]
    stability_frames: u32,
    /// Frames a still view renders before it is scored (temporal techniques converge).
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u32).range(1..=10000))]
    steady_frames: u32,
    /// Scenes the sweep runs its whole ladder on, each with its own Pareto front
    /// (default: avenue and window, unless --scene or --set scene.kind names one).
    /// The names are `scene.kind`'s, checked as that key is.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["single", "speedup", "from_json", "scene"])]
    scenes: Option<Vec<String>>,
    /// Timed frames of the brute force in --speedup.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    brute_frames: u32,
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Args, Clone, Default)]
struct ViewArgs {
    /// Preset: a built-in name (day, mist, sunset, eclipse, night) or a path to a TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    preset: Option<String>,
    /// Scene to build: avenue, window, open, pinhole (shorthand for --set scene.kind=...),
    /// or a glTF 2.0 file FILE.gltf|FILE.glb (--set scene.kind=gltf --set scene.path=FILE).
    #[arg(long, value_name = "NAME|FILE", value_parser = scene_parser)]
    scene: Option<SceneArg>,
    /// Light-shaft technique; shorthand for --set technique=...
    #[arg(long, value_parser = technique_parser())]
    technique: Option<String>,
    /// Override any setting by its dotted path, e.g. --set sun.elevation_deg=12. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(Clone)]
enum SceneArg {
    Avenue,
    Window,
    Open,
    Pinhole,
    File(PathBuf),
}

/// `--scene`: a built-in scene's name, or a path ending in `.gltf` or `.glb`.
fn scene_parser(value: &str) -> Result<SceneArg, String> {
    Ok(match value {
        "avenue" => SceneArg::Avenue,
        "window" => SceneArg::Window,
        "open" => SceneArg::Open,
        "pinhole" => SceneArg::Pinhole,
        v if [".gltf", ".glb"].iter().any(|e| v.to_ascii_lowercase().ends_with(e)) => SceneArg::File(v.into()),
        v => {
            return Err(format!(
                "`{v}` is neither a built-in scene (avenue, window, open, pinhole) nor a .gltf or .glb file"
            ))
        }
    })
}

#[derive(Args)]
struct RenderArgs {
    /// Output PNG file (written atomically: never left half-written).
    #[arg(long, value_name = "FILE.png")]
    out: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(1..=65536))]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720, value_parser = clap::value_parser!(u32).range(1..=65536))]
    height: u32,
    /// Write color.exr, depth.exr, shadow_map.exr (and shadow_cascade_N.exr with cascades), sun_visibility.exr (32-bit float, with PNG previews), the technique's buffers and frame.json here; the directory is created, with its parents, if missing.
    #[arg(long, value_name = "DIR")]
    dump_buffers: Option<PathBuf>,
    /// Render this many frames of the same view (temporal techniques accumulate; wind and
    /// `--set animation.time_s=` animate), then write the last one and its dumps.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    frames: u32,
    #[command(flatten)]
    view: ViewArgs,
}

impl ViewArgs {
    /// The options as command-line arguments again, for another build's binary.
    fn to_args(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(p) = &self.preset {
            out.extend(["--preset".into(), p.clone()]);
        }
        if let Some(scene) = &self.scene {
            let name = match scene {
                SceneArg::Avenue => "avenue".into(),
                SceneArg::Window => "window".into(),
                SceneArg::Open => "open".into(),
                SceneArg::Pinhole => "pinhole".into(),
                SceneArg::File(path) => path.display().to_string(),
            };
            out.extend(["--scene".into(), name]);
        }
        if let Some(t) = &self.technique {
            out.extend(["--technique".into(), t.clone()]);
        }
        for s in &self.set {
            out.extend(["--set".into(), s.clone()]);
        }
        out
    }

    fn settings(&self) -> anyhow::Result<Settings> {
        let mut overrides = Vec::new();
        if let Some(scene) = &self.scene {
            let kind = match scene {
                SceneArg::Avenue => SceneKind::Avenue,
                SceneArg::Window => SceneKind::Window,
                SceneArg::Open => SceneKind::Open,
                SceneArg::Pinhole => SceneKind::Pinhole,
                SceneArg::File(path) => {
                    let path = path.to_str().ok_or_else(|| anyhow::anyhow!("--scene: the path is not UTF-8"))?;
                    overrides.push(format!("scene.path=\"{}\"", path.replace('\\', "\\\\").replace('"', "\\\"")));
                    SceneKind::Gltf
                }
            };
            overrides.push(format!("scene.kind={}", serde_json::to_value(kind)?.as_str().unwrap()));
        }
        if let Some(t) = &self.technique {
            overrides.push(format!("technique={t}"));
        }
        overrides.extend(self.set.iter().cloned());
        Ok(Settings::load(self.preset.as_deref(), &overrides)?)
    }
}

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    komorebi::output::ImageKind::of(&args.out)?;
    komorebi::output::check_target(&args.out)?;
    let settings = args.view.settings()?;
    let mut h = Headless::new(&settings, args.width, args.height)?;
    h.render_frames(args.frames)?;
    if let Some(dir) = &args.dump_buffers {
        h.dump_buffers(dir)?;
    }
    h.save(&args.out)?;
    log::info!("wrote {}", args.out.display());
    Ok(())
}

/// Where a scene's Pareto plot goes: `--plot`, else `<stem>-pareto.png` beside the report;
/// `-<scene>` before the extension where the report holds several scenes.
fn plot_path(args: &BenchArgs, scene: &str, scenes: usize) -> PathBuf {
    let report = args.from_json.as_ref().unwrap_or(&args.json);
    let one = args.plot.clone().unwrap_or_else(|| {
        let stem = report.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "bench".into());
        report.with_file_name(format!("{stem}-pareto.png"))
    });
    if scenes <= 1 {
        return one;
    }
    let stem = one.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let ext = one.extension().map(|e| e.to_string_lossy().to_string()).unwrap_or_else(|| "png".into());
    one.with_file_name(format!("{stem}-{scene}.{ext}"))
}

/// Writes each scene's Pareto plot; returns the paths written.
fn write_plots(args: &BenchArgs, report: &komorebi::bench::sweep::Report) -> anyhow::Result<Vec<PathBuf>> {
    let scenes = komorebi::bench::sweep::scenes(report);
    let mut written = Vec::new();
    for scene in &scenes {
        let path = plot_path(args, scene, scenes.len());
        let plot = komorebi::bench::sweep::pareto_plot(report, scene);
        komorebi::output::write_ldr(&path, plot.width(), plot.height(), plot.as_raw())?;
        written.push(path);
    }
    Ok(written)
}

/// The scenes a sweep runs on: `--scenes`, else the default pair where the settings
/// leave `scene.kind` at its default, else the settings' own scene alone.
fn sweep_scenes(args: &BenchArgs, settings: &komorebi::settings::Settings) -> Vec<String> {
    match &args.scenes {
        Some(list) => list.clone(),
        None if settings.scene.kind == komorebi::settings::SceneKind::default() => {
            komorebi::bench::sweep::DEFAULT_SCENES.iter().map(|s| s.to_string()).collect()
        }
        None => Vec::new(),
    }
}

fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    komorebi::output::ImageKind::of_ldr(&plot_path(args, "", 1))?;
    let settings = args.view.settings()?;
    if let Some(baseline) = &args.baseline {
        return bench_against(args, baseline);
    }
    if args.single {
        let mut h = Headless::new(&settings, args.width, args.height)?;
        let adapter = &h.ctx.caps.adapter;
        println!("adapter: {} ({:?}, {:?})", adapter.name, adapter.backend, adapter.device_type);
        let runs = komorebi::bench::single::run(&mut h, &settings, args.frames, args.rounds)?;
        let size = format!(
            "{}x{}, {} frames x {} rounds, medians [min, max]",
            args.width, args.height, args.frames, args.rounds
        );
        print!("{}", komorebi::bench::single::report(&runs, &settings.technique, &size));
        return Ok(());
    }
    if args.speedup {
        return speedup(args, &settings);
    }
    let resolutions =
        if args.quick { vec![(160, 90), (320, 180)] } else { vec![(640, 360), (1280, 720), (1920, 1080)] };
    let options = komorebi::bench::sweep::SweepOptions {
        width: args.width,
        height: args.height,
        frames: args.frames,
        quick: args.quick,
        resolutions,
        scenes: sweep_scenes(args, &settings),
        stability: komorebi::bench::stability::StabilityOptions {
            warmup: args.stability_frames.div_ceil(2),
            frames: args.stability_frames,
            steady: args.steady_frames,
            ..Default::default()
        },
    };
    if let Some(path) = &args.from_json {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut report: komorebi::bench::sweep::Report =
            serde_json::from_str(&text).with_context(|| format!("{} is not a bench report", path.display()))?;
        komorebi::bench::sweep::mark_fronts(&mut report.results);
        print!("{}", komorebi::bench::sweep::table(&report));
        for p in write_plots(args, &report)? {
            println!("wrote {}", p.display());
        }
        return Ok(());
    }
    let bar = progress_bar();
    let report = komorebi::bench::sweep::run(&settings, &options, |done, total, label| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    })?;
    bar.finish_and_clear();
    print!("{}", komorebi::bench::sweep::table(&report));
    let json = serde_json::to_string_pretty(&report)?;
    komorebi::output::write_atomic(&args.json, |tmp| std::fs::write(tmp, &json).map_err(|e| e.to_string()))?;
    println!("wrote {}", args.json.display());
    for p in write_plots(args, &report)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// `bench --single --baseline PATH`: per round, one `bench --single` process of this
/// build and one of the baseline's, in alternating order, then per-pass ratios.
fn bench_against(args: &BenchArgs, baseline: &std::path::Path) -> anyhow::Result<()> {
    use komorebi::bench::single::{baseline_report, frame_tables};
    let this = std::env::current_exe().context("cannot find this build's own binary")?;
    let mut common = vec!["bench".to_string(), "--single".into()];
    for (flag, value) in [("--width", args.width), ("--height", args.height), ("--frames", args.frames)] {
        common.extend([flag.to_string(), value.to_string()]);
    }
    common.extend(args.view.to_args());
    let ours_args: Vec<String> = common.iter().cloned().chain(["--rounds".into(), "1".into()]).collect();
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for round in 0..args.rounds {
        let run = |exe: &std::path::Path, argv: &[String], out: &mut Vec<_>| -> anyhow::Result<()> {
            let tables = frame_tables(&run_bench_process(exe, argv)?);
            anyhow::ensure!(!tables.is_empty(), "`{}` printed no timing table", exe.display());
            out.push(tables);
            Ok(())
        };
        if round % 2 == 0 {
            run(&this, &ours_args, &mut ours)?;
            run(baseline, &common, &mut theirs)?;
        } else {
            run(baseline, &common, &mut theirs)?;
            run(&this, &ours_args, &mut ours)?;
        }
        eprintln!("komorebi: round {} of {} done", round + 1, args.rounds);
    }
    print!("{}", baseline_report(&ours, &theirs, &baseline.display().to_string()));
    Ok(())
}

/// Runs `exe` with `argv` and returns its standard output; a failure names the binary
/// and ends with what it printed.
fn run_bench_process(exe: &std::path::Path, argv: &[String]) -> anyhow::Result<String> {
    let out = std::process::Command::new(exe)
        .args(argv)
        .output()
        .with_context(|| format!("cannot run `{}` (give --baseline the path of a komorebi binary)", exe.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(6).collect::<Vec<_>>().into_iter().rev().collect();
        anyhow::bail!("`{} {}` failed ({}):\n{}", exe.display(), argv.join(" "), out.status, tail.join("\n"));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn speedup(args: &BenchArgs, settings: &Settings) -> anyhow::Result<()> {
    use komorebi::bench::speedup;
    let options = speedup::SpeedupOptions {
        sizes: args.sizes.clone(),
        frames: args.frames,
        brute_frames: args.brute_frames,
        quick: args.quick,
    };
    let bar = progress_bar();
    let report = speedup::run(settings, &options, |done, total, label| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    })?;
    bar.finish_and_clear();
    print!("{}", speedup::table(&report));
    let json = serde_json::to_string_pretty(&report)?;
    komorebi::output::write_atomic(&args.json, |tmp| std::fs::write(tmp, &json).map_err(|e| e.to_string()))?;
    println!("wrote {}", args.json.display());
    Ok(())
}

fn progress_bar() -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(1);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

fn compare(args: &CompareArgs) -> anyhow::Result<()> {
    let settings = args.view.settings()?;
    for path in komorebi::figures::compare(&settings, &args.out, args.width, args.height)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn reference(args: &ReferenceArgs) -> anyhow::Result<()> {
    let kind = komorebi::output::ImageKind::of(&args.out)?;
    let base = args.view.settings()?;
    let settings = komorebi::bench::sweep::apply(&base, komorebi::bench::sweep::REFERENCE_OVERRIDES)?;
    let mut h = Headless::new(&settings, args.width, args.height)?;
    h.render()?;
    h.save(&args.out)?;
    if kind == komorebi::output::ImageKind::Exr {
        // The float reference is for tools; a preview beside it is for people.
        let preview = args.out.with_extension("png");
        h.save(&preview)?;
        println!("wrote {} and the preview {}", args.out.display(), preview.display());
    } else {
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

fn export_scene(args: &ExportSceneArgs) -> anyhow::Result<()> {
    if !args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
        anyhow::bail!("--out `{}` must end in .glb (export-scene writes binary glTF)", args.out.display());
    }
    let settings = args.view.settings()?;
    let scene = komorebi::scene::Scene::build(&settings.scene)?;
    let camera = komorebi::scene::Camera::from_settings(&settings.camera, 16, 9);
    let bytes = komorebi::scene::gltf_export::to_glb(&scene, &camera);
    komorebi::output::write_atomic(&args.out, |tmp| std::fs::write(tmp, &bytes).map_err(|e| e.to_string()))?;
    let triangles = (scene.opaque.indices.len() + scene.foliage.indices.len()) / 3;
    println!("wrote {} ({triangles} triangles, {} bytes)", args.out.display(), bytes.len());
    Ok(())
}

fn export_shaders(args: &ExportArgs) -> anyhow::Result<()> {
    let written = komorebi::shaders::export::export(args.lang, &args.out)?;
    println!("wrote {} shaders and index.json into {}", written.len(), args.out.display());
    Ok(())
}

fn view_or_fallback(args: &ViewArgs, script: komorebi::viewer::Script) -> anyhow::Result<()> {
    if let Some(path) = &script.screenshot {
        komorebi::output::ImageKind::of_ldr(path)?;
    }
    let settings = args.settings()?;
    let fallback = script.screenshot.clone().unwrap_or_else(|| PathBuf::from("komorebi.png"));
    match komorebi::viewer::run_script(settings, script) {
        Err(komorebi::viewer::ViewerError::NoDisplay(why)) => {
            let out = fallback;
            eprintln!("komorebi: no display ({why}); rendering a still to {} instead", out.display());
            render(&RenderArgs { out, width: 1280, height: 720, dump_buffers: None, frames: 1, view: args.clone() })
        }
        other => other.context("viewer failed"),
    }
}

fn main() -> ExitCode {
    // Single-threaded here: nothing else reads the environment yet.
    komorebi::gpu::environment::ensure_runtime_dir();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    // Usage errors exit 1 like every other bad input (clap's default is 2); help and
    // --version print and exit 0.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { ExitCode::FAILURE } else { ExitCode::SUCCESS };
            let _ = e.print();
            return code;
        }
    };
    let result = match &cli.command {
        Some(Command::Render(args)) => render(args),
        Some(Command::View(a)) => view_or_fallback(
            &a.view,
            komorebi::viewer::Script {
                frames: a.frames,
                screenshot: a.screenshot.clone(),
                resizes: a.resize.clone(),
                size: a.size,
                preset: a.view.preset.clone(),
                split: a.split.as_deref().map(registered),
                trace: a.trace_events,
                chaos: a.chaos,
                chaos_report_every: a.chaos_report_every,
                chaos_from: a.chaos_from,
            },
        ),
        Some(Command::Bench(args)) => bench(args),
        Some(Command::Compare(args)) => compare(args),
        Some(Command::Reference(args)) => reference(args),
        Some(Command::ExportShaders(args)) => export_shaders(args),
        Some(Command::ExportScene(args)) => export_scene(args),
        None => view_or_fallback(
            &cli.view,
            komorebi::viewer::Script { preset: cli.view.preset.clone(), ..Default::default() },
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_report(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, each said once: our messages often quote their
/// cause already (`cannot read preset …: No such file or directory`), and anyhow's chain
/// would repeat it.
fn error_report(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let line = cause.to_string();
        if !text.contains(line.trim()) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(line.trim());
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// An argument: a real subcommand or flag, a value for one, or anything.
    fn arg() -> impl Strategy<Value = String> {
        let known = [
            "render",
            "view",
            "bench",
            "compare",
            "reference",
            "export-shaders",
            "export-scene",
            "--out",
            "--width",
            "--height",
            "--set",
            "--preset",
            "--scene",
            "--technique",
            "--frames",
            "--dump-buffers",
            "--lang",
            "--single",
            "--quick",
            "--json",
            "--help",
            "--version",
            "day",
            "eclipse",
            "avenue",
            "pinhole",
            "x.glb",
            "out.png",
            "out.exr",
            "out.txt",
            "volumetric",
            "glsl",
            "0",
            "-1",
            "65537",
            "nan",
            "sun.elevation_deg=5",
            "camera.fov_deg=500",
            "=",
            "",
        ];
        prop_oneof![
            proptest::sample::select(known.map(String::from).to_vec()),
            "\\PC{0,12}",
            any::<i64>().prop_map(|i| i.to_string())
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

        /// Clap and then the settings never panic on any argument vector, and an error
        /// names one of the arguments given (or the one that is missing).
        #[test]
        fn argument_vectors_never_panic_and_errors_name_an_argument(args in proptest::collection::vec(arg(), 0..7)) {
            let argv: Vec<String> = std::iter::once("komorebi".to_string()).chain(args.iter().cloned()).collect();
            let names = |msg: &str| args.iter().any(|a| !a.is_empty() && msg.contains(a.as_str())) || msg.contains("--") || msg.contains('<');
            match Cli::try_parse_from(&argv) {
                Err(e) => {
                    let msg = e.to_string();
                    prop_assert!(!e.use_stderr() || names(&msg), "{argv:?}: {msg}");
                }
                Ok(cli) => {
                    let view = match &cli.command {
                        Some(Command::Render(a)) => Some(&a.view),
                        Some(Command::Compare(a)) => Some(&a.view),
                        Some(Command::Reference(a)) => Some(&a.view),
                        Some(Command::ExportScene(a)) => Some(&a.view),
                        None => Some(&cli.view),
                        _ => None,
                    };
                    if let Some(Err(e)) = view.map(ViewArgs::settings) {
                        let msg = format!("{e:#}");
                        prop_assert!(names(&msg) || msg.contains('`'), "{argv:?}: {msg}");
                    }
                }
            }
        }
    }
}
