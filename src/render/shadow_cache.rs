//! When the sun's shadow map must be redrawn. It is half of the base frame (20,800
//! alpha-tested leaf cards at 2048²), and most frames change nothing it depends on: the
//! sun, the scene and shadow settings (both replace the map), the wind's time while
//! the wind blows, and the fitted frustum. The fit follows the camera, so a frame reuses
//! the last map, and its frustum, while no point of the scene would move by a texel. Each
//! cascade is its own layer with its own fit: a frame redraws only the cascades whose fit
//! moved (a near cascade moves with every step, a far one seldom).

use crate::frame::{ShadowCascades, ShadowFrustum, MAX_CASCADES};
use crate::scene::Aabb;
use glam::Vec3;

/// What the layers of the shadow texture were drawn with.
#[derive(Clone, Copy, Debug)]
pub struct ShadowCache {
    frusta: [ShadowFrustum; MAX_CASCADES],
    count: usize,
    generation: u64,
    /// Animation time and wind strength, while wind sways the leaves
    /// ([`crate::frame::swaying_leaves`]).
    swaying_at: Option<[f32; 2]>,
}

impl ShadowCache {
    /// The layers drawn for `cascades`, `generation` and this animation state.
    pub fn new(cascades: &ShadowCascades, generation: u64, time_s: f32, wind: f32) -> Self {
        let swaying_at = crate::frame::swaying_leaves(time_s, wind);
        ShadowCache { frusta: cascades.frusta, count: cascades.count, generation, swaying_at }
    }

    /// Per cascade, the frustum of its cached layer if a frame with `wanted` (and this
    /// generation and animation state) may reuse it: the same map texture and cascade
    /// count, still leaves or the same time, and no corner of `bounds` moved by a texel
    /// or more in that layer.
    pub fn reusable(
        &self,
        wanted: &ShadowCascades,
        generation: u64,
        time_s: f32,
        wind: f32,
        bounds: &Aabb,
        resolution: u32,
    ) -> [Option<ShadowFrustum>; MAX_CASCADES] {
        let same_leaves = self.swaying_at == crate::frame::swaying_leaves(time_s, wind);
        let same = self.generation == generation && same_leaves && self.count == wanted.count;
        std::array::from_fn(|c| {
            let (old, new) = (&self.frusta[c], &wanted.frusta[c]);
            (same && c < self.count && texels_moved(old, new, bounds, resolution) < 1.0).then_some(*old)
        })
    }
}

/// How far, in shadow-map texels, any corner of `bounds` moves in the map (across the
/// light or in depth) between two frusta.
pub fn texels_moved(a: &ShadowFrustum, b: &ShadowFrustum, bounds: &Aabb, resolution: u32) -> f32 {
    let half = resolution as f32 * 0.5;
    let depth_texels = a.depth_range / a.texel_size.max(1e-9);
    let corners = if bounds.is_empty() { [Vec3::ZERO; 8] } else { bounds.corners() };
    corners
        .iter()
        .map(|&p| {
            let (pa, pb) = (a.view_proj.project_point3(p), b.view_proj.project_point3(p));
            let d = (pa - pb).abs();
            (d.x * half).max(d.y * half).max(d.z * depth_texels)
        })
        .fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frustum(shift: f32) -> ShadowFrustum {
        let m = glam::camera::rh::proj::directx::orthographic(-10.0 + shift, 10.0 + shift, -10.0, 10.0, 0.0, 50.0);
        ShadowFrustum { view_proj: m, texel_size: 20.0 / 1000.0, depth_range: 50.0, caster_top: 0.0, depth_sign: 1.0 }
    }

    fn one(shift: f32) -> ShadowCascades {
        ShadowCascades::single(frustum(shift), 50.0)
    }

    #[test]
    fn a_sub_texel_fit_change_reuses_the_map_and_a_texel_redraws_it() {
        let bounds = Aabb { min: Vec3::splat(-5.0), max: Vec3::splat(5.0) };
        let cache = ShadowCache::new(&one(0.0), 3, 0.0, 0.0);
        let kept =
            |c: &ShadowCache, s: f32, g: u64, t: f32, w: f32| c.reusable(&one(s), g, t, w, &bounds, 1000)[0].is_some();
        // 1000 texels over 20 m: 2 cm per texel.
        assert!(kept(&cache, 0.01, 3, 9.0, 0.0));
        assert!(!kept(&cache, 0.03, 3, 9.0, 0.0));
        assert!(!kept(&cache, 0.0, 4, 0.0, 0.0), "a new map texture");
        let swaying = ShadowCache::new(&one(0.0), 3, 1.0, 1.0);
        assert!(kept(&swaying, 0.0, 3, 1.0, 1.0));
        assert!(!kept(&swaying, 0.0, 3, 1.1, 1.0), "the leaves moved");
    }

    #[test]
    fn each_cascade_is_kept_or_redrawn_on_its_own() {
        let bounds = Aabb { min: Vec3::splat(-5.0), max: Vec3::splat(5.0) };
        let mut drawn = one(0.0);
        drawn.count = 3;
        let cache = ShadowCache::new(&drawn, 1, 0.0, 0.0);
        let mut wanted = drawn;
        wanted.frusta[1] = frustum(0.05);
        let kept = cache.reusable(&wanted, 1, 0.0, 0.0, &bounds, 1000).map(|f| f.is_some());
        assert_eq!(kept, [true, false, true, false], "the moved cascade alone is redrawn; none past the count");
        wanted.count = 2;
        assert!(cache.reusable(&wanted, 1, 0.0, 0.0, &bounds, 1000).iter().all(Option::is_none), "a new count");
    }
}
