//! Ground truth: the left camera's pose at every frame ([`GroundTruthPose`]), in the scenario's
//! ENU frame and as WGS84 through the fixed geodetic origin ([`LocalTangentPlane`]).

use super::route::Route;
use crate::drive::GroundTruthPose;
use crate::geo::{Enu, LocalTangentPlane};

/// The truth at `t_s`: ENU `(e, n, camera height)`, `wgs84_from_enu` of it, and the yaw.
pub fn truth_at(route: &Route, ltp: &LocalTangentPlane, t_s: f64) -> GroundTruthPose {
    let st = route.state(t_s);
    let enu = Enu::new(st.east_m, st.north_m, route.camera_height_m);
    let geo = ltp.wgs84_from_enu(enu);
    GroundTruthPose {
        t_s,
        lat_deg: geo.lat_deg,
        lon_deg: geo.lon_deg,
        east_m: enu.e_m,
        north_m: enu.n_m,
        up_m: enu.u_m,
        yaw_rad: st.yaw_rad,
    }
}

/// One sample per frame `k`, at `t = k / fps`.
pub fn truth_per_frame(
    route: &Route,
    ltp: &LocalTangentPlane,
    first: usize,
    frames: usize,
    fps: f64,
) -> Vec<GroundTruthPose> {
    (first..first + frames)
        .map(|k| truth_at(route, ltp, k as f64 / fps))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::ground_truth::CSV_HEADER;
    use crate::geo::Wgs84;
    use crate::sim::grid::Grid;
    use crate::sim::path::wrap;
    use crate::sim::scenario::Scenario;

    #[test]
    fn truth_is_consistent_in_enu_wgs84_and_yaw() {
        let sc = Scenario::builtin("city-loop")
            .expect("shipped")
            .expect("valid");
        let route = Route::new(&sc, &Grid::new(&sc.city));
        let o = sc.origin;
        let ltp = LocalTangentPlane::new(Wgs84::new(o.lat_deg, o.lon_deg, o.h_m)).expect("origin");
        let fps = 30.0;
        let rows = truth_per_frame(&route, &ltp, 0, 3000, fps);
        for w in rows.windows(2) {
            let (a, b) = (w[0], w[1]);
            let back = ltp.enu_from_wgs84(Wgs84::new(b.lat_deg, b.lon_deg, o.h_m + b.up_m));
            assert!(
                (back.e_m - b.east_m).abs() < 0.01 && (back.n_m - b.north_m).abs() < 0.01,
                "{b:?} vs {back:?}"
            );
            let (de, dn) = (b.east_m - a.east_m, b.north_m - a.north_m);
            if de.hypot(dn) > 0.05 {
                let mid_yaw = a.yaw_rad + wrap(b.yaw_rad - a.yaw_rad) / 2.0;
                assert!(
                    wrap(dn.atan2(de) - mid_yaw).abs() < 0.01,
                    "yaw {mid_yaw} vs motion at t = {}",
                    b.t_s
                );
            }
            assert!((b.t_s - a.t_s - 1.0 / fps).abs() < 1e-12);
        }
        // A metre east of the origin is ~1/(R cos φ) degrees of longitude.
        let east = ltp.wgs84_from_enu(Enu::new(1000.0, 0.0, 0.0));
        let dlon =
            (east.lon_deg - o.lon_deg).to_radians() * 6_378_137.0 * o.lat_deg.to_radians().cos();
        assert!((dlon - 1000.0).abs() < 5.0, "{dlon}");
        assert!(rows[0].csv_row().split(',').count() == CSV_HEADER.split(',').count());
    }
}
