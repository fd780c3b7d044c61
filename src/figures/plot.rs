//! A small scatter plot for the benchmark's Pareto chart: error against milliseconds on
//! a log time axis, labelled points, the Pareto front joined by a line.
//!
//! The layout is computed first ([`layout`]) and drawn second, so tests can check what
//! a reader needs: the legend sits outside the data area and covers nothing, ticks are
//! round numbers, and no label lies on another label or on a point.

use super::text::{draw_text, fill, text_width};
use image::{Rgba, RgbaImage};

/// One measured configuration: a labelled point of the scatter plot.
pub struct Point {
    /// Time in milliseconds: the x axis, log scale.
    pub x_ms: f64,
    /// Error against the reference: the y axis, linear from 0.
    pub y_error: f64,
    /// Text drawn beside the point.
    pub label: String,
    /// Index into the palette: one colour per technique.
    pub series: usize,
}

/// An axis-aligned box in image pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left edge.
    pub x0: f32,
    /// Top edge (image y runs down).
    pub y0: f32,
    /// Right edge.
    pub x1: f32,
    /// Bottom edge.
    pub y1: f32,
}

impl Rect {
    fn at(x: f32, y: f32, w: f32, h: f32) -> Self {
        Rect { x0: x, y0: y, x1: x + w, y1: y + h }
    }

    /// Whether the two boxes overlap; boxes that only touch do not.
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// Whether this box lies wholly within `o` (edges may touch).
    pub fn inside(&self, o: &Rect) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }

    fn overlap_area(&self, o: &Rect) -> f32 {
        let w = (self.x1.min(o.x1) - self.x0.max(o.x0)).max(0.0);
        let h = (self.y1.min(o.y1) - self.y0.max(o.y0)).max(0.0);
        w * h
    }
}

/// Where everything goes, in pixels.
pub struct Layout {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The data area: every marker and label lies inside it.
    pub plot: Rect,
    /// Tick values on the x axis, milliseconds.
    pub x_ticks: Vec<f64>,
    /// Tick values on the y axis: 0 and then equal round steps.
    pub y_ticks: Vec<f64>,
    /// The y axis runs from 0 to this (a multiple of the tick step).
    pub y_max: f64,
    /// The x axis's extent, (left, right), as log10 of milliseconds.
    pub x_range_log10: (f64, f64),
    /// Each point's marker box, in the order of the points.
    pub markers: Vec<Rect>,
    /// Each point's label box.
    pub labels: Vec<Rect>,
    /// Where each point's leader line starts (the point's centre) when its label sits away
    /// from the point; `None` when the label is right beside it.
    pub leaders: Vec<Option<(f32, f32)>>,
    /// The legend box, to the right of the data area.
    pub legend: Rect,
}

const PALETTE: [[u8; 3]; 6] =
    [[90, 90, 90], [220, 120, 30], [40, 110, 200], [40, 160, 90], [170, 60, 160], [200, 50, 50]];
const LABEL_SIZE: f32 = 13.0;
const MARKER: f32 = 9.0;

/// The tick step for a range: 1, 2 or 5 times a power of ten, giving about `target` ticks.
pub fn nice_step(range: f64, target: usize) -> f64 {
    let raw = (range / target.max(1) as f64).max(1e-12);
    let magnitude = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(10.0 * magnitude)
}

/// A tick value as text with as many decimals as the step needs.
fn tick_text(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Round ticks on a log axis: 1, 2, 3, 5 per decade within one decade, 1, 2, 5 over a
/// few, every decade when the range is wide.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mantissas: &[f64] = match hi - lo {
        r if r > 2.5 => &[1.0],
        r if r > 1.0 => &[1.0, 2.0, 5.0],
        _ => &[1.0, 2.0, 3.0, 5.0],
    };
    let mut out = Vec::new();
    for e in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for m in mantissas {
            let v = m * 10f64.powi(e);
            if (lo..=hi).contains(&v.log10()) {
                out.push(v);
            }
        }
    }
    out
}

/// Points on the lower-left hull: no other point is both faster and more accurate.
pub fn pareto_front(points: &[Point]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&a, &b| points[a].x_ms.total_cmp(&points[b].x_ms));
    let mut best = f64::INFINITY;
    idx.into_iter()
        .filter(|&i| {
            let keep = points[i].y_error < best;
            best = best.min(points[i].y_error);
            keep
        })
        .collect()
}

