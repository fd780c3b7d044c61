//! The benchmark's Pareto chart: error against milliseconds, both on log axes, the
//! Pareto front joined by a line and labelled in place, every other point numbered and
//! keyed to a table under the plot.
//!
//! A sweep puts 30 or more settings in one chart, most of them in a narrow band of
//! error, so a label per point cannot be read: the front (what a user would ship) gets
//! its settings written beside it, and the rest a short number. The error axis is
//! logarithmic so the media techniques' 0.01–0.06 can be read beside radial blur's 0.5.
//!
//! The layout is computed first ([`layout`]) and drawn second, so tests can check what
//! a reader needs: the legend sits outside the data area and covers nothing, ticks are
//! round numbers, and no label lies on another label or on a point.

use super::text::{draw_text, fill, text_width};
use image::{Rgba, RgbaImage};

/// One measured configuration: a point of the scatter plot.
pub struct Point {
    /// Time in milliseconds: the x axis, log scale.
    pub x_ms: f64,
    /// Error against the reference: the y axis, log scale.
    pub y_error: f64,
    /// The settings in short: beside the point on the front, in the key otherwise.
    pub label: String,
    /// Index into the legend and the palette: one colour per technique.
    pub series: usize,
}

impl Point {
    /// Whether the point can be drawn on log axes.
    fn drawable(&self) -> bool {
        self.x_ms.is_finite() && self.x_ms > 0.0 && self.y_error.is_finite() && self.y_error > 0.0
    }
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

/// A point's text in the plot and where it goes.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// What is written: the settings on the front, else the point's key number.
    pub text: String,
    /// Its box.
    pub rect: Rect,
    /// Where a leader line from the point's centre starts, when the label sits away
    /// from it.
    pub leader: Option<(f32, f32)>,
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
    /// Tick values on the y axis.
    pub y_ticks: Vec<f64>,
    /// The x axis's extent, (left, right), as log10 of milliseconds.
    pub x_range_log10: (f64, f64),
    /// The y axis's extent, (bottom, top), as log10 of the error.
    pub y_range_log10: (f64, f64),
    /// Each point's marker box, in the order of the points; `None` for a point log axes
    /// cannot show (zero, negative or not finite), which the key still lists.
    pub markers: Vec<Option<Rect>>,
    /// Each drawn point's label; `None` where its marker is.
    pub labels: Vec<Option<Label>>,
    /// The points on the Pareto front, fastest first.
    pub front: Vec<usize>,
    /// The legend box, to the right of the data area.
    pub legend: Rect,
    /// The key under the plot: each point's row, top-left corner of its text.
    pub key_rows: Vec<(f32, f32)>,
}

const PALETTE: [[u8; 3]; 6] =
    [[90, 90, 90], [220, 120, 30], [40, 110, 200], [40, 160, 90], [170, 60, 160], [200, 50, 50]];
const LABEL_SIZE: f32 = 13.0;
const KEY_SIZE: f32 = 13.0;
const KEY_ROW: f32 = 17.0;
const MARKER: f32 = 9.0;
const WIDTH: u32 = 1100;
const PLOT_HEIGHT: f32 = 560.0;

/// The colour of a series' markers, labels and legend entry.
pub fn series_colour(series: usize) -> [u8; 3] {
    PALETTE[series % PALETTE.len()]
}

/// The tick step for a range: 1, 2 or 5 times a power of ten, giving about `target` ticks.
pub fn nice_step(range: f64, target: usize) -> f64 {
    let raw = (range / target.max(1) as f64).max(1e-12);
    let magnitude = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(10.0 * magnitude)
}

/// A tick value as text with as many decimals as it needs (at most 4).
fn tick_text(v: f64) -> String {
    let decimals = (-v.log10().floor()).clamp(0.0, 4.0) as usize;
    format!("{v:.decimals$}")
}

/// Round ticks on a log axis: 1, 2, 3, 5 per decade within two decades, 1, 2, 5 over a
/// few, every decade when the range is wide.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mantissas: &[f64] = match hi - lo {
        r if r > 3.0 => &[1.0],
        r if r > 2.0 => &[1.0, 2.0, 5.0],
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

