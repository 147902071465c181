use super::*;
use crate::config::Config;
use crate::geo::{Enu, LocalTangentPlane, Wgs84};
use crate::nmea::{Body, Decoder, Sentence};
use chrono::NaiveDate;

/// A cycle's sentences, decoded (checksums required).
fn decoded(sentences: &[String]) -> Vec<Sentence> {
    let mut dec = Decoder::new(false);
    let mut out = Vec::new();
    dec.push(sentences.concat().as_bytes(), |r| out.extend(r.ok()));
    dec.finish(|r| out.extend(r.ok()));
    out
}

fn utc_start() -> NaiveDateTime {
    NaiveDate::from_ymd_opt(2024, 5, 14)
        .and_then(|d| d.and_hms_opt(10, 0, 0))
        .expect("date")
}

/// 10 Hz rows driving east at 10 m/s: fused until 3 s, vision alone after, nothing before 0.5 s.
fn rows() -> Vec<TrajectoryRow> {
    let ltp = LocalTangentPlane::new(Wgs84::new(40.48, -3.36, 640.0)).expect("origin");
    (0..=60)
        .map(|k| {
            let t_s = f64::from(k) * 0.1;
            let e = 10.0 * t_s;
            let g = ltp.wgs84_from_enu(Enu::new(e, 0.0, 0.0));
            let source = match t_s {
                t if t < 0.5 => Source::None,
                t if t <= 3.0 => Source::Fused,
                _ => Source::Vision,
            };
            let none = source == Source::None;
            TrajectoryRow {
                t_s,
                lat_deg: if none { f64::NAN } else { g.lat_deg },
                lon_deg: if none { f64::NAN } else { g.lon_deg },
                east_m: if none { f64::NAN } else { e },
                north_m: 0.0,
                sigma_e_m: 1.5,
                sigma_n_m: 2.5,
                source,
            }
        })
        .collect()
}

#[test]
fn one_cycle_per_second_with_the_kind_of_its_row() {
    let gw = Config::default_config().expect("defaults").gateway();
    let cycles = track_cycles(&rows(), &[], utc_start(), &gw.emit, 1.0);
    let t: Vec<f64> = cycles.iter().map(|c| c.0).collect();
    assert_eq!(t, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let quality = |sentences: &[String]| {
        decoded(sentences)
            .into_iter()
            .find_map(|s| match s.body {
                Body::Gga(g) => Some(g.fix_type.map(|f| format!("{f:?}"))),
                _ => None,
            })
            .flatten()
    };
    let kinds: Vec<Option<String>> = cycles.iter().map(|c| quality(&c.1)).collect();
    assert_eq!(kinds[0].as_deref(), Some("Invalid"), "{kinds:?}");
    assert_eq!(kinds[1].as_deref(), Some("Gps"), "{kinds:?}");
    assert_eq!(kinds[3].as_deref(), Some("Gps"), "{kinds:?}");
    assert_eq!(kinds[4].as_deref(), Some("Estimated"), "{kinds:?}");
    assert_eq!(kinds[6].as_deref(), Some("Estimated"), "{kinds:?}");
    // The UTC advances with the cycles.
    assert!(cycles[2]
        .1
        .iter()
        .any(|s| s.starts_with("$GPGGA,100002.00,")));
}

#[test]
fn speed_and_course_come_from_the_track() {
    let gw = Config::default_config().expect("defaults").gateway();
    let cycles = track_cycles(&rows(), &[], utc_start(), &gw.emit, 1.0);
    let rmc = decoded(&cycles[5].1)
        .into_iter()
        .find_map(|s| match s.body {
            Body::Rmc(r) => Some(r),
            _ => None,
        })
        .expect("an RMC");
    let knots = rmc.speed_over_ground.expect("speed");
    assert!(
        (f64::from(knots) - 10.0 / 0.514_444).abs() < 0.05,
        "{knots} kn"
    );
    let course = rmc.true_course.expect("course");
    assert!((f64::from(course) - 90.0).abs() < 0.01, "{course}°");
}

#[test]
fn nothing_to_emit_without_rows_or_rate() {
    let gw = Config::default_config().expect("defaults").gateway();
    assert!(track_cycles(&[], &[], utc_start(), &gw.emit, 1.0).is_empty());
    assert!(track_cycles(&rows(), &[], utc_start(), &gw.emit, 0.0).is_empty());
}
