//! The `komorebi` command: the viewer by default, or headless subcommands.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use komorebi::headless::Headless;
use komorebi::settings::{SceneKind, Settings, Technique};
use std::path::PathBuf;
use std::process::ExitCode;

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
    /// Time the frame: median GPU milliseconds per pass over many frames.
    Bench(BenchArgs),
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
    #[arg(long, value_enum, value_name = "TECHNIQUE")]
    split: Option<Technique>,
    /// Initial window size in pixels, e.g. 960x540.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Scripted mode: window sizes to step through, e.g. 640x360,0x0,1280x720 (0x0 minimizes).
    #[arg(long, value_name = "WxH,...", value_delimiter = ',', value_parser = parse_size)]
    resize: Vec<(u32, u32)>,
    #[command(flatten)]
    view: ViewArgs,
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
    /// Timed frames (after 3 warm-up frames).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10000))]
    frames: u32,
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Args, Clone, Default)]
struct ViewArgs {
    /// Preset: a built-in name (day, sunset) or a path to a TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    preset: Option<String>,
    /// Scene to build; shorthand for --set scene.kind=...
    #[arg(long, value_enum)]
    scene: Option<SceneArg>,
    /// Light-shaft technique; shorthand for --set technique=...
    #[arg(long, value_enum)]
    technique: Option<Technique>,
    /// Override any setting by its dotted path, e.g. --set sun.elevation_deg=12. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(clap::ValueEnum, Clone, Copy)]
enum SceneArg {
    Avenue,
    Window,
    Open,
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
    /// Write color.exr, depth.exr, shadow_map.exr (32-bit float, with PNG previews) and frame.json here.
    #[arg(long, value_name = "DIR")]
    dump_buffers: Option<PathBuf>,
    #[command(flatten)]
    view: ViewArgs,
}

impl ViewArgs {
    fn settings(&self) -> anyhow::Result<Settings> {
        let mut overrides = Vec::new();
        if let Some(scene) = self.scene {
            let kind = match scene {
                SceneArg::Avenue => SceneKind::Avenue,
                SceneArg::Window => SceneKind::Window,
                SceneArg::Open => SceneKind::Open,
            };
            overrides.push(format!("scene.kind={}", serde_json::to_value(kind)?.as_str().unwrap()));
        }
        if let Some(t) = self.technique {
            overrides.push(format!("technique={}", t.name()));
        }
        overrides.extend(self.set.iter().cloned());
        Ok(Settings::load(self.preset.as_deref(), &overrides)?)
    }
}

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let settings = args.view.settings()?;
    let mut h = Headless::new(&settings, args.width, args.height)?;
    h.render();
    if let Some(dir) = &args.dump_buffers {
        h.dump_buffers(dir)?;
    }
    h.save_png(&args.out)?;
    log::info!("wrote {}", args.out.display());
    Ok(())
}

fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let settings = args.view.settings()?;
    let mut h = Headless::new(&settings, args.width, args.height)?;
    let t = komorebi::bench::time_frames(&mut h, 3, args.frames);
    let adapter = &h.ctx.caps.adapter;
    println!("adapter: {} ({:?}, {:?})", adapter.name, adapter.backend, adapter.device_type);
    komorebi::bench::print_table(&format!("{}x{}, {} frames, medians", args.width, args.height, args.frames), &t);
    Ok(())
}

fn view_or_fallback(args: &ViewArgs, script: komorebi::viewer::Script) -> anyhow::Result<()> {
    let settings = args.settings()?;
    let fallback = script.screenshot.clone().unwrap_or_else(|| PathBuf::from("komorebi.png"));
    match komorebi::viewer::run_script(settings, script) {
        Err(komorebi::viewer::ViewerError::NoDisplay(why)) => {
            let out = fallback;
            eprintln!("komorebi: no display ({why}); rendering a still to {} instead", out.display());
            render(&RenderArgs { out, width: 1280, height: 720, dump_buffers: None, view: args.clone() })
        }
        other => other.context("viewer failed"),
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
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
                split: a.split,
            },
        ),
        Some(Command::Bench(args)) => bench(args),
        None => view_or_fallback(
            &cli.view,
            komorebi::viewer::Script { preset: cli.view.preset.clone(), ..Default::default() },
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
