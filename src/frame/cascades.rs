//! Cascaded sun shadows: the view out to `shadow.max_distance` split into up to
//! [`MAX_CASCADES`] slices by the practical split scheme, each with its own orthographic
//! frustum and a `shadow.resolution`² layer of one map array. Every cascade keeps the
//! casters' whole range along the light (a canopy above a near slice still casts into
//! it), so all cascades share the light's rotation and depth mapping and differ only in
//! their window across the light: a reader steps through cascade 0's map space and moves
//! into cascade c's by a per-axis scale and offset ([`CascadeUniform`]).
//!
//! The shader half lives in shaders/common.wgsl (`cascade_at`, `to_cascade`); this file is
//! its reference: [`ShadowCascades::cascade_at`] is the selection the GPU makes.

use super::ShadowFrustum;
use crate::scene::{Aabb, Camera};
use glam::{Mat4, Vec3, Vec4};

/// The most cascades a frame holds (the top of `shadow.cascades`' range).
pub const MAX_CASCADES: usize = 4;

/// One cascade as shaders read it; mirrors `struct Cascade` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CascadeUniform {
    /// xyz: scale from cascade 0's map space (uv with v down, depth) into this cascade's;
    /// w: the bias scale, this cascade's texel over cascade 0's times the depth scale, so
    /// a bias of so many texels stays so many of this cascade's texels.
    pub scale: [f32; 4],
    /// xyz: offset after the scale; w: the view depth (m along the camera's forward axis)
    /// where this cascade ends.
    pub offset: [f32; 4],
    /// x: the map's width and y: its height (m); z: a texel's size (m); w: the view
    /// depth where this cascade's band into the next begins (m; its end when it has none).
    pub size: [f32; 4],
}

/// A stretch of the view, in view depth (m along the camera's forward axis), to fit a
/// cascade to.
#[derive(Clone, Copy, Debug)]
pub struct ViewSlice {
    /// Where it starts; 0 takes in the eye and the stretch before the near plane.
    pub from: f32,
    /// Where it ends.
    pub to: f32,
    /// Round the window's extents up to a coarse step (an eighth to a sixteenth of
    /// itself), so that while the camera pans the window keeps its size, its texels stay
    /// on one grid and shadow edges do not shimmer. The single map keeps its tight fit.
    pub quantize: bool,
}

/// The sun's cascades for one frame, nearest first.
#[derive(Clone, Copy, Debug)]
pub struct ShadowCascades {
    /// Each cascade's frustum; the first `count` are in use, the rest repeat the last.
    pub frusta: [ShadowFrustum; MAX_CASCADES],
    /// The view depth (m) where each cascade ends; the last ends at `max_distance`.
    pub far: [f32; MAX_CASCADES],
    /// Cascades in use, 1 to [`MAX_CASCADES`].
    pub count: usize,
    /// The band at each split, as a fraction of the nearer cascade's depth span.
    pub blend: f32,
}

impl ShadowCascades {
    /// One map over the whole view, ending at `far`: the single map, or an application's.
    pub fn single(frustum: ShadowFrustum, far: f32) -> Self {
        ShadowCascades { frusta: [frustum; MAX_CASCADES], far: [far; MAX_CASCADES], count: 1, blend: 0.0 }
    }

    /// Komorebi's own cascades for this camera and sun: `shadow.cascades` slices split by
    /// `shadow.split_lambda`, each fitted by [`fit_slice`] from the start of the band
    /// before it to its end. One cascade is exactly [`super::fit_shadow`].
    pub fn fit(
        camera: &Camera,
        to_sun: Vec3,
        bounds: &Aabb,
        casters: &Aabb,
        settings: &crate::settings::ShadowSettings,
    ) -> Self {
        let count = (settings.cascades as usize).clamp(1, MAX_CASCADES);
        if count == 1 {
            let far = settings.max_distance.min(camera.far);
            return Self::single(super::fit_shadow(camera, to_sun, bounds, casters, settings), far);
        }
        let ends = split_distances(camera.near, settings.max_distance.min(camera.far), count, settings.split_lambda);
        let blend = settings.cascade_blend;
        let fit = |i: usize| {
            let from =
                if i == 0 { 0.0 } else { band_start(ends[i - 1], if i >= 2 { ends[i - 2] } else { 0.0 }, blend) };
            fit_slice(
                camera,
                to_sun,
                bounds,
                casters,
                settings.resolution,
                ViewSlice { from, to: ends[i], quantize: true },
            )
        };
        let mut frusta = [fit(0); MAX_CASCADES];
        for c in 1..MAX_CASCADES {
            frusta[c] = if c < count { fit(c) } else { frusta[count - 1] };
        }
        let far = std::array::from_fn(|c| ends[c.min(count - 1)]);
        ShadowCascades { frusta, far, count, blend }
    }

