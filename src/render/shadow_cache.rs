//! When the sun's shadow map must be redrawn. It is half of the base frame (20,800
//! alpha-tested leaf cards at 2048²), and most frames change nothing it depends on: the
//! sun, the scene and shadow settings (both replace the map), the wind's time while
//! the wind blows, and the fitted frustum. The fit follows the camera, so a frame reuses
//! the last map, and its frustum, while no point of the scene would move by a texel.

use crate::frame::ShadowFrustum;
use crate::scene::Aabb;
use glam::Vec3;

/// What the map in the shadow texture was drawn with.
#[derive(Clone, Copy, Debug)]
pub struct ShadowCache {
    frustum: ShadowFrustum,
    generation: u64,
    /// Animation time and wind strength, while wind sways the leaves
    /// ([`crate::frame::swaying_leaves`]).
    swaying_at: Option<[f32; 2]>,
}

impl ShadowCache {
    /// The map drawn for `frustum`, `generation` and this animation state.
    pub fn new(frustum: ShadowFrustum, generation: u64, time_s: f32, wind: f32) -> Self {
        ShadowCache { frustum, generation, swaying_at: crate::frame::swaying_leaves(time_s, wind) }
    }

    /// The frustum of the cached map, if a frame with `wanted` (and this generation and
    /// animation state) may reuse it: the same map texture, still leaves or the same
    /// time, and no corner of `bounds` moved by a texel or more in the map.
    pub fn reusable(
        &self,
        wanted: &ShadowFrustum,
        generation: u64,
        time_s: f32,
        wind: f32,
        bounds: &Aabb,
        resolution: u32,
    ) -> Option<ShadowFrustum> {
        let same_leaves = self.swaying_at == crate::frame::swaying_leaves(time_s, wind);
        let same = self.generation == generation && same_leaves;
        (same && texels_moved(&self.frustum, wanted, bounds, resolution) < 1.0).then_some(self.frustum)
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

    #[test]
    fn a_sub_texel_fit_change_reuses_the_map_and_a_texel_redraws_it() {
        let bounds = Aabb { min: Vec3::splat(-5.0), max: Vec3::splat(5.0) };
        let cache = ShadowCache::new(frustum(0.0), 3, 0.0, 0.0);
        // 1000 texels over 20 m: 2 cm per texel.
        assert!(cache.reusable(&frustum(0.01), 3, 9.0, 0.0, &bounds, 1000).is_some());
        assert!(cache.reusable(&frustum(0.03), 3, 9.0, 0.0, &bounds, 1000).is_none());
        assert!(cache.reusable(&frustum(0.0), 4, 0.0, 0.0, &bounds, 1000).is_none(), "a new map texture");
        let swaying = ShadowCache::new(frustum(0.0), 3, 1.0, 1.0);
        assert!(swaying.reusable(&frustum(0.0), 3, 1.0, 1.0, &bounds, 1000).is_some());
        assert!(swaying.reusable(&frustum(0.0), 3, 1.1, 1.0, &bounds, 1000).is_none(), "the leaves moved");
    }
}
