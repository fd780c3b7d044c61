//! Perspective camera and the depth conventions every pass shares.
//!
//! Clip space is wgpu's (DirectX-like, y up) with **reversed Z**: depth 1 at the near
//! plane and 0 at the far plane. Reversed Z keeps f32 depth precise to ~1e-7 relative
//! at any distance; standard Z loses three orders of magnitude at 0.1..1000 m. The
//! paper's eq (3) still applies, with near and far exchanged. The functions here are
//! the CPU reference for eqs (1)-(3); `shaders/common.wgsl` implements the same.

use glam::{Mat4, Vec2, Vec3, Vec4};

/// How a depth buffer maps view distance to 0..1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthConvention {
    /// 1 at the near plane, 0 at the far plane (Komorebi's own, for f32 precision).
    #[default]
    Reversed,
    /// 0 at the near plane, 1 at the far plane (most applications).
    Standard,
    /// Reversed with the far plane at infinity (Bevy's projection): d = near / z, 1 at the
    /// near plane, 0 only at infinity. Such a buffer has no far plane; Komorebi takes sky
    /// pixels (d = 0), and anything farther than the camera's `far`, to lie at `far`.
    ReversedInfinite,
}

/// A perspective camera: where it is, where it looks, and its matrices. Komorebi's own
/// cameras come from settings (reversed Z); a library caller's from its own matrices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, metres, world space (y up).
    pub position: Vec3,
    /// Unit view direction.
    forward: Vec3,
    /// Vertical field of view, radians.
    pub fov_y_rad: f32,
    /// Viewport width over height.
    pub aspect: f32,
    /// Distance to the near clip plane, metres.
    pub near: f32,
    /// Distance to the far clip plane, metres.
    pub far: f32,
    /// Which way the depth buffer runs.
    pub depth: DepthConvention,
    view: Mat4,
    projection: Mat4,
}

impl Camera {
    /// The reversed-Z camera the settings describe, for a `width`×`height` viewport.
    pub fn from_settings(s: &crate::settings::CameraSettings, width: u32, height: u32) -> Self {
        let aspect = width as f32 / height.max(1) as f32;
        Camera::look_at(s.position.into(), s.target.into(), s.fov_deg.to_radians(), aspect, s.near, s.far)
    }

    /// A reversed-Z perspective camera at `position` looking at `target`. A view
    /// straight up or down takes +Z as its up vector, so the basis never degenerates.
    pub fn look_at(position: Vec3, target: Vec3, fov_y_rad: f32, aspect: f32, near: f32, far: f32) -> Self {
        let forward = (target - position).normalize();
        let up = if forward.y.abs() > 0.999 { Vec3::Z } else { Vec3::Y };
        let view = glam::camera::rh::view::look_to_mat4(position, forward, up);
        // Near and far swapped: reversed Z.
        let projection = glam::camera::rh::proj::directx::perspective(fov_y_rad, aspect, far, near);
        Camera { position, forward, fov_y_rad, aspect, near, far, depth: DepthConvention::Reversed, view, projection }
    }

    /// A caller's camera from its own view and projection matrices (right-handed, clip
    /// depth 0..1 in either convention), with the near and far planes it uses.
    pub fn from_matrices(view: Mat4, projection: Mat4, near: f32, far: f32, depth: DepthConvention) -> Self {
        let inv = view.inverse();
        let position = inv.transform_point3(Vec3::ZERO);
        let forward = inv.transform_vector3(-Vec3::Z).normalize();
        let fov_y_rad = 2.0 * (1.0 / projection.y_axis.y).atan();
        let aspect = projection.y_axis.y / projection.x_axis.x;
        Camera { position, forward, fov_y_rad, aspect, near, far, depth, view, projection }
    }

    /// Unit view direction, world space.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// A point one metre ahead: what `camera.target` means in settings.
    pub fn target(&self) -> Vec3 {
        self.position + self.forward
    }

