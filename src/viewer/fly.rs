//! A fly camera: yaw and pitch from mouse drags, movement from held keys.

use crate::settings::CameraSettings;
use glam::Vec3;
use std::collections::HashSet;
use winit::keyboard::KeyCode;

pub struct FlyCamera {
    position: Vec3,
    yaw: f32,
    pitch: f32,
    held: HashSet<KeyCode>,
    dragging: bool,
    last_cursor: Option<(f32, f32)>,
}

impl FlyCamera {
    pub fn from_settings(c: &CameraSettings) -> Self {
        let pos = Vec3::from(c.position);
        let d = (Vec3::from(c.target) - pos).normalize();
        FlyCamera {
            position: pos,
            yaw: d.x.atan2(-d.z),
            pitch: d.y.clamp(-1.0, 1.0).asin(),
            held: HashSet::new(),
            dragging: false,
            last_cursor: None,
        }
    }

    fn forward(&self) -> Vec3 {
        Vec3::new(self.yaw.sin() * self.pitch.cos(), self.pitch.sin(), -self.yaw.cos() * self.pitch.cos())
    }

    pub fn key(&mut self, code: KeyCode, pressed: bool) {
        if pressed {
            self.held.insert(code);
        } else {
            self.held.remove(&code);
        }
    }

    pub fn drag(&mut self, pressed: bool) {
        self.dragging = pressed;
        self.last_cursor = None;
    }

    pub fn cursor(&mut self, x: f32, y: f32) {
        if self.dragging {
            if let Some((lx, ly)) = self.last_cursor {
                self.yaw += (x - lx) * 0.004;
                self.pitch = (self.pitch - (y - ly) * 0.004).clamp(-1.55, 1.55);
            }
            self.last_cursor = Some((x, y));
        }
    }

    /// Moves by the held keys over `dt` seconds and writes the result into `camera`.
    pub fn update(&mut self, dt: f32, camera: &mut CameraSettings) {
        let fwd = self.forward();
        let right = fwd.cross(Vec3::Y).normalize_or(Vec3::X);
        let mut v = Vec3::ZERO;
        let held = |k| self.held.contains(&k);
        if held(KeyCode::KeyW) {
            v += fwd;
        }
        if held(KeyCode::KeyS) {
            v -= fwd;
        }
        if held(KeyCode::KeyD) {
            v += right;
        }
        if held(KeyCode::KeyA) {
            v -= right;
        }
        if held(KeyCode::KeyE) {
            v += Vec3::Y;
        }
        if held(KeyCode::KeyQ) {
            v -= Vec3::Y;
        }
        let fast = held(KeyCode::ShiftLeft) || held(KeyCode::ShiftRight);
        let speed = if fast { 20.0 } else { 4.0 };
        self.position += v.normalize_or_zero() * speed * dt;
        self.position = self.position.clamp(Vec3::splat(-999.0), Vec3::splat(999.0));
        camera.position = self.position.to_array();
        camera.target = (self.position + fwd).to_array();
    }
}
