//! `bench --single`: what the current settings' frame costs, per pass, and what its
//! technique adds to the base frame (`technique=none`), robust to the noise of a moving
//! sun's shadow pass.
//!
//! A technique's cost is not the difference of two frame totals: the shadow pass alone
//! varies by ±20% between runs on lavapipe, more than radial blur costs. It is the sum of
//! the technique's own passes plus what it adds to the resolve, against a resolve without
//! it measured in the same process. Base and technique frames alternate over rounds, and
//! every figure is the median over rounds with its min–max spread.
//!
//! Every table prints in one format, which older builds print too (a heading, then
//! `  pass  12.345 ms` rows), so `--baseline` can run another build's binary beside this
//! one and compare the two pass by pass ([`parse_tables`]).

use super::{time_frames, Timings};
use crate::headless::Headless;
use crate::settings::Settings;

/// A value over rounds: its median and its range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// The median.
    pub median: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`; NaN for none.
    pub fn of(values: &[f64]) -> Self {
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if values.is_empty() {
            return Spread { median: f64::NAN, min: f64::NAN, max: f64::NAN };
        }
        Spread { median: super::median(values.to_vec()), min, max }
    }
}

impl std::fmt::Display for Spread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:>9.3} ms [{:.3}, {:.3}]", self.median, self.min, self.max)
    }
}

/// Passes every frame has, whatever its technique: the rest are the technique's own.
pub const BASE_PASSES: [&str; 4] = ["shadow", "light shadows", "forward", "resolve"];

/// What a technique adds to a frame: its own passes' time, plus the resolve's time
/// beyond `base`'s resolve (a technique makes the resolve read and upsample its output).
pub fn technique_cost(base: &Timings, frame: &Timings) -> f64 {
    let pass = |t: &Timings, name: &str| t.passes.iter().find(|p| p.pass == name).map_or(0.0, |p| p.median_ms);
    let own: f64 = frame.passes.iter().filter(|p| !BASE_PASSES.contains(&p.pass.as_str())).map(|p| p.median_ms).sum();
    own + pass(frame, "resolve") - pass(base, "resolve")
}

/// One frame kind's timings, round by round.
#[derive(Default)]
pub struct Rounds {
    /// Each round's timings, in order.
    pub rounds: Vec<Timings>,
}

impl Rounds {
    /// Each pass in the first round's order (then any the first round lacks), with its
    /// spread over rounds; then `total` and `wall`.
    pub fn passes(&self) -> Vec<(String, Spread)> {
        let mut names: Vec<String> = Vec::new();
        for t in &self.rounds {
            for p in &t.passes {
                if !names.contains(&p.pass) {
                    names.push(p.pass.clone());
                }
            }
        }
        let of =
            |f: &dyn Fn(&Timings) -> Option<f64>| Spread::of(&self.rounds.iter().filter_map(f).collect::<Vec<_>>());
        let mut out: Vec<(String, Spread)> = names
            .iter()
            .map(|n| (n.clone(), of(&|t| t.passes.iter().find(|p| &p.pass == n).map(|p| p.median_ms))))
            .collect();
        out.push(("total".into(), of(&|t| Some(t.total_ms))));
        out.push(("wall".into(), of(&|t| Some(t.wall_ms))));
        out
    }
}

/// Both frames a user sees: the sun (or wind) moving, so the shadow map is redrawn every
/// frame, and a still view that reuses it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// `shadow.cache = false`.
    Moving,
    /// `shadow.cache = true`.
    Static,
}

impl Motion {
    /// The table heading's opening words.
    pub fn heading(self) -> &'static str {
        match self {
            Motion::Moving => "moving sun (shadow map redrawn every frame)",
            Motion::Static => "static (shadow map reused)",
        }
    }

    fn apply(self, s: &Settings) -> Settings {
        let mut s = s.clone();
        s.shadow.cache = self == Motion::Static;
        s
    }
}

/// The measurements of `bench --single` for one motion.
pub struct SingleRun {
    /// Moving or static.
    pub motion: Motion,
    /// The frame with `technique=none` (empty when the settings' technique is `none`).
    pub base: Rounds,
    /// The frame with the settings as given.
    pub frame: Rounds,
    /// What the frame's passes did in its last round ([`crate::passes::work`]).
    pub work: Vec<crate::passes::work::PassWork>,
}

impl SingleRun {
    /// The technique's cost ([`technique_cost`]) round by round, over rounds.
    pub fn cost(&self) -> Spread {
        let costs: Vec<f64> =
            self.base.rounds.iter().zip(&self.frame.rounds).map(|(b, f)| technique_cost(b, f)).collect();
        Spread::of(&costs)
    }
}

/// Runs `rounds` rounds of the base frame and the settings' frame, alternating, for
/// each motion; `frames` timed frames of each after 3 untimed.
pub fn run(h: &mut Headless, settings: &Settings, frames: u32, rounds: u32) -> Result<Vec<SingleRun>, crate::GpuError> {
    let mut base = settings.clone();
    base.technique = "none".into();
    let with_base = settings.technique != base.technique;
    let mut out = Vec::new();
    for motion in [Motion::Moving, Motion::Static] {
        let mut run = SingleRun { motion, base: Rounds::default(), frame: Rounds::default(), work: Vec::new() };
        for _ in 0..rounds.max(1) {
            if with_base {
                h.set_settings(&motion.apply(&base))?;
                run.base.rounds.push(time_frames(h, 3, frames)?);
            }
            h.set_settings(&motion.apply(settings))?;
            run.frame.rounds.push(time_frames(h, 3, frames)?);
        }
        run.work = h.renderer.work(&h.ctx);
        out.push(run);
    }
    Ok(out)
}

/// One table as printed: the heading, the source in parentheses, and each pass's median
/// with its spread.
pub fn table(heading: &str, source: &str, rows: &[(String, Spread)]) -> String {
    let mut s = format!("{heading}  ({source})\n");
    for (name, spread) in rows {
        s += &format!("  {name:<14} {spread}\n");
    }
    s
}

/// The frame's work per pass ([`crate::passes::work`]): counts, no milliseconds, so
/// [`parse_tables`] reads past it.
pub fn work_table(work: &[crate::passes::work::PassWork]) -> String {
    use crate::passes::work::short_count;
    let mut s = format!(
        "work per frame{:<2}{:>12} {:>11} {:>11} {:>9} {:>11} {:>11}\n",
        "", "invocations", "shadow taps", "samples", "cells", "reads", "writes"
    );
    for w in work {
        let invocations = w.invocations.map_or("geometry".to_string(), short_count);
        s += &format!(
            "  {:<14}{:>12} {:>11} {:>11} {:>9} {:>11} {:>11}{}\n",
            w.pass,
            invocations,
            short_count(w.shadow_taps),
            short_count(w.samples),
            short_count(w.cells),
            short_count(w.reads),
            short_count(w.writes),
            if w.bound { "  (at most)" } else { "" }
        );
    }
    s
}

/// The report `bench --single` prints: per motion, the base frame's and the frame's
/// tables, and what the technique adds, in milliseconds and as a share of the base frame.
pub fn report(runs: &[SingleRun], technique: &str, size: &str) -> String {
    let mut s = String::new();
    for run in runs {
        let source = run.frame.rounds.first().map_or("gpu-timestamps", |t| t.source);
        if !run.base.rounds.is_empty() {
            let heading = format!("base frame (technique none), {}, {size}", run.motion.heading());
            s += &table(&heading, source, &run.base.passes());
        }
        s += &table(&format!("{}, technique {technique}, {size}", run.motion.heading()), source, &run.frame.passes());
        if !run.base.rounds.is_empty() {
            let base_total = Spread::of(&run.base.rounds.iter().map(|t| t.total_ms).collect::<Vec<_>>());
            let cost = run.cost();
            s += &format!(
                "  {technique} adds {:.3} ms [{:.3}, {:.3}] (its own passes and its share of the resolve): \
                 {:.1}% of the base frame's {:.3} ms\n",
                cost.median,
                cost.min,
                cost.max,
                100.0 * cost.median / base_total.median,
                base_total.median
            );
        }
        s += &work_table(&run.work);
        s += "\n";
    }
    s
}

/// A table parsed from `bench --single`'s output, of this build or an older one.
#[derive(Clone, Debug, PartialEq)]
pub struct ParsedTable {
    /// The heading line, without the source in parentheses.
    pub heading: String,
    /// Each row's pass name and milliseconds.
    pub rows: Vec<(String, f64)>,
}

impl ParsedTable {
    /// Whether the table times the base frame (this build's `technique=none` tables).
    pub fn is_base_frame(&self) -> bool {
        self.heading.starts_with("base frame")
    }

    /// The motion the heading names; builds before the shadow cache redrew the map
    /// every frame, so a heading that names neither is a moving sun's.
    pub fn motion(&self) -> Motion {
        if self.heading.contains("static") {
            Motion::Static
        } else {
            Motion::Moving
        }
    }

    /// The milliseconds of pass `name`.
    pub fn ms(&self, name: &str) -> Option<f64> {
        self.rows.iter().find(|(n, _)| n == name).map(|r| r.1)
    }
}

/// The tables in `bench --single`'s standard output: a line that starts in column 0
/// opens a table, each indented `name value ms …` line is a row.
pub fn parse_tables(text: &str) -> Vec<ParsedTable> {
    let mut tables: Vec<ParsedTable> = Vec::new();
    for line in text.lines() {
        if line.trim().is_empty() {
            continue;
        }
        if !line.starts_with(' ') {
            let heading = line.split("  (").next().unwrap_or(line).trim().to_string();
            tables.push(ParsedTable { heading, rows: Vec::new() });
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some(ms) = words.iter().position(|w| *w == "ms") else { continue };
        let (Some(table), true) = (tables.last_mut(), ms >= 2) else { continue };
        if let Ok(value) = words[ms - 1].parse::<f64>() {
            table.rows.push((words[..ms - 1].join(" "), value));
        }
    }
    tables.retain(|t| !t.rows.is_empty());
    tables
}

/// The frame's tables of one run's output (not the base frame's), by motion.
pub fn frame_tables(text: &str) -> Vec<ParsedTable> {
    parse_tables(text).into_iter().filter(|t| !t.is_base_frame()).collect()
}

/// Per motion and pass, this build's and the baseline's medians over rounds and their
/// ratio, for passes either build has.
pub fn baseline_report(ours: &[Vec<ParsedTable>], theirs: &[Vec<ParsedTable>], baseline: &str) -> String {
    let mut s = format!("this build against {baseline}, medians over {} rounds each, interleaved\n", ours.len());
    for motion in [Motion::Moving, Motion::Static] {
        let pick = |runs: &[Vec<ParsedTable>]| -> Vec<ParsedTable> {
            runs.iter().filter_map(|r| r.iter().find(|t| t.motion() == motion).cloned()).collect()
        };
        let (a, b) = (pick(ours), pick(theirs));
        if a.is_empty() || b.is_empty() {
            s += &format!(
                "{}: not printed by {}\n",
                motion.heading(),
                if a.is_empty() { "this build" } else { baseline }
            );
            continue;
        }
        s +=
            &format!("{}\n  {:<14} {:>30} {:>30} {:>7}\n", motion.heading(), "pass", "this build", "baseline", "ratio");
        let mut names: Vec<String> = Vec::new();
        for t in a.iter().chain(&b) {
            for (n, _) in &t.rows {
                if !names.contains(n) {
                    names.push(n.clone());
                }
            }
        }
        for name in names {
            let spread = |tables: &[ParsedTable]| {
                let v: Vec<f64> = tables.iter().filter_map(|t| t.ms(&name)).collect();
                (!v.is_empty()).then(|| Spread::of(&v))
            };
            let cell = |x: Option<Spread>| x.map_or(format!("{:>30}", "–"), |x| format!("{:>30}", x.to_string()));
            let (x, y) = (spread(&a), spread(&b));
            let ratio = match (x, y) {
                (Some(x), Some(y)) if y.median > 0.0 => format!("{:>6.2}×", x.median / y.median),
                _ => format!("{:>7}", "–"),
            };
            s += &format!("  {name:<14} {} {} {ratio}\n", cell(x), cell(y));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::PassTiming;

    fn timings(passes: &[(&str, f64)]) -> Timings {
        let passes: Vec<PassTiming> =
            passes.iter().map(|(n, ms)| PassTiming { pass: n.to_string(), median_ms: *ms }).collect();
        let total_ms = passes.iter().map(|p| p.median_ms).sum();
        Timings { source: "gpu-timestamps", passes, total_ms, wall_ms: total_ms + 1.0 }
    }

    #[test]
    fn a_technique_costs_its_own_passes_and_its_share_of_the_resolve() {
        let base = timings(&[("shadow", 120.0), ("forward", 100.0), ("resolve", 5.0)]);
        // The shadow pass moved by 30 ms between the two frames: noise, not cost.
        let frame =
            timings(&[("shadow", 150.0), ("forward", 100.0), ("march", 40.0), ("blur h", 3.0), ("resolve", 7.5)]);
        assert!((technique_cost(&base, &frame) - 45.5).abs() < 1e-12);
        assert_eq!(technique_cost(&base, &base), 0.0);
    }

    #[test]
    fn spreads_give_the_median_and_the_range() {
        let s = Spread::of(&[3.0, 1.0, 10.0]);
        assert_eq!((s.median, s.min, s.max), (3.0, 1.0, 10.0));
        assert!(Spread::of(&[]).median.is_nan());
    }

    /// The old format (9c667a8 printed one table, with no motion in its heading), the
    /// format before this one (moving and static), and this build's own output.
    #[test]
    fn tables_parse_from_every_build_format() {
        let old = "adapter: llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)\n1280x720, 5 frames, medians  (gpu-timestamps)\n  \
                   shadow           115.125 ms\n  forward          106.000 ms\n  total            238.500 ms\n";
        let t = parse_tables(old);
        assert_eq!(t.len(), 1);
        assert_eq!((t[0].motion(), t[0].ms("shadow"), t[0].ms("total")), (Motion::Moving, Some(115.125), Some(238.5)));
        let before = "moving sun (shadow map redrawn every frame), 64x36, 1 frames, medians  (gpu-timestamps)\n  \
                      light shadows      1.000 ms\n  total              2.000 ms\n  wall               3.000 ms\n\
                      static (shadow map reused), 64x36, 1 frames, medians  (gpu-timestamps)\n  total 1.500 ms\n";
        let t = parse_tables(before);
        assert_eq!(t.iter().map(|t| t.motion()).collect::<Vec<_>>(), [Motion::Moving, Motion::Static]);
        assert_eq!(t[0].ms("light shadows"), Some(1.0));
        let run = |total| SingleRun {
            motion: Motion::Static,
            base: Rounds { rounds: vec![timings(&[("forward", 2.0), ("resolve", 1.0)])] },
            frame: Rounds { rounds: vec![timings(&[("forward", 2.0), ("march", total), ("resolve", 1.5)])] },
            // The work table between the frame's table and the next holds no milliseconds.
            work: vec![crate::passes::work::PassWork::threads("march", 2304).samples(27_648)],
        };
        let ours = report(&[run(4.0)], "volumetric", "64x36, 1 frames × 1 rounds");
        let t = parse_tables(&ours);
        assert_eq!(t.len(), 2, "{ours}");
        assert!(t[0].is_base_frame() && !t[1].is_base_frame() && t[1].motion() == Motion::Static, "{ours}");
        assert_eq!((t[1].ms("march"), t[1].ms("total")), (Some(4.0), Some(7.5)));
        assert!(ours.contains("volumetric adds 4.500 ms"), "{ours}");
        let compared = baseline_report(&[frame_tables(&ours)], &[frame_tables(before)], "old");
        assert!(compared.contains("static (shadow map reused)"), "{compared}");
        let total = compared.lines().rfind(|l| l.trim_start().starts_with("total")).unwrap();
        assert!(total.contains("7.500 ms") && total.contains("1.500 ms") && total.contains("5.00×"), "{compared}");
    }
}