    /// World to view space (right-handed, looking down -Z).
    pub fn view(&self) -> Mat4 {
        self.view
    }

    /// View to clip space; clip depth runs 0..1 as [`Camera::depth`] says.
    pub fn projection(&self) -> Mat4 {
        self.projection
    }

    /// World to clip space: `projection() * view()`.
    pub fn view_proj(&self) -> Mat4 {
        self.projection * self.view
    }

    /// Paper eq (3): view-space depth in metres from a depth-buffer value.
    pub fn linear_depth(&self, depth: f32) -> f32 {
        match self.depth {
            DepthConvention::Reversed => linearize_depth(depth, self.near, self.far),
            DepthConvention::Standard => linearize_depth(depth, self.far, self.near),
            DepthConvention::ReversedInfinite if depth <= 0.0 => self.far,
            DepthConvention::ReversedInfinite => (self.near / depth).min(self.far),
        }
    }

    /// Paper eq (2): the ray through `uv` (0..1, y down), scaled so that its
    /// component along the view axis is 1. Then eq (1), `position + dir * linear_depth`,
    /// lands exactly on the surface.
    pub fn ray_dir(&self, uv: Vec2) -> Vec3 {
        let ndc = Vec2::new(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
        let p = self.view_proj().inverse() * Vec4::new(ndc.x, ndc.y, 0.5, 1.0);
        let d = p.truncate() / p.w - self.position;
        d / d.dot(self.forward())
    }

    /// Paper eq (1).
    pub fn world_position(&self, uv: Vec2, depth: f32) -> Vec3 {
        self.position + self.ray_dir(uv) * self.linear_depth(depth)
    }

    /// Screen position (0..1, y down) and depth-buffer value of a world point. Points
    /// behind the camera give `None`.
    pub fn project(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let c = self.view_proj() * p.extend(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        Some((Vec2::new(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5), ndc.z))
    }

    /// Screen position of a direction at infinity (the sun), y down; may lie outside
    /// 0..1. Directions behind the camera are mirrored to a far-off point so that the
    /// value stays finite; check `forward().dot(dir)` to know which side it is.
    pub fn project_direction(&self, dir: Vec3) -> Vec2 {
        let v = self.view().transform_vector3(dir);
        let c = self.projection() * Vec4::new(v.x, v.y, v.z, 0.0);
        let w = if c.w.abs() < 1e-6 { 1e-6 } else { c.w.abs() };
        let ndc = Vec2::new(c.x, c.y) / w;
        Vec2::new(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5)
    }
}

/// Paper eq (3), `((-f*n)/(f-n)) / (depth - f/(f-n))`, with n and f exchanged for
/// reversed Z: `((-f*n)/(n-f)) / (depth - n/(n-f))`. Called with near and far swapped,
/// it is the standard-Z form.
pub fn linearize_depth(depth: f32, near: f32, far: f32) -> f32 {
    ((-far * near) / (near - far)) / (depth - near / (near - far))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera::look_at(
            Vec3::new(0.6, 1.7, 34.0),
            Vec3::new(0.0, 4.5, 0.0),
            60f32.to_radians(),
            16.0 / 9.0,
            0.1,
            1000.0,
        )
    }

    #[test]
    fn depth_linearization_round_trips() {
        let c = cam();
        for i in 0..200 {
            let t = i as f32 / 199.0;
            let z = c.near * (c.far / c.near).powf(t);
            // Project a point at view depth z onto the view axis.
            let p = c.position + c.forward() * z;
            let (_, depth) = c.project(p).unwrap();
            let back = c.linear_depth(depth);
            assert!(((back - z) / z).abs() < 1e-4, "z={z} back={back}");
        }
    }

    #[test]
    fn world_position_reconstruction_round_trips() {
        let c = cam();
        let mut rng = 12345u32;
        let mut next = || {
            rng = rng.wrapping_mul(1664525).wrapping_add(1013904223);
            (rng >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..500 {
            let p = Vec3::new(next() * 40.0 - 20.0, next() * 10.0, next() * 60.0 - 40.0);
            let Some((uv, depth)) = c.project(p) else {
                continue;
            };
            if !(0.0..=1.0).contains(&depth) {
                continue;
            }
            let back = c.world_position(uv, depth);
            let rel = (back - p).length() / (p - c.position).length();
            assert!(rel < 1e-4, "p={p} back={back} rel={rel}");
        }
    }

    #[test]
    fn a_camera_from_its_own_matrices_agrees_in_either_depth_convention() {
        let c = cam();
        let back = Camera::from_matrices(c.view(), c.projection(), c.near, c.far, DepthConvention::Reversed);
        assert!((back.position - c.position).length() < 1e-4 && (back.forward() - c.forward()).length() < 1e-5);
        assert!((back.fov_y_rad - c.fov_y_rad).abs() < 1e-5 && (back.aspect - c.aspect).abs() < 1e-5);
        let standard = glam::camera::rh::proj::directx::perspective(c.fov_y_rad, c.aspect, c.near, c.far);
        let s = Camera::from_matrices(c.view(), standard, c.near, c.far, DepthConvention::Standard);
        for z in [0.2f32, 3.0, 40.0, 700.0] {
            let (_, d) = s.project(s.position + s.forward() * z).unwrap();
            assert!(((s.linear_depth(d) - z) / z).abs() < 1e-3, "standard Z at {z}: {}", s.linear_depth(d));
        }
    }

    /// Bevy's projection (infinite reversed Z, `perspective_infinite_reverse_rh`): depth is
    /// near / z, and eqs (1)–(3) still reconstruct the point; sky and anything past `far`
    /// land on `far`.
    #[test]
    fn an_infinite_reversed_projection_linearizes_as_near_over_depth() {
        let c = cam();
        let infinite = glam::camera::rh::proj::directx::perspective_infinite_reverse(c.fov_y_rad, c.aspect, c.near);
        let i = Camera::from_matrices(c.view(), infinite, c.near, c.far, DepthConvention::ReversedInfinite);
        for z in [0.1f32, 0.5, 3.0, 40.0, 700.0] {
            let p = i.position + i.forward() * z + Vec3::new(0.3, -0.2, 0.0) * z * 0.1;
            let (uv, d) = i.project(p).unwrap();
            assert!(((d - c.near / i.view().transform_point3(p).z.abs()) / d).abs() < 1e-5, "d at {z}: {d}");
            let back = i.world_position(uv, d);
            assert!((back - p).length() / z < 1e-4, "at {z}: {back} for {p}");
        }
        assert_eq!(i.linear_depth(0.0), c.far, "sky lies at far");
        assert_eq!(i.linear_depth(c.near / (10.0 * c.far)), c.far, "past far clamps to far");
    }

    #[test]
    fn looking_straight_up_or_down_keeps_a_basis() {
        for target in [Vec3::new(0.0, 50.0, 0.0), Vec3::new(0.0, -50.0, 0.0)] {
            let c = Camera::look_at(Vec3::new(0.0, 2.0, 0.0), target, 1.0, 1.5, 0.1, 100.0);
            assert!(c.view().is_finite() && c.view_proj().inverse().is_finite(), "{target}");
            assert!(c.ray_dir(Vec2::splat(0.3)).is_finite());
        }
    }

    #[test]
    fn sun_projection_is_finite_everywhere() {
        let c = cam();
        for dir in [c.forward(), -c.forward(), Vec3::Y, -Vec3::Y, Vec3::X] {
            let uv = c.project_direction(dir);
            assert!(uv.is_finite());
        }
        let ahead = c.project_direction(c.forward());
        assert!((ahead - Vec2::splat(0.5)).length() < 1e-4);
    }
}
