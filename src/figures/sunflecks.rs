//! The sun as a disk (#14) in three figures: the avenue's leaf shadows with `hard` and
//! `sun_disk` filtering, the pinhole row at two sun elevations, and eclipse crescents
//! under the trees.

use super::grid::{compose, Panel};
use super::{frame, to_rgba};
use crate::bench::sweep::apply;
use crate::headless::Headless;
use crate::scene::pinhole::{HOLE_SIDE, HOLE_X};
use crate::settings::Settings;
use image::RgbaImage;

/// The dappled path: a midday sun through a dense canopy (5000 leaves a tree), the
/// shadow map at 4096² over 25 m, looking down the path.
const DAPPLED: [(&str, &str); 8] = [
    ("technique", "none"),
    ("scene.kind", "avenue"),
    ("scene.leaves_per_tree", "5000"),
    ("sun.elevation_deg", "62"),
    ("sun.azimuth_deg", "170"),
    ("shadow.resolution", "4096"),
    ("shadow.max_distance", "25"),
    ("camera.target", "[0, 0, 3]"),
];

/// `hard` against `sun_disk` on the avenue's path.
pub fn softness(h: &mut Headless, base: &Settings) -> anyhow::Result<RgbaImage> {
    let mut panels = Vec::new();
    for (softness, caption) in [("hard", "hard: 3×3 tent PCF"), ("sun_disk", "sun_disk: the sun's 0.53° disk")] {
        let mut o = DAPPLED.to_vec();
        o.extend([("shadow.softness", softness), ("camera.position", "[0.6, 1.8, 10]")]);
        panels.push(Panel { image: frame(h, base, &o)?, caption: caption.into() });
    }
    Ok(compose("Sunflecks on the avenue: leaf shadows soften with the leaves' height", &panels, 2))
}

/// Each hole's sunfleck seen from straight above, its visibility scaled to its own peak,
/// at sun elevations 60° and 30° (rows).
pub fn pinhole(h: &mut Headless, base: &Settings) -> anyhow::Result<RgbaImage> {
    let (w, ht) = (h.renderer.targets.size().0 as f64, h.renderer.targets.size().1 as f64);
    // A 1 m wide window from 4.5 m up: the 0.5 m hole's fleck fits at 30°.
    let (height, window) = (4.5f64, 1.0f64);
    let fov = 2.0 * (0.5 * window * ht / w / height).atan().to_degrees();
    let mut panels = Vec::new();
    for elevation in [60.0f64, 30.0] {
        for (x, side) in HOLE_X.iter().zip(HOLE_SIDE) {
            let z = base.scene.pinhole_height as f64 / elevation.to_radians().tan();
            let (el, fov) = (elevation.to_string(), fov.max(5.0).to_string());
            let position = format!("[{x}, {height}, {z}]");
            let target = format!("[{x}, 0, {}]", z - 1e-3);
            let o = [
                ("technique", "none"),
                ("scene.kind", "pinhole"),
                ("shadow.resolution", "4096"),
                ("shadow.max_distance", "5"),
                ("shadow.softness", "sun_disk"),
                ("sun.elevation_deg", el.as_str()),
                ("sun.azimuth_deg", "0"),
                ("camera.fov_deg", fov.as_str()),
                ("camera.position", position.as_str()),
                ("camera.target", target.as_str()),
            ];
            h.set_settings(&apply(base, &o)?)?;
            h.render()?;
            let vis = h.read_sun_visibility();
            let peak = vis.data.iter().copied().fold(0.0f32, f32::max).max(1e-6);
            let image = to_rgba(&vis, |t| [t[0] / peak; 3], true);
            let caption = format!("{side} m, {elevation}°: peak {:.0}%", peak * 100.0);
            panels.push(Panel { image, caption });
        }
    }
    Ok(compose("Pinhole images: six square holes 10 m up, each fleck scaled to its own peak", &panels, 6))
}

/// The eclipse preset's view of the ground under the canopy, without and with the eclipse.
pub fn eclipse(h: &mut Headless, base: &Settings) -> anyhow::Result<RgbaImage> {
    let p = Settings::load(Some("eclipse"), &[])?;
    let text = |v: [f32; 3]| format!("[{}, {}, {}]", v[0], v[1], v[2]);
    let (position, target) = (text(p.camera.position), text(p.camera.target));
    let (el, az, fov) = (p.sun.elevation_deg.to_string(), p.sun.azimuth_deg.to_string(), p.camera.fov_deg.to_string());
    let mut panels = Vec::new();
    for (eclipse, caption) in [("0", "no eclipse: round images of the sun"), ("0.7", "sun.eclipse = 0.7: crescents")] {
        let o = [
            ("technique", "none"),
            ("scene.kind", "avenue"),
            ("scene.leaves_per_tree", "6000"),
            ("sun.elevation_deg", el.as_str()),
            ("sun.azimuth_deg", az.as_str()),
            ("sun.eclipse", eclipse),
            ("shadow.resolution", "4096"),
            ("shadow.max_distance", "10"),
            ("camera.position", position.as_str()),
            ("camera.target", target.as_str()),
            ("camera.fov_deg", fov.as_str()),
            ("shading.exposure_ev", "-2.5"),
        ];
        panels.push(Panel { image: frame(h, base, &o)?, caption: caption.into() });
    }
    Ok(compose("A partial eclipse: the sunflecks under the trees turn into crescents", &panels, 2))
}
