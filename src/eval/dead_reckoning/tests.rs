use super::*;
use crate::drive::TimedFix;
use crate::geo::Wgs84;
use crate::nmea::{FixQuality, GpsFix, NmeaStats};
use crate::time::Timestamp;
use chrono::NaiveDate;

fn ltp() -> LocalTangentPlane {
    LocalTangentPlane::new(Wgs84::new(40.4818, -3.3643, 640.0)).expect("valid origin")
}

/// An epoch at `t_s`: valid at `(east, north)` with RMC speed/course when given, else invalid.
fn epoch(t_s: f64, at: Option<[f64; 2]>, speed_course: Option<(f64, f64)>) -> TimedFix {
    let mut fix = GpsFix::empty(Timestamp::from_secs_f64(t_s));
    if let Some([e, n]) = at {
        let g = ltp().wgs84_from_enu(Enu::new(e, n, 0.0));
        fix.lat_deg = Some(g.lat_deg);
        fix.lon_deg = Some(g.lon_deg);
        fix.quality = FixQuality::Gps;
        fix.valid = true;
    }
    if let Some((s, c)) = speed_course {
        fix.speed_mps = Some(s);
        fix.course_deg = Some(c);
    }
    TimedFix { t_s, fix }
}

fn log(fixes: Vec<TimedFix>) -> GpsLog {
    GpsLog {
        fixes,
        stats: NmeaStats::default(),
        utc_start: NaiveDate::from_ymd_opt(2024, 5, 14)
            .and_then(|d| d.and_hms_opt(10, 0, 0))
            .expect("date"),
        untimed: 0,
    }
}

fn close(row: &TrajectoryRow, e: f64, n: f64) -> bool {
    (row.east_m - e).hypot(row.north_m - n) < 1e-6
}

/// Driving east at 10 m/s with RMC speed and course 90°: two invalid epochs (the receiver still
/// talks in the tunnel) and then three missing ones are extrapolated straight on, even though
/// the true path turned north inside; the first fix after the gap is taken as received.
#[test]
fn gaps_continue_at_the_last_speed_and_course() {
    let mut fixes: Vec<TimedFix> = (0..=3)
        .map(|k| {
            let t = f64::from(k);
            epoch(t, Some([10.0 * t, 0.0]), Some((10.0, 90.0)))
        })
        .collect();
    fixes.push(epoch(4.0, None, None));
    fixes.push(epoch(5.0, None, None));
    // Epochs 6, 7 and 8 missing; GPS back at 9 s, 40 m north of the straight line.
    fixes.push(epoch(9.0, Some([60.0, 40.0]), Some((10.0, 0.0))));
    let rows = trajectory_dead_reckoning(&log(fixes), &ltp());
    let t: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
    assert_eq!(t, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    for (row, k) in rows[4..9].iter().zip(4..) {
        assert_eq!(row.source, Source::DeadReckoning);
        assert!(close(row, 10.0 * f64::from(k), 0.0), "{row:?}");
        let back = ltp().enu_from_wgs84(Wgs84::new(row.lat_deg, row.lon_deg, 640.0));
        assert!((back.e_m - row.east_m).abs() < 1e-6);
    }
    assert_eq!(rows[9].source, Source::Gps);
    assert!(close(&rows[9], 60.0, 40.0));
}

/// Without RMC speed and course (GGA-only receivers) the velocity comes from the last two
/// fixes; before the first fix there is nothing to extrapolate.
#[test]
fn without_rmc_the_velocity_comes_from_the_last_two_fixes() {
    let fixes = vec![
        epoch(0.0, None, None),
        epoch(1.0, Some([0.0, 0.0]), None),
        epoch(2.0, Some([3.0, 4.0]), None),
        epoch(3.0, None, None),
        epoch(4.0, None, None),
    ];
    let rows = trajectory_dead_reckoning(&log(fixes), &ltp());
    assert_eq!(rows.len(), 5);
    assert_eq!(rows[0].source, Source::None);
    assert!(!rows[0].has_position());
    assert!(close(&rows[3], 6.0, 8.0), "{:?}", rows[3]);
    assert!(close(&rows[4], 9.0, 12.0), "{:?}", rows[4]);
}

/// A receiver at 5 Hz: the period is its median spacing, so a 1 s gap gets four rows.
#[test]
fn the_period_follows_the_receiver() {
    let mut fixes: Vec<TimedFix> = (0..10)
        .map(|k| {
            let t = f64::from(k) * 0.2;
            epoch(t, Some([5.0 * t, 0.0]), Some((5.0, 90.0)))
        })
        .collect();
    fixes.push(epoch(2.8, Some([14.0, 0.0]), Some((5.0, 90.0))));
    let rows = trajectory_dead_reckoning(&log(fixes), &ltp());
    let extrapolated: Vec<f64> = rows
        .iter()
        .filter(|r| r.source == Source::DeadReckoning)
        .map(|r| r.t_s)
        .collect();
    assert_eq!(extrapolated.len(), 4, "{extrapolated:?}");
    assert!((extrapolated[0] - 2.0).abs() < 1e-9 && (extrapolated[3] - 2.6).abs() < 1e-9);
}