/// Points on the lower-left hull, fastest first: no other point is as fast or faster and
/// more accurate, or faster and as accurate (of two equal points, the first listed).
pub fn pareto_front(points: &[Point]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len()).filter(|&i| points[i].drawable()).collect();
    idx.sort_by(|&a, &b| {
        points[a].x_ms.total_cmp(&points[b].x_ms).then(points[a].y_error.total_cmp(&points[b].y_error))
    });
    let mut best = f64::INFINITY;
    idx.into_iter()
        .filter(|&i| {
            let keep = points[i].y_error < best;
            best = best.min(points[i].y_error);
            keep
        })
        .collect()
}

/// A point's row in the key: its number, technique, settings, milliseconds and error.
pub fn key_text(i: usize, p: &Point, legend: &[&str]) -> String {
    let technique = legend.get(p.series).copied().unwrap_or("?");
    format!("{:>2}  {technique} {}  {:.1} ms  {:.4}", i + 1, p.label, p.x_ms, p.y_error)
}

/// The log10 extent of `values` with margins, at least `min_span` decades wide.
fn log_range(values: impl Iterator<Item = f64>, below: f64, above: f64, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (1.0, 10.0) };
    let (l0, l1) = ((lo * below).log10(), (hi * above).log10());
    if l1 - l0 < min_span {
        let mid = 0.5 * (l0 + l1);
        (mid - min_span / 2.0, mid + min_span / 2.0)
    } else {
        (l0, l1)
    }
}

/// Places the data area, axis ticks, markers, labels, the legend (one entry per name in
/// `legend`) and the key for `points`, without drawing anything.
pub fn layout(points: &[Point], legend: &[&str]) -> Layout {
    let legend_w = legend.iter().map(|n| text_width(n, 15.0)).fold(0.0, f32::max) + 36.0;
    let plot = Rect { x0: 80.0, y0: 74.0, x1: WIDTH as f32 - legend_w - 24.0, y1: PLOT_HEIGHT - 60.0 };
    let legend_rect = Rect::at(plot.x1 + 16.0, plot.y0, legend_w, legend.len() as f32 * 20.0 + 8.0);
    let drawn = || points.iter().filter(|p| p.drawable());
    let (lx0, lx1) = log_range(drawn().map(|p| p.x_ms), 0.85, 1.3, 0.3);
    let (ly0, ly1) = log_range(drawn().map(|p| p.y_error), 0.7, 1.4, 0.5);
    let px = |x: f64| plot.x0 + ((x.log10() - lx0) / (lx1 - lx0)) as f32 * (plot.x1 - plot.x0);
    let py = |y: f64| plot.y1 - ((y.log10() - ly0) / (ly1 - ly0)) as f32 * (plot.y1 - plot.y0);
    let centres: Vec<Option<(f32, f32)>> =
        points.iter().map(|p| p.drawable().then(|| (px(p.x_ms), py(p.y_error)))).collect();
    let markers: Vec<Option<Rect>> =
        centres.iter().map(|c| c.map(|(x, y)| Rect::at(x - MARKER / 2.0, y - MARKER / 2.0, MARKER, MARKER))).collect();
    let front = pareto_front(points);
    let labels = place_labels(points, &centres, &markers, &front, &plot);
    let (key_rows, key_height) = key_layout(points, legend, plot.y1 + 64.0);
    Layout {
        width: WIDTH,
        height: (plot.y1 + 64.0 + key_height + 12.0) as u32,
        plot,
        x_ticks: log_ticks(lx0, lx1),
        y_ticks: log_ticks(ly0, ly1),
        x_range_log10: (lx0, lx1),
        y_range_log10: (ly0, ly1),
        markers,
        labels,
        front,
        legend: legend_rect,
        key_rows,
    }
}

