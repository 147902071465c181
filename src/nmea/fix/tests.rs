use super::*;
use crate::nmea::{parse_sentence, Framer};

fn feed(acc: &mut FixAccumulator, lines: &[&str]) -> Vec<GpsFix> {
    let mut f = Framer::new(true);
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        for raw in f.push(format!("{l}\r\n").as_bytes()) {
            let s = parse_sentence(raw.expect("framed")).expect(l);
            acc.push(&s, Timestamp::from_ms(i as i64), &mut out);
        }
    }
    out
}

const EPOCH1: [&str; 4] = [
    "$GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,",
    "$GPGSA,A,3,10,28,09,13,,,,,,,,,03.4,01.7,03.0",
    "$GPGSV,1,1,04,28,14,150,41,09,15,254,41,10,43,192,47,13,06,081,36",
    "$GPRMC,193221.00,A,2037.7279,N,08704.0848,W,00.1,201.8,231207,01,W,A",
];
const EPOCH2: [&str; 4] = [
    "$GPGGA,193222.00,2037.72832,N,08704.08469,W,1,04,1.7,-30.00,M,-13.9,M,,",
    "$GPGSA,A,3,10,28,09,13,,,,,,,,,03.4,01.7,03.0",
    "$GPGSV,1,1,04,28,14,150,41,09,15,254,41,10,43,192,47,13,06,081,36",
    "$GPRMC,193222.00,A,2037.7283,N,08704.0847,W,00.0,201.8,231207,01,W,A",
];

#[test]
fn merges_an_epoch_and_closes_on_the_learned_last_sentence() {
    let mut acc = FixAccumulator::new();
    // The first epoch closes when the second starts (time change) and teaches the closer (RMC).
    let first = feed(&mut acc, &EPOCH1);
    assert!(first.is_empty());
    let second = feed(&mut acc, &EPOCH2);
    assert_eq!(
        second.len(),
        2,
        "epoch 1 at the time change, epoch 2 on its RMC"
    );
    let f = &second[0];
    assert_eq!(f.time_of_day, NaiveTime::from_hms_opt(19, 32, 21));
    assert_eq!(f.date, NaiveDate::from_ymd_opt(2007, 12, 23));
    assert!(f.valid);
    assert_eq!(f.quality, FixQuality::Gps);
    assert_eq!(f.sats_used, Some(4));
    assert_eq!(f.used_prns, vec![10, 28, 9, 13]);
    assert_eq!(f.fix_dim, Some(3));
    assert_eq!(f.passthrough.len(), 2);
    // Last position sentence wins (as in gpsd): RMC's 4-decimal minutes.
    let lat = f.lat_deg.expect("lat");
    assert!((lat - (20.0 + 37.7279 / 60.0)).abs() < 1e-12);
    assert!((f.speed_mps.expect("speed") - 0.1 * MPS_PER_KNOT).abs() < 1e-6);
    assert!((f.alt_msl_m.expect("alt") + 30.4).abs() < 1e-4);
    assert_eq!(second[1].time_of_day, NaiveTime::from_hms_opt(19, 32, 22));
}

#[test]
fn several_gngsa_per_epoch_do_not_close_it_early() {
    let e = |s: u32| {
        vec![
            format!("$GNGGA,1200{s:02}.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,"),
            "$GNGSA,A,3,04,05,09,12,,,,,,,,,1.5,0.9,1.2,1".to_string(),
            "$GNGSA,A,3,65,66,67,68,,,,,,,,,1.5,0.9,1.2,2".to_string(),
            format!("$GNRMC,1200{s:02}.00,A,4807.03800,N,01131.00000,E,10.0,84.4,140524,,,A"),
        ]
    };
    let mut acc = FixAccumulator::new();
    let mut all = Vec::new();
    for s in 0..4 {
        let lines = e(s);
        let refs: Vec<&str> = lines.iter().map(String::as_str).collect();
        all.extend(feed(&mut acc, &refs));
    }
    assert_eq!(acc.stats.late_sentences, 0);
    assert_eq!(all.len(), 4, "epochs 0-3, the last closed on its RMC");
    for f in &all[1..] {
        assert_eq!(f.used_prns.len(), 8);
        assert!(f.speed_mps.is_some(), "RMC joined its epoch");
    }
}

