//! Cascaded sun shadows on lavapipe: a pan without shimmer, the march against a single map
//! as fine as the nearest cascade, and each cascade's layer redrawn only when its fit moves.

mod common;

use common::*;
use glam::{Vec2, Vec3};
use komorebi::frame::FrameInfo;
use komorebi::gpu::readback::Image;

/// The sun's visibility at `p` in cascade `c`'s layer `map` of a frame's shadow map: a
/// bilinear comparison (the shaders' one tap), 2 cm of bias toward the sun.
fn map_visibility(info: &FrameInfo, map: &Image, c: usize, p: Vec3) -> f32 {
    let f = &info.shadow.frusta[c];
    let q = f.view_proj.project_point3(p + info.sun_direction * 0.02);
    let uv = Vec2::new(0.5 * q.x + 0.5, 0.5 - 0.5 * q.y);
    let t = uv * map.width as f32 - 0.5;
    let (x0, y0) = (t.x.floor(), t.y.floor());
    let (fx, fy) = (t.x - x0, t.y - y0);
    let lit = |x: f32, y: f32| {
        let (x, y) = ((x.max(0.0) as u32).min(map.width - 1), (y.max(0.0) as u32).min(map.height - 1));
        if q.z <= map.at(x, y)[0] {
            1.0
        } else {
            0.0
        }
    };
    let top = lit(x0, y0) * (1.0 - fx) + lit(x0 + 1.0, y0) * fx;
    let bottom = lit(x0, y0 + 1.0) * (1.0 - fx) + lit(x0 + 1.0, y0 + 1.0) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// Shimmer over a slow sideways pan under a still sun: the mean change, between
/// consecutive frames, of the sun's visibility at fixed points 5 cm above the ground
/// (within 40 m), each looked up in the frame's own shadow map, in the cascade (or the
/// two of a band, blended) the frame reads there. Sun and leaves are still, so every
/// point's visibility would stay; what changes it is the map's texel grid moving under
/// the scene as the fit follows the camera.
fn pan_shimmer(cascades: &str) -> f64 {
    let mut h = headless(&["technique=none", "shadow.resolution=1024", cascades], 96, 54);
    let eye = Vec3::from(h.renderer.settings.camera.position);
    let target = Vec3::from(h.renderer.settings.camera.target);
    let first = h.render().unwrap().clone();
    // Ground points on a grid through the view.
    let points: Vec<Vec3> = (0..4000)
        .map(|k| Vec2::new((k % 80) as f32 / 79.0, 0.55 + 0.45 * (k / 80) as f32 / 49.0))
        .filter_map(|uv| {
            let dir = first.camera.ray_dir(uv);
            let t = -(eye.y - 0.05) / dir.y;
            (dir.y < 0.0 && t * dir.length() < 40.0).then(|| eye + dir * t)
        })
        .collect();
    assert!(points.len() > 1500, "{} points", points.len());
    let step = Vec3::new(0.013, 0.0, 0.004);
    let mut previous: Option<Vec<f32>> = None;
    let (mut sum, mut n) = (0.0, 0usize);
    for k in 0..10 {
        let (e, t) = (eye + step * k as f32, target + step * k as f32);
        let s = h.renderer.settings.with_override("camera.position", &format!("[{}, {}, {}]", e.x, e.y, e.z)).unwrap();
        let s = s.with_override("camera.target", &format!("[{}, {}, {}]", t.x, t.y, t.z)).unwrap();
        h.set_settings(&s).unwrap();
        let info = h.render().unwrap().clone();
        let maps: Vec<Image> = (0..info.shadow.count).map(|c| h.read_shadow_cascade(c)).collect();
        let vis: Vec<f32> = points
            .iter()
            .map(|&p| {
                let (c, w) = info.shadow.cascade_at((p - info.camera.position).dot(info.camera.forward()));
                let v = map_visibility(&info, &maps[c], c, p);
                if w > 0.0 {
                    v * (1.0 - w) + map_visibility(&info, &maps[c + 1], c + 1, p) * w
                } else {
                    v
                }
            })
            .collect();
        if let Some(before) = &previous {
            sum += vis.iter().zip(before).map(|(a, b)| (a - b).abs() as f64).sum::<f64>();
            n += vis.len();
        }
        previous = Some(vis);
    }
    sum / n as f64
}

#[test]
fn a_slow_pan_under_a_still_sun_shimmers_no_more_than_the_single_map() {
    let single = pan_shimmer("shadow.cascades=1");
    let four = pan_shimmer("shadow.cascades=4");
    eprintln!("pan shimmer: single map {single:.5}, four cascades {four:.5}");
    assert!(single > 0.0, "the metric sees the single map's refits");
    assert!(four <= single, "four cascades shimmer {four:.5} against the single map's {single:.5}");
}

/// The mean of the volumetric technique's in-scatter image.
fn mean_inscatter(overrides: &[&str]) -> (f64, komorebi::frame::FrameInfo) {
    let mut h = headless(overrides, 160, 90);
    let info = h.render().unwrap().clone();
    let img = buffer(&h, "inscatter");
    let m = img.texels().map(|t| luminance(t) as f64).sum::<f64>() / (img.width * img.height) as f64;
    (m, info)
}

#[test]
fn the_march_with_cascades_matches_a_single_map_as_fine_as_the_nearest_cascade() {
    let base = ["technique=volumetric", "volumetric.jitter=none", "volumetric.blur=none", "volumetric.temporal=false"];
    fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        [base, extra].concat()
    }
    let (cascaded, info) = mean_inscatter(&with(&base, &["shadow.cascades=4", "shadow.resolution=512"]));
    let single_512 = komorebi::frame::FrameInfo::new(
        &settings(&with(&base, &["shadow.resolution=512"])),
        160,
        90,
        &komorebi::scene::Scene::build(&settings(&[]).scene).unwrap().bounds,
        &komorebi::scene::Scene::build(&settings(&[]).scene).unwrap().casters,
    );
    // The single map's resolution at which its texels are the nearest cascade's.
    let ratio = single_512.shadow.first().texel_size / info.shadow.first().texel_size;
    assert!(ratio > 1.5, "the nearest cascade is only {ratio}× finer");
    let resolution = format!("shadow.resolution={}", (512.0 * ratio).ceil() as u32);
    let (single, _) = mean_inscatter(&with(&base, &["shadow.cascades=1", &resolution]));
    let (coarse, _) = mean_inscatter(&with(&base, &["shadow.cascades=1", "shadow.resolution=512"]));
    let off = (cascaded / single - 1.0).abs();
    eprintln!("mean in-scatter: cascades {cascaded:.5}, single at {resolution} {single:.5}, single at 512 {coarse:.5}");
    assert!(off < 0.01, "cascades {cascaded} against the fine single map {single}: {:.2}% off", off * 100.0);
}

