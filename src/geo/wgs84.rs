//! WGS84 ellipsoid: constants, radii of curvature, geodetic ↔ ECEF conversion.

use super::GeoError;

/// Semi-major (equatorial) axis a, metres.
pub const SEMI_MAJOR_AXIS_M: f64 = 6_378_137.0;
/// Inverse flattening 1/f.
pub const INVERSE_FLATTENING: f64 = 298.257_223_563;
/// Flattening f = (a − b) / a.
pub const FLATTENING: f64 = 1.0 / INVERSE_FLATTENING;
/// Semi-minor (polar) axis b = a (1 − f), metres.
pub const SEMI_MINOR_AXIS_M: f64 = SEMI_MAJOR_AXIS_M * (1.0 - FLATTENING);
/// First eccentricity squared e² = f (2 − f).
pub const ECCENTRICITY_SQ: f64 = FLATTENING * (2.0 - FLATTENING);
/// Second eccentricity squared e′² = e² / (1 − e²).
pub const SECOND_ECCENTRICITY_SQ: f64 = ECCENTRICITY_SQ / (1.0 - ECCENTRICITY_SQ);

/// Bowring iterations cap; near Earth it converges in 2–3.
const MAX_ITERATIONS: usize = 10;
/// Latitude change below which the iteration has converged, radians (≈ 6 nm on the ground).
const CONVERGENCE_RAD: f64 = 1e-15;

/// Geodetic position on the WGS84 ellipsoid.
///
/// `lat_deg` ∈ [−90, 90] and `lon_deg` ∈ [−180, 180], degrees; `h_m` is the ellipsoidal
/// height, metres (not height above mean sea level).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wgs84 {
    /// Geodetic latitude φ, degrees, positive north.
    pub lat_deg: f64,
    /// Longitude λ, degrees, positive east.
    pub lon_deg: f64,
    /// Height above the ellipsoid h, metres.
    pub h_m: f64,
}

impl Wgs84 {
    /// Builds a position without checking it; see [`Wgs84::validate`].
    pub const fn new(lat_deg: f64, lon_deg: f64, h_m: f64) -> Self {
        Self {
            lat_deg,
            lon_deg,
            h_m,
        }
    }

    /// Returns `self` if all fields are finite, |φ| ≤ 90° and λ ∈ [−180°, 180°].
    pub fn validate(self) -> Result<Self, GeoError> {
        for (field, value) in [
            ("lat_deg", self.lat_deg),
            ("lon_deg", self.lon_deg),
            ("h_m", self.h_m),
        ] {
            if !value.is_finite() {
                return Err(GeoError::NonFinite { field, value });
            }
        }
        if !(-90.0..=90.0).contains(&self.lat_deg) {
            return Err(GeoError::LatitudeOutOfRange {
                lat_deg: self.lat_deg,
            });
        }
        if !(-180.0..=180.0).contains(&self.lon_deg) {
            return Err(GeoError::LongitudeOutOfRange {
                lon_deg: self.lon_deg,
            });
        }
        Ok(self)
    }
}

/// Earth-centred Earth-fixed Cartesian position, metres.
///
/// +x through (φ, λ) = (0°, 0°), +y through (0°, 90°E), +z through the north pole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecef {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// z, metres.
    pub z_m: f64,
}

impl Ecef {
    /// Builds an ECEF position.
    pub const fn new(x_m: f64, y_m: f64, z_m: f64) -> Self {
        Self { x_m, y_m, z_m }
    }
}

/// Prime-vertical radius of curvature at geodetic latitude `lat_deg`, metres.
///
/// N = a / √(1 − e² sin²φ)
pub fn prime_vertical_radius_m(lat_deg: f64) -> f64 {
    let s = lat_deg.to_radians().sin();
    SEMI_MAJOR_AXIS_M / (1.0 - ECCENTRICITY_SQ * s * s).sqrt()
}

/// Meridian radius of curvature at geodetic latitude `lat_deg`, metres.
///
/// M = a (1 − e²) / (1 − e² sin²φ)^(3/2)
pub fn meridian_radius_m(lat_deg: f64) -> f64 {
    let s = lat_deg.to_radians().sin();
    let w2 = 1.0 - ECCENTRICITY_SQ * s * s;
    SEMI_MAJOR_AXIS_M * (1.0 - ECCENTRICITY_SQ) / (w2 * w2.sqrt())
}

/// Metres per degree of latitude and of longitude on the ellipsoid surface (h = 0) at `lat_deg`.
///
/// (m_per_deg_lat, m_per_deg_lon) = (M · π/180, N cos φ · π/180); multiply by (M + h)/M and
/// (N + h)/N for a height h. Use it to convert small metre offsets or sigmas to degrees.
pub fn meters_per_degree(lat_deg: f64) -> (f64, f64) {
    let rad_per_deg = std::f64::consts::PI / 180.0;
    let m_per_deg_lat = meridian_radius_m(lat_deg) * rad_per_deg;
    let m_per_deg_lon = prime_vertical_radius_m(lat_deg) * lat_deg.to_radians().cos() * rad_per_deg;
    (m_per_deg_lat, m_per_deg_lon.max(0.0))
}