    /// The nearest cascade: the single map when there is one.
    pub fn first(&self) -> &ShadowFrustum {
        &self.frusta[0]
    }

    /// The cascades in use.
    pub fn used(&self) -> &[ShadowFrustum] {
        &self.frusta[..self.count]
    }

    /// The cascade a point at view depth `depth` (m) reads, and the weight of the next
    /// one across the band at its far end (0 outside it): the selection shaders make.
    pub fn cascade_at(&self, depth: f32) -> (usize, f32) {
        let last = self.count - 1;
        let i = (0..last).find(|&i| depth < self.far[i]).unwrap_or(last);
        if i == last {
            return (i, 0.0);
        }
        let start = band_start(self.far[i], if i == 0 { 0.0 } else { self.far[i - 1] }, self.blend);
        let w = ((depth - start) / (self.far[i] - start).max(1e-6)).clamp(0.0, 1.0);
        (i, if self.far[i] > start { w } else { 0.0 })
    }

    /// Each cascade as shaders read it, relative to cascade 0 (whose entry is the
    /// identity, so one cascade reads exactly as the single map did).
    pub fn uniforms(&self) -> [CascadeUniform; MAX_CASCADES] {
        let first = self.first();
        let to_first = first.view_proj.inverse();
        std::array::from_fn(|c| {
            let f = &self.frusta[c];
            let (w, h) = (f.axis(0).w, f.axis(1).w);
            let previous = if c == 0 { 0.0 } else { self.far[c - 1] };
            let band = if c + 1 < self.count { band_start(self.far[c], previous, self.blend) } else { self.far[c] };
            let size = [w, h, f.texel_size, band];
            if c == 0 {
                return CascadeUniform { scale: [1.0; 4], offset: [0.0, 0.0, 0.0, self.far[0]], size };
            }
            // Cascade 0's NDC to this one's: a diagonal affine map (same rotation).
            let r = f.view_proj * to_first;
            let (a, b) = (Vec3::new(r.x_axis.x, r.y_axis.y, r.z_axis.z), r.w_axis.truncate());
            // uv = (x/2 + 1/2, 1/2 − y/2) on both sides.
            let offset = Vec3::new(0.5 * (b.x - a.x + 1.0), 0.5 * (1.0 - a.y - b.y), b.z);
            let bias = f.texel_size / first.texel_size.max(1e-12) * a.z;
            CascadeUniform { scale: a.extend(bias).to_array(), offset: offset.extend(self.far[c]).to_array(), size }
        })
    }

    /// Whether cascade `c`'s frustum differs from cascade 0's only by its window across
    /// the light (and a depth scale and offset): the form [`CascadeUniform`] can express.
    pub fn shares_rotation(&self, c: usize) -> bool {
        let r = self.frusta[c].view_proj * self.frusta[0].view_proj.inverse();
        let off = [r.x_axis.y, r.x_axis.z, r.y_axis.x, r.y_axis.z, r.z_axis.x, r.z_axis.y];
        let diag = Vec3::new(r.x_axis.x, r.y_axis.y, r.z_axis.z);
        let tol = 1e-3 * diag.abs().max_element().max(1.0);
        off.iter().all(|v| v.abs() <= tol) && r.w_axis.w.is_finite()
    }
}

/// Where the band at the end of a cascade spanning `previous`..`end` begins.
fn band_start(end: f32, previous: f32, blend: f32) -> f32 {
    end - blend * (end - previous)
}

/// The view depths where `count` cascades end, from `near` to `far`: the practical split
/// scheme, `lambda` of the logarithmic split plus 1 − `lambda` of the uniform one.
pub fn split_distances(near: f32, far: f32, count: usize, lambda: f32) -> [f32; MAX_CASCADES] {
    let near = near.clamp(1e-3, far * 0.5);
    std::array::from_fn(|i| {
        let t = ((i + 1).min(count)) as f32 / count as f32;
        let log = near * (far / near).powf(t);
        let uniform = near + (far - near) * t;
        if i + 1 >= count {
            far
        } else {
            lambda * log + (1.0 - lambda) * uniform
        }
    })
}

