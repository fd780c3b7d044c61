//! Bevy's view, sun and shadow cascades as Komorebi's library inputs: plain functions on
//! the values Bevy extracts, so they are tested without a device.
//!
//! Bevy builds with glam 0.33 and Komorebi with 0.34: matrices cross by their 16 floats.

use bevy::math as bm;
use komorebi::{CameraInput, CascadeInput, DepthConvention, SunInput};

/// What keeps a Bevy view from becoming Komorebi's inputs; each says what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A projection other than Bevy's perspective one.
    #[error("the camera's projection is not Bevy's perspective projection (infinite reversed Z): Komorebi's shafts need a `Projection::Perspective` camera")]
    Projection,
    /// A camera matrix with NaN or infinity.
    #[error("the camera's matrices are not finite")]
    NotFinite,
    /// More cascades than Komorebi reads.
    #[error("the sun has {count} shadow cascades; Komorebi reads at most {max}: lower `CascadeShadowConfigBuilder::num_cascades`")]
    Cascades { count: usize, max: usize },
    /// The sky distance is not a positive finite number of metres.
    #[error("sky_distance_m = {0}: it must be finite and greater than the camera's near plane")]
    SkyDistance(f32),
}

/// A Bevy (glam 0.33) matrix as Komorebi's (glam 0.34).
pub fn mat4(m: bm::Mat4) -> glam::Mat4 {
    glam::Mat4::from_cols_array(&m.to_cols_array())
}

/// A Bevy (glam 0.33) vector as Komorebi's (glam 0.34).
pub fn vec3(v: bm::Vec3) -> glam::Vec3 {
    glam::Vec3::from_array(v.to_array())
}

/// The camera from `ExtractedView`'s `clip_from_view` and `world_from_view`. Bevy's
/// perspective projection is infinite reversed Z with the near plane at
/// `clip_from_view.w_axis.z`; there is no far plane, so sky pixels (and anything
/// farther) are taken to lie at `sky_distance_m`.
pub fn camera(
    clip_from_view: bm::Mat4,
    world_from_view: bm::Mat4,
    sky_distance_m: f32,
) -> Result<CameraInput, InputError> {
    let projection = mat4(clip_from_view);
    let view = mat4(world_from_view).inverse();
    if !(projection.is_finite() && view.is_finite()) {
        return Err(InputError::NotFinite);
    }
    // The infinite reversed form: clip z = near, clip w = −z_view.
    let infinite = projection.z_axis == glam::Vec4::new(0.0, 0.0, 0.0, -1.0)
        && projection.w_axis.x == 0.0
        && projection.w_axis.y == 0.0
        && projection.w_axis.w == 0.0;
    let near = projection.w_axis.z;
    if !infinite || near <= 0.0 {
        return Err(InputError::Projection);
    }
    if !(sky_distance_m.is_finite() && sky_distance_m > near) {
        return Err(InputError::SkyDistance(sky_distance_m));
    }
    Ok(CameraInput { view, projection, near, far: sky_distance_m, depth: DepthConvention::ReversedInfinite })
}

/// The sun of an `ExtractedDirectionalLight`: toward it is the light's `transform.back()`
/// (a directional light shines along its forward axis); its illuminance is
/// `color × illuminance` in lux, times the camera's exposure, so that it is in the units
/// of Bevy's pre-exposed HDR frame (a white Lambertian surface facing it shows E/π).
pub fn sun(back: bm::Vec3, color: bm::Vec3, illuminance_lux: f32, exposure: f32) -> SunInput {
    let direction = vec3(back).normalize_or(glam::Vec3::Y);
    SunInput { direction, illuminance: vec3(color) * illuminance_lux * exposure }
}

/// The cascades after the first, as Komorebi reads them, from the light's
/// `clip_from_world` matrices and `CascadeShadowConfig::bounds`, written into `out`
/// (kept by the caller, so a frame allocates nothing). Returns the first cascade's matrix.
pub fn cascades(
    mut clip_from_world: impl ExactSizeIterator<Item = bm::Mat4>,
    bounds: &[f32],
    out: &mut Vec<CascadeInput>,
) -> Result<glam::Mat4, InputError> {
    let (count, max) = (clip_from_world.len(), komorebi::frame::MAX_CASCADES);
    let first = clip_from_world.next().filter(|_| count <= max).ok_or(InputError::Cascades { count, max })?;
    out.clear();
    out.extend(clip_from_world.enumerate().map(|(i, m)| CascadeInput {
        light_view_proj: mat4(m),
        far_bound: bounds.get(i + 1).copied().unwrap_or(f32::INFINITY),
    }));
    Ok(mat4(first))
}

