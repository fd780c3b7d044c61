//! The epipolar slice geometry in f64: the CPU reference of `shaders/epipolar_endpoints.wgsl`
//! and of the unwarp's slice lookup, written for clarity. Positions are NDC, y up.

use glam::{DMat4, DVec2, DVec3, DVec4};

/// The epipole: the sun's projection, clamped to ±100 so nearly parallel slices stay
/// finite; behind the camera it is the anti-solar point. Returns (NDC, sun in front).
pub fn epipole(view_proj: DMat4, to_sun: DVec3) -> (DVec2, bool) {
    let c: DVec4 = view_proj * to_sun.extend(0.0);
    let w = if c.w.abs() < 1e-9 { 1e-9_f64.copysign(c.w) } else { c.w };
    let mut p = DVec2::new(c.x, c.y) / w;
    let m = p.abs().max_element();
    if !p.is_finite() {
        p = DVec2::ZERO;
    } else if m > 100.0 {
        p *= 100.0 / m;
    }
    (p, c.w > 0.0)
}

/// The screen rectangle through the outermost pixel centres: |x| ≤ e.x, |y| ≤ e.y.
pub fn screen_extent(width: u32, height: u32) -> DVec2 {
    DVec2::ONE - DVec2::new(1.0 / width as f64, 1.0 / height as f64)
}

/// The screen boundary at perimeter position u ∈ [0, 1): left edge top to bottom,
/// bottom left to right, right bottom to top, top right to left.
pub fn exit_point(u: f64, e: DVec2) -> DVec2 {
    let edge = ((u * 4.0).floor() as u32).min(3);
    let f = (u * 4.0).fract();
    let lerp = |a: f64, b: f64| a + (b - a) * f;
    match edge {
        0 => DVec2::new(-e.x, lerp(e.y, -e.y)),
        1 => DVec2::new(lerp(-e.x, e.x), -e.y),
        2 => DVec2::new(e.x, lerp(-e.y, e.y)),
        _ => DVec2::new(lerp(e.x, -e.x), e.y),
    }
}

/// Where the segment a + d·t, t ∈ [0, 1], enters and leaves |x| ≤ e.
pub fn clip_segment(a: DVec2, d: DVec2, e: DVec2) -> (f64, f64) {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        if d[k].abs() < 1e-12 {
            if a[k].abs() > e[k] {
                return (1.0, 0.0);
            }
        } else {
            let (ta, tb) = ((-e[k] - a[k]) / d[k], (e[k] - a[k]) / d[k]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    (t0, t1)
}

/// One slice's entry and far end (its exit, pushed out to one pixel per sample when
/// shorter), or `None` for an invalid slice.
pub fn slice_ends(
    i: u32,
    slices: u32,
    samples: u32,
    epipole: DVec2,
    width: u32,
    height: u32,
) -> Option<(DVec2, DVec2)> {
    let e = screen_extent(width, height);
    let exit = exit_point(i as f64 / slices as f64, e);
    let inside = epipole.x.abs() <= e.x + 1e-5 && epipole.y.abs() <= e.y + 1e-5;
    let entry = if inside {
        epipole
    } else {
        let d = exit - epipole;
        let (t0, t1) = clip_segment(epipole, d, e);
        if t0 > t1 || t0 > 1.0 - 1e-4 {
            return None;
        }
        epipole + d * t0
    };
    let size = DVec2::new(width as f64, height as f64);
    let length_px = ((exit - entry) * 0.5 * size).length();
    if length_px < 1e-3 {
        return None;
    }
    let far = if length_px < samples as f64 { entry + (exit - entry) * (samples as f64 / length_px) } else { exit };
    Some((entry, far))
}

/// The perimeter position (0..1) where the line from the epipole through `q` leaves the
/// screen: which slices a pixel lies between (slice u·N and the next).
pub fn perimeter(epipole: DVec2, q: DVec2, e: DVec2) -> f64 {
    let mut d = q - epipole;
    if d.length_squared() < 1e-14 {
        d = DVec2::new(0.0, -1.0);
    }
    let t = |k: usize| if d[k] > 0.0 { (e[k] - epipole[k]) / d[k] } else { (-e[k] - epipole[k]) / d[k] };
    let (tx, ty) = (t(0), t(1));
    let use_x = d.x.abs() > 1e-12 && (d.y.abs() <= 1e-12 || tx <= ty);
    let x = epipole + d * if use_x { tx } else { ty };
    let u = match (use_x, d.x < 0.0, d.y < 0.0) {
        (true, true, _) => (e.y - x.y) / (2.0 * e.y),
        (true, false, _) => 2.0 + (x.y + e.y) / (2.0 * e.y),
        (false, _, true) => 1.0 + (x.x + e.x) / (2.0 * e.x),
        (false, _, false) => 3.0 + (e.x - x.x) / (2.0 * e.x),
    };
    u / 4.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sun_on_screen_starts_every_slice_and_the_perimeter_walk_closes() {
        let e = screen_extent(320, 180);
        for i in 0..64 {
            let (entry, exit) = slice_ends(i, 64, 16, DVec2::new(0.2, 0.1), 320, 180).expect("valid");
            assert!((entry - DVec2::new(0.2, 0.1)).length() < 1e-12);
            // The exit lies on the boundary, and the perimeter lookup finds it again.
            let on_edge = (exit.x.abs() - e.x).abs() < 1e-9 || (exit.y.abs() - e.y).abs() < 1e-9;
            assert!(on_edge, "{i}: {exit}");
            let u = perimeter(entry, exit, e);
            assert!((u - i as f64 / 64.0).abs() < 1e-9 || (i == 0 && (u - 1.0).abs() < 1e-9), "{i}: {u}");
        }
    }

    #[test]
    fn a_sun_beyond_an_edge_invalidates_the_slices_on_that_edge() {
        // Far left of the screen: slices exiting on the left edge cannot be reached.
        let epipole = DVec2::new(-3.0, 0.0);
        for i in 0..16 {
            let ends = slice_ends(i, 64, 16, epipole, 320, 180);
            assert!(ends.is_none(), "left-edge slice {i} should be invalid");
        }
        let valid = (0..64).filter(|&i| slice_ends(i, 64, 16, epipole, 320, 180).is_some()).count();
        assert!(valid >= 40, "{valid} slices");
    }

    #[test]
    fn the_epipole_is_finite_for_any_sun_and_anti_solar_behind() {
        let view_proj = glam::camera::rh::proj::directx::perspective(1.0f32, 1.6, 0.1, 100.0).as_dmat4();
        let (ahead, front) = epipole(view_proj, DVec3::new(0.0, 0.0, -1.0));
        assert!(front && ahead.length() < 1e-9);
        let (behind, front) = epipole(view_proj, DVec3::new(0.1, 0.0, 1.0).normalize());
        assert!(!front && behind.x < 0.0, "the anti-solar point mirrors the sun: {behind}");
        let (side, _) = epipole(view_proj, DVec3::X);
        assert!(side.is_finite() && side.abs().max_element() <= 100.0 + 1e-9);
    }
}
