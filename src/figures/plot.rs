//! A small scatter plot for the benchmark's Pareto chart: error against milliseconds,
//! log-scaled time axis, labelled points, and the Pareto front joined by a line.

use super::text::{draw_text, fill, text_width};
use image::{Rgba, RgbaImage};

pub struct Point {
    pub x_ms: f64,
    pub y_error: f64,
    pub label: String,
    /// Index into the palette: one colour per technique.
    pub series: usize,
}

const PALETTE: [[u8; 3]; 4] = [[90, 90, 90], [220, 120, 30], [40, 110, 200], [40, 160, 90]];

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

pub fn scatter(title: &str, x_label: &str, y_label: &str, legend: &[&str], points: &[Point]) -> RgbaImage {
    let (w, h) = (900u32, 560u32);
    let (left, right, top, bottom) = (80.0f32, 20.0f32, 74.0f32, 60.0f32);
    let mut img = RgbaImage::new(w, h);
    fill(&mut img, 0, 0, w, h, [255, 255, 255]);
    draw_text(&mut img, left, 12.0, 22.0, [20, 20, 20], title);
    let (xmin, xmax) = points.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.x_ms), b.max(p.x_ms)));
    let ymax = points.iter().map(|p| p.y_error).fold(1e-6, f64::max) * 1.1;
    let (lx0, lx1) = ((xmin * 0.8).max(1e-3).log10(), (xmax * 1.25).max(1e-2).log10());
    let px = |x: f64| left + ((x.max(1e-3).log10() - lx0) / (lx1 - lx0)) as f32 * (w as f32 - left - right);
    let py = |y: f64| h as f32 - bottom - (y / ymax) as f32 * (h as f32 - top - bottom);
    let axis = [60, 60, 60];
    line(&mut img, (left, h as f32 - bottom), (w as f32 - right, h as f32 - bottom), axis);
    line(&mut img, (left, top), (left, h as f32 - bottom), axis);
    // Ticks: powers of ten and their halves on x, quarters on y.
    for e in (lx0.floor() as i32)..=(lx1.ceil() as i32) {
        for m in [1.0, 1.5, 2.0, 3.0, 5.0, 7.0] {
            let v = m * 10f64.powi(e);
            let x = px(v);
            if x >= left && x <= w as f32 - right {
                line(&mut img, (x, h as f32 - bottom), (x, h as f32 - bottom + 5.0), axis);
                let t = format!("{v}");
                draw_text(&mut img, x - text_width(&t, 14.0) / 2.0, h as f32 - bottom + 8.0, 14.0, axis, &t);
            }
        }
    }
    for q in 0..=4 {
        let v = ymax * q as f64 / 4.0;
        let y = py(v);
        line(&mut img, (left - 5.0, y), (left, y), axis);
        draw_text(&mut img, 8.0, y - 8.0, 14.0, axis, &format!("{v:.3}"));
    }
    draw_text(&mut img, w as f32 / 2.0 - text_width(x_label, 16.0) / 2.0, h as f32 - 28.0, 16.0, [20, 20, 20], x_label);
    draw_text(&mut img, 8.0, top - 30.0, 16.0, [20, 20, 20], y_label);
    let front = pareto_front(points);
    for pair in front.windows(2) {
        let (a, b) = (&points[pair[0]], &points[pair[1]]);
        line(&mut img, (px(a.x_ms), py(a.y_error)), (px(b.x_ms), py(b.y_error)), [180, 180, 180]);
    }
    for p in points {
        let (x, y) = (px(p.x_ms), py(p.y_error));
        let c = PALETTE[p.series % PALETTE.len()];
        fill(&mut img, (x - 4.0).max(0.0) as u32, (y - 4.0).max(0.0) as u32, 9, 9, c);
        draw_text(&mut img, x + 7.0, y - 9.0, 13.0, c, &p.label);
    }
    for (i, name) in legend.iter().enumerate() {
        let (x, y) = (w as f32 - 200.0, top + 4.0 + i as f32 * 20.0);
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
}