/// Fits the sun's orthographic frustum to the camera's view over `slice`, clipped to the
/// scene, with depth covering every caster. Across the light, only the casters' footprint
/// can hold shadow, so the window is clipped to it too: on the avenue that is a strip a
/// few tens of metres wide instead of the whole view. The window is snapped to whole
/// texels so shadows do not shimmer as the camera moves.
pub fn fit_slice(
    camera: &Camera,
    to_sun: Vec3,
    bounds: &Aabb,
    casters: &Aabb,
    resolution: u32,
    slice: ViewSlice,
) -> ShadowFrustum {
    let up = if to_sun.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let light_view = glam::camera::rh::view::look_to_mat4(Vec3::ZERO, -to_sun, up);
    let view = view_slice_bounds(camera, slice.from, slice.to);
    let clipped = Aabb { min: view.min.max(bounds.min), max: view.max.min(bounds.max) };
    let region = if clipped.is_empty() { *bounds } else { clipped };
    let (mut lo, mut hi) = light_box(&light_view, &region);
    if slice.quantize && !clipped.is_empty() {
        // A cascade: also within the slice's own corners in light space. The box of the
        // world-space box of them is up to twice as wide, and a cascade's point is its
        // small texels. (The single map keeps its fit.)
        let (vlo, vhi) = slice_light_box(camera, &light_view, slice.from, slice.to);
        let (tlo, thi) = (lo.max(vlo), hi.min(vhi));
        if tlo.x < thi.x && tlo.y < thi.y {
            (lo, hi) = (tlo, thi);
        }
    }
    if !casters.is_empty() {
        let (clo, chi) = light_box(&light_view, casters);
        let (nlo, nhi) = (lo.max(clo), hi.min(chi));
        if nlo.x < nhi.x && nlo.y < nhi.y {
            (lo, hi) = (nlo, nhi);
        }
    }
    let (zlo, zhi) = {
        let (l, h) = light_box(&light_view, bounds);
        (l.z, h.z)
    };
    // Independent x and y extents: a low sun squeezes the view into a thin band of
    // light space, and a square window would waste most of the map on it.
    let steady = |e: f32| if slice.quantize { quantize_up(e) } else { e };
    let ex = steady((hi.x - lo.x).max(1.0));
    let ey = steady((hi.y - lo.y).max(1.0));
    let (tx, ty) = (ex / resolution as f32, ey / resolution as f32);
    let snap = |v: f32, t: f32| (v / t).floor() * t;
    let (left, bottom) = (snap(lo.x, tx), snap(lo.y, ty));
    let (right, top) = (left + ex + tx, bottom + ey + ty);
    let texel = ((right - left) / resolution as f32).max((top - bottom) / resolution as f32);
    // Looking down -z: near/far are distances, with a margin so nothing clips.
    let (near, far) = (-zhi - 1.0, -zlo + 1.0);
    let proj = glam::camera::rh::proj::directx::orthographic(left, right, bottom, top, near, far);
    let caster_top = if casters.is_empty() {
        0.0
    } else {
        let top = casters.corners().iter().map(|c| light_view.transform_point3(*c).z).fold(f32::NEG_INFINITY, f32::max);
        ((-top - near) / (far - near)).clamp(0.0, 1.0)
    };
    ShadowFrustum {
        view_proj: proj * light_view,
        texel_size: texel,
        depth_range: far - near,
        caster_top,
        depth_sign: 1.0,
    }
}

/// The box in light space around the view's slice from view depth `from` to `to`: its
/// eight corners, or from 0 the eye and the near and far planes' corners.
fn slice_light_box(camera: &Camera, light_view: &Mat4, from: f32, to: f32) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in slice_corners(camera, from, to) {
        let q = light_view.transform_point3(p);
        lo = lo.min(q);
        hi = hi.max(q);
    }
    (lo, hi)
}

