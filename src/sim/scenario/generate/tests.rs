use super::zones::{clear_of, turn};
use super::*;
use proptest::prelude::*;

fn tunnel_length_m(sc: &Scenario, t: &super::super::TunnelSection) -> f64 {
    let grid = Grid::new(&sc.city);
    t.spans
        .iter()
        .flat_map(|s| Grid::span_segments(*s))
        .map(|s| {
            let [a, b] = Grid::ends(s).map(|n| grid.node_xy(n));
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum()
}

#[test]
fn two_hundred_seeds_validate_round_trip_and_vary() {
    let (mut left, mut right, mut straight, mut starts, mut fast, mut night) = (0, 0, 0, 0, 0, 0);
    let (mut canyons, mut outages, mut curves) = (0, 0, 0);
    for seed in 0..200u64 {
        let sc = generate(seed, 3.0).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let text = to_toml(&sc).expect("toml");
        let back = Scenario::from_toml(&text, "generated").expect("validates");
        assert_eq!(back, sc, "seed {seed} round trip");
        assert_eq!(sc.scenario.name, format!("random-{seed}"));
        assert!(sc.tunnel.len() <= 3, "seed {seed}");
        for t in &sc.tunnel {
            let l = tunnel_length_m(&sc, t);
            assert!((100.0..=1000.0).contains(&l), "seed {seed}: tunnel {l} m");
        }
        // GPS-less zones keep open sky between them (zones.rs).
        let zones: Vec<Vec<_>> = sc
            .tunnel
            .iter()
            .map(|t| &t.spans)
            .chain(sc.outage.iter().map(|o| &o.spans))
            .map(|spans| spans.iter().flat_map(|s| Grid::span_segments(*s)).collect())
            .collect();
        for (a, za) in zones.iter().enumerate() {
            for zb in &zones[a + 1..] {
                assert!(
                    clear_of(&sc, za, zb),
                    "seed {seed}: zones closer than CLEAR_M"
                );
            }
        }
        let d = &sc.scenario.description;
        left += usize::from(d.contains("left turn") || d.contains("left curve"));
        right += usize::from(d.contains("right turn") || d.contains("right curve"));
        straight += usize::from(d.contains("straight"));
        starts += usize::from(d.contains("start in"));
        fast += usize::from(sc.route.speed_limit_kmh >= 100.0);
        canyons += usize::from(!sc.city.canyon.is_empty());
        outages += usize::from(!sc.outage.is_empty());
        curves += usize::from(sc.route.curve.iter().any(|c| c.radius_m > 20.0));
        for l in &sc.lighting {
            assert!((7.0..=22.0).contains(&l.time_of_day_h), "seed {seed}");
        }
        night += usize::from(sc.lighting.iter().any(|l| l.time_of_day_h >= 19.5));
        assert!(sc.route.speed_limit_kmh <= 130.0);
        assert!((0..sc.route.waypoints.len()).any(|k| turn(&sc, k) != 0));
    }
    for (what, n) in [
        ("left", left),
        ("right", right),
        ("straight", straight),
        ("fast", fast),
        ("night", night),
        ("canyon", canyons),
        ("outage", outages),
        ("curve", curves),
    ] {
        assert!(n >= 10, "{what}: only {n} of 200");
    }
    assert!(
        (25..=75).contains(&starts),
        "start in a zone: {starts} of 200"
    );
}

#[test]
fn same_seed_same_text_other_seed_other_text() {
    for seed in [0, 7, u64::MAX] {
        let a = to_toml(&generate(seed, 3.0).expect("a")).expect("toml");
        let b = to_toml(&generate(seed, 3.0).expect("b")).expect("toml");
        assert_eq!(a, b, "seed {seed}");
    }
    assert_ne!(
        to_toml(&generate(1, 3.0).expect("1")).expect("toml"),
        to_toml(&generate(2, 3.0).expect("2")).expect("toml")
    );
}

#[test]
fn drive_lasts_about_the_minutes_asked() {
    for seed in 0..40u64 {
        for minutes in [0.2, 3.0, 10.0] {
            let sc = generate(seed, minutes).expect("valid");
            let route = Route::new(&sc, &Grid::new(&sc.city));
            let t = sc.scenario.duration_s.unwrap_or(route.end_t_s);
            let want = minutes * 60.0;
            assert!(
                t >= 0.5 * want && t <= 1.6 * want.max(1.0) + 1.0 || sc.route.laps == 1,
                "seed {seed}, {minutes} min: {t} s"
            );
            assert!(t <= 1.6 * want + 1.0, "seed {seed}, {minutes} min: {t} s");
        }
    }
}

#[test]
fn minutes_out_of_range_is_named() {
    for m in [0.0, -1.0, f64::NAN, 500.0] {
        let e = generate(1, m).expect_err("rejected").to_string();
        assert!(e.contains("--minutes"), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn any_seed_round_trips_through_toml(seed in any::<u64>(), minutes in 0.1f64..20.0) {
        let sc = generate(seed, minutes).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let text = to_toml(&sc).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let back = Scenario::from_toml(&text, "prop").map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(back, sc);
    }
}