#[test]
fn a_camera_step_redraws_the_near_cascades_and_keeps_the_far_one() {
    let mut h = headless(&["technique=none", "shadow.cascades=4", "scene.leaves_per_tree=200"], 96, 54);
    h.render().unwrap();
    assert_eq!(h.renderer.shadow_redraw, [true; 4], "the first frame draws every cascade");
    h.render().unwrap();
    assert!(h.renderer.shadow_cached && h.renderer.shadow_redraw == [false; 4], "a still view draws none");
    let p = glam::Vec3::from(h.renderer.settings.camera.position) + glam::Vec3::new(0.0, 0.0, -0.05);
    let s = h.renderer.settings.with_override("camera.position", &format!("[{}, {}, {}]", p.x, p.y, p.z)).unwrap();
    h.set_settings(&s).unwrap();
    let before = h.read_shadow_cascade(3);
    h.render().unwrap();
    let redraw = h.renderer.shadow_redraw;
    assert!(redraw[0], "a 5 cm step moves the nearest cascade's fit: {redraw:?}");
    assert!(!redraw[3], "and not the farthest's: {redraw:?}");
    assert_eq!(h.read_shadow_cascade(3).data, before.data, "the kept layer is untouched");
}

/// Where the window room's sun patch has its side edges: the jambs at x = ±1.25 m lie
/// along a sun straight from the north (azimuth 0), so each side edge of the patch on the
/// floor is the line x = ±1.25 at every depth, in any cascade.
const JAMB_X: f32 = 1.25;

