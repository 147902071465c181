use super::*;
use crate::nmea::{parse_sentence, Body, FixAccumulator, FixQuality, Framer, GpsFix};
use crate::time::Timestamp;
use chrono::NaiveDate;
use proptest::prelude::*;

fn cfg(version: NmeaVersion) -> EmitConfig {
    EmitConfig {
        talker: Talker::GP,
        version,
        sentences: SentenceSet {
            gga: true,
            rmc: true,
            vtg: true,
            gsa: true,
            gst: true,
            gll: true,
            zda: true,
            gsv: true,
        },
        compat_estimated: false,
    }
}

fn fix(kind: FixKind, lat: f64, lon: f64) -> OutputFix {
    OutputFix {
        utc: NaiveDate::from_ymd_opt(2024, 5, 14)
            .and_then(|d| d.and_hms_milli_opt(12, 34, 56, 780)),
        kind,
        differential: false,
        lat_deg: lat,
        lon_deg: lon,
        alt_msl_m: Some(545.4),
        geoid_sep_m: Some(46.9),
        sats_used: Some(8),
        hdop: Some(0.9),
        pdop: Some(1.5),
        vdop: Some(1.2),
        used_prns: vec![4, 5, 9, 12],
        speed_mps: Some(13.5),
        course_deg: Some(84.42),
        sigma: Some(OutputSigma {
            lat_m: 1.8,
            lon_m: 1.3,
            alt_m: Some(3.2),
        }),
    }
}

/// Emits a cycle and decodes it back through our own framer + parser + accumulator.
fn round_trip(c: &EmitConfig, f: &OutputFix) -> (Vec<String>, GpsFix) {
    let mut lines = Vec::new();
    c.emit_cycle(f, &[], &mut lines);
    let mut framer = Framer::new(false);
    let mut acc = FixAccumulator::new();
    let mut out = Vec::new();
    for l in &lines {
        assert!(l.ends_with("\r\n") && l.len() <= 84, "{l:?}");
        for raw in framer.push(l.as_bytes()) {
            let s = parse_sentence(raw.expect("framed")).expect(l);
            acc.push(&s, Timestamp::from_ms(0), &mut out);
        }
    }
    out.extend(acc.flush());
    assert_eq!(out.len(), 1);
    (lines, out.remove(0))
}

#[test]
fn gga_matches_a_hand_checked_sentence() {
    let c = cfg(NmeaVersion::V23);
    let f = fix(FixKind::Gps, 48.1173, 11.516666667);
    assert_eq!(
        c.gga(&f, true),
        "$GPGGA,123456.78,4807.03800,N,01131.00000,E,1,08,0.90,545.40,M,46.90,M,,*5C\r\n"
    );
}

#[test]
fn fix_kinds_map_to_quality_and_mode() {
    let c = cfg(NmeaVersion::V41);
    for (kind, q, status, mode) in [
        (FixKind::Gps, ",1,", ",A,", ",A,V*"),
        (FixKind::Fused, ",1,", ",A,", ",A,V*"),
        (FixKind::Estimated, ",6,", ",A,", ",E,V*"),
        (FixKind::None, ",0,", ",V,", ",N,V*"),
    ] {
        let f = fix(kind, 48.1, 11.5);
        let have = kind != FixKind::None;
        let gga = c.gga(&f, have);
        assert!(
            gga.contains(&format!("E{q}")) || gga.contains(&format!(",{q}")),
            "{gga}"
        );
        let rmc = c.rmc(&f, have);
        assert!(
            rmc.starts_with(&format!("$GPRMC,123456.78{status}")),
            "{rmc}"
        );
        assert!(rmc.contains(mode), "{rmc}");
    }
    let compat = EmitConfig {
        compat_estimated: true,
        ..c
    };
    let f = fix(FixKind::Estimated, 48.1, 11.5);
    assert!(compat.gga(&f, true).contains(",E,1,08,"));
    assert!(compat.rmc(&f, true).contains(",A,V*"));
}

