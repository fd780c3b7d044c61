//! `view --frames N --chaos SEED`: the real window driven by seeded random events
//! (resizes down to 0×0 and 1×1, technique and split switches, settings drawn from
//! [`RANGES`](crate::settings::RANGES) and [`CHOICES`](crate::settings::CHOICES), camera teleports, preset
//! loads, screenshots), with the process's memory and wgpu's live objects reported at
//! fixed points. The same seed gives the same events.
//!
//! Memory is only comparable between like states, so before each report the soak
//! returns to the settings, size and layout it started with, renders a few frames,
//! and only then reads the counters: a leak shows as growth from one report to the next.

use crate::gpu::memory::{
    heap_stats, peak_resident_bytes, resident_bytes, rust_heap_bytes, trim_heap, GpuCounts, HeapStats,
};
use crate::settings::{choices, range_of, Settings};
use crate::shafts::registry::REGISTRY;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::path::PathBuf;

/// One random event.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A new window size in physical pixels; 0×0 acts as a minimize.
    Resize(u32, u32),
    /// Pick a technique (as keys 1–9 do).
    Technique(&'static str),
    /// Split screen on or off, with the right side's technique and the divider's place.
    Split {
        /// Split screen shown.
        on: bool,
        /// The technique right of the divider.
        right: &'static str,
        /// The divider's place as a fraction of the width, 0..1.
        at: f32,
    },
    /// A settings edit, in `--set` syntax.
    Set(String, String),
    /// Move the camera.
    Teleport {
        /// The camera's new position, metres.
        position: [f32; 3],
        /// The point it looks at, metres.
        target: [f32; 3],
    },
    /// Load a built-in preset.
    Preset(&'static str),
    /// Write a screenshot.
    Screenshot,
}

/// The soak's cost cap on keys whose range reaches frames that take seconds or
/// gigabytes on a software rasterizer: values above these are drawn again below them.
/// The full ranges are the property tests' and the NaN sweep's.
const SOAK_CAPS: &[(&str, f64)] = &[
    ("scene.leaves_per_tree", 2000.0),
    ("scene.trees_per_row", 12.0),
    ("shadow.resolution", 2048.0),
    ("shadow.sun_disk_taps", 64.0),
    ("shadow.blocker_taps", 48.0),
    ("shadow.light_resolution", 1024.0),
    ("volumetric.samples", 256.0),
    ("volumetric.soft_shadow_taps", 8.0),
    ("froxel.grid", 96.0),
    ("froxel.shadow_taps", 16.0),
    ("epipolar.slices", 1024.0),
    ("epipolar.samples_per_slice", 512.0),
    ("epipolar.max_samples_on_ray", 1024.0),
    ("epipolar.fallback_samples", 128.0),
    ("epipolar.samples", 256.0),
    ("radial.samples", 128.0),
];

/// Largest window side a resize draws, pixels.
const MAX_SIDE: u32 = 480;
/// Frames the soak spends back in its starting state before a report: one per
/// registered technique (so every technique's buffers are sized for that state again),
/// then two in the starting technique.
fn settle_frames() -> u64 {
    REGISTRY.len() as u64 + 2
}

/// The state of a chaos soak: its random stream and where it reports.
pub struct Chaos {
    rng: Pcg64,
    /// Frames between reports.
    pub report_every: u64,
    /// Where screenshots go: a private directory, removed when the soak ends.
    dir: PathBuf,
    reports: Vec<Report>,
    /// Soak frames less viewer ticks after the warm-up: the frames [`Chaos::replay_from`]
    /// skipped (their events drawn, not applied), less the frames played twice.
    skipped: i64,
    /// The random stream as it stood at the first frame of the interval now playing, and
    /// that frame: where the interval starts again when its report grew
    /// ([`Chaos::report`]).
    interval: (Pcg64, u64),
    /// The run's length in frames, where known ([`Chaos::ending_at`]): the memory verdict
    /// is judged as the report comes, so that a report that grew can be played again.
    frames: Option<u64>,
    /// Whether the interval now playing is a second play of the one before.
    again: bool,
}

/// One report: the process's memory and wgpu's live objects at a frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// Frames (redraws) so far.
    pub frame: u64,
    /// Resident set size after the heap's free pages went back to the system, bytes.
    pub rss: u64,
    /// Peak resident set size, bytes.
    pub peak_rss: u64,
    /// The C heap's bytes in use and held free.
    pub heap: HeapStats,
    /// wgpu's live objects.
    pub gpu: GpuCounts,
    /// Pipelines (and their shader modules) built on first use and kept by the
    /// renderer's bounded caches ([`crate::render::Renderer::cached_pipelines`]).
    pub cached: crate::render::CachedPipelines,
    /// The GPU allocator's live allocations, (label, bytes) sorted: what the verdict names
    /// when the live objects change.
    #[serde(skip)]
    pub allocations: Vec<(String, u64)>,
    /// Bytes the GPU allocator's memory blocks reserve (0 where it gives no report).
    pub allocator_reserved: u64,
    /// Whether device memory comes from this process's C heap (a CPU device: lavapipe
    /// allocates it with `malloc`), so the allocator's blocks are part of `heap`.
    pub device_memory_in_heap: bool,
    /// The Rust heap's bytes in use, where the binary counts them
    /// ([`crate::gpu::memory::CountingAllocator`]).
    pub rust_heap: Option<u64>,
    /// Whether this report ends a second play of the same events as the report before it
    /// (the same frame): a cache fills up once, a leak grows again.
    pub again: bool,
}

