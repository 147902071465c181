use super::*;
use crate::sim::path::wrap;

fn city_loop() -> (Scenario, Route) {
    let sc = Scenario::builtin("city-loop")
        .expect("shipped")
        .expect("valid");
    let grid = Grid::new(&sc.city);
    let route = Route::new(&sc, &grid);
    (sc, route)
}

#[test]
fn knots_respect_acceleration_and_deceleration_limits() {
    let (sc, route) = city_loop();
    let (a_max, d_max) = (sc.route.max_accel_mps2, sc.route.max_decel_mps2);
    let (mut a_seen, mut d_seen) = (0.0f64, 0.0f64);
    for w in route.knots.windows(2) {
        let ds = w[1].s_m - w[0].s_m;
        assert!(ds >= 0.0 && w[1].t_s >= w[0].t_s);
        if ds > 0.0 {
            let a = (w[1].v_mps.powi(2) - w[0].v_mps.powi(2)) / (2.0 * ds);
            a_seen = a_seen.max(a);
            d_seen = d_seen.max(-a);
        }
    }
    assert!(
        a_seen <= a_max + 1e-9 && a_seen > 0.5 * a_max,
        "max accel {a_seen}"
    );
    assert!(
        d_seen <= d_max + 1e-9 && d_seen > 0.3 * d_max,
        "max decel {d_seen}"
    );
}

#[test]
fn sampled_speed_obeys_limits_turns_and_finite_differences() {
    let (sc, route) = city_loop();
    let dt = 0.02;
    let mut prev = route.state(0.0);
    let mut t = dt;
    let mut v_peak = 0.0f64;
    let lap_len = route.lap_length_m();
    while t <= route.end_t_s + 1.0 {
        let st = route.state(t);
        let x = (st.s_m / route.total_length_m()) * (route.limit_mps.len() - 1) as f64;
        let at = |k: f64| route.limit_mps[(k as usize).min(route.limit_mps.len() - 1)];
        let limit = at(x.floor()).max(at(x.ceil()));
        assert!(
            st.speed_mps <= limit + 1e-6,
            "{} m/s over the limit {limit} at t = {t}",
            st.speed_mps
        );
        let lat = st.speed_mps.powi(2) * st.curvature.abs();
        assert!(
            lat <= sc.route.max_lateral_mps2 + 1e-6,
            "lateral {lat} m/s² at t = {t}"
        );
        let a = (st.speed_mps - prev.speed_mps) / dt;
        assert!(
            a <= sc.route.max_accel_mps2 + 1e-6 && -a <= sc.route.max_decel_mps2 + 1e-6,
            "a = {a} at t = {t}"
        );
        // Position and yaw follow the speed: |Δp| ≈ v Δt, yaw is the direction of motion.
        let (de, dn) = (st.east_m - prev.east_m, st.north_m - prev.north_m);
        let moved = de.hypot(dn);
        assert!(
            (moved - (st.s_m - prev.s_m)).abs() < 1e-3 + 0.01 * moved,
            "moved {moved} at t = {t}"
        );
        if moved > 0.05 && (prev.s_m / lap_len).floor() == (st.s_m / lap_len).floor() {
            assert!(
                wrap(dn.atan2(de) - st.yaw_rad).abs() < 0.02,
                "yaw off the path at t = {t}"
            );
        }
        v_peak = v_peak.max(st.speed_mps);
        prev = st;
        t += dt;
    }
    assert!(
        v_peak > 0.9 * sc.route.speed_limit_kmh / 3.6,
        "peak {v_peak} m/s"
    );
    assert!(
        (prev.s_m - route.total_length_m()).abs() < 1e-6,
        "drives all laps"
    );
    assert_eq!(prev.speed_mps, 0.0, "parked at the end");
}

#[test]
fn stops_last_as_configured_at_zero_speed() {
    let (sc, route) = city_loop();
    let expected: usize = sc
        .route
        .stop
        .iter()
        .map(|s| s.laps.as_ref().map_or(sc.route.laps as usize, |l| l.len()))
        .sum();
    assert_eq!(route.stops.len(), expected);
    assert!(expected >= 2);
    let dt = 0.01;
    for st in &route.stops {
        let mut t = st.t_s - 30.0;
        let (mut first, mut last) = (None, None);
        while t < st.t_s + st.duration_s + 30.0 {
            let s = route.state(t);
            if s.speed_mps == 0.0 && (s.s_m - st.s_m).abs() < 1e-9 {
                first.get_or_insert(t);
                last = Some(t);
            }
            t += dt;
        }
        let (first, last) = (first.expect("stands still"), last.expect("stands still"));
        assert!(
            ((last - first) - st.duration_s).abs() <= 2.0 * dt,
            "stood {} s, configured {}",
            last - first,
            st.duration_s
        );
        let before = route.state(st.t_s - 2.0);
        assert!(before.speed_mps > 0.5, "approaches moving");
        assert!(
            route.path.at(st.s_m % route.lap_length_m()).curvature == 0.0,
            "stops on a straight"
        );
    }
}

#[test]
fn camera_looks_along_the_heading_from_its_height() {
    let (sc, route) = city_loop();
    for t in [3.0, 50.0, 120.0, 333.0] {
        let st = route.state(t);
        let pose = route.world_from_left_camera(t);
        let forward = pose.rotation * nalgebra::Vector3::z();
        let down = pose.rotation * nalgebra::Vector3::y();
        let right = pose.rotation * nalgebra::Vector3::x();
        assert!(
            (forward.x - st.yaw_rad.cos()).abs() < 1e-9
                && (forward.y - st.yaw_rad.sin()).abs() < 1e-9
        );
        assert!((down.z + 1.0).abs() < 1e-9);
        assert!(right.cross(&down).dot(&forward) > 0.999, "right-handed");
        assert!((pose.translation.z - sc.camera.height_m).abs() < 1e-12);
        assert!((pose.translation.x - st.east_m).abs() < 1e-12);
    }
}

#[test]
fn city_loop_is_about_two_kilometres_driven_three_times() {
    let (_, route) = city_loop();
    assert!(
        (1700.0..2300.0).contains(&route.lap_length_m()),
        "{}",
        route.lap_length_m()
    );
    assert!(route.laps >= 3);
}

#[test]
fn highway_speeds_slow_for_large_radius_corners() {
    let sc = Scenario::builtin("highway")
        .expect("shipped")
        .expect("valid");
    let route = Route::new(&sc, &Grid::new(&sc.city));
    let a_lat = sc.route.max_lateral_mps2;
    let (mut v_top, mut v_curve, mut in_curve) = (0.0f64, 0.0f64, false);
    let mut t = 0.0;
    while t <= route.end_t_s {
        let st = route.state(t);
        v_top = v_top.max(st.speed_mps);
        let lat = st.speed_mps.powi(2) * st.curvature.abs();
        assert!(lat <= a_lat + 1e-6, "lateral {lat} m/s² at t = {t}");
        // The 55 m curve inside the tunnel (a left turn: curvature +1/55).
        if (st.curvature - 1.0 / 55.0).abs() < 1e-9 {
            in_curve = true;
            v_curve = v_curve.max(st.speed_mps);
        }
        t += 0.05;
    }
    assert!(v_top * 3.6 > 125.0, "top speed {} km/h", v_top * 3.6);
    assert!(in_curve, "drives the tunnel curve");
    assert!(
        v_curve <= (a_lat * 55.0).sqrt() + 1e-6 && v_curve > 0.8 * (a_lat * 55.0).sqrt(),
        "curve speed {v_curve} m/s"
    );
}
