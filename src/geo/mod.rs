//! Geodesy: WGS84 geodetic ↔ ECEF ↔ local East-North-Up tangent plane (pure, f64, SI units).
//!
//! Frames:
//! - [`Wgs84`]: geodetic latitude/longitude in degrees, ellipsoidal height in metres (not MSL).
//! - [`Ecef`]: Earth-centred Earth-fixed Cartesian, metres; +x through (0°, 0°), +z to the north pole.
//! - [`Enu`]: local East-North-Up, metres, relative to a [`LocalTangentPlane`] origin.

pub mod enu;
pub mod wgs84;

pub use enu::{Enu, LocalTangentPlane};
pub use wgs84::{
    ecef_from_wgs84, meridian_radius_m, meters_per_degree, prime_vertical_radius_m,
    wgs84_from_ecef, Ecef, Wgs84,
};

/// Invalid geodetic input; each variant names the offending field and carries its value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GeoError {
    /// `field` (`lat_deg`, `lon_deg` or `h_m`) is NaN or infinite.
    #[error("{field} = {value} is not finite")]
    NonFinite {
        /// Name of the offending field.
        field: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// Latitude outside [−90, 90] degrees.
    #[error("lat_deg = {lat_deg} is outside [-90, 90]")]
    LatitudeOutOfRange {
        /// The rejected latitude, degrees.
        lat_deg: f64,
    },
    /// Longitude outside [−180, 180] degrees.
    #[error("lon_deg = {lon_deg} is outside [-180, 180]")]
    LongitudeOutOfRange {
        /// The rejected longitude, degrees.
        lon_deg: f64,
    },
}

#[cfg(test)]
pub(crate) mod test_util {
    use super::{meters_per_degree, Wgs84};

    /// Separation of two nearby geodetic points, metres: Δlat·(M π/180), Δlon·(N cos φ π/180), Δh.
    pub(crate) fn separation_m(a: Wgs84, b: Wgs84) -> f64 {
        let (m_per_deg_lat, m_per_deg_lon) = meters_per_degree(a.lat_deg);
        let mut dlon_deg = b.lon_deg - a.lon_deg;
        if dlon_deg > 180.0 {
            dlon_deg -= 360.0;
        } else if dlon_deg < -180.0 {
            dlon_deg += 360.0;
        }
        let dn = (b.lat_deg - a.lat_deg) * m_per_deg_lat;
        let de = dlon_deg * m_per_deg_lon;
        let du = b.h_m - a.h_m;
        (dn * dn + de * de + du * du).sqrt()
    }
}
