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
