//! The sun as a directional light.

use crate::settings::SunSettings;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    pub elevation_deg: f32,
    pub azimuth_deg: f32,
    pub angular_diameter_deg: f32,
}

impl Sun {
    pub fn from_settings(s: &SunSettings) -> Self {
        Sun { elevation_deg: s.elevation_deg, azimuth_deg: s.azimuth_deg, angular_diameter_deg: s.angular_diameter_deg }
    }

    /// Unit vector toward the sun. Azimuth runs clockwise from north (-Z) to east (+X).
    pub fn direction(&self) -> Vec3 {
        let (el, az) = (self.elevation_deg.to_radians(), self.azimuth_deg.to_radians());
        Vec3::new(az.sin() * el.cos(), el.sin(), -az.cos() * el.cos()).normalize()
    }

    /// Fraction of the sun disk above the horizon: 0 when set, 1 when fully risen.
    /// Direct light is scaled by it so that sunset is continuous, not a switch.
    pub fn above_horizon(&self) -> f32 {
        let r = self.angular_diameter_deg * 0.5;
        ((self.elevation_deg + r) / (2.0 * r)).clamp(0.0, 1.0)
    }
}