#[cfg(test)]
mod tests {
    use super::*;

    use glam::camera::rh::proj::directx as proj;

    /// A Komorebi (glam 0.34) matrix as Bevy's.
    fn bevy(m: glam::Mat4) -> bm::Mat4 {
        bm::Mat4::from_cols_array(&m.to_cols_array())
    }

    /// Bevy's own projection of a perspective camera.
    fn bevy_projection(near: f32) -> bm::Mat4 {
        bevy(proj::perspective_infinite_reverse(1.0, 16.0 / 9.0, near))
    }

    #[test]
    fn bevys_perspective_camera_is_infinite_reversed_z_with_its_near_plane() {
        let world_from_view = bm::Mat4::from_translation(bm::Vec3::new(1.0, 2.0, 3.0));
        let c = camera(bevy_projection(0.1), world_from_view, 500.0).unwrap();
        assert_eq!(c.depth, DepthConvention::ReversedInfinite);
        assert_eq!((c.near, c.far), (0.1, 500.0));
        let eye = c.view.inverse().transform_point3(glam::Vec3::ZERO);
        assert!((eye - glam::Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6, "{eye}");
        // A point 7 m ahead lands at depth near / 7, as Bevy's depth buffer holds it.
        let clip = c.projection * c.view * glam::Vec4::new(1.0, 2.0, -4.0, 1.0);
        assert!((clip.z / clip.w - 0.1 / 7.0).abs() < 1e-7);
    }

    #[test]
    fn other_projections_and_bad_values_are_errors() {
        let ortho = bevy(proj::orthographic(-1.0, 1.0, -1.0, 1.0, 0.1, 100.0));
        assert_eq!(camera(ortho, bm::Mat4::IDENTITY, 500.0).unwrap_err(), InputError::Projection);
        let finite = bevy(proj::perspective(1.0, 1.5, 0.1, 100.0));
        assert_eq!(camera(finite, bm::Mat4::IDENTITY, 500.0).unwrap_err(), InputError::Projection);
        let nan = bm::Mat4::from_translation(bm::Vec3::NAN);
        assert_eq!(camera(bevy_projection(0.1), nan, 500.0).unwrap_err(), InputError::NotFinite);
        for sky in [0.05, f32::NAN, f32::INFINITY] {
            let e = camera(bevy_projection(0.1), bm::Mat4::IDENTITY, sky).unwrap_err();
            assert!(matches!(e, InputError::SkyDistance(_)), "{sky}: {e}");
        }
    }

    #[test]
    fn the_sun_is_toward_the_light_in_the_frames_exposed_units() {
        let s = sun(bm::Vec3::new(0.0, 2.0, 0.0), bm::Vec3::new(1.0, 0.5, 0.25), 1000.0, 0.01);
        assert_eq!(s.direction, glam::Vec3::Y);
        assert_eq!(s.illuminance, glam::Vec3::new(10.0, 5.0, 2.5));
        assert!(sun(bm::Vec3::ZERO, bm::Vec3::ONE, 1.0, 1.0).direction.is_finite());
    }

    #[test]
    fn cascades_after_the_first_carry_their_far_bounds() {
        let m = |x: f32| bm::Mat4::from_translation(bm::Vec3::X * x);
        let mut out = Vec::new();
        let first = cascades([m(1.0), m(2.0), m(3.0)].into_iter(), &[10.0, 30.0, 150.0], &mut out).unwrap();
        assert_eq!(first, mat4(m(1.0)));
        assert_eq!(out.len(), 2);
        assert_eq!((out[0].far_bound, out[1].far_bound), (30.0, 150.0));
        assert_eq!(out[1].light_view_proj, mat4(m(3.0)));
        let many = vec![m(0.0); komorebi::frame::MAX_CASCADES + 1];
        assert!(matches!(cascades(many.into_iter(), &[], &mut out), Err(InputError::Cascades { .. })));
        assert!(matches!(cascades([].into_iter(), &[], &mut out), Err(InputError::Cascades { count: 0, .. })));
    }
}