impl Report {
    /// The live objects a leak would grow: wgpu's counts less the caches' pipelines and
    /// their modules, and less the texture count (see [`Chaos::verdict`]).
    fn objects(&self) -> GpuCounts {
        GpuCounts {
            textures: 0,
            pipelines: self.gpu.pipelines - self.cached.pipelines as isize,
            shader_modules: self.gpu.shader_modules - self.cached.shader_modules as isize,
            ..self.gpu.clone()
        }
    }

    /// Resident bytes less what the allocator holds free: the process's memory in use,
    /// without the allocator's high-water mark.
    fn rss_in_use(&self) -> u64 {
        self.rss.saturating_sub(self.heap.free)
    }

    /// The GPU allocator's blocks, where they are heap: kept while any allocation lives
    /// in them, and on lavapipe mostly untouched pages. The live objects and bytes in
    /// them are judged exactly; the blocks are the GPU allocator's high-water mark.
    fn gpu_blocks_in_heap(&self) -> u64 {
        if self.device_memory_in_heap {
            self.allocator_reserved
        } else {
            0
        }
    }

    /// The heap's bytes in use less the Rust heap's and the GPU allocator's blocks: what
    /// the drivers hold for themselves (Mesa's compiled shaders and state), and malloc's
    /// few bytes of overhead on each Rust allocation.
    fn drivers_heap(&self) -> u64 {
        self.heap.in_use.saturating_sub(self.rust_heap.unwrap_or(0)).saturating_sub(self.gpu_blocks_in_heap())
    }
}

/// What a frame of the soak asks the viewer to do.
pub enum Step {
    /// The first frames: draw the registry's technique `i` (and the next one split beside
    /// it) with every capped key at its cap, in the largest window the soak makes, so
    /// that every allocator reaches its high-water mark before the first report; the
    /// first also builds the forward pass's every feature set
    /// ([`crate::render::Renderer::build_every_surface_variant`]). Past the registry's
    /// end: back to the starting settings and size.
    WarmUp(usize),
    /// Apply an event.
    Event(Event),
    /// Go back to the starting settings, size and layout before a report; frame `i` of
    /// the settling draws the registry's technique `i`, or the starting one past the end.
    Settle(usize),
    /// Read and print the counters.
    Report,
    /// Nothing this frame.
    Idle,
}

