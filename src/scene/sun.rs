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

/// A partial solar eclipse: the moon's disk, taken as large as the sun's, covering part
/// of it. The CPU reference of the shaders' crescent kernel, sky disk and dimming.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eclipse {
    /// Fraction of the sun's diameter covered, 0 (none) to 1 (total).
    pub magnitude: f64,
    /// Where the moon sits, degrees clockwise from the top of the disk (toward the
    /// zenith) as seen looking at the sun.
    pub angle_deg: f64,
}

impl Eclipse {
    /// The eclipse the settings describe.
    pub fn from_settings(s: &SunSettings) -> Self {
        Eclipse { magnitude: s.eclipse.clamp(0.0, 1.0) as f64, angle_deg: s.eclipse_angle_deg as f64 }
    }

    /// Distance between the moon's and the sun's centres, in sun radii: 2 at first
    /// contact, 0 when total.
    pub fn separation(&self) -> f64 {
        2.0 * (1.0 - self.magnitude.clamp(0.0, 1.0))
    }

    /// Fraction of the sun's area left visible: 1 minus the lens two unit circles
    /// `separation` apart share, over π.
    pub fn visible_fraction(&self) -> f64 {
        let h = (self.separation() * 0.5).clamp(0.0, 1.0);
        let lens = 2.0 * h.acos() - 2.0 * h * (1.0 - h * h).sqrt();
        (1.0 - lens / std::f64::consts::PI).clamp(0.0, 1.0)
    }

    /// The moon's centre relative to the sun's, as a direction offset in sun radii
    /// (perpendicular to `to_sun`).
    pub fn moon_offset(&self, to_sun: glam::DVec3) -> glam::DVec3 {
        let (up, right) = sky_basis(to_sun);
        let a = self.angle_deg.to_radians();
        (up * a.cos() + right * a.sin()) * self.separation()
    }

    /// Whether the moon hides the point `offset` (sun radii, perpendicular to `to_sun`)
    /// of the sun's disk.
    pub fn covers(&self, to_sun: glam::DVec3, offset: glam::DVec3) -> bool {
        self.magnitude > 0.0 && (offset - self.moon_offset(to_sun)).length_squared() < 1.0
    }
}

/// The sky's axes at the sun as an observer facing it sees them: `up` toward the
/// zenith (north, −Z, when the sun is overhead) and `right`, both unit and
/// perpendicular to `to_sun`.
pub fn sky_basis(to_sun: glam::DVec3) -> (glam::DVec3, glam::DVec3) {
    let d = to_sun.normalize_or(glam::DVec3::Y);
    let toward = if d.y.abs() > 0.999 { glam::DVec3::NEG_Z } else { glam::DVec3::Y };
    let up = (toward - d * toward.dot(d)).normalize();
    (up, d.cross(up))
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
    fn an_eclipse_hides_the_lens_area_and_sits_where_it_is_told() {
        let none = Eclipse { magnitude: 0.0, angle_deg: 0.0 };
        let total = Eclipse { magnitude: 1.0, angle_deg: 0.0 };
        assert!((none.visible_fraction() - 1.0).abs() < 1e-12 && total.visible_fraction() < 1e-12);
        // Monte Carlo over the disk against the closed form, at magnitude 0.6.
        let e = Eclipse { magnitude: 0.6, angle_deg: 30.0 };
        let d = glam::DVec3::new(0.3, 0.5, -0.8).normalize();
        let (up, right) = sky_basis(d);
        assert!(up.dot(d).abs() < 1e-12 && right.dot(d).abs() < 1e-12 && up.y > 0.0);
        let n = 200_000;
        let mut visible = 0;
        for i in 0..n {
            let r = ((i as f64 + 0.5) / n as f64).sqrt();
            let t = i as f64 * 2.399963229728653;
            if !e.covers(d, (up * t.cos() + right * t.sin()) * r) {
                visible += 1;
            }
        }
        assert!((visible as f64 / n as f64 - e.visible_fraction()).abs() < 2e-3);
        // 30° clockwise from the top: up and a little to the right.
        let m = e.moon_offset(d);
        assert!(m.dot(up) > 0.0 && m.dot(right) > 0.0 && (m.length() - 0.8).abs() < 1e-12);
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