/// The view slice's corners (world space): from 0, the eye and the near plane's.
fn slice_corners(camera: &Camera, from: f32, to: f32) -> impl Iterator<Item = Vec3> {
    let inv = camera.view_proj().inverse();
    let depth_at = |d: f32| camera.project(camera.position + camera.forward() * d).map_or(0.0, |p| p.1);
    let near = if from <= 0.0 { 1.0 } else { depth_at(from) };
    let far = depth_at(to);
    let eye = (from <= 0.0).then_some(camera.position);
    let corners = [near, far].into_iter().flat_map(move |z| {
        [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)].map(|(x, y)| {
            let p = inv * Vec4::new(x, y, z, 1.0);
            p.truncate() / p.w
        })
    });
    eye.into_iter().chain(corners)
}

/// The box in light space around `b`'s corners.
fn light_box(light_view: &Mat4, b: &Aabb) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for c in b.corners() {
        let p = light_view.transform_point3(c);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

/// `e` rounded up to a step of 2^(⌊log₂ e⌋ − 3): within an eighth of itself.
fn quantize_up(e: f32) -> f32 {
    let step = 2f32.powi(e.log2().floor() as i32 - 3);
    (e / step).ceil() * step
}

/// The box around the view from view depth `from` to `to`. From 0 it takes in the eye:
/// rays start there, and the stretch before the near plane must be in the shadow map
/// too, or it reads as lit (a narrow view under an overhead sun showed it).
fn view_slice_bounds(camera: &Camera, from: f32, to: f32) -> Aabb {
    slice_corners(camera, from, to).fold(Aabb::EMPTY, |b, p| b.grow(p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    fn avenue(overrides: &[&str]) -> (Camera, Vec3, Aabb, Aabb, crate::settings::ShadowSettings) {
        let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
        let s = Settings::load(None, &overrides).expect("valid overrides");
        let scene = crate::scene::Scene::build(&s.scene).expect("the avenue builds");
        let camera = Camera::from_settings(&s.camera, 320, 180);
        let to_sun = crate::scene::Sun::from_settings(&s.sun).direction();
        (camera, to_sun, scene.bounds, scene.casters, s.shadow)
    }

    #[test]
    fn one_cascade_is_the_single_map_and_reads_through_the_identity() {
        let (camera, to_sun, bounds, casters, shadow) = avenue(&[]);
        let single = super::super::fit_shadow(&camera, to_sun, &bounds, &casters, &shadow);
        let c = ShadowCascades::fit(&camera, to_sun, &bounds, &casters, &shadow);
        assert_eq!(c.count, 1);
        assert_eq!(c.first().view_proj, single.view_proj);
        assert_eq!(c.first().texel_size, single.texel_size);
        let u = c.uniforms()[0];
        assert_eq!((u.scale, &u.offset[..3]), ([1.0; 4], &[0.0; 3][..]));
        assert_eq!(c.cascade_at(1e9), (0, 0.0), "one cascade has no band");
    }

    #[test]
    fn splits_run_from_uniform_to_logarithmic_and_end_at_max_distance() {
        let uniform = split_distances(1.0, 101.0, 4, 0.0);
        assert_eq!(uniform, [26.0, 51.0, 76.0, 101.0]);
        let log = split_distances(1.0, 10_000.0, 4, 1.0);
        for (d, want) in log.iter().zip([10.0, 100.0, 1000.0, 10_000.0]) {
            assert!((d / want - 1.0).abs() < 1e-4, "{log:?}");
        }
        let practical = split_distances(0.1, 70.0, 3, 0.75);
        assert!(practical.windows(2).all(|w| w[0] < w[1]) || practical[2] == 70.0, "{practical:?}");
        assert_eq!(practical[2], 70.0);
    }

    #[test]
    fn each_cascade_covers_its_slice_and_nearer_ones_have_finer_texels() {
        let (camera, to_sun, bounds, casters, shadow) = avenue(&["shadow.cascades=4"]);
        let c = ShadowCascades::fit(&camera, to_sun, &bounds, &casters, &shadow);
        assert_eq!(c.count, 4);
        let texels = c.frusta.map(|f| f.texel_size);
        assert!(texels.windows(2).all(|w| w[0] <= w[1]) && texels[0] < texels[3], "{texels:?}");
        let single = super::super::fit_shadow(&camera, to_sun, &bounds, &casters, &shadow).texel_size;
        assert!(texels[0] < 0.5 * single, "the nearest cascade {} against the single map's {single}", texels[0]);
        // Points of the view that lie on the casters' footprint: in every cascade that
        // reads them (the band's too), they are inside the map.
        let mut checked = 0;
        for k in 0..400 {
            let uv = glam::Vec2::new((k % 20) as f32 / 19.0, (k / 20) as f32 / 19.0);
            for d in [0.5f32, 3.0, 6.0, 9.5, 12.0, 20.0, 40.0, 69.0] {
                let p = camera.position + camera.ray_dir(uv) * d;
                let inside_casters = (p.cmpge(casters.min) & p.cmple(casters.max)).all();
                if !inside_casters || !(p.cmpge(bounds.min) & p.cmple(bounds.max)).all() {
                    continue;
                }
                let (i, w) = c.cascade_at(d);
                for j in [i, (i + 1).min(3)].into_iter().take(if w > 0.0 { 2 } else { 1 }) {
                    let q = c.frusta[j].view_proj.project_point3(p);
                    assert!(
                        q.x.abs() <= 1.0 && q.y.abs() <= 1.0 && (0.0..=1.0).contains(&q.z),
                        "{d} m in cascade {j}: {q}"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked > 500, "{checked}");
    }

    #[test]
    fn the_band_weight_rises_from_zero_to_one_before_each_split() {
        let (camera, to_sun, bounds, casters, shadow) = avenue(&["shadow.cascades=3", "shadow.cascade_blend=0.2"]);
        let c = ShadowCascades::fit(&camera, to_sun, &bounds, &casters, &shadow);
        let split = c.far[0];
        let start = split - 0.2 * split;
        assert_eq!(c.cascade_at(start - 0.01), (0, 0.0));
        let (i, w) = c.cascade_at(0.5 * (start + split));
        assert!(i == 0 && (w - 0.5).abs() < 1e-3, "{w}");
        assert_eq!(c.cascade_at(split + 0.01).0, 1);
        assert_eq!(c.cascade_at(1e9), (2, 0.0), "past the last split the last cascade, no band");
        let u = c.uniforms();
        assert_eq!((u[0].size[3], u[0].offset[3]), (start, split), "the shader's band is the reference's");
    }

    #[test]
    fn a_cascade_maps_from_cascade_zero_as_its_own_matrix_does() {
        let (camera, to_sun, bounds, casters, shadow) = avenue(&["shadow.cascades=4"]);
        let c = ShadowCascades::fit(&camera, to_sun, &bounds, &casters, &shadow);
        let u = c.uniforms();
        let uv = |m: Mat4, p: Vec3| {
            let q = m.project_point3(p);
            Vec3::new(0.5 * q.x + 0.5, 0.5 - 0.5 * q.y, q.z)
        };
        for p in [Vec3::new(0.5, 0.2, 3.0), Vec3::new(-2.0, 4.0, 20.0), Vec3::new(1.0, 7.0, 50.0)] {
            let l0 = uv(c.frusta[0].view_proj, p);
            for (k, uk) in u.iter().enumerate().skip(1) {
                assert!(c.shares_rotation(k));
                let via = l0 * Vec3::from_slice(&uk.scale[..3]) + Vec3::from_slice(&uk.offset[..3]);
                let direct = uv(c.frusta[k].view_proj, p);
                assert!((via - direct).abs().max_element() < 1e-4, "cascade {k}: {via} vs {direct}");
            }
        }
    }

    #[test]
    fn a_slow_pan_keeps_each_cascades_texel_size() {
        let (mut camera, to_sun, bounds, casters, shadow) = avenue(&["shadow.cascades=4"]);
        let target = camera.position + camera.forward() * 10.0;
        let fit = |cam: &Camera| ShadowCascades::fit(cam, to_sun, &bounds, &casters, &shadow);
        let first = fit(&camera);
        let mut same = 0;
        for step in 1..=40 {
            let p = camera.position + Vec3::X * 0.01;
            camera = Camera::look_at(
                p,
                target + Vec3::X * 0.01 * step as f32,
                camera.fov_y_rad,
                camera.aspect,
                camera.near,
                camera.far,
            );
            let now = fit(&camera);
            same += (0..4).filter(|&i| now.frusta[i].texel_size == first.frusta[i].texel_size).count();
        }
        assert!(same >= 150, "{same} of 160 cascade fits kept their texel size over a 40 cm pan");
    }
}
