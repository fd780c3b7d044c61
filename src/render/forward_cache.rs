//! When the forward pass's outputs can stand for this frame's. On lavapipe the forward
//! pass is most of a still frame (the sun disk's filter on every pixel); a still view, with
//! nothing it reads changed, gets the same shaded frame, depth and linear depth, so it
//! keeps last frame's, as the shadow map is kept ([`super::shadow_cache`]). What changes
//! from frame to frame in a still view (the march's jitter, the temporal history) lives
//! in the techniques' own passes, which run every frame.

use crate::frame::FrameUniforms;
use crate::passes::forward::SurfaceFeatures;

/// What the forward pass's targets were drawn with: every uniform it reads (the frame's
/// whole block, animation time only while leaves sway), the pipelines' feature set, and
/// the generations of the shadow map texture and of the targets.
#[derive(Clone, Copy)]
pub struct ForwardCache {
    uniforms: FrameUniforms,
    features: SurfaceFeatures,
    shadow_generation: u64,
    target_generation: u64,
}

impl ForwardCache {
    /// The key of a frame drawn with these inputs.
    pub fn new(
        uniforms: &FrameUniforms,
        features: SurfaceFeatures,
        shadow_generation: u64,
        target_generation: u64,
    ) -> Self {
        let mut uniforms = *uniforms;
        // Time moves only swaying leaves (`time.y` is the wind): with still leaves the
        // same surfaces at another moment shade alike.
        if uniforms.time[1] == 0.0 {
            uniforms.time = [0.0; 4];
        }
        ForwardCache { uniforms, features, shadow_generation, target_generation }
    }

    /// Whether a frame with key `wanted`, whose shadow maps were all reused, may keep the
    /// targets this key drew.
    pub fn reusable(&self, wanted: &ForwardCache) -> bool {
        self.features == wanted.features
            && self.shadow_generation == wanted.shadow_generation
            && self.target_generation == wanted.target_generation
            && bytemuck::bytes_of(&self.uniforms) == bytemuck::bytes_of(&wanted.uniforms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(f: impl Fn(&mut FrameUniforms)) -> ForwardCache {
        let mut u: FrameUniforms = bytemuck::Zeroable::zeroed();
        f(&mut u);
        ForwardCache::new(&u, SurfaceFeatures::DEFAULT, 1, 1)
    }

    #[test]
    fn still_leaves_at_another_time_reuse_and_anything_else_redraws() {
        let still = key(|_| {});
        assert!(still.reusable(&key(|u| u.time[0] = 3.0)), "time alone, no wind");
        let swaying = key(|u| u.time = [1.0, 0.5, 0.0, 0.0]);
        assert!(!swaying.reusable(&key(|u| u.time = [1.1, 0.5, 0.0, 0.0])), "leaves moved");
        assert!(!still.reusable(&key(|u| u.camera_pos[0] = 1e-3)), "the camera moved");
        assert!(!still.reusable(&key(|u| u.shading[3] = 1.0)), "another debug view");
        let other =
            ForwardCache::new(&still.uniforms, SurfaceFeatures { lights: true, ..SurfaceFeatures::DEFAULT }, 1, 1);
        assert!(!still.reusable(&other), "other pipelines");
        assert!(!still.reusable(&ForwardCache::new(&still.uniforms, SurfaceFeatures::DEFAULT, 2, 1)), "a new map");
        assert!(!still.reusable(&ForwardCache::new(&still.uniforms, SurfaceFeatures::DEFAULT, 1, 2)), "new targets");
    }
}