/// Places the data area, axis ticks, markers, labels and the legend (one entry per name in
/// `legend`) for `points`, without drawing anything.
pub fn layout(points: &[Point], legend: &[&str]) -> Layout {
    let (width, height) = (960u32, 580u32);
    let legend_w = legend.iter().map(|n| text_width(n, 15.0)).fold(0.0, f32::max) + 36.0;
    let plot = Rect { x0: 80.0, y0: 74.0, x1: width as f32 - legend_w - 24.0, y1: height as f32 - 60.0 };
    let legend_rect = Rect::at(plot.x1 + 16.0, plot.y0, legend_w, legend.len() as f32 * 20.0 + 8.0);
    let finite = || points.iter().filter(|p| p.x_ms.is_finite() && p.y_error.is_finite());
    let (xmin, xmax) = finite().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.x_ms), b.max(p.x_ms)));
    let (xmin, xmax) = if xmin.is_finite() { (xmin, xmax) } else { (1.0, 10.0) };
    let data_max = finite().map(|p| p.y_error).fold(1e-6, f64::max);
    let step = nice_step(data_max * 1.08, 4);
    let y_max = (data_max * 1.08 / step).ceil() * step;
    let y_ticks = (0..=((y_max / step).round() as usize)).map(|i| i as f64 * step).collect();
    // Margins in log space so the outermost markers and their labels stay inside.
    let (lx0, lx1) = ((xmin * 0.85).max(1e-3).log10(), (xmax * 1.3).max(1e-2).log10());
    let lx1 = if lx1 - lx0 < 0.1 { lx0 + 0.1 } else { lx1 };
    let px = |x: f64| plot.x0 + ((x.max(1e-3).log10() - lx0) / (lx1 - lx0)) as f32 * (plot.x1 - plot.x0);
    let py = |y: f64| plot.y1 - (y / y_max) as f32 * (plot.y1 - plot.y0);
    let centres: Vec<(f32, f32)> = points.iter().map(|p| (px(p.x_ms), py(p.y_error))).collect();
    let markers: Vec<Rect> =
        centres.iter().map(|&(x, y)| Rect::at(x - MARKER / 2.0, y - MARKER / 2.0, MARKER, MARKER)).collect();
    let (labels, leaders) = place_labels(points, &centres, &markers, &plot);
    Layout {
        width,
        height,
        plot,
        x_ticks: log_ticks(lx0, lx1),
        y_ticks,
        y_max,
        x_range_log10: (lx0, lx1),
        markers,
        labels,
        leaders,
        legend: legend_rect,
    }
}

/// Greedy label placement: for each point, the first spot around it (nearest first,
/// then farther out with a leader line) that stays inside the plot and touches no
/// marker and no label placed before; failing that, the spot that overlaps least.
fn place_labels(
    points: &[Point],
    centres: &[(f32, f32)],
    markers: &[Rect],
    plot: &Rect,
) -> (Vec<Rect>, Vec<Option<(f32, f32)>>) {
    let mut placed: Vec<Rect> = Vec::with_capacity(points.len());
    let mut leaders = Vec::with_capacity(points.len());
    let h = LABEL_SIZE + 2.0;
    for (p, &(x, y)) in points.iter().zip(centres) {
        let w = text_width(&p.label, LABEL_SIZE) + 2.0;
        let mut best: Option<(f32, Rect, bool)> = None;
        'rings: for (ring, gap) in [7.0f32, 18.0, 32.0, 50.0, 72.0].into_iter().enumerate() {
            let candidates = [
                (x + gap, y - h / 2.0),
                (x - gap - w, y - h / 2.0),
                (x - w / 2.0, y - gap - h),
                (x - w / 2.0, y + gap),
                (x + gap, y - gap - h),
                (x + gap, y + gap),
                (x - gap - w, y - gap - h),
                (x - gap - w, y + gap),
            ];
            for (cx, cy) in candidates {
                let r = Rect::at(cx, cy, w, h);
                if !r.inside(plot) {
                    continue;
                }
                let overlap: f32 = markers.iter().chain(&placed).map(|o| r.overlap_area(o)).sum();
                if best.is_none_or(|(b, _, _)| overlap < b) {
                    best = Some((overlap, r, ring > 0));
                }
                if overlap == 0.0 {
                    break 'rings;
                }
            }
        }
        let (_, rect, leader) = best.unwrap_or((0.0, Rect::at(x + 7.0, y - h / 2.0, w, h), false));
        placed.push(rect);
        leaders.push(leader.then_some((x, y)));
    }
    (placed, leaders)
}

