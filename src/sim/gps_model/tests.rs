use super::nmea_out::{epoch_lines, receiver_emit_config};
use super::stats::ErrorStats;
use super::*;
use crate::geo::{LocalTangentPlane, Wgs84};
use crate::nmea::EpochDecoder;
use crate::sim::grid::Grid;

fn run(name: &str) -> (Scenario, City, Route, GpsTrack) {
    let sc = Scenario::builtin(name).expect("shipped").expect("valid");
    let city = City::new(&sc);
    let route = Route::new(&sc, &Grid::new(&sc.city));
    let track = simulate(&sc, &city, &route, route.end_t_s);
    (sc, city, route, track)
}

fn inside(city: &City, route: &Route, t: f64) -> bool {
    let s = route.state(t);
    outage_at(city, [s.east_m, s.north_m]).is_some()
}

#[test]
fn no_fix_exactly_inside_zones_and_for_the_reacquisition_delay() {
    let (sc, city, route, track) = run("city-loop");
    // One tunnel and one outage street per lap.
    assert_eq!(
        track.outages.len(),
        2 * sc.route.laps as usize,
        "{:?}",
        track.outages
    );
    for o in &track.outages {
        let exit = o.exit_t_s.expect("left the zone");
        assert!(
            inside(&city, &route, o.enter_t_s + 0.01) && !inside(&city, &route, o.enter_t_s - 0.01),
            "{o:?}"
        );
        assert!(
            inside(&city, &route, exit - 0.01) && !inside(&city, &route, exit + 0.01),
            "{o:?}"
        );
        assert!(o.delay_s >= sc.gps.reacquisition_s[0] && o.delay_s <= sc.gps.reacquisition_s[1]);
        assert_eq!(o.first_fix_t_s, Some((exit + o.delay_s).ceil()));
    }
    assert_eq!(
        track
            .outages
            .iter()
            .filter(|o| o.cause == OutageCause::Tunnel)
            .count(),
        sc.route.laps as usize
    );
    for e in &track.epochs {
        let zone = inside(&city, &route, e.t_s);
        let reacquiring = track.outages.iter().any(|o| {
            o.exit_t_s
                .is_some_and(|x| e.t_s >= x && e.t_s < x + o.delay_s)
        });
        assert_eq!(
            e.fix.is_none(),
            zone || reacquiring,
            "t = {}: {:?}",
            e.t_s,
            e.state
        );
        if matches!(e.state, ReceiverState::Outage(OutageCause::Tunnel)) {
            assert!(e.in_view.is_empty(), "no satellites in a tunnel");
        }
    }
    let expected: f64 = track
        .outages
        .iter()
        .map(|o| o.first_fix_t_s.expect("back") - o.enter_t_s.ceil())
        .sum();
    assert_eq!(track.outage_seconds(), expected);
}

#[test]
fn first_fixes_after_an_outage_are_degraded_then_normal() {
    let (sc, _, _, track) = run("city-loop");
    let n = sc.gps.degraded_fixes as usize;
    for o in &track.outages {
        let first = o.first_fix_t_s.expect("back") as usize;
        let after: Vec<&SimFix> = track.epochs[first..]
            .iter()
            .map_while(|e| e.fix.as_ref())
            .collect();
        assert!(after.len() > n, "fixes after the outage: {}", after.len());
        assert!(after[..n].iter().all(|f| f.degraded) && !after[n].degraded);
        assert!(
            after[0].dop.hdop > after[n].dop.hdop,
            "reported HDOP falls back"
        );
        assert!(after[0].sigma_m[0] > after[n].sigma_m[0]);
    }
}

#[test]
fn error_process_has_configured_statistics_and_memory() {
    let cfg = GpsSection::default();
    let mut p = ErrorProcess::new(cfg, 99);
    let d = Dop {
        pdop: 1.8,
        hdop: 1.0,
        vdop: 1.5,
    };
    let errs: Vec<[f64; 2]> = (0..200_000)
        .map(|k| p.step(k as f64, 1.0, &d, 1.0, 0.0))
        .map(|(e, m)| {
            assert!(!m, "no multipath under open sky");
            [e[0], e[1]]
        })
        .collect();
    let s = ErrorStats::from_errors(&errs).expect("long run");
    let sigma = (cfg.bias_sigma_m.powi(2) + cfg.white_sigma_m.powi(2) / 2.0).sqrt();
    for got in [s.sigma_east_m, s.sigma_north_m] {
        assert!((got - sigma).abs() < 0.05 * sigma, "σ {got} vs {sigma}");
    }
    let mean_e = errs.iter().map(|e| e[0]).sum::<f64>() / errs.len() as f64;
    assert!(mean_e.abs() < 0.1 * sigma, "mean {mean_e}");
    let white_share = cfg.white_sigma_m.powi(2) / 2.0 / sigma.powi(2);
    let rho1 = (1.0 - white_share) * (-1.0 / cfg.bias_tau_s).exp();
    assert!(
        (s.acf_1 - rho1).abs() < 0.02,
        "acf(1) {} vs {rho1}",
        s.acf_1
    );
    let tau = s.autocorr_time_s.expect("decorrelates");
    let expected = cfg.bias_tau_s * ((1.0 - white_share) * 1f64.exp()).ln();
    assert!(
        (tau - expected).abs() < 0.2 * expected,
        "τ {tau} vs {expected}"
    );
}