impl Chaos {
    /// A soak with its own screenshot directory under the system's temporary directory.
    pub fn new(seed: u64, report_every: u64) -> std::io::Result<Self> {
        let dir = std::env::temp_dir().join(format!("komorebi-chaos-{}-{seed}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let report_every = report_every.max(settle_frames() + REGISTRY.len() as u64 + 10);
        let rng = Pcg64::seed_from_u64(seed);
        let interval = (rng.clone(), Self::warm_up_frames() + 1);
        let (reports, skipped, frames, again) = (Vec::new(), 0, None, false);
        Ok(Chaos { rng, report_every, dir, reports, skipped, interval, frames, again })
    }

    /// Tells the soak it runs `frames` frames, so that it judges memory as each report
    /// comes: a report whose growth would fail the verdict is played again, from the
    /// report before it, with the same events ([`Chaos::report`]).
    pub fn ending_at(mut self, frames: u64) -> Self {
        self.frames = Some(frames);
        self
    }

    /// The last frame of the warm-up.
    fn warm_up_frames() -> u64 {
        REGISTRY.len() as u64 + 1
    }

    /// Replays the soak from frame `from` on, to chase a report without the hours before
    /// it: the warm-up runs as ever, then the events of the frames up to `from` are drawn
    /// from the random stream (as the full run draws them: a draw depends on the settings'
    /// keys, not their values) and dropped, and the frame after the warm-up is `from`.
    pub fn replay_from(&mut self, from: u64, settings: &Settings) {
        let first = Self::warm_up_frames() + 1;
        for frame in first..from {
            let _ = self.step(frame, settings);
        }
        self.skipped = from.saturating_sub(first) as i64;
        self.interval = (self.rng.clone(), from.max(first));
    }

    /// The soak's frame number at the viewer's `tick` (counted from 1): the same, less
    /// the frames [`Chaos::replay_from`] skipped.
    pub fn frame_of(&self, tick: u64) -> u64 {
        if tick <= Self::warm_up_frames() {
            tick
        } else {
            tick.saturating_add_signed(self.skipped)
        }
    }

    /// Where the soak's screenshots go (each replaces the one before).
    pub fn screenshot_path(&self) -> PathBuf {
        self.dir.join("chaos.png")
    }

    /// What frame `frame` (counted from 1) does.
    pub fn step(&mut self, frame: u64, settings: &Settings) -> Step {
        if frame <= Self::warm_up_frames() {
            return Step::WarmUp(frame as usize - 1);
        }
        let phase = frame % self.report_every;
        let settle_from = self.report_every - settle_frames();
        if phase == 0 {
            Step::Report
        } else if phase >= settle_from {
            Step::Settle((phase - settle_from) as usize)
        } else {
            self.event(settings).map_or(Step::Idle, Step::Event)
        }
    }

    /// A random event, about one frame in three.
    pub fn event(&mut self, settings: &Settings) -> Option<Event> {
        let r = &mut self.rng;
        let roll: f32 = r.random();
        let pick = |r: &mut Pcg64| REGISTRY[r.random_range(0..REGISTRY.len())].name;
        Some(match roll {
            x if x < 0.66 => return None,
            x if x < 0.70 => Event::Resize(side(r), side(r)),
            x if x < 0.74 => Event::Technique(pick(r)),
            x if x < 0.77 => Event::Split { on: r.random_bool(0.6), right: pick(r), at: r.random() },
            x if x < 0.92 => {
                let (key, value) = random_setting(r, settings)?;
                Event::Set(key, value)
            }
            x if x < 0.97 => Event::Teleport { position: teleport(r, 0.2), target: teleport(r, -5.0) },
            x if x < 0.985 => {
                let names = crate::settings::builtin_preset_names();
                Event::Preset(names[r.random_range(0..names.len())])
            }
            _ => Event::Screenshot,
        })
    }

    /// Records and prints a report; returns it. Waits for the device first, so objects
    /// dropped by frames still in flight are gone and the counts are comparable.
    ///
    /// Where the run's length is known ([`Chaos::ending_at`]) and the memory verdict would
    /// fail at this report, the frames since the report before it are played again with
    /// the same events (they start from the same settled state), ending in a second
    /// report at this frame: the verdict then tells a cache or high-water mark that the
    /// first play filled from a leak that grows again. The events after it are the run's
    /// as ever.
    pub fn report(&mut self, frame: u64, device: &wgpu::Device, cached: crate::render::CachedPipelines) -> &Report {
        let _ = device.poll(wgpu::PollType::wait_indefinitely());
        trim_heap();
        let mut report = Report {
            frame,
            rss: resident_bytes().unwrap_or(0),
            peak_rss: peak_resident_bytes().unwrap_or(0),
            heap: heap_stats().unwrap_or_default(),
            gpu: GpuCounts::of(device),
            cached,
            allocations: Vec::new(),
            allocator_reserved: 0,
            device_memory_in_heap: device.adapter_info().device_type == wgpu::DeviceType::Cpu,
            rust_heap: rust_heap_bytes(),
            again: self.again,
        };
        if let Some(a) = device.generate_allocator_report() {
            report.allocations = a.allocations.into_iter().map(|a| (a.name, a.size)).collect();
            report.allocations.sort_unstable();
            report.allocator_reserved = a.total_reserved_bytes;
        }
        let (g, mb) = (&report.gpu, |b: u64| b as f64 / 1048576.0);
        eprintln!(
            "komorebi-chaos: frame {frame}{} rss {:.1} MB peak {:.1} MB heap in use {:.1} MB free {:.1} MB \
             (rust {:.1} MB, gpu blocks {:.1} MB, drivers {:.1} MB) buffers {} \
             textures {} views {} bind_groups {} pipelines {} (cached variants {}) shader_modules {} (cached {}) \
             allocations {} \
             buffer_bytes {} texture_bytes {} allocator_reserved {}",
            if report.again { " (the same events again)" } else { "" },
            mb(report.rss),
            mb(report.peak_rss),
            mb(report.heap.in_use),
            mb(report.heap.free),
            mb(report.rust_heap.unwrap_or(0)),
            mb(report.gpu_blocks_in_heap()),
            mb(report.drivers_heap()),
            g.buffers,
            g.textures,
            g.texture_views,
            g.bind_groups,
            g.pipelines,
            cached.pipelines,
            g.shader_modules,
            cached.shader_modules,
            g.allocations,
            g.buffer_bytes,
            g.texture_bytes,
            report.allocator_reserved
        );
        self.record(report)
    }

    /// Keeps a report and decides what plays next.
    fn record(&mut self, report: Report) -> &Report {
        let frame = report.frame;
        self.reports.push(report);
        self.play_again_if_grown(frame);
        self.reports.last().expect("just pushed")
    }

    /// Starts the interval that ended at `frame` again when the memory verdict fails there
    /// and a second play could tell why; else the next interval starts here.
    fn play_again_if_grown(&mut self, frame: u64) {
        let failed_here = |f: &Failure| f.repeatable && f.frame == frame;
        let grew =
            !self.again && self.frames.is_some_and(|n| self.judge_until(n).err().is_some_and(|f| failed_here(&f)));
        if grew {
            eprintln!(
                "komorebi-chaos: memory grew by frame {frame}: playing frames {} to {frame} again with the same events",
                self.interval.1
            );
            self.rng = self.interval.0.clone();
            self.skipped -= (frame + 1 - self.interval.1) as i64;
        } else {
            self.interval = (self.rng.clone(), frame + 1);
        }
        self.again = grew;
    }
}

/// Why a soak failed: the message, the report's frame, and whether playing the events
/// that led to it a second time could show its growth to be a cache filling up.
struct Failure {
    message: String,
    frame: u64,
    repeatable: bool,
}

impl Failure {
    fn final_at(frame: u64, message: String) -> Self {
        Failure { message, frame, repeatable: false }
    }
}

/// One judged quantity over the second half: its largest growth over the base, and the
/// steps that a second play of the same events showed to be a cache filling up.
struct Judged {
    worst: f64,
    filled: String,
}

impl Chaos {
    /// The soak's verdict from its reports.
    ///
    /// Live objects: every report after the first must hold the second's exactly, less
    /// the pipelines (and their modules) that bounded caches built on first use
    /// (`Report::objects`). wgpu-hal's texture count is left out: it counts the
    /// destruction of swapchain textures but not their creation, so it falls by one per
    /// presented frame.
    ///
    /// Memory, over the second half of the run and at least [`RSS_WARM_UP_FRAMES`] in:
    /// no report more than [`RSS_TOLERANCE`] above the first, in each of
    /// - the Rust heap's bytes in use (a leak of Komorebi's, wgpu's or egui's allocations;
    ///   where the binary counts them),
    /// - the drivers' heap: the heap's bytes in use less the Rust heap's and less the GPU
    ///   allocator's memory blocks where device memory is heap (a leak inside Mesa),
    /// - the resident size less what the allocator holds free (a leak of anything else:
    ///   mapped memory, driver code).
    ///
    /// A report above that limit is played again: the frames since the report before it
    /// run a second time with the same events ([`Chaos::report`]). Where the second play
    /// grows by at most [`SECOND_PLAY_SHARE`] of the first, the first filled a cache or
    /// high-water mark (llvmpipe's shader variants, built the first time a pipeline meets a
    /// state it has not drawn with): the verdict names the step and judges the reports
    /// after it against the second play's. A leak grows again.
    ///
    /// Memory that falls is given back, not leaked. The GPU allocator's blocks are its
    /// high-water mark (a block stays while any allocation lives in it; what lives there
    /// is the live objects' bytes, judged exactly above), and so is a resident size that
    /// moves while these hold (the heap's free pages go back to the system before each
    /// report): the verdict names both and passes. Before the warm-up ends, Mesa's shader
    /// caches and the high-water marks still grow, in a step each time the random
    /// settings first reach a heavier frame.
    pub fn verdict(&self) -> Result<String, String> {
        self.judge_until(self.reports.last().map_or(0, |r| r.frame)).map_err(|f| f.message)
    }

    /// The verdict on the reports so far, for a run whose last report is at frame `last`.
    fn judge_until(&self, last: u64) -> Result<String, Failure> {
        let [_, base, later @ ..] = self.reports.as_slice() else {
            return Ok(format!("{} reports: too few to judge (the first is warm-up)", self.reports.len()));
        };
        if let Some(r) = later.iter().find(|r| r.objects() != base.objects()) {
            let (a, b) = (base.objects(), r.objects());
            return Err(Failure::final_at(
                r.frame,
                format!(
                    "live wgpu objects changed from frame {} to {} (cached variants {} and {} left out): {a:?} -> {b:?}{}",
                    base.frame,
                    r.frame,
                    base.cached.pipelines,
                    r.cached.pipelines,
                    allocations_changed(&base.allocations, &r.allocations)
                ),
            ));
        }
        let mut said = format!("live objects unchanged from frame {} on", base.frame);
        let from = RSS_WARM_UP_FRAMES.max(last / 2);
        let warm: Vec<&Report> = self.reports.iter().filter(|r| r.frame >= from).collect();
        let Some(first) = warm.first() else { return Ok(said) };
        let mb = |b: u64| b as f64 / 1048576.0;
        let mut judged: Vec<(&str, Measure)> = Vec::new();
        if first.rust_heap.is_some() {
            judged.push(("the Rust heap's bytes in use", |r| r.rust_heap.unwrap_or(0)));
        }
        judged.push(("the drivers' heap", Report::drivers_heap));
        judged.push(("the resident size less the allocator's free bytes", Report::rss_in_use));
        for (what, f) in judged {
            let j = judge_growth(&warm, what, f)?;
            said += &format!("; {what} at most {:+.2}% from {:.1} MB{}", j.worst * 100.0, mb(f(first)), j.filled);
        }
        let ratio = |r: &&Report| r.rss as f64 / first.rss.max(1) as f64 - 1.0;
        let rss = warm.iter().map(ratio).fold(0.0, f64::max);
        let blocks = |r: &Report| mb(r.gpu_blocks_in_heap());
        let (lo, hi) = warm.iter().map(|r| blocks(r)).fold((f64::MAX, 0.0f64), |(lo, hi), b| (lo.min(b), hi.max(b)));
        said += &format!(
            " from frame {} on; the GPU allocator's blocks in the heap {lo:.0}–{hi:.0} MB; the resident size at most \
             {:+.2}% from {:.1} MB",
            first.frame,
            rss * 100.0,
            mb(first.rss)
        );
        if rss > RSS_TOLERANCE {
            said += " (the allocator's high-water mark: its free bytes, not a leak)";
        }
        Ok(said)
    }
}

/// Judges one quantity over the reports of the second half (`warm`, in order): no report
/// more than [`RSS_TOLERANCE`] above the first, except where the report after it played
/// the same events again ([`Report::again`]) and grew by at most [`SECOND_PLAY_SHARE`] of
/// what the first play grew: a cache or high-water mark filled by the first play, which
/// the reports after are judged against.
fn judge_growth(warm: &[&Report], what: &str, f: Measure) -> Result<Judged, Failure> {
    let mb = |b: i64| b as f64 / 1048576.0;
    let (mut base, mut worst, mut filled, mut paired) = (f(warm[0]), 0.0f64, String::new(), false);
    for (i, r) in warm.iter().enumerate().skip(1) {
        if std::mem::take(&mut paired) {
            continue;
        }
        let grew = f(r) as f64 / base.max(1) as f64 - 1.0;
        if grew <= RSS_TOLERANCE {
            worst = worst.max(grew);
            continue;
        }
        let Some(second) = warm.get(i + 1).filter(|n| n.again && !r.again) else {
            let message = format!(
                "{what} grew by {:.1}% from {:.1} MB at frame {} to frame {} (limit {:.0}%)",
                grew * 100.0,
                mb(base as i64),
                warm[0].frame,
                r.frame,
                RSS_TOLERANCE * 100.0
            );
            return Err(Failure { message, frame: r.frame, repeatable: !r.again });
        };
        let first_play = f(r) as i64 - f(warm[i - 1]) as i64;
        let second_play = f(second) as i64 - f(r) as i64;
        if second_play as f64 > SECOND_PLAY_SHARE * first_play.max(0) as f64 {
            let message = format!(
                "{what} grew by {:+.1} MB in the frames to {} and by {:+.1} MB when the same events were played again \
                 (more than {:.0}% of the first time: a leak, not a cache filling up)",
                mb(first_play),
                r.frame,
                mb(second_play),
                SECOND_PLAY_SHARE * 100.0
            );
            return Err(Failure::final_at(r.frame, message));
        }
        filled += &format!(
            " (a cache filled by frame {}: {:+.1} MB, and {:+.1} MB when the same events were played again)",
            r.frame,
            mb(first_play),
            mb(second_play)
        );
        (base, paired) = (base.max(f(second)), true);
    }
    Ok(Judged { worst, filled })
}

/// How much of a first play's growth a second play of the same events may add and still
/// be a cache filling up rather than a leak: a quarter.
pub const SECOND_PLAY_SHARE: f64 = 0.25;

/// One quantity the soak's verdict watches, in bytes.
type Measure = fn(&Report) -> u64;

/// The GPU allocations in one list and not the other, by label and size, as
/// `; allocations gone: […]; new: […]` (empty when the lists hold the same).
fn allocations_changed(before: &[(String, u64)], after: &[(String, u64)]) -> String {
    let mut count: std::collections::BTreeMap<&(String, u64), isize> = Default::default();
    before.iter().for_each(|a| *count.entry(a).or_default() -= 1);
    after.iter().for_each(|a| *count.entry(a).or_default() += 1);
    let list = |sign: isize| {
        let items = count.iter().filter(|(_, n)| n.signum() == sign);
        items.map(|((name, bytes), n)| format!("{}× {name:?} {bytes} B", n.abs())).collect::<Vec<_>>().join(", ")
    };
    let (gone, new) = (list(-1), list(1));
    if gone.is_empty() && new.is_empty() {
        String::new()
    } else {
        format!("; allocations gone: [{gone}]; new: [{new}]")
    }
}

/// The fewest frames before the resident size is judged (the second half of the run
/// at the most).
pub const RSS_WARM_UP_FRAMES: u64 = 1000;

/// How far the resident size may move after warm-up: 5%.
pub const RSS_TOLERANCE: f64 = 0.05;

impl Drop for Chaos {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// `start` with every key of the soak's cost caps at its cap: the heaviest frame the soak can
/// draw, for the warm-up.
pub fn heaviest(start: &Settings) -> Settings {
    let tree = start.to_tree();
    let mut s = start.clone();
    for (key, cap) in SOAK_CAPS {
        let (group, name) = key.split_once('.').expect("dotted keys");
        let value = match tree.get(group).and_then(|g| g.get(name)) {
            Some(toml::Value::Array(items)) => format!("[{}]", vec![cap.to_string(); items.len()].join(", ")),
            _ => cap.to_string(),
        };
        if let Ok(next) = s.with_override(key, &value) {
            s = next;
        }
    }
    s
}

/// The largest window side the soak draws, pixels.
pub fn max_side() -> u32 {
    MAX_SIDE
}

/// A window side: 0 and 1 a tenth of the time each, else up to [`MAX_SIDE`].
fn side(r: &mut Pcg64) -> u32 {
    match r.random_range(0..10) {
        0 => 0,
        1 => 1,
        _ => r.random_range(2..=MAX_SIDE),
    }
}

/// A point in and around the avenue, at least `min_y` metres up.
fn teleport(r: &mut Pcg64, min_y: f32) -> [f32; 3] {
    [r.random_range(-40.0..40.0), r.random_range(min_y..30.0), r.random_range(-60.0..60.0)]
}

/// A random settings leaf and a random value for it: from its range (log-uniform over
/// wide ones, as the panel's sliders), its names, or true/false.
fn random_setting(r: &mut Pcg64, settings: &Settings) -> Option<(String, String)> {
    let tree = settings.to_tree();
    let mut leaves = Vec::new();
    for (group, table) in tree.as_table()?.iter().filter_map(|(g, t)| Some((g, t.as_table()?))) {
        leaves.extend(table.iter().map(|(name, value)| (format!("{group}.{name}"), value.clone())));
    }
    // The one top-level list.
    leaves.push((crate::settings::LIGHTS_KEY.to_string(), toml::Value::Array(Vec::new())));
    let (key, value) = leaves.swap_remove(r.random_range(0..leaves.len()));
    if key == crate::settings::VOLUMES_KEY {
        return Some((key, random_volumes(r)));
    }
    if key == crate::settings::LIGHTS_KEY {
        return Some((key, random_lights(r)));
    }
    let value = match value {
        toml::Value::Boolean(_) => r.random_bool(0.5).to_string(),
        toml::Value::String(_) => {
            let names = choices(&key);
            if names.is_empty() {
                return None; // a free-form string (a file path): nothing to draw from
            }
            names[r.random_range(0..names.len())].to_string()
        }
        toml::Value::Integer(_) => format!("{}", number(r, &key)?.round() as i64),
        toml::Value::Float(_) => format!("{}", number(r, &key)?),
        toml::Value::Array(items) => {
            let parts: Option<Vec<String>> = items.iter().map(|_| number(r, &key).map(|v| format!("{v}"))).collect();
            format!("[{}]", parts?.join(", "))
        }
        _ => return None,
    };
    Some((key, value))
}

/// Up to the most fog volumes allowed, anywhere in the scene, camera included, as the
/// viewer's edit writes them.
fn random_volumes(r: &mut Pcg64) -> String {
    let n = r.random_range(0..=crate::settings::MAX_FOG_VOLUMES);
    let list: Vec<crate::settings::FogVolume> = (0..n)
        .map(|_| {
            let size = [0; 3].map(|_| r.random_range(0.5f32.ln()..60f32.ln()).exp());
            let smallest = size.iter().copied().fold(f32::INFINITY, f32::min);
            crate::settings::FogVolume {
                shape: if r.random_bool(0.5) { crate::settings::VolumeShape::Box } else { Default::default() },
                center: teleport(r, -2.0),
                size,
                density: r.random_range(0.0..0.1),
                edge_m: r.random_range(0.0..=1.0) * smallest * 0.5,
            }
        })
        .collect();
    crate::settings::volumes_override(&list)
}

/// Up to the most lights allowed, anywhere, the camera's place included.
fn random_lights(r: &mut Pcg64) -> String {
    use crate::settings::{LightKind, LightSettings};
    let n = r.random_range(0..=crate::settings::MAX_LIGHTS);
    let list: Vec<LightSettings> = (0..n)
        .map(|_| {
            let outer = r.random_range(1.0..89.9f32);
            let kind = if r.random_bool(0.5) { LightKind::Spot } else { LightKind::Point };
            LightSettings {
                kind,
                position: teleport(r, -2.0),
                direction: [r.random_range(-1.0..1.0), r.random_range(-1.0..-0.1), r.random_range(-1.0..1.0)],
                intensity_cd: r.random_range(0.0..1e5),
                color: [r.random_range(0.1..1.0), r.random_range(0.1..1.0), r.random_range(0.1..1.0)],
                inner_deg: r.random_range(0.0..outer * 0.99),
                outer_deg: outer,
                range_m: r.random_range(0.5..200.0),
                shadows: kind == LightKind::Spot
                    && outer <= crate::settings::MAX_SHADOWED_OUTER_DEG
                    && r.random_bool(0.5),
            }
        })
        .collect();
    crate::settings::lights_override(&list)
}

/// A number in `key`'s range, under the soak's cap.
fn number(r: &mut Pcg64, key: &str) -> Option<f64> {
    let range = range_of(key)?;
    let cap = SOAK_CAPS.iter().find(|(k, _)| *k == key).map_or(range.max, |(_, c)| c.min(range.max));
    let (lo, hi) = (range.min, cap.max(range.min));
    let wide = lo > 0.0 && hi > 50.0 * lo;
    Some(if wide { (lo.ln() + r.random::<f64>() * (hi.ln() - lo.ln())).exp() } else { r.random_range(lo..=hi) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_draws_the_same_events_and_every_kind_appears() {
        let s = Settings::default();
        let draw = |seed| {
            let mut c = Chaos::new(seed, 1000).unwrap();
            (0..3000).filter_map(|_| c.event(&s)).collect::<Vec<_>>()
        };
        let (a, b) = (draw(7), draw(7));
        assert_eq!(a, b);
        assert_ne!(a, draw(8));
        let kinds = |e: &Event| std::mem::discriminant(e);
        let distinct: std::collections::HashSet<_> = a.iter().map(kinds).collect();
        assert_eq!(distinct.len(), 7, "every kind of event within 3000 frames");
        assert!(a.iter().any(|e| *e == Event::Resize(0, 0) || matches!(e, Event::Resize(1, _) | Event::Resize(_, 1))));
    }

    /// The verdict on these reports.
    fn judge(reports: Vec<Report>) -> Result<String, String> {
        let mut c = Chaos::new(1, 1000).unwrap();
        c.reports = reports;
        c.verdict()
    }

    fn report(frame: u64, rss_mb: u64, buffers: isize) -> Report {
        let gpu = GpuCounts { buffers, textures: -(frame as isize), ..Default::default() };
        let heap = HeapStats { in_use: rss_mb << 19, free: 0 };
        let (rss, cached, allocations) = (rss_mb << 20, Default::default(), Vec::new());
        let (allocator_reserved, device_memory_in_heap, rust_heap) = (0, false, None);
        Report {
            frame,
            rss,
            peak_rss: rss,
            heap,
            gpu,
            cached,
            allocations,
            allocator_reserved,
            device_memory_in_heap,
            rust_heap,
            again: false,
        }
    }

    #[test]
    fn the_verdict_fails_on_changed_objects_or_grown_memory_after_warm_up() {
        // Growth within the warm-up (the first half, here up to frame 2,000), then a fall,
        // texture counts falling: no growth.
        let ok = judge(vec![
            report(500, 500, 30),
            report(1000, 800, 40),
            report(2000, 820, 40),
            report(3000, 790, 40),
            report(4000, 800, 40),
        ]);
        assert!(
            ok.as_ref()
                .is_ok_and(|v| v.contains("the resident size at most +0.00% from 820.0 MB")
                    && v.contains("from frame 2000 on")),
            "{ok:?}"
        );
        let leak = judge(vec![report(1000, 500, 30), report(2000, 800, 40), report(3000, 800, 41)]);
        assert!(leak.is_err_and(|e| e.contains("live wgpu objects changed")));
        // A leak goes on growing through the second half: the first report over the limit
        // fails.
        let grown =
            judge(vec![report(1000, 800, 40), report(2000, 800, 40), report(3000, 850, 40), report(4000, 900, 40)]);
        assert!(
            grown
                .as_ref()
                .is_err_and(|e| e.contains("drivers' heap grew by 6.2% from 400.0 MB at frame 2000 to frame 3000")),
            "{grown:?}"
        );
        assert!(judge(vec![report(100, 800, 40)]).is_ok_and(|v| v.contains("too few")));
        // Memory outside the heap (mapped by a driver) that grows: the resident size less
        // the heap's free bytes moves, the heap does not.
        let mapped =
            |frame, rss_mb| Report { heap: HeapStats { in_use: 400 << 20, free: 0 }, ..report(frame, rss_mb, 40) };
        let outside = judge(vec![mapped(1000, 800), mapped(2000, 800), mapped(3000, 900)]);
        assert!(
            outside.as_ref().is_err_and(|e| e.contains("resident size less the allocator's free bytes")),
            "{outside:?}"
        );
    }

    #[test]
    fn a_cache_filling_up_is_not_a_leak_but_the_same_growth_uncached_is() {
        let at = |frame, pipelines, cached| {
            let mut r = report(frame, 800, 40);
            (r.gpu.pipelines, r.gpu.shader_modules) = (pipelines, pipelines - 10);
            r.cached = crate::render::CachedPipelines { pipelines: cached, shader_modules: cached };
            r
        };
        let filling = judge(vec![at(500, 60, 0), at(1000, 68, 2), at(1500, 69, 3), at(2000, 71, 5)]);
        assert!(filling.is_ok(), "{filling:?}");
        let leak = judge(vec![at(500, 60, 0), at(1000, 68, 2), at(1500, 69, 2)]);
        assert!(leak.is_err_and(|e| e.contains("live wgpu objects changed")));
    }

    #[test]
    fn a_gpu_block_taken_from_the_heap_or_memory_given_back_passes_but_rust_or_driver_growth_fails() {
        // Heap (MB): Rust's, the GPU allocator's blocks, the drivers' own.
        let at = |frame, rust: u64, blocks: u64, drivers: u64| {
            let mut r = report(frame, 900, 40);
            r.heap.in_use = (rust + blocks + drivers) << 20;
            (r.rust_heap, r.allocator_reserved, r.device_memory_in_heap) = (Some(rust << 20), blocks << 20, true);
            r
        };
        let block = judge(vec![at(1000, 100, 192, 300), at(2000, 100, 192, 300), at(3000, 100, 320, 300)]);
        assert!(block.as_ref().is_ok_and(|v| v.contains("blocks in the heap 192–320 MB")), "{block:?}");
        let given_back = judge(vec![at(1000, 100, 192, 300), at(2000, 120, 192, 340), at(3000, 80, 192, 250)]);
        assert!(given_back.is_ok(), "{given_back:?}");
        let rust = judge(vec![at(1000, 100, 192, 300), at(2000, 100, 192, 300), at(3000, 110, 192, 300)]);
        assert!(rust.as_ref().is_err_and(|e| e.contains("Rust heap's bytes in use grew by 10.0%")), "{rust:?}");
        let drivers = judge(vec![at(1000, 100, 192, 300), at(2000, 100, 192, 300), at(3000, 100, 192, 330)]);
        assert!(drivers.as_ref().is_err_and(|e| e.contains("drivers' heap grew by 10.0%")), "{drivers:?}");
        // On a GPU the blocks are device memory, not heap: the same heap growth is the drivers'.
        let gpu = |frame, heap_mb: u64| Report { device_memory_in_heap: false, ..at(frame, 100, 0, heap_mb) };
        let on_gpu = judge(vec![gpu(1000, 492), gpu(2000, 492), gpu(3000, 620)]);
        assert!(on_gpu.is_err_and(|e| e.contains("drivers' heap grew")));
    }

    #[test]
    fn changed_objects_name_the_allocations_that_came_and_went() {
        let mut c = Chaos::new(1, 1000).unwrap();
        let with = |frame, views, allocations: &[(&str, u64)]| {
            let mut r = report(frame, 800, 40);
            r.gpu.texture_views = views;
            r.allocations = allocations.iter().map(|(n, b)| (n.to_string(), *b)).collect();
            r
        };
        let base = [("frame targets", 4096), ("shadow map", 65536)];
        c.reports = vec![with(1000, 73, &base), with(2000, 73, &base), with(3000, 77, &[base[0], ("noise", 512)])];
        let v = c.verdict();
        let said = "allocations gone: [1× \"shadow map\" 65536 B]; new: [1× \"noise\" 512 B]";
        assert!(v.as_ref().is_err_and(|e| e.contains(said)), "{v:?}");
        assert_eq!(allocations_changed(&c.reports[0].allocations, &c.reports[1].allocations), "");
    }

    #[test]
    fn a_replay_draws_the_same_events_from_its_first_frame_as_the_whole_run() {
        let s = Settings::default();
        let events = |c: &mut Chaos, frames: std::ops::RangeInclusive<u64>| {
            let mut v = Vec::new();
            for tick in frames {
                if let Step::Event(e) = c.step(c.frame_of(tick), &s) {
                    v.push((c.frame_of(tick), e));
                }
            }
            v
        };
        let mut whole = Chaos::new(5, 100).unwrap();
        let all = events(&mut whole, 1..=400);
        let mut replay = Chaos::new(5, 100).unwrap();
        replay.replay_from(250, &s);
        let warm_up = Chaos::warm_up_frames();
        assert_eq!(replay.frame_of(warm_up), warm_up);
        assert_eq!(replay.frame_of(warm_up + 1), 250);
        let tail = events(&mut replay, 1..=400 - 250 + warm_up + 1);
        assert!(tail.len() > 20, "{}", tail.len());
        assert_eq!(tail, all.into_iter().filter(|(f, _)| *f >= 250).collect::<Vec<_>>());
    }

    /// Plays a soak of `frames` frames on the event stream alone, its reports' drivers'
    /// heap from `drivers_mb(frame, again)`: the events applied, by frame, and the reports.
    fn play(mut c: Chaos, frames: u64, drivers_mb: impl Fn(u64, bool) -> u64) -> (Vec<(u64, Event)>, Chaos) {
        let (s, mut events) = (Settings::default(), Vec::new());
        for tick in 1.. {
            let frame = c.frame_of(tick);
            match c.step(frame, &s) {
                Step::Event(e) => events.push((frame, e)),
                Step::Report => {
                    let (mb, again) = (drivers_mb(frame, c.again), c.again);
                    c.record(Report { again, heap: HeapStats { in_use: mb << 20, free: 0 }, ..report(frame, 900, 40) });
                }
                _ => {}
            }
            if frame >= frames {
                break;
            }
        }
        (events, c)
    }

    #[test]
    fn a_report_that_grew_plays_its_frames_again_with_the_same_events_and_the_run_goes_on_as_without() {
        // The drivers' heap steps from 300 to 340 MB in the frames to 3000, once: a cache.
        let cache = |frame, _again| if frame < 3000 { 300 } else { 340 };
        let (whole, c) = play(Chaos::new(5, 1000).unwrap(), 4000, cache);
        assert!(c.verdict().is_err_and(|e| e.contains("drivers' heap grew by 13.3%")), "without a second play");
        let (played, c) = play(Chaos::new(5, 1000).unwrap().ending_at(4000), 4000, cache);
        let frames: Vec<(u64, bool)> = c.reports.iter().map(|r| (r.frame, r.again)).collect();
        assert_eq!(frames, [(1000, false), (2000, false), (3000, false), (3000, true), (4000, false)]);
        let interval = whole.iter().filter(|(f, _)| (2001..=3000).contains(f)).cloned().collect::<Vec<_>>();
        let (before, after) = whole.split_at(whole.iter().position(|(f, _)| *f > 3000).unwrap());
        assert!(interval.len() > 100, "{}", interval.len());
        assert_eq!(played, [before, &interval, after].concat(), "the same events twice, then the run's own");
        let v = c.verdict();
        assert!(v.as_ref().is_ok_and(|v| v.contains("a cache filled by frame 3000: +40.0 MB, and +0.0 MB")), "{v:?}");
        // A leak grows again in the second play, and fails.
        let leak = |frame: u64, again| 300 + 20 * (frame / 1000) + 20 * u64::from(again);
        let (_, c) = play(Chaos::new(5, 1000).unwrap().ending_at(4000), 4000, leak);
        let v = c.verdict();
        assert!(v.as_ref().is_err_and(|e| e.contains("by +20.0 MB when the same events were played again")), "{v:?}");
    }

    #[test]
    fn a_second_play_judges_the_reports_after_it_against_the_filled_cache() {
        let at = |frame, again, mb: u64| Report {
            again,
            heap: HeapStats { in_use: mb << 20, free: 0 },
            ..report(frame, 900, 40)
        };
        let filled = [at(1000, false, 300), at(2000, false, 300), at(3000, false, 340), at(3000, true, 341)];
        let then = |mb| judge([filled.as_slice(), &[at(4000, false, mb)]].concat());
        assert!(then(350).is_ok(), "within 5% of the second play's 341 MB");
        assert!(then(370).is_err_and(|e| e.contains("drivers' heap grew by 8.5%")));
        // A second play that grows by more than a quarter of the first is a leak.
        let slow = judge(vec![at(1000, false, 300), at(2000, false, 300), at(3000, false, 320), at(3000, true, 330)]);
        assert!(slow.is_err_and(|e| e.contains("a leak, not a cache filling up")));
    }

    #[test]
    fn the_allocators_high_water_mark_is_named_and_passes() {
        let held = |frame, rss_mb: u64, free_mb: u64| Report {
            heap: HeapStats { in_use: 300 << 20, free: free_mb << 20 },
            ..report(frame, rss_mb, 40)
        };
        let v = judge(vec![held(1000, 700, 0), held(2000, 700, 0), held(3000, 780, 80), held(4000, 790, 90)]);
        assert!(v.as_ref().is_ok_and(|v| v.contains("high-water mark")), "{v:?}");
    }

    #[test]
    fn the_warm_up_puts_every_capped_key_at_its_cap() {
        let h = heaviest(&Settings::default());
        assert_eq!((h.shadow.resolution, h.scene.leaves_per_tree, h.volumetric.samples), (2048, 2000, 256));
        assert_eq!(h.froxel.grid, [96, 96, 96], "arrays capped element by element");
        assert!(h.validate().is_ok());
    }

    #[test]
    fn drawn_settings_are_mostly_valid_and_within_the_soak_caps() {
        let s = Settings::default();
        let mut r = Pcg64::seed_from_u64(3);
        let (mut valid, mut total) = (0, 0);
        for _ in 0..2000 {
            let Some((key, value)) = random_setting(&mut r, &s) else { continue };
            total += 1;
            if let Ok(edited) = s.with_override(&key, &value) {
                valid += 1;
                assert!(edited.shadow.resolution <= 2048 && edited.scene.leaves_per_tree <= 2000, "{key}={value}");
            }
        }
        // Cross-key rules (near < far, fade start < end…) refuse a few; most are accepted.
        assert!(valid * 10 >= total * 8, "{valid} of {total} drawn settings were valid");
    }
}