#[test]
fn no_fix_has_empty_position_fields() {
    let c = cfg(NmeaVersion::V23);
    let f = fix(FixKind::None, 48.1, 11.5);
    assert_eq!(
        c.gga(&f, false),
        "$GPGGA,123456.78,,,,,0,08,0.90,,M,,M,,*5F\r\n"
    );
    assert!(c
        .rmc(&f, false)
        .starts_with("$GPRMC,123456.78,V,,,,,,,140524,,,N*"));
}

#[test]
fn minutes_never_print_as_sixty() {
    let c = cfg(NmeaVersion::V23);
    let f = fix(FixKind::Gps, 47.999_999_999, -0.000_000_001);
    let gga = c.gga(&f, true);
    assert!(gga.contains(",4800.00000,N,00000.00000,E,"), "{gga}");
}

#[test]
fn receiver_gsa_passes_through_only_for_measured_fixes() {
    let c = cfg(NmeaVersion::V23);
    let pass = vec![
        "$GPGSA,A,3,10,28,09,13,,,,,,,,,03.4,01.7,03.0*00".to_string(),
        "$GPGSV,1,1,01,28,14,150,41*4A".to_string(),
    ];
    let mut out = Vec::new();
    c.emit_cycle(&fix(FixKind::Gps, 48.1, 11.5), &pass, &mut out);
    assert!(out
        .iter()
        .any(|s| s == "$GPGSA,A,3,10,28,09,13,,,,,,,,,03.4,01.7,03.0*00\r\n"));
    assert!(out.iter().any(|s| s.starts_with("$GPGSV")));
    out.clear();
    c.emit_cycle(&fix(FixKind::Estimated, 48.1, 11.5), &pass, &mut out);
    assert!(out.iter().any(|s| s.starts_with("$GPGSA,A,3,04,05,09,12,")));
}

proptest! {
    #[test]
    fn emit_then_parse_round_trips(
        lat in -89.999f64..89.999, lon in -179.999f64..179.999,
        speed in 0.0f64..70.0, course in 0.0f64..359.99,
        v41 in any::<bool>(), est in any::<bool>(),
    ) {
        let c = cfg(if v41 { NmeaVersion::V41 } else { NmeaVersion::V23 });
        let mut f = fix(if est { FixKind::Estimated } else { FixKind::Gps }, lat, lon);
        f.speed_mps = Some(speed);
        f.course_deg = Some(course);
        let (lines, back) = round_trip(&c, &f);
        prop_assert!(back.valid, "{lines:?}");
        // 5 decimals of minutes: rounding error ≤ 0.5e-5′ = 8.4e-8°.
        prop_assert!((back.lat_deg.unwrap_or(f64::NAN) - lat).abs() < 8.5e-8);
        prop_assert!((back.lon_deg.unwrap_or(f64::NAN) - lon).abs() < 8.5e-8);
        prop_assert!((back.speed_mps.unwrap_or(f64::NAN) - speed).abs() < 0.001);
        prop_assert!((back.course_deg.unwrap_or(f64::NAN) - course).abs() < 0.006);
        prop_assert_eq!(back.utc(), f.utc.map(|t| t.with_nanosecond(780_000_000).unwrap_or(t)));
        prop_assert_eq!(back.quality, if est { FixQuality::Estimated } else { FixQuality::Gps });
        let s = back.sigma.expect("gst");
        prop_assert!((s.lat_m - 1.8).abs() < 1e-3);
    }
}

#[test]
fn every_emitted_sentence_parses_as_its_kind() {
    let c = cfg(NmeaVersion::V41);
    let mut out = Vec::new();
    c.emit_cycle(&fix(FixKind::Fused, -33.9, 151.2), &[], &mut out);
    let mut framer = Framer::new(false);
    let mut kinds = Vec::new();
    for l in &out {
        for raw in framer.push(l.as_bytes()) {
            let s = parse_sentence(raw.expect("framed")).expect(l);
            if let Body::Gsa(g) = &s.body {
                assert_eq!(g.prns, vec![4, 5, 9, 12]);
            }
            kinds.push(s.kind);
        }
    }
    assert_eq!(kinds.len(), 7, "{out:?}");
}