/// The key's rows in as many columns as fit the width, top to bottom then left to right,
/// starting at `top`; and its height.
fn key_layout(points: &[Point], legend: &[&str], top: f32) -> (Vec<(f32, f32)>, f32) {
    let widest = (0..points.len()).map(|i| text_width(&key_text(i, &points[i], legend), KEY_SIZE)).fold(0.0, f32::max);
    let (margin, gap) = (24.0, 28.0);
    let columns = (((WIDTH as f32 - 2.0 * margin + gap) / (widest + gap)).floor() as usize).clamp(1, 3);
    let rows = points.len().div_ceil(columns);
    let rows_xy = (0..points.len())
        .map(|i| (margin + (i / rows) as f32 * (widest + gap), top + (i % rows) as f32 * KEY_ROW))
        .collect();
    (rows_xy, rows as f32 * KEY_ROW)
}

/// Where a label of `w`×`h` may go around (x, y): nearest first, in sixteen directions,
/// then farther out. The first ring touches the marker.
fn candidates(x: f32, y: f32, w: f32, h: f32) -> impl Iterator<Item = (Rect, bool)> {
    [6.0f32, 14.0, 26.0, 42.0, 62.0, 88.0, 120.0, 160.0].into_iter().enumerate().flat_map(move |(ring, gap)| {
        (0..16).map(move |k| {
            let a = k as f32 * std::f32::consts::TAU / 16.0;
            let (c, s) = (a.cos(), a.sin());
            let (cx, cy) = (x + c * (gap + w / 2.0), y - s * (gap + h / 2.0));
            (Rect::at(cx - w / 2.0, cy - h / 2.0, w, h), ring > 1)
        })
    })
}