fn line(img: &mut RgbaImage, (x0, y0): (f32, f32), (x1, y1): (f32, f32), color: [u8; 3]) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()) as usize).max(1);
    for i in 0..=n {
        let t = i as f32 / n as f32;
        let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgba([color[0], color[1], color[2], 255]));
        }
    }
}

/// The nearest point of `r` to (x, y): where a leader line meets its label.
fn nearest_on(r: &Rect, x: f32, y: f32) -> (f32, f32) {
    (x.clamp(r.x0, r.x1), y.clamp(r.y0, r.y1))
}

/// Draws the plot [`layout`] places: title, axes with ticks and labels, the Pareto front as
/// a grey line, each point in its series' colour with its label, and the legend.
pub fn scatter(title: &str, x_label: &str, y_label: &str, legend: &[&str], points: &[Point]) -> RgbaImage {
    let l = layout(points, legend);
    let mut img = RgbaImage::new(l.width, l.height);
    fill(&mut img, 0, 0, l.width, l.height, [255, 255, 255]);
    draw_text(&mut img, l.plot.x0, 12.0, 22.0, [20, 20, 20], title);
    let axis = [60, 60, 60];
    let (lx0, lx1) = l.x_range_log10;
    let px = |x: f64| l.plot.x0 + ((x.log10() - lx0) / (lx1 - lx0)) as f32 * (l.plot.x1 - l.plot.x0);
    let py = |y: f64| l.plot.y1 - (y / l.y_max) as f32 * (l.plot.y1 - l.plot.y0);
    line(&mut img, (l.plot.x0, l.plot.y1), (l.plot.x1, l.plot.y1), axis);
    line(&mut img, (l.plot.x0, l.plot.y0), (l.plot.x0, l.plot.y1), axis);
    let mut last_label_end = f32::NEG_INFINITY;
    for &v in &l.x_ticks {
        let x = px(v);
        line(&mut img, (x, l.plot.y1), (x, l.plot.y1 + 5.0), axis);
        let t = tick_text(v, if v >= 1.0 { 1.0 } else { v });
        let tw = text_width(&t, 14.0);
        if x - tw / 2.0 > last_label_end + 6.0 {
            draw_text(&mut img, x - tw / 2.0, l.plot.y1 + 8.0, 14.0, axis, &t);
            last_label_end = x + tw / 2.0;
        }
    }
    let step = l.y_ticks.get(1).copied().unwrap_or(l.y_max);
    for &v in &l.y_ticks {
        let y = py(v);
        line(&mut img, (l.plot.x0 - 5.0, y), (l.plot.x0, y), axis);
        let t = tick_text(v, step);
        draw_text(&mut img, l.plot.x0 - 10.0 - text_width(&t, 14.0), y - 8.0, 14.0, axis, &t);
    }
    let mid = (l.plot.x0 + l.plot.x1) / 2.0;
    draw_text(&mut img, mid - text_width(x_label, 16.0) / 2.0, l.height as f32 - 28.0, 16.0, [20, 20, 20], x_label);
    draw_text(&mut img, 8.0, l.plot.y0 - 30.0, 16.0, [20, 20, 20], y_label);
    let front = pareto_front(points);
    for pair in front.windows(2) {
        let (a, b) = (&points[pair[0]], &points[pair[1]]);
        line(&mut img, (px(a.x_ms), py(a.y_error)), (px(b.x_ms), py(b.y_error)), [180, 180, 180]);
    }
    for (i, p) in points.iter().enumerate() {
        let c = PALETTE[p.series % PALETTE.len()];
        let (m, label) = (l.markers[i], l.labels[i]);
        if let Some((x, y)) = l.leaders[i] {
            line(&mut img, (x, y), nearest_on(&label, x, y), [200, 200, 200]);
        }
        fill(&mut img, m.x0.max(0.0) as u32, m.y0.max(0.0) as u32, MARKER as u32, MARKER as u32, c);
        draw_text(&mut img, label.x0 + 1.0, label.y0, LABEL_SIZE, c, &p.label);
    }
    for (i, name) in legend.iter().enumerate() {
        let (x, y) = (l.legend.x0 + 8.0, l.legend.y0 + 4.0 + i as f32 * 20.0);
        let c = PALETTE[i % PALETTE.len()];
        fill(&mut img, x as u32, y as u32 + 4, 10, 10, c);
        draw_text(&mut img, x + 16.0, y, 15.0, c, name);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let p = |x, y| Point { x_ms: x, y_error: y, label: String::new(), series: 0 };
        let pts = [p(1.0, 0.5), p(2.0, 0.6), p(3.0, 0.2), p(4.0, 0.3), p(5.0, 0.1)];
        assert_eq!(pareto_front(&pts), vec![0, 2, 4]);
    }

    #[test]
    fn steps_are_one_two_or_five_times_a_power_of_ten() {
        for (range, step) in [(0.528, 0.2), (0.31, 0.1), (0.09, 0.05), (7.0, 2.0), (1.0, 0.5), (400.0, 100.0)] {
            let s = nice_step(range, 4);
            assert!((s - step).abs() < 1e-12, "{range}: {s}");
        }
    }

    /// The sweep's points as `bench` measured them at 1280×720 (docs/bench.json), where
    /// the old legend hid radial blur's point and its label.
    fn measured() -> Vec<Point> {
        let p = |x, y, l: &str, s| Point { x_ms: x, y_error: y, label: l.into(), series: s };
        vec![
            p(161.7, 0.207, "default", 0),
            p(212.1, 0.480, "n=32", 1),
            p(242.3, 0.483, "n=64", 1),
            p(289.1, 0.405, "n=128", 1),
            p(237.6, 0.079, "n=8 s=0.5", 2),
            p(219.6, 0.062, "n=16 s=0.5", 2),
            p(257.0, 0.053, "n=32 s=0.5", 2),
            p(241.9, 0.049, "n=64 s=0.5", 2),
            p(292.5, 0.072, "n=8 s=1", 2),
            p(305.7, 0.055, "n=16 s=1", 2),
            p(336.9, 0.044, "n=32 s=1", 2),
            p(393.0, 0.039, "n=64 s=1", 2),
        ]
    }

    fn check(points: &[Point]) {
        let l = layout(points, &["none", "radial-blur", "volumetric"]);
        for (i, label) in l.labels.iter().enumerate() {
            assert!(label.inside(&l.plot), "label {} leaves the plot", points[i].label);
            assert!(!label.intersects(&l.legend), "label {} under the legend", points[i].label);
            for (j, m) in l.markers.iter().enumerate() {
                assert!(!label.intersects(m), "label {} covers point {}", points[i].label, points[j].label);
            }
            for (j, other) in l.labels.iter().enumerate().skip(i + 1) {
                assert!(!label.intersects(other), "labels {} and {} overlap", points[i].label, points[j].label);
            }
        }
        for m in &l.markers {
            assert!(!m.intersects(&l.legend) && m.inside(&l.plot), "a point under the legend or outside");
        }
        let step = l.y_ticks[1] - l.y_ticks[0];
        assert!((nice_step(step * 4.0, 4) - step).abs() < 1e-12, "y step {step} is not round");
        for t in &l.y_ticks {
            assert!(((t / step) - (t / step).round()).abs() < 1e-9, "y tick {t}");
        }
        assert!(l.y_max >= points.iter().map(|p| p.y_error).fold(0.0, f64::max));
        for t in &l.x_ticks {
            let m = t / 10f64.powf(t.log10().floor());
            assert!([1.0, 2.0, 3.0, 5.0].iter().any(|r| (m - r).abs() < 1e-9), "x tick {t}");
        }
        assert!(l.x_ticks.len() >= 2, "x axis has {} ticks", l.x_ticks.len());
    }

    #[test]
    fn legend_covers_nothing_ticks_are_round_and_labels_never_overlap() {
        check(&measured());
        // A tight cluster, as a ladder of nearby settings makes.
        let cluster: Vec<Point> = (0..10)
            .map(|i| Point {
                x_ms: 100.0 + i as f64 * 3.0,
                y_error: 0.05 + (i % 3) as f64 * 0.004,
                label: format!("slices={} n={}", 64 << (i % 4), 8 * (i + 1)),
                series: i % 3,
            })
            .chain(measured())
            .collect();
        check(&cluster);
    }
}