#[test]
fn course_wraps_into_0_to_360() {
    let c = cfg(NmeaVersion::V23);
    let mut f = fix(FixKind::Gps, 48.1, 11.5);
    f.course_deg = Some(359.996);
    assert!(
        c.rmc(&f, true).contains(",0.00,140524,"),
        "{}",
        c.rmc(&f, true)
    );
    f.course_deg = Some(-90.0);
    assert!(c.vtg(&f, true).starts_with("$GPVTG,270.00,T,"));
}

#[test]
fn gga_is_the_last_timed_sentence_of_every_cycle() {
    let c = cfg(NmeaVersion::V41);
    for kind in [FixKind::Gps, FixKind::Estimated, FixKind::None] {
        let mut out = Vec::new();
        c.emit_cycle(&fix(kind, 48.1, 11.5), &[], &mut out);
        let kinds: Vec<&str> = out.iter().map(|s| &s[3..6]).collect();
        let gga = kinds.iter().position(|k| *k == "GGA").expect("gga");
        assert!(
            kinds[..gga].contains(&"RMC") && kinds[..gga].contains(&"GLL"),
            "{kinds:?}"
        );
        assert!(
            kinds[gga + 1..]
                .iter()
                .all(|k| ["GSA", "GSV", "GST", "ZDA"].contains(k)),
            "{kinds:?}"
        );
    }
}

#[test]
fn absurd_values_are_left_empty_and_every_sentence_still_parses() {
    let c = cfg(NmeaVersion::V41);
    let mut f = fix(FixKind::Estimated, -89.999_999, -179.999_999);
    f.speed_mps = Some(5.1e37);
    f.course_deg = Some(f64::NAN);
    f.hdop = Some(f64::INFINITY);
    f.alt_msl_m = Some(-999_999.99);
    f.geoid_sep_m = Some(1e300);
    f.sigma = Some(OutputSigma {
        lat_m: 1e7,
        lon_m: 999_999.0,
        alt_m: Some(f64::NAN),
    });
    let mut out = Vec::new();
    c.emit_cycle(&f, &[], &mut out);
    let mut framer = Framer::new(false);
    for l in &out {
        assert!(l.len() <= 102 + 2, "{l:?}");
        for raw in framer.push(l.as_bytes()) {
            parse_sentence(raw.expect("framed")).expect(l);
        }
    }
    let rmc = out.iter().find(|l| l.starts_with("$GPRMC")).expect("rmc");
    assert!(rmc.contains(",W,,,"), "no speed, no course: {rmc}");
}

#[test]
fn receiver_times_keep_their_millisecond_and_a_leap_second_prints_as_60() {
    let c = cfg(NmeaVersion::V23);
    let day = NaiveDate::from_ymd_opt(2016, 12, 31).expect("date");
    let cases = [
        (day.and_hms_milli_opt(12, 34, 56, 780), "123456.78"),
        (day.and_hms_milli_opt(12, 34, 56, 123), "123456.123"),
        (day.and_hms_milli_opt(23, 59, 59, 1500), "235960.50"),
        (day.and_hms_milli_opt(23, 59, 59, 1000), "235960.00"),
    ];
    for (utc, text) in cases {
        let f = OutputFix {
            utc,
            ..fix(FixKind::Gps, 48.1, 11.5)
        };
        let (lines, back) = round_trip(&c, &f);
        let gga = lines.iter().find(|l| l.starts_with("$GPGGA")).expect("GGA");
        assert!(gga.starts_with(&format!("$GPGGA,{text},")), "{gga}");
        assert_eq!(back.utc(), utc, "{gga}");
    }
}