/// Geodetic → ECEF, closed form.
///
/// x = (N + h) cos φ cos λ, y = (N + h) cos φ sin λ, z = (N (1 − e²) + h) sin φ,
/// with N = a / √(1 − e² sin²φ).
pub fn ecef_from_wgs84(p: Wgs84) -> Ecef {
    let (sin_lat, cos_lat) = p.lat_deg.to_radians().sin_cos();
    let (sin_lon, cos_lon) = p.lon_deg.to_radians().sin_cos();
    let n = SEMI_MAJOR_AXIS_M / (1.0 - ECCENTRICITY_SQ * sin_lat * sin_lat).sqrt();
    let r_xy = (n + p.h_m) * cos_lat;
    Ecef {
        x_m: r_xy * cos_lon,
        y_m: r_xy * sin_lon,
        z_m: (n * (1.0 - ECCENTRICITY_SQ) + p.h_m) * sin_lat,
    }
}

/// ECEF → geodetic, Bowring's method iterated to convergence (< 1e-15 rad).
///
/// With p = √(x² + y²) and parametric latitude β (start: tan β = z / ((1 − f) p)), iterate
/// tan φ = (z + e′² b sin³β) / (p − e² a cos³β), tan β = (1 − f) tan φ;
/// then λ = atan2(y, x) ∈ (−180°, 180°] and h = p cos φ + z sin φ − a √(1 − e² sin²φ)
/// (well conditioned at the poles). On the polar axis (p = 0): φ = ±90° (sign of z, +90° at the
/// centre), λ = 0, h = |z| − b. Sub-0.1 mm for points outside ~43 km of the centre (outside the
/// evolute of the ellipsoid); finite for every finite input.
pub fn wgs84_from_ecef(p: Ecef) -> Wgs84 {
    let Ecef { x_m, y_m, z_m } = p;
    let p_m = x_m.hypot(y_m);
    if p_m == 0.0 {
        let lat_deg = if z_m >= 0.0 { 90.0 } else { -90.0 };
        return Wgs84 {
            lat_deg,
            lon_deg: 0.0,
            h_m: z_m.abs() - SEMI_MINOR_AXIS_M,
        };
    }

    let mut lon_deg = y_m.atan2(x_m).to_degrees();
    if lon_deg <= -180.0 {
        lon_deg = 180.0;
    }

    let a = SEMI_MAJOR_AXIS_M;
    let b = SEMI_MINOR_AXIS_M;
    let mut beta = z_m.atan2((1.0 - FLATTENING) * p_m);
    let mut lat = beta;
    for _ in 0..MAX_ITERATIONS {
        let (sin_b, cos_b) = beta.sin_cos();
        let next = (z_m + SECOND_ECCENTRICITY_SQ * b * sin_b * sin_b * sin_b)
            .atan2(p_m - ECCENTRICITY_SQ * a * cos_b * cos_b * cos_b);
        let done = (next - lat).abs() < CONVERGENCE_RAD;
        lat = next;
        if done {
            break;
        }
        let (sin_l, cos_l) = lat.sin_cos();
        beta = ((1.0 - FLATTENING) * sin_l).atan2(cos_l);
    }

    let (sin_lat, cos_lat) = lat.sin_cos();
    let h_m =
        p_m * cos_lat + z_m * sin_lat - a * (1.0 - ECCENTRICITY_SQ * sin_lat * sin_lat).sqrt();
    Wgs84 {
        lat_deg: lat.to_degrees(),
        lon_deg,
        h_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::test_util::separation_m;
    use proptest::prelude::*;

    fn assert_ecef_near(got: Ecef, want: Ecef, tol_m: f64) {
        let d = ((got.x_m - want.x_m).powi(2)
            + (got.y_m - want.y_m).powi(2)
            + (got.z_m - want.z_m).powi(2))
        .sqrt();
        assert!(d <= tol_m, "got {got:?}, want {want:?}, |Δ| = {d} m");
    }

    #[test]
    fn constants_match_published_values() {
        // NIMA TR8350.2: b = 6356752.3142 m, e² = 0.00669437999014.
        assert!((SEMI_MINOR_AXIS_M - 6_356_752.314_2).abs() < 1e-4);
        assert!((ECCENTRICITY_SQ - 0.006_694_379_990_14).abs() < 1e-14);
        assert!((SECOND_ECCENTRICITY_SQ - 0.006_739_496_742_28).abs() < 1e-14);
    }

    #[test]
    fn equator_prime_meridian_maps_to_semi_major_axis() {
        let ecef = ecef_from_wgs84(Wgs84::new(0.0, 0.0, 0.0));
        assert_ecef_near(ecef, Ecef::new(SEMI_MAJOR_AXIS_M, 0.0, 0.0), 1e-9);
        let back = wgs84_from_ecef(ecef);
        assert_eq!(back, Wgs84::new(0.0, 0.0, 0.0));
    }

    #[test]
    fn poles_map_to_semi_minor_axis() {
        let north = ecef_from_wgs84(Wgs84::new(90.0, 0.0, 0.0));
        assert_ecef_near(north, Ecef::new(0.0, 0.0, SEMI_MINOR_AXIS_M), 1e-9);
        let south = ecef_from_wgs84(Wgs84::new(-90.0, 45.0, 100.0));
        assert_ecef_near(south, Ecef::new(0.0, 0.0, -SEMI_MINOR_AXIS_M - 100.0), 1e-9);
    }

    #[test]
    fn polar_axis_and_centre_are_finite() {
        let n = wgs84_from_ecef(Ecef::new(0.0, 0.0, SEMI_MINOR_AXIS_M + 100.0));
        assert_eq!(n, Wgs84::new(90.0, 0.0, 100.0));
        let s = wgs84_from_ecef(Ecef::new(0.0, 0.0, -SEMI_MINOR_AXIS_M));
        assert_eq!(s, Wgs84::new(-90.0, 0.0, 0.0));
        let centre = wgs84_from_ecef(Ecef::new(0.0, 0.0, 0.0));
        assert!(
            centre.lat_deg.is_finite() && centre.h_m.is_finite(),
            "{centre:?}"
        );
        let near_axis = wgs84_from_ecef(Ecef::new(1e-9, -1e-9, SEMI_MINOR_AXIS_M));
        assert!((near_axis.lat_deg - 90.0).abs() < 1e-12, "{near_axis:?}");
        assert!(near_axis.h_m.abs() < 1e-6, "{near_axis:?}");
    }

    #[test]
    fn cartconvert_geocentric_example() {
        // GeographicLib CartConvert(1): `33.3 44.4 6000` => `3816209.60 3737108.55 3485109.57`.
        let want = Ecef::new(3_816_209.60, 3_737_108.55, 3_485_109.57);
        let ecef = ecef_from_wgs84(Wgs84::new(33.3, 44.4, 6000.0));
        assert_ecef_near(ecef, want, 0.01);
        let back = wgs84_from_ecef(want);
        assert!(
            separation_m(back, Wgs84::new(33.3, 44.4, 6000.0)) < 0.01,
            "{back:?}"
        );
    }

    #[test]
    fn longitude_is_in_half_open_range() {
        let west = wgs84_from_ecef(Ecef::new(-SEMI_MAJOR_AXIS_M, -0.0, 0.0));
        assert_eq!(west.lon_deg, 180.0);
        let just_west = wgs84_from_ecef(ecef_from_wgs84(Wgs84::new(10.0, -179.999, 0.0)));
        assert!((just_west.lon_deg + 179.999).abs() < 1e-9, "{just_west:?}");
    }

    #[test]
    fn meters_per_degree_matches_published_table() {
        // Wikipedia "Latitude", length of a degree (WGS84), km, rounded to the metre.
        for (lat_deg, lat_km, lon_km) in [
            (0.0, 110.574, 111.320),
            (30.0, 110.852, 96.486),
            (45.0, 111.132, 78.847),
            (60.0, 111.412, 55.800),
            (90.0, 111.694, 0.0),
        ] {
            let (m_lat, m_lon) = meters_per_degree(lat_deg);
            assert!(
                (m_lat - lat_km * 1000.0).abs() < 1.0,
                "lat {lat_deg}: {m_lat}"
            );
            assert!(
                (m_lon - lon_km * 1000.0).abs() < 1.0,
                "lat {lat_deg}: {m_lon}"
            );
        }
        assert!((meridian_radius_m(0.0) - 6_335_439.327).abs() < 1e-3);
        assert!((prime_vertical_radius_m(90.0) - 6_399_593.626).abs() < 1e-3);
    }

    #[test]
    fn round_trip_grid_within_0_1_mm() {
        let mut worst_m = 0.0_f64;
        for lat_i in -180..=180 {
            let lat_deg = f64::from(lat_i) * 0.5;
            for lon_deg in [-180.0, -97.3, 0.0, 12.5, 179.999_999] {
                for h_m in [-12_000.0, -500.0, 0.0, 3_000.0, 10_000.0, 1e5, 3.6e7] {
                    let p = Wgs84::new(lat_deg, lon_deg, h_m);
                    let back = wgs84_from_ecef(ecef_from_wgs84(p));
                    worst_m = worst_m.max(separation_m(p, back));
                }
            }
        }
        assert!(worst_m < 1e-4, "worst round-trip error {worst_m} m");
    }

    proptest! {
        #[test]
        fn wgs84_ecef_wgs84_round_trip_within_1_mm(
            lat_deg in -89.9..=89.9_f64,
            lon_deg in -180.0..=180.0_f64,
            h_m in -500.0..=10_000.0_f64,
        ) {
            let p = Wgs84::new(lat_deg, lon_deg, h_m);
            let back = wgs84_from_ecef(ecef_from_wgs84(p));
            let err_m = separation_m(p, back);
            prop_assert!(err_m <= 1e-3, "{p:?} -> {back:?}: {err_m} m");
        }
    }
}