/// One row's crossing of one side edge of the patch: the side (−1 west, 1 east), the view
/// depth (m) of the floor there, the edge's offset from the jamb's line (m, toward +x) at
/// visibility 0.5, and the penumbra's width (m) between visibility 0.75 and 0.25.
#[derive(Clone, Copy, Debug)]
struct EdgeSample {
    side: i32,
    depth: f32,
    offset: f32,
    width: f32,
}

/// The patch's side edges, row by row, in a frame of the window room seen from above
/// (visibility from `shading.debug_view = shadow`, 320×180), with four cascades split
/// uniformly up to `max_distance`. Rows within 0.4 m of the patch's near and far ends
/// are left out: those are other edges.
fn patch_edges(softness: &str, max_distance: f32) -> (Vec<EdgeSample>, komorebi::frame::FrameInfo) {
    let max = format!("shadow.max_distance={max_distance}");
    let overrides = [
        "scene.kind=window",
        "technique=none",
        "shading.debug_view=shadow",
        "sun.elevation_deg=15",
        "sun.azimuth_deg=0",
        "camera.position=[0, 4, 21.5]",
        "camera.target=[0, 0, 12]",
        "shadow.cascades=4",
        "shadow.split_lambda=0",
        softness,
        &max,
    ];
    let (w, ht) = (320, 180);
    let mut h = headless(&overrides, w, ht);
    let info = h.render().unwrap().clone();
    let vis = h.read_hdr();
    let cam = info.camera;
    let floor = |x: f32, y: u32| {
        let dir = cam.ray_dir(Vec2::new((x + 0.5) / w as f32, (y as f32 + 0.5) / ht as f32));
        cam.position + dir * ((0.01 - cam.position.y) / dir.y)
    };
    // The pixel x (fractional) where visibility first falls through `level`, walking from
    // column `from` by `step`.
    let crossing = |y: u32, from: i32, step: i32, level: f32| -> Option<f32> {
        let mut x = from;
        let mut before = vis.at(x as u32, y)[0];
        loop {
            let next = x + step;
            if next < 0 || next >= w as i32 {
                return None;
            }
            let v = vis.at(next as u32, y)[0];
            if v < level {
                return Some(x as f32 + step as f32 * (before - level) / (before - v));
            }
            (x, before) = (next, v);
        }
    };
    let mut samples = Vec::new();
    for y in 0..ht {
        // The column over the patch's middle line, x = 0.
        let centre = (0..w).min_by_key(|&x| (floor(x as f32, y).x.abs() * 1e4) as i64).unwrap() as i32;
        let mid = floor(centre as f32, y);
        if cam.ray_dir(Vec2::new(0.5, (y as f32 + 0.5) / ht as f32)).y >= 0.0 || vis.at(centre as u32, y)[0] < 0.98 {
            continue; // above the horizon, or not across the patch
        }
        // Well inside the patch's length: its near and far ends are other edges.
        if !(10.4..16.0).contains(&mid.z) {
            continue;
        }
        for step in [-1, 1] {
            let (Some(half), Some(a), Some(b)) =
                (crossing(y, centre, step, 0.5), crossing(y, centre, step, 0.75), crossing(y, centre, step, 0.25))
            else {
                continue;
            };
            let p = floor(half, y);
            samples.push(EdgeSample {
                side: step,
                depth: (p - cam.position).dot(cam.forward()),
                offset: p.x - step as f32 * JAMB_X,
                width: (floor(a, y).x - floor(b, y).x).abs(),
            });
        }
    }
    (samples, info)
}

