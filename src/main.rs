//! The `komorebi` command: the viewer by default, or headless subcommands.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use komorebi::headless::Headless;
use komorebi::settings::{SceneKind, Settings};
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
    View(ViewArgs),
    /// Time the frame: median GPU milliseconds per pass over many frames.
    Bench(BenchArgs),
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
    println!(
        "adapter: {} ({:?}, {:?})",
        adapter.name, adapter.backend, adapter.device_type
    );
    komorebi::bench::print_table(
        &format!("{}x{}, {} frames, medians", args.width, args.height, args.frames),
        &t,
    );
    Ok(())
}

fn view_or_fallback(args: &ViewArgs) -> anyhow::Result<()> {
    let settings = args.settings()?;
    match komorebi::viewer::run(settings) {
        Err(komorebi::viewer::ViewerError::NoDisplay(why)) => {
            let out = PathBuf::from("komorebi.png");
            eprintln!(
                "komorebi: no display ({why}); rendering a still to {} instead",
                out.display()
            );
            render(&RenderArgs {
                out,
                width: 1280,
                height: 720,
                dump_buffers: None,
                view: args.clone(),
            })
        }
        other => other.context("viewer failed"),
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Render(args)) => render(args),
        Some(Command::View(args)) => view_or_fallback(args),
        Some(Command::Bench(args)) => bench(args),
        None => view_or_fallback(&cli.view),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
