//! The sun as a directional light.

use crate::settings::SunSettings;
use glam::Vec3;

/// The sun's place in the sky and the size of its disk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    /// Degrees above the horizon; negative below it.
    pub elevation_deg: f32,
    /// Degrees clockwise from north (-Z) seen from above; east is +X.
    pub azimuth_deg: f32,
    /// Apparent diameter of the disk, degrees.
    pub angular_diameter_deg: f32,
}

impl Sun {
    /// The sun the settings describe.
    pub fn from_settings(s: &SunSettings) -> Self {
        Sun { elevation_deg: s.elevation_deg, azimuth_deg: s.azimuth_deg, angular_diameter_deg: s.angular_diameter_deg }
    }

    /// The sun in a given direction (toward it), of a given angular diameter.
    pub fn from_direction(to_sun: Vec3, angular_diameter_deg: f32) -> Self {
        let d = to_sun.normalize_or(Vec3::Y);
        Sun {
            elevation_deg: d.y.clamp(-1.0, 1.0).asin().to_degrees(),
            azimuth_deg: d.x.atan2(-d.z).to_degrees(),
            angular_diameter_deg,
        }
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

/// A simple day for the viewer's time-of-day slider: the sun rises in the east at 6:00,
/// culminates at `max_elevation_deg` in the south at 12:00 and sets in the west at 18:00,
/// moving 15° of azimuth per hour. Returns (elevation, azimuth) in degrees.
pub fn sun_at_hour(hours: f32, max_elevation_deg: f32) -> (f32, f32) {
    let phase = (hours - 6.0) / 12.0 * std::f32::consts::PI;
    let elevation = max_elevation_deg * phase.sin();
    let azimuth = 90.0 + (hours - 6.0) * 15.0;
    (elevation.clamp(-90.0, 90.0), azimuth.rem_euclid(360.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sun_from_its_direction_round_trips() {
        for (el, az) in [(20.0f32, 0.0f32), (5.0, 90.0), (60.0, -135.0), (89.0, 10.0), (-8.0, 200.0)] {
            let sun = Sun { elevation_deg: el, azimuth_deg: az, angular_diameter_deg: 0.53 };
            let back = Sun::from_direction(sun.direction(), 0.53);
            assert!((back.direction() - sun.direction()).length() < 1e-5, "{el} {az}");
        }
    }

    #[test]
    fn the_day_rises_east_peaks_south_and_sets_west() {
        let (e6, a6) = sun_at_hour(6.0, 60.0);
        let (e12, a12) = sun_at_hour(12.0, 60.0);
        let (e18, a18) = sun_at_hour(18.0, 60.0);
        assert!(e6.abs() < 1e-4 && (a6 - 90.0).abs() < 1e-4);
        assert!((e12 - 60.0).abs() < 1e-4 && (a12 - 180.0).abs() < 1e-4);
        assert!(e18.abs() < 1e-3 && (a18 - 270.0).abs() < 1e-4);
        assert!(sun_at_hour(3.0, 60.0).0 < 0.0);
    }
}