/// Greedy label placement, the front first: for each point, the first spot around it
/// that stays inside the plot and touches no marker and no label placed before. A front
/// point whose settings find no such spot is numbered instead; a number that finds none
/// takes the spot that overlaps least.
fn place_labels(
    points: &[Point],
    centres: &[Option<(f32, f32)>],
    markers: &[Option<Rect>],
    front: &[usize],
    plot: &Rect,
) -> Vec<Option<Label>> {
    let mut labels: Vec<Option<Label>> = vec![None; points.len()];
    let mut placed: Vec<Rect> = Vec::with_capacity(points.len());
    let order = front.iter().copied().chain((0..points.len()).filter(|i| !front.contains(i)));
    for i in order {
        let Some((x, y)) = centres[i] else { continue };
        let number = (i + 1).to_string();
        let texts: &[String] =
            if front.contains(&i) { &[format!("{} {}", i + 1, points[i].label), number] } else { &[number] };
        let mut best: Option<(f32, Label)> = None;
        'texts: for text in texts {
            let (w, h) = (text_width(text, LABEL_SIZE) + 2.0, LABEL_SIZE + 2.0);
            for (rect, away) in candidates(x, y, w, h).filter(|(r, _)| r.inside(plot)) {
                let overlap: f32 = markers.iter().flatten().chain(&placed).map(|o| rect.overlap_area(o)).sum();
                let label = Label { text: text.clone(), rect, leader: away.then_some((x, y)) };
                if overlap == 0.0 {
                    best = Some((0.0, label));
                    break 'texts;
                }
                if best.as_ref().is_none_or(|(b, _)| overlap < *b) {
                    best = Some((overlap, label));
                }
            }
        }
        let (_, label) = best.unwrap_or_else(|| {
            (0.0, Label { text: (i + 1).to_string(), rect: Rect::at(x + 6.0, y - 8.0, 14.0, 15.0), leader: None })
        });
        placed.push(label.rect);
        labels[i] = Some(label);
    }
    labels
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
/// a grey line, each point in its series' colour with its label, the legend and the key.
pub fn scatter(title: &str, x_label: &str, y_label: &str, legend: &[&str], points: &[Point]) -> RgbaImage {
    let l = layout(points, legend);
    let mut img = RgbaImage::new(l.width, l.height);
    fill(&mut img, 0, 0, l.width, l.height, [255, 255, 255]);
    draw_text(&mut img, l.plot.x0, 12.0, 22.0, [20, 20, 20], title);
    let axis = [60, 60, 60];
    let ((lx0, lx1), (ly0, ly1)) = (l.x_range_log10, l.y_range_log10);
    let px = |x: f64| l.plot.x0 + ((x.log10() - lx0) / (lx1 - lx0)) as f32 * (l.plot.x1 - l.plot.x0);
    let py = |y: f64| l.plot.y1 - ((y.log10() - ly0) / (ly1 - ly0)) as f32 * (l.plot.y1 - l.plot.y0);
    line(&mut img, (l.plot.x0, l.plot.y1), (l.plot.x1, l.plot.y1), axis);
    line(&mut img, (l.plot.x0, l.plot.y0), (l.plot.x0, l.plot.y1), axis);
    let mut last_label_end = f32::NEG_INFINITY;
    for &v in &l.x_ticks {
        let x = px(v);
        line(&mut img, (x, l.plot.y1), (x, l.plot.y1 + 5.0), axis);
        let t = tick_text(v);
        let tw = text_width(&t, 14.0);
        if x - tw / 2.0 > last_label_end + 6.0 {
            draw_text(&mut img, x - tw / 2.0, l.plot.y1 + 8.0, 14.0, axis, &t);
            last_label_end = x + tw / 2.0;
        }
    }
    for &v in &l.y_ticks {
        let y = py(v);
        line(&mut img, (l.plot.x0 - 5.0, y), (l.plot.x0, y), axis);
        let t = tick_text(v);
        draw_text(&mut img, l.plot.x0 - 10.0 - text_width(&t, 14.0), y - 8.0, 14.0, axis, &t);
    }
    let mid = (l.plot.x0 + l.plot.x1) / 2.0;
    draw_text(&mut img, mid - text_width(x_label, 16.0) / 2.0, l.plot.y1 + 30.0, 16.0, [20, 20, 20], x_label);
    draw_text(&mut img, 8.0, l.plot.y0 - 30.0, 16.0, [20, 20, 20], y_label);
    for pair in l.front.windows(2) {
        let (a, b) = (&points[pair[0]], &points[pair[1]]);
        line(&mut img, (px(a.x_ms), py(a.y_error)), (px(b.x_ms), py(b.y_error)), [180, 180, 180]);
    }
    // Leader lines first, so none crosses a marker or a label drawn after it.
    for label in l.labels.iter().flatten() {
        if let Some((x, y)) = label.leader {
            line(&mut img, (x, y), nearest_on(&label.rect, x, y), [200, 200, 200]);
        }
    }
    for (i, p) in points.iter().enumerate() {
        let (Some(m), Some(label)) = (l.markers[i], &l.labels[i]) else { continue };
        let c = series_colour(p.series);
        fill(&mut img, m.x0.max(0.0) as u32, m.y0.max(0.0) as u32, MARKER as u32, MARKER as u32, c);
        draw_text(&mut img, label.rect.x0 + 1.0, label.rect.y0, LABEL_SIZE, c, &label.text);
    }
    for (i, name) in legend.iter().enumerate() {
        let (x, y) = (l.legend.x0 + 8.0, l.legend.y0 + 4.0 + i as f32 * 20.0);
        let c = series_colour(i);
        fill(&mut img, x as u32, y as u32 + 4, 10, 10, c);
        draw_text(&mut img, x + 16.0, y, 15.0, c, name);
    }
    for (i, (p, &(x, y))) in points.iter().zip(&l.key_rows).enumerate() {
        let c = series_colour(p.series);
        let text = key_text(i, p, legend);
        let front = l.front.contains(&i);
        draw_text(&mut img, x, y, KEY_SIZE, if front { c } else { [70, 70, 70] }, &text);
    }
    img
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let p = |x, y| Point { x_ms: x, y_error: y, label: String::new(), series: 0 };
        let pts = [p(1.0, 0.5), p(2.0, 0.6), p(3.0, 0.2), p(4.0, 0.3), p(5.0, 0.1), p(f64::NAN, 0.01)];
        assert_eq!(pareto_front(&pts), vec![0, 2, 4]);
        // Equal times: the more accurate one; equal points: the first.
        let pts = [p(2.0, 0.4), p(1.0, 0.5), p(1.0, 0.3), p(3.0, 0.1), p(3.0, 0.1)];
        assert_eq!(pareto_front(&pts), vec![2, 3]);
    }

    #[test]
    fn steps_are_one_two_or_five_times_a_power_of_ten() {
        for (range, step) in [(0.528, 0.2), (0.31, 0.1), (0.09, 0.05), (7.0, 2.0), (1.0, 0.5), (400.0, 100.0)] {
            let s = nice_step(range, 4);
            assert!((s - step).abs() < 1e-12, "{range}: {s}");
        }
    }

    /// What a reader needs of a layout: every drawn point labelled, no label on another
    /// label, a marker or the legend, round ticks on both log axes, the key one row a
    /// point under the plot.
    pub(crate) fn check(points: &[Point], legend: &[&str]) {
        let l = layout(points, legend);
        for (i, p) in points.iter().enumerate() {
            assert_eq!(l.markers[i].is_some(), p.drawable(), "point {} drawn or not", p.label);
            let Some(label) = &l.labels[i] else {
                assert!(!p.drawable(), "point {} has no label", p.label);
                continue;
            };
            let want = if l.front.contains(&i) {
                vec![format!("{} {}", i + 1, p.label), (i + 1).to_string()]
            } else {
                vec![(i + 1).to_string()]
            };
            assert!(want.contains(&label.text), "point {} is labelled {:?}", p.label, label.text);
            let r = label.rect;
            assert!(r.inside(&l.plot), "label {} leaves the plot", label.text);
            assert!(!r.intersects(&l.legend), "label {} under the legend", label.text);
            for (j, m) in l.markers.iter().enumerate() {
                assert!(!m.is_some_and(|m| r.intersects(&m)), "label {} covers point {}", label.text, j + 1);
            }
            for (j, other) in l.labels.iter().enumerate().skip(i + 1) {
                if let Some(o) = other {
                    assert!(!r.intersects(&o.rect), "labels {} and {} overlap", label.text, j + 1);
                }
            }
        }
        for m in l.markers.iter().flatten() {
            assert!(!m.intersects(&l.legend) && m.inside(&l.plot), "a point under the legend or outside");
        }
        for t in l.x_ticks.iter().chain(&l.y_ticks) {
            let m = t / 10f64.powf(t.log10().floor());
            assert!([1.0, 2.0, 3.0, 5.0].iter().any(|r| (m - r).abs() < 1e-9), "tick {t}");
        }
        assert!(l.x_ticks.len() >= 2 && l.y_ticks.len() >= 2, "{} x and {} y ticks", l.x_ticks.len(), l.y_ticks.len());
        assert_eq!(l.key_rows.len(), points.len(), "one key row a point");
        assert!(l.key_rows.iter().all(|&(_, y)| y > l.plot.y1 && y + KEY_ROW <= l.height as f32), "key under the plot");
    }

    #[test]
    fn a_tight_cluster_is_numbered_without_overlaps() {
        let cluster: Vec<Point> = (0..30)
            .map(|i| Point {
                x_ms: 100.0 + i as f64 * 3.0,
                y_error: 0.03 + (i % 5) as f64 * 0.002,
                label: format!("slices={} n={}", 64 << (i % 4), 8 * (i + 1)),
                series: i % 3,
            })
            .chain([Point { x_ms: 90.0, y_error: 0.5, label: "far".into(), series: 1 }])
            .chain([Point { x_ms: 0.0, y_error: 0.0, label: "exact".into(), series: 0 }])
            .collect();
        check(&cluster, &["none", "radial-blur", "volumetric"]);
        let l = layout(&cluster, &["none", "radial-blur", "volumetric"]);
        assert!(l.front.contains(&30), "the fastest point is on the front");
        assert!(l.labels[31].is_none(), "a zero error cannot sit on a log axis; the key lists it");
    }
}
