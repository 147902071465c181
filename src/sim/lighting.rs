//! Sun and sky: the sun's direction from latitude, date and local solar time, and the
//! illumination of a face from its normal. No shadows except a street-canyon factor.

use super::scenario::Lighting;
use chrono::{DateTime, Datelike, Utc};

/// Illumination of the scene for one lap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sun {
    /// Unit vector towards the sun, ENU.
    pub dir: [f64; 3],
    /// Direct irradiance on a surface facing the sun (0 at night).
    pub sun: f64,
    /// Diffuse sky level on an upward face.
    pub sky: f64,
}

/// Sky and sun levels fade out between these solar elevations, degrees.
const TWILIGHT_DEG: [f64; 2] = [-6.0, 8.0];
/// Diffuse level that remains at night (city glow).
const NIGHT_SKY: f64 = 0.03;

impl Sun {
    /// Solar position (Cooper's declination `δ = 23.44° sin(360°(284 + N)/365)`, hour angle
    /// `H = 15°(t − 12)`): `sin e = sin φ sin δ + cos φ cos δ cos H`; azimuth from north
    /// `atan2(−sin H, tan δ cos φ − sin φ cos H)`.
    pub fn new(l: &Lighting, lat_deg: f64, date: DateTime<Utc>) -> Self {
        let n = f64::from(date.ordinal());
        let decl = (23.44f64).to_radians() * ((284.0 + n) / 365.0 * std::f64::consts::TAU).sin();
        let hour = (15.0 * (l.time_of_day_h - 12.0)).to_radians();
        let lat = lat_deg.to_radians();
        let sin_el = lat.sin() * decl.sin() + lat.cos() * decl.cos() * hour.cos();
        let el = sin_el.clamp(-1.0, 1.0).asin();
        let az = (-hour.sin()).atan2(decl.tan() * lat.cos() - lat.sin() * hour.cos());
        let dir = [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()];
        let day = smoothstep(TWILIGHT_DEG[0], TWILIGHT_DEG[1], el.to_degrees());
        Self {
            dir,
            sun: l.sun * day * smoothstep(-1.0, 6.0, el.to_degrees()),
            sky: NIGHT_SKY + (l.sky - NIGHT_SKY).max(0.0) * day,
        }
    }

    pub fn elevation_deg(&self) -> f64 {
        self.dir[2].asin().to_degrees()
    }

    /// `E = sky·(1 + n_z)/2 + 0.15·sky·(1 − n_z)/2 + sun·max(0, n·s)·lit`: sky dome seen by the face,
    /// light bounced off the ground, direct sun on the lit fraction.
    pub fn face(&self, normal: [f64; 3], lit: f64) -> f32 {
        let nz = normal[2];
        let cos = normal[0] * self.dir[0] + normal[1] * self.dir[1] + normal[2] * self.dir[2];
        let e = self.sky * (1.0 + nz) / 2.0
            + 0.15 * self.sky * (1.0 - nz) / 2.0
            + self.sun * cos.max(0.0) * lit;
        e as f32
    }

    /// Fraction of a street floor in sun: `clamp(1 − H·|sin Δ| / (W·tan e))` for a canyon of
    /// height `H`, width `W`, `Δ` the sun's azimuth relative to the street.
    pub fn street_lit_fraction(&self, street_dir: [f64; 2], width_m: f64, height_m: f64) -> f64 {
        let horiz = (self.dir[0] * self.dir[0] + self.dir[1] * self.dir[1]).sqrt();
        if self.dir[2] <= 0.0 {
            return 0.0;
        }
        if horiz < 1e-9 || height_m <= 0.0 {
            return 1.0;
        }
        let cross = (street_dir[0] * self.dir[1] - street_dir[1] * self.dir[0]).abs() / horiz;
        let tan_e = self.dir[2] / horiz;
        (1.0 - height_m * cross / (width_m * tan_e)).clamp(0.0, 1.0)
    }

    /// Radiance of the sky seen by the camera.
    pub fn sky_radiance(&self) -> f32 {
        (1.6 * self.sky + 0.25 * self.sun * self.dir[2].max(0.0)) as f32
    }
}

fn smoothstep(lo: f64, hi: f64, x: f64) -> f64 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn date() -> DateTime<Utc> {
        "2024-06-21T12:00:00Z".parse().expect("date")
    }

    #[test]
    fn noon_sun_is_south_and_high_at_madrid_in_june() {
        let s = Sun::new(
            &Lighting {
                time_of_day_h: 12.0,
                sun: 1.0,
                sky: 0.35,
            },
            40.4,
            date(),
        );
        assert!(
            (s.elevation_deg() - (90.0 - 40.4 + 23.44)).abs() < 0.5,
            "{}",
            s.elevation_deg()
        );
        assert!(s.dir[1] < 0.0, "south");
        let morning = Sun::new(
            &Lighting {
                time_of_day_h: 8.0,
                sun: 1.0,
                sky: 0.35,
            },
            40.4,
            date(),
        );
        assert!(
            morning.dir[0] > 0.5,
            "east in the morning: {:?}",
            morning.dir
        );
        let night = Sun::new(
            &Lighting {
                time_of_day_h: 0.5,
                sun: 1.0,
                sky: 0.35,
            },
            40.4,
            date(),
        );
        assert_eq!(night.sun, 0.0);
        assert!(night.face([0.0, 0.0, 1.0], 1.0) < 0.05);
        assert!(
            s.face([0.0, -1.0, 0.0], 1.0) > s.face([0.0, 1.0, 0.0], 1.0),
            "south face brighter"
        );
    }

    #[test]
    fn deep_canyon_across_the_sun_is_shaded() {
        let s = Sun::new(
            &Lighting {
                time_of_day_h: 9.0,
                sun: 1.0,
                sky: 0.35,
            },
            40.4,
            date(),
        );
        let along_sun = [s.dir[0], s.dir[1]];
        let n = (along_sun[0].powi(2) + along_sun[1].powi(2)).sqrt();
        let along = [along_sun[0] / n, along_sun[1] / n];
        assert!((s.street_lit_fraction(along, 10.0, 40.0) - 1.0).abs() < 1e-9);
        assert_eq!(
            s.street_lit_fraction([-along[1], along[0]], 10.0, 40.0),
            0.0
        );
    }
}
