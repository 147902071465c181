//! Local East-North-Up (ENU) tangent plane at a WGS84 origin.

use super::wgs84::{ecef_from_wgs84, wgs84_from_ecef, Ecef, Wgs84};
use super::GeoError;

/// Position in a local East-North-Up frame, metres from the [`LocalTangentPlane`] origin.
///
/// +e east, +n north, +u along the ellipsoid normal at the origin (not the local vertical of
/// the point: a point on the ellipsoid d metres away has u ≈ −d² / 2R).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Enu {
    /// East, metres.
    pub e_m: f64,
    /// North, metres.
    pub n_m: f64,
    /// Up, metres.
    pub u_m: f64,
}

impl Enu {
    /// Builds an ENU position.
    pub const fn new(e_m: f64, n_m: f64, u_m: f64) -> Self {
        Self { e_m, n_m, u_m }
    }
}

/// ENU tangent plane at a WGS84 origin, with the ECEF → ENU rotation precomputed.
///
/// With origin (φ₀, λ₀) and origin ECEF o, `[e n u]ᵀ = R (p − o)` and `p = o + Rᵀ [e n u]ᵀ`:
/// ```text
/// R = | −sin λ₀          cos λ₀           0     |   (east)
///     | −sin φ₀ cos λ₀   −sin φ₀ sin λ₀   cos φ₀ |   (north)
///     |  cos φ₀ cos λ₀    cos φ₀ sin λ₀   sin φ₀ |   (up)
/// ```
/// At a pole the east/north axes follow λ₀ (north points along the meridian λ₀ + 180°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalTangentPlane {
    origin: Wgs84,
    origin_ecef: Ecef,
    /// Rows: east, north, up unit vectors in ECEF.
    rot: [[f64; 3]; 3],
}

impl LocalTangentPlane {
    /// Tangent plane at `origin`; rejects non-finite fields, |lat| > 90° and lon ∉ [−180°, 180°].
    pub fn new(origin: Wgs84) -> Result<Self, GeoError> {
        let origin = origin.validate()?;
        let (sin_lat, cos_lat) = origin.lat_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = origin.lon_deg.to_radians().sin_cos();
        let rot = [
            [-sin_lon, cos_lon, 0.0],
            [-sin_lat * cos_lon, -sin_lat * sin_lon, cos_lat],
            [cos_lat * cos_lon, cos_lat * sin_lon, sin_lat],
        ];
        Ok(Self {
            origin,
            origin_ecef: ecef_from_wgs84(origin),
            rot,
        })
    }

    /// The origin this plane was built at (as given, after validation).
    pub fn origin(&self) -> Wgs84 {
        self.origin
    }

    /// The origin in ECEF, metres.
    pub fn origin_ecef(&self) -> Ecef {
        self.origin_ecef
    }

    /// ECEF → ENU: `[e n u]ᵀ = R (p − o)`.
    pub fn enu_from_ecef(&self, p: Ecef) -> Enu {
        let d = [
            p.x_m - self.origin_ecef.x_m,
            p.y_m - self.origin_ecef.y_m,
            p.z_m - self.origin_ecef.z_m,
        ];
        let row = |r: [f64; 3]| r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
        Enu {
            e_m: row(self.rot[0]),
            n_m: row(self.rot[1]),
            u_m: row(self.rot[2]),
        }
    }

    /// ENU → ECEF: `p = o + Rᵀ [e n u]ᵀ`.
    pub fn ecef_from_enu(&self, p: Enu) -> Ecef {
        let [e, n, u] = self.rot;
        let col = |i: usize| e[i] * p.e_m + n[i] * p.n_m + u[i] * p.u_m;
        Ecef {
            x_m: self.origin_ecef.x_m + col(0),
            y_m: self.origin_ecef.y_m + col(1),
            z_m: self.origin_ecef.z_m + col(2),
        }
    }

    /// Geodetic → ENU via ECEF. Input is not validated; NaN propagates.
    pub fn enu_from_wgs84(&self, p: Wgs84) -> Enu {
        self.enu_from_ecef(ecef_from_wgs84(p))
    }