/// Least-squares line through (depth, value) pairs, evaluated at `at`.
fn line_at(points: &[(f32, f32)], at: f32) -> f32 {
    let n = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + x as f64, b + y as f64));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = points.iter().map(|&(x, _)| (x as f64 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|&(x, y)| (x as f64 - mx) * (y as f64 - my)).sum();
    (my + sxy / sxx.max(1e-12) * (at as f64 - mx)) as f32
}

/// The mean of `f` over `samples`.
fn mean_of(samples: &[EdgeSample], f: fn(&EdgeSample) -> f32) -> f32 {
    samples.iter().map(f).sum::<f32>() / samples.len() as f32
}

/// The patch's straight side edges cross each split with no step: the edge's mean offset
/// from its true line in the 2 m before a split's band and in the 2 m after it agree to
/// 0.4 of the coarser cascade's texel (measured: ≤ 0.6 mm with `sun_disk`, ≤ 1.4 mm hard,
/// at 5.4 mm texels; one cascade's map moved by one texel shows as a 4.6–5.6 mm step at its
/// split, checked by shifting cascades ≥ 1 in `shadow_position`). With `sun_disk` the
/// band's own edge lies within 0.6 texel of them, and the penumbra's width (fitted as a
/// line over depth, as it narrows toward the wall) changes by under 15% across the split.
#[test]
fn a_shadow_edge_crossing_a_split_has_no_step() {
    for softness in ["shadow.softness=sun_disk", "shadow.softness=hard"] {
        let soft = softness.ends_with("sun_disk");
        // Uniform splits at max_distance·(i+1)/4: each split in turn put at 9.2 m, the
        // patch's middle.
        for split in 0..3 {
            let (samples, info) = patch_edges(softness, 9.2 * 4.0 / (split + 1) as f32);
            let end = info.shadow.far[split];
            let start = end - info.shadow.blend * (end - if split == 0 { 0.0 } else { info.shadow.far[split - 1] });
            let texel = info.shadow.frusta[split].texel_size.max(info.shadow.frusta[split + 1].texel_size);
            for side in [-1, 1] {
                let pick = |lo: f32, hi: f32| -> Vec<EdgeSample> {
                    samples.iter().copied().filter(|s| s.side == side && s.depth >= lo && s.depth < hi).collect()
                };
                let (before, band, after) = (pick(start - 2.0, start), pick(start, end), pick(end, end + 2.0));
                let what = format!("{softness}, split {split} at {start:.2}..{end:.2} m, side {side}");
                assert!(
                    before.len() >= 10 && after.len() >= 10 && band.len() >= 2,
                    "{what}: {} / {} / {} edge samples",
                    before.len(),
                    band.len(),
                    after.len()
                );
                let (o0, o1) = (mean_of(&before, |e| e.offset), mean_of(&after, |e| e.offset));
                eprintln!(
                    "{what}: edge offset {:.2} mm before, {:.2} mm after (texels {:.2} mm)",
                    o0 * 1e3,
                    o1 * 1e3,
                    texel * 1e3
                );
                assert!((o1 - o0).abs() < 0.4 * texel, "{what}: the edge steps by {:.2} mm", (o1 - o0) * 1e3);
                if !soft {
                    continue; // a hard edge's crossing is a pixel's step: only its mean tells
                }
                let o_band = mean_of(&band, |e| e.offset);
                assert!(
                    (o_band - 0.5 * (o0 + o1)).abs() < 0.6 * texel,
                    "{what}: the band's edge is {:.2} mm off",
                    o_band * 1e3
                );
                let at = 0.5 * (start + end);
                let width = |s: &[EdgeSample]| line_at(&s.iter().map(|e| (e.depth, e.width)).collect::<Vec<_>>(), at);
                let (w0, w1) = (width(&before), width(&after));
                eprintln!("{what}: penumbra {:.1} mm before, {:.1} mm after", w0 * 1e3, w1 * 1e3);
                assert!((w1 / w0 - 1.0).abs() < 0.15, "{what}: the penumbra goes from {w0} to {w1} m");
            }
        }
    }
}