#[test]
fn invalid_sentences_make_an_invalid_fix() {
    let mut acc = FixAccumulator::new();
    let mut out = feed(
        &mut acc,
        &[
            "$GPGGA,120000.00,,,,,0,00,99.99,,,,,,",
            "$GPRMC,120000.00,V,,,,,,,140524,,,N",
            "$GPGGA,120001.00,,,,,0,00,99.99,,,,,,",
        ],
    );
    assert_eq!(out.len(), 1);
    let f = out.remove(0);
    assert!(!f.valid);
    assert_eq!(f.quality, FixQuality::Invalid);
}

#[test]
fn estimated_mode_from_receiver_is_kept() {
    let mut acc = FixAccumulator::new();
    let mut out = feed(
        &mut acc,
        &[
            "$GPGGA,120000.00,4807.03800,N,01131.00000,E,6,00,,545.4,M,46.9,M,,",
            "$GPRMC,120000.00,A,4807.03800,N,01131.00000,E,10.0,84.4,140524,,,E",
        ],
    );
    out.extend(acc.flush());
    assert_eq!(out[0].quality, FixQuality::Estimated);
    assert!(out[0].valid);
}

#[test]
fn gga_only_receiver_carries_the_date_over_midnight() {
    let mut acc = FixAccumulator::new();
    let mut out = feed(
        &mut acc,
        &[
            "$GPRMC,235959.00,A,4807.03800,N,01131.00000,E,10.0,84.4,311224,,,A",
            "$GPGGA,000000.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,",
        ],
    );
    out.extend(acc.flush());
    assert_eq!(out.len(), 2);
    assert_eq!(out[1].date, NaiveDate::from_ymd_opt(2025, 1, 1));
}

#[test]
fn zda_date_matches_the_epoch_time_across_midnight() {
    let zda = NaiveDate::from_ymd_opt(2024, 1, 2)
        .and_then(|d| d.and_hms_opt(0, 0, 1))
        .expect("dt");
    let tod = NaiveTime::from_hms_opt(23, 59, 59).expect("tod");
    assert_eq!(
        nearest_date(zda, tod),
        NaiveDate::from_ymd_opt(2024, 1, 1).expect("d")
    );
}

#[test]
fn gst_sigma_joins_the_epoch() {
    let mut acc = FixAccumulator::new();
    let mut out = feed(
        &mut acc,
        &[
            "$GPGGA,120000.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,",
            "$GPGST,120000.00,1.5,2.1,1.2,45.0,1.8,1.3,3.2",
        ],
    );
    out.extend(acc.flush());
    let s = out[0].sigma.expect("sigma");
    assert!((s.lat_m - 1.8).abs() < 1e-6 && (s.lon_m - 1.3).abs() < 1e-6);
    assert!((s.alt_m.expect("alt") - 3.2).abs() < 1e-6);
}

#[test]
fn a_zda_after_its_epoch_dates_it_and_starts_no_epoch_of_its_own() {
    // hemi.log: 2 Hz GGA + VTG, a ZDA after the VTG of every other epoch.
    let mut acc = FixAccumulator::new();
    let lines = [
        "$GPGGA,194050.00,4221.8237733,N,07101.9411707,W,1,00,3.3,10.835,M,-33.320,M,,*62",
        "$GPVTG,330.63,T,345.26,M,0.00,N,0.00,K,A*20",
        "$GPZDA,194050.00,07,09,2018,00,00*6A",
        "$GPGGA,194050.50,4221.8237941,N,07101.9410746,W,1,00,3.3,10.526,M,-33.320,M,,*67",
        "$GPVTG,156.55,T,171.19,M,0.00,N,0.00,K,A*2E",
        "$GPGGA,194051.00,4221.8238054,N,07101.9410555,W,1,00,3.3,10.862,M,-33.320,M,,*6C",
        "$GPVTG,156.55,T,171.19,M,0.00,N,0.00,K,A*2E",
        "$GPZDA,194051.00,07,09,2018,00,00*6B",
    ];
    let fixes = feed(&mut acc, &lines);
    assert_eq!(fixes.len(), 3, "{fixes:#?}");
    assert!(fixes.iter().all(|f| f.valid && f.lat_deg.is_some()));
    // The first ZDA is inside the first epoch (no closer learnt yet); once VTG is learnt as
    // the closer, the third epoch closes on it and its ZDA trails, dating it afterwards.
    let date = NaiveDate::from_ymd_opt(2018, 9, 7);
    assert!(fixes.iter().all(|f| f.date == date), "{fixes:#?}");
    assert_eq!(acc.last_date.map(|(d, _)| Some(d)), Some(date));
    assert!(
        acc.peek().is_none(),
        "no epoch left open by the trailing ZDA"
    );
    assert_eq!(acc.stats.late_sentences, 0);
}