#[test]
fn multipath_jumps_are_of_the_configured_size() {
    let cfg = GpsSection {
        multipath_per_min: 30.0,
        ..GpsSection::default()
    };
    let mut p = ErrorProcess::new(cfg, 5);
    let d = Dop {
        pdop: 2.0,
        hdop: 1.0,
        vdop: 1.5,
    };
    let mut jumps = 0;
    let mut was = false;
    for k in 0..20_000 {
        let (e, m) = p.step(k as f64, 1.0, &d, 1.0, 1.0);
        if m {
            let h = e[0].hypot(e[1]);
            assert!(
                h > cfg.multipath_jump_m[0] - 5.0 && h < cfg.multipath_jump_m[1] + 5.0,
                "{h}"
            );
        }
        jumps += usize::from(m && !was);
        was = m;
    }
    // ~30 per minute minus the time spent inside jumps (mean 4 s each): ~20000/60·30/(1+2) ≈ 3300.
    assert!((800..5000).contains(&jumps), "{jumps} jumps");
}

#[test]
fn canyon_streets_raise_hdop_and_bring_multipath() {
    let (_, _, _, open) = run("open-road");
    let (_, _, _, canyon) = run("canyon");
    let mean_hdop = |t: &GpsTrack| {
        let v: Vec<f64> = t
            .epochs
            .iter()
            .filter_map(|e| e.fix.as_ref())
            .filter(|f| !f.degraded)
            .map(|f| f.dop.hdop)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (ho, hc) = (mean_hdop(&open), mean_hdop(&canyon));
    assert!(ho < 1.5 && hc > 1.5 * ho, "HDOP open {ho}, canyon {hc}");
    let mp = |t: &GpsTrack| {
        t.epochs
            .iter()
            .filter(|e| e.fix.as_ref().is_some_and(|f| f.multipath))
            .count()
    };
    assert_eq!(mp(&open), 0);
    assert!(mp(&canyon) > 10, "{} multipath epochs", mp(&canyon));
    let sats = |t: &GpsTrack| {
        t.epochs
            .iter()
            .map(|e| e.in_view.iter().filter(|(s, _)| s.los).count())
            .sum::<usize>() as f64
            / t.epochs.len() as f64
    };
    assert!(sats(&canyon) < sats(&open), "satellites in line of sight");
}

#[test]
fn nmea_round_trips_through_our_parser() {
    let (sc, _, _, track) = run("city-loop");
    let o = sc.origin;
    let ltp = LocalTangentPlane::new(Wgs84::new(o.lat_deg, o.lon_deg, o.h_m)).expect("origin");
    let cfg = receiver_emit_config();
    let mut text = String::new();
    for e in track.epochs.iter().take(400) {
        for l in epoch_lines(e, &ltp, o.geoid_sep_m, &cfg) {
            text.push_str(&l);
        }
    }
    let (fixes, stats, _) = EpochDecoder::decode_all(text.as_bytes(), false);
    assert_eq!(stats.bad(), 0, "{stats:?}");
    assert_eq!(fixes.len(), 400);
    let mut valid = 0;
    let mut prev_valid = true;
    for (f, e) in fixes.iter().zip(&track.epochs) {
        assert_eq!(f.valid, e.fix.is_some(), "t = {}", e.t_s);
        if let Some(sf) = &e.fix {
            valid += 1;
            let back = ltp.enu_from_wgs84(Wgs84::new(
                f.lat_deg.expect("lat"),
                f.lon_deg.expect("lon"),
                o.h_m,
            ));
            assert!(
                (back.e_m - sf.east_m).abs() < 0.05 && (back.n_m - sf.north_m).abs() < 0.05,
                "{back:?} vs {sf:?}"
            );
            assert_eq!(f.sats_used, Some(sf.used_prns.len() as u32));
            // After a no-fix cycle (which has no GST) the accumulator has learned GSV as the
            // cycle's last sentence and closes the first fix before its GST.
            assert_eq!(f.sigma.is_some(), prev_valid, "GST parsed at t = {}", e.t_s);
            assert_eq!(f.sats_in_view, Some(e.in_view.len() as u32));
        }
        prev_valid = f.valid;
    }
    assert!(valid > 300, "{valid} valid fixes");
}

#[test]
fn another_drive_seed_is_another_day_in_the_same_city() {
    let (sc, city, route, day1) = run("bus-line");
    let mut other = sc.clone();
    other.scenario.drive_seed = Some(sc.scenario.seed ^ 0x5EED);
    let city2 = City::new(&other);
    assert_eq!(
        city2.buildings.list, city.buildings.list,
        "the city keeps its seed"
    );
    let day2 = simulate(&other, &city2, &route, route.end_t_s);
    // The same zones without a fix, other errors inside the fixes.
    assert_eq!(day1.outages.len(), day2.outages.len());
    let (e1, e2) = (day1.fix_errors_m(), day2.fix_errors_m());
    let differ = e1.iter().zip(&e2).filter(|(a, b)| a != b).count();
    assert!(
        differ > e1.len() / 2,
        "{differ} of {} fixes differ",
        e1.len()
    );
    // Without drive_seed the day is the city's.
    let mut same = sc.clone();
    same.scenario.drive_seed = Some(sc.scenario.seed);
    let again = simulate(&same, &City::new(&same), &route, route.end_t_s);
    assert_eq!(again.fix_errors_m(), e1);
}