    /// ENU → geodetic via ECEF; longitude in (−180°, 180°].
    pub fn wgs84_from_enu(&self, p: Enu) -> Wgs84 {
        wgs84_from_ecef(self.ecef_from_enu(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::test_util::separation_m;
    use crate::geo::wgs84::{meridian_radius_m, meters_per_degree, prime_vertical_radius_m};
    use proptest::prelude::*;

    fn ltp(lat_deg: f64, lon_deg: f64, h_m: f64) -> LocalTangentPlane {
        LocalTangentPlane::new(Wgs84::new(lat_deg, lon_deg, h_m)).expect("test origin is valid")
    }

    fn enu_dist_m(a: Enu, b: Enu) -> f64 {
        ((a.e_m - b.e_m).powi(2) + (a.n_m - b.n_m).powi(2) + (a.u_m - b.u_m).powi(2)).sqrt()
    }

    /// Point at `dist_m` along great-circle bearing `bearing_rad` from `o` on a sphere of
    /// radius √(M N); independent of the code under test, valid across the poles.
    fn offset_point(o: Wgs84, bearing_rad: f64, dist_m: f64, h_m: f64) -> Wgs84 {
        let r_m = (meridian_radius_m(o.lat_deg) * prime_vertical_radius_m(o.lat_deg)).sqrt();
        let delta = dist_m / r_m;
        let lat1 = o.lat_deg.to_radians();
        let sin_lat2 = (lat1.sin() * delta.cos() + lat1.cos() * delta.sin() * bearing_rad.cos())
            .clamp(-1.0, 1.0);
        let lat2 = sin_lat2.asin();
        let dlon = (bearing_rad.sin() * delta.sin() * lat1.cos())
            .atan2(delta.cos() - lat1.sin() * sin_lat2);
        let mut lon_deg = o.lon_deg + dlon.to_degrees();
        if lon_deg > 180.0 {
            lon_deg -= 360.0;
        } else if lon_deg < -180.0 {
            lon_deg += 360.0;
        }
        Wgs84::new(lat2.to_degrees(), lon_deg, h_m)
    }

    #[test]
    fn origin_maps_to_zero() {
        let plane = ltp(48.8562, 2.3508, 67.4);
        let enu = plane.enu_from_wgs84(plane.origin());
        assert!(enu_dist_m(enu, Enu::new(0.0, 0.0, 0.0)) < 1e-9, "{enu:?}");
        assert_eq!(plane.origin(), Wgs84::new(48.8562, 2.3508, 67.4));
    }

    #[test]
    fn height_above_origin_is_up() {
        let plane = ltp(-33.8688, 151.2093, 20.0);
        let enu = plane.enu_from_wgs84(Wgs84::new(-33.8688, 151.2093, 120.0));
        assert!(enu_dist_m(enu, Enu::new(0.0, 0.0, 100.0)) < 1e-6, "{enu:?}");
    }

    #[test]
    fn one_km_north_along_meridian() {
        for lat0 in [-60.0, 0.0, 45.0, 89.0] {
            let plane = ltp(lat0, 10.0, 0.0);
            let (m_per_deg_lat, _) = meters_per_degree(lat0);
            let enu = plane.enu_from_wgs84(Wgs84::new(lat0 + 1000.0 / m_per_deg_lat, 10.0, 0.0));
            let sag_m = 1000.0_f64.powi(2) / (2.0 * meridian_radius_m(lat0));
            assert!(enu.e_m.abs() < 1e-6, "lat0 {lat0}: {enu:?}");
            assert!((enu.n_m - 1000.0).abs() < 0.01, "lat0 {lat0}: {enu:?}");
            assert!((enu.u_m + sag_m).abs() < 1e-3, "lat0 {lat0}: {enu:?}");
            assert!(enu.u_m < -0.07 && enu.u_m > -0.09, "lat0 {lat0}: {enu:?}");
        }
    }

    #[test]
    fn one_km_east_along_parallel() {
        for lat0 in [-45.0, 45.0] {
            let plane = ltp(lat0, -120.0, 0.0);
            let (_, m_per_deg_lon) = meters_per_degree(lat0);
            let enu = plane.enu_from_wgs84(Wgs84::new(lat0, -120.0 + 1000.0 / m_per_deg_lon, 0.0));
            let sag_m = 1000.0_f64.powi(2) / (2.0 * prime_vertical_radius_m(lat0));
            assert!((enu.e_m - 1000.0).abs() < 0.01, "lat0 {lat0}: {enu:?}");
            assert!((enu.u_m + sag_m).abs() < 1e-3, "lat0 {lat0}: {enu:?}");
            // A parallel is not a great circle: it bends poleward by d² tan φ / 2N.
            let bend_m = sag_m * lat0.to_radians().tan();
            assert!((enu.n_m - bend_m).abs() < 1e-3, "lat0 {lat0}: {enu:?}");
        }
    }

    #[test]
    fn cartconvert_local_cartesian_example() {
        // GeographicLib CartConvert(1): `33.3 44.4 6000 | CartConvert -l 33 44 20`
        // => `37288.97 33374.29 5783.64`.
        let plane = ltp(33.0, 44.0, 20.0);
        let enu = plane.enu_from_wgs84(Wgs84::new(33.3, 44.4, 6000.0));
        assert!(
            enu_dist_m(enu, Enu::new(37_288.97, 33_374.29, 5_783.64)) < 0.01,
            "{enu:?}"
        );
    }

    #[test]
    fn rotation_is_orthonormal() {
        for (lat, lon) in [(0.0, 0.0), (37.5, -122.3), (-90.0, 45.0), (90.0, 180.0)] {
            let r = ltp(lat, lon, 0.0).rot;
            for i in 0..3 {
                for j in 0..3 {
                    let dot: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (dot - want).abs() < 1e-15,
                        "({lat}, {lon}) R·Rᵀ[{i}][{j}] = {dot}"
                    );
                }
            }
        }
    }

    #[test]
    fn pole_origins_round_trip() {
        for origin in [Wgs84::new(90.0, 0.0, 0.0), Wgs84::new(-90.0, 123.0, 50.0)] {
            let plane = LocalTangentPlane::new(origin).expect("pole is a valid origin");
            for enu in [Enu::new(0.0, 0.0, 0.0), Enu::new(1000.0, -2000.0, 10.0)] {
                let p = plane.wgs84_from_enu(enu);
                assert!(p.lat_deg.is_finite() && p.lon_deg.is_finite() && p.h_m.is_finite());
                let again = plane.enu_from_wgs84(p);
                assert!(
                    enu_dist_m(enu, again) < 1e-6,
                    "{origin:?}: {enu:?} -> {again:?}"
                );
            }
        }
    }

    #[test]
    fn new_rejects_bad_origins_naming_the_field() {
        let cases = [
            (Wgs84::new(f64::NAN, 0.0, 0.0), "lat_deg"),
            (Wgs84::new(0.0, f64::INFINITY, 0.0), "lon_deg"),
            (Wgs84::new(0.0, 0.0, f64::NEG_INFINITY), "h_m"),
            (Wgs84::new(90.5, 0.0, 0.0), "lat_deg = 90.5"),
            (Wgs84::new(-90.5, 0.0, 0.0), "lat_deg = -90.5"),
            (Wgs84::new(0.0, 180.5, 0.0), "lon_deg = 180.5"),
            (Wgs84::new(0.0, -181.0, 0.0), "lon_deg = -181"),
        ];
        for (origin, needle) in cases {
            let err = LocalTangentPlane::new(origin).expect_err("origin must be rejected");
            let msg = err.to_string();
            assert!(msg.contains(needle), "{origin:?}: {msg:?} lacks {needle:?}");
        }
        assert_eq!(
            LocalTangentPlane::new(Wgs84::new(91.0, 0.0, 0.0)),
            Err(GeoError::LatitudeOutOfRange { lat_deg: 91.0 })
        );
        for lon_deg in [-180.0, 180.0] {
            assert!(LocalTangentPlane::new(Wgs84::new(0.0, lon_deg, 0.0)).is_ok());
        }
    }

    proptest! {
        #[test]
        fn wgs84_enu_wgs84_round_trip_within_1_mm(
            lat0 in -90.0..=90.0_f64,
            lon0 in -180.0..=180.0_f64,
            h0 in -500.0..=3000.0_f64,
            bearing_rad in 0.0..std::f64::consts::TAU,
            dist_m in 0.0..=50_000.0_f64,
            h_m in -500.0..=3000.0_f64,
        ) {
            let plane = ltp(lat0, lon0, h0);
            let p = offset_point(plane.origin(), bearing_rad, dist_m, h_m);
            let back = plane.wgs84_from_enu(plane.enu_from_wgs84(p));
            let err_m = separation_m(p, back);
            prop_assert!(err_m <= 1e-3, "{p:?} -> {back:?}: {err_m} m");
        }

        #[test]
        fn enu_wgs84_enu_round_trip_within_1_mm(
            lat0 in -90.0..=90.0_f64,
            lon0 in -180.0..=180.0_f64,
            h0 in -500.0..=3000.0_f64,
            bearing_rad in 0.0..std::f64::consts::TAU,
            dist_m in 0.0..=50_000.0_f64,
            u_m in -1000.0..=3000.0_f64,
        ) {
            let plane = ltp(lat0, lon0, h0);
            let enu = Enu::new(dist_m * bearing_rad.sin(), dist_m * bearing_rad.cos(), u_m);
            let again = plane.enu_from_wgs84(plane.wgs84_from_enu(enu));
            let err_m = enu_dist_m(enu, again);
            prop_assert!(err_m <= 1e-3, "{enu:?} -> {again:?}: {err_m} m");
        }
    }
}
