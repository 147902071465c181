use super::*;
use crate::nmea::{NmeaVersion, SentenceSet, Talker};

fn cfg(rate_hz: u32) -> GatewayConfig {
    GatewayConfig {
        emit: EmitConfig {
            talker: Talker::GP,
            version: NmeaVersion::V23,
            sentences: SentenceSet {
                gga: true,
                rmc: true,
                vtg: true,
                gsa: true,
                gst: true,
                ..Default::default()
            },
            compat_estimated: false,
        },
        rate_hz,
        fix_timeout_ms: 1500,
        uere_m: 7.22,
        allow_missing_checksum: false,
    }
}

fn with_cs(body: &str) -> String {
    let cs = crate::nmea::checksum::xor_checksum(body.as_bytes());
    format!("${body}*{cs:02X}\r\n")
}

fn epoch(sec: u32, quality: u8) -> String {
    let (status, mode) = match quality {
        0 => ('V', 'N'),
        6 => ('A', 'E'),
        _ => ('A', 'A'),
    };
    let pos = if quality == 0 {
        ",,,".to_string()
    } else {
        "4807.03800,N,01131.00000,E".to_string()
    };
    with_cs(&format!(
        "GPGGA,1200{sec:02}.00,{pos},{quality},08,0.9,545.4,M,46.9,M,,"
    )) + &with_cs(&format!(
        "GPRMC,1200{sec:02}.00,{status},{pos},10.0,84.4,140524,,,{mode}"
    ))
}

/// Drives the core with one receiver epoch per second and a tick every 10 ms.
fn run(core: &mut GatewayCore, epochs: &[(u32, u8)], seconds: i64) -> Vec<OutputCycle> {
    let mut out = Vec::new();
    for ms in (0..seconds * 1000).step_by(10) {
        let t = Timestamp::from_ms(ms);
        if ms % 1000 == 50 {
            if let Some((sec, q)) = epochs.iter().find(|(s, _)| i64::from(*s) == ms / 1000) {
                core.push_bytes(t, epoch(*sec, *q).as_bytes(), &mut out);
            }
        }
        core.tick(t, &mut out);
    }
    out
}

#[test]
fn each_epoch_is_emitted_when_it_arrives_and_time_always_advances() {
    let mut core = GatewayCore::new(cfg(1), None);
    let epochs: Vec<(u32, u8)> = (0..10).map(|s| (s, 1)).collect();
    let out = run(&mut core, &epochs, 10);
    let fix_cycles: Vec<_> = out.iter().filter(|c| c.fix.kind == FixKind::Gps).collect();
    // Epoch 0 closes after 300 ms of silence (cycle end not yet learned); the rest on their RMC.
    assert_eq!(fix_cycles.len(), 10);
    assert_eq!(fix_cycles[0].t.as_ns(), 360_000_000);
    for c in &fix_cycles[1..] {
        assert_eq!(
            c.t.as_ns() % 1_000_000_000,
            50_000_000,
            "emitted on arrival, not on a tick"
        );
    }
    let times: Vec<_> = out.iter().filter_map(|c| c.fix.utc).collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    assert!(out
        .iter()
        .all(|c| c.sentences.iter().all(|s| s.ends_with("\r\n"))));
}

#[test]
fn outage_turns_into_none_after_the_timeout_and_keeps_cycling() {
    let mut core = GatewayCore::new(cfg(1), None);
    let mut epochs: Vec<(u32, u8)> = (0..5).map(|s| (s, 1)).collect();
    epochs.extend((5..8).map(|s| (s, 0)));
    let out = run(&mut core, &epochs, 12);
    let last_gps = out
        .iter()
        .rposition(|c| c.fix.kind == FixKind::Gps)
        .expect("gps cycles");
    assert!(out[last_gps + 1..]
        .iter()
        .all(|c| c.fix.kind == FixKind::None));
    // After the receiver goes silent (t = 8 s) cycles continue at ≤ 1.25 s spacing.
    let tail: Vec<_> = out.iter().filter(|c| c.t.as_ns() > 8_000_000_000).collect();
    assert!(tail.len() >= 3, "{}", tail.len());
    assert!(tail
        .windows(2)
        .all(|w| w[1].t.since_ns(w[0].t) <= 1_250_000_000));
    let none = &tail[0].sentences;
    assert!(
        none.iter()
            .any(|s| s.starts_with("$GPGGA") && s.contains(",0,")),
        "{none:?}"
    );
    assert!(none
        .iter()
        .any(|s| s.starts_with("$GPRMC") && s.contains(",V,")));
    assert!(
        tail.iter().all(|c| c.fix.utc.is_some()),
        "time continues on the monotonic clock"
    );
}

#[test]
fn five_hz_output_from_a_one_hz_receiver() {
    let mut core = GatewayCore::new(cfg(5), None);
    let epochs: Vec<(u32, u8)> = (0..10).map(|s| (s, 1)).collect();
    let out = run(&mut core, &epochs, 10);
    let in_window = out
        .iter()
        .filter(|c| (2_000_000_000..8_000_000_000).contains(&c.t.as_ns()))
        .count();
    assert!((28..=31).contains(&in_window), "{in_window} cycles in 6 s");
}

#[test]
fn receiver_estimated_fix_is_passed_on_as_estimated() {
    let mut core = GatewayCore::new(cfg(1), None);
    let out = run(&mut core, &[(0, 6), (1, 6), (2, 6)], 3);
    assert!(out.iter().any(|c| c.fix.kind == FixKind::Estimated));
    let est = out
        .iter()
        .find(|c| c.fix.kind == FixKind::Estimated)
        .expect("estimated");
    assert!(
        est.sentences
            .iter()
            .any(|s| s.starts_with("$GPGGA") && s.contains(",6,08,")),
        "{:?}",
        est.sentences
    );
}

#[test]
fn fast_receiver_is_decimated_to_the_output_rate() {
    let mut core = GatewayCore::new(cfg(1), None);
    let mut out = Vec::new();
    for i in 0..50u32 {
        let t = Timestamp::from_ms(i64::from(i) * 100);
        let body = format!(
            "GPGGA,1200{:02}.{:01}0,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,",
            i / 10,
            i % 10
        );
        core.push_bytes(t, with_cs(&body).as_bytes(), &mut out);
        core.tick(t, &mut out);
    }
    assert!((4..=6).contains(&out.len()), "{} cycles in 5 s", out.len());
    assert!(core.gateway_stats().decimated > 30);
}

#[test]
fn sigma_from_hdop_when_no_gst() {
    let mut core = GatewayCore::new(cfg(1), None);
    let out = run(&mut core, &[(0, 1), (1, 1)], 2);
    let gps = out
        .iter()
        .find(|c| c.fix.kind == FixKind::Gps)
        .expect("gps cycle");
    let s = gps.fix.sigma.expect("sigma");
    let expect = 0.9 * 7.22 / std::f64::consts::SQRT_2;
    assert!((s.lat_m - expect).abs() < 1e-4);
    assert!(gps.sentences.iter().any(|l| l.starts_with("$GPGST")));
}

#[test]
fn gga_only_receiver_uses_the_date_hint() {
    let date = NaiveDate::from_ymd_opt(2026, 12, 12);
    let mut core = GatewayCore::new(cfg(1), date);
    let mut out = Vec::new();
    for s in 0..3u32 {
        let body =
            format!("GPGGA,1200{s:02}.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,");
        core.push_bytes(
            Timestamp::from_ms(i64::from(s) * 1000),
            with_cs(&body).as_bytes(),
            &mut out,
        );
    }
    let c = out.first().expect("cycle");
    assert_eq!(c.fix.utc.map(|u| u.date()), date);
    assert!(c
        .sentences
        .iter()
        .any(|s| s.starts_with("$GPRMC") && s.contains(",121226,")));
}

use chrono::Timelike;

fn receiver_utc(sec: u32) -> chrono::NaiveDateTime {
    NaiveDate::from_ymd_opt(2024, 5, 14)
        .and_then(|d| d.and_hms_opt(12, 0, sec))
        .expect("valid time")
}

#[test]
fn fix_cycles_carry_the_receivers_time_and_date_whatever_the_system_date() {
    let systems = [
        NaiveDate::from_ymd_opt(1970, 1, 1),
        NaiveDate::from_ymd_opt(2041, 6, 1),
        None,
    ];
    for system in systems {
        let mut core = GatewayCore::new(cfg(1), system);
        let mut out = Vec::new();
        // The stream starts on a GGA whose RMC was lost: the first epoch has no date.
        let gga = epoch(0, 1)
            .lines()
            .next()
            .map(|l| format!("{l}\n"))
            .expect("GGA");
        core.push_bytes(Timestamp::from_ms(50), gga.as_bytes(), &mut out);
        out.extend(run(
            &mut core,
            &(1..10).map(|s| (s, 1)).collect::<Vec<_>>(),
            10,
        ));
        // The epochs' cycles (whole seconds; the repeats between them are at .25 s).
        let fixes: Vec<_> = out
            .iter()
            .filter(|c| c.fix.kind == FixKind::Gps)
            .filter(|c| c.fix.utc.is_some_and(|u| u.nanosecond() == 0))
            .collect();
        // Without a system date, the two epochs before the first RMC have no UTC at all.
        let want = if system.is_some() { 10 } else { 8 };
        assert_eq!(fixes.len(), want, "{system:?}: {} fix cycles", fixes.len());
        // Epoch 1 closes on its GGA too (the closer learnt from epoch 0), before any RMC was
        // seen: its time is the receiver's, its date the system's. From epoch 2 on, the
        // receiver's date.
        for c in fixes.iter().filter(|c| c.t.as_ns() > 1_000_000_000) {
            let sec = (c.t.as_ns() / 1_000_000_000) as u32;
            let utc = c.fix.utc.expect("time");
            assert_eq!(
                utc.time(),
                receiver_utc(sec).time(),
                "{system:?} at {:?}",
                c.t
            );
            let rmc = c
                .sentences
                .iter()
                .find(|s| s.starts_with("$GPRMC"))
                .expect("RMC");
            assert!(rmc.contains(&format!("1200{sec:02}.00,A,")), "{rmc}");
            if sec >= 2 {
                assert_eq!(utc, receiver_utc(sec), "{system:?} at {:?}", c.t);
                assert!(rmc.contains(",140524,"), "{rmc}");
            }
        }
        let events = core.take_clock_events();
        assert_eq!(
            events.len(),
            usize::from(system.is_some()) * 2,
            "{events:?}"
        );
    }
}

#[test]
fn cycles_between_epochs_carry_the_last_epoch_on_the_monotonic_clock() {
    let mut core = GatewayCore::new(cfg(5), NaiveDate::from_ymd_opt(2026, 1, 1));
    let out = run(&mut core, &(0..10).map(|s| (s, 1)).collect::<Vec<_>>(), 10);
    let times: Vec<_> = out.iter().filter_map(|c| c.fix.utc).collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    for c in out.iter().filter(|c| c.t.as_ns() > 1_100_000_000) {
        let ms_after_arrival = (c.t.as_ns() / 1_000_000 - 50).rem_euclid(1000);
        let sec = ((c.t.as_ns() / 1_000_000 - 50) / 1000) as u32;
        let want = receiver_utc(sec) + chrono::Duration::milliseconds(ms_after_arrival);
        assert_eq!(
            c.fix.utc,
            Some(want),
            "cycle at {:?} ({:?})",
            c.t,
            c.fix.kind
        );
    }
}

/// A GGA + RMC epoch at `hhmmss` on `ddmmyy`.
fn dated_epoch(hhmmss: &str, ddmmyy: &str) -> String {
    let pos = "4807.03800,N,01131.00000,E";
    with_cs(&format!("GPGGA,{hhmmss},{pos},1,08,0.9,545.4,M,46.9,M,,"))
        + &with_cs(&format!("GPRMC,{hhmmss},A,{pos},10.0,84.4,{ddmmyy},,,A"))
}

/// Feeds `(monotonic ms, epoch bytes)` with a tick every 10 ms up to `end_ms`.
fn feed_epochs(core: &mut GatewayCore, epochs: &[(i64, String)], end_ms: i64) -> Vec<OutputCycle> {
    let mut out = Vec::new();
    for ms in (0..end_ms).step_by(10) {
        if let Some((_, bytes)) = epochs.iter().find(|(at, _)| *at == ms) {
            core.push_bytes(Timestamp::from_ms(ms), bytes.as_bytes(), &mut out);
        }
        core.tick(Timestamp::from_ms(ms), &mut out);
    }
    out
}

/// The GGA time field of each cycle that carries a position.
fn gga_times(out: &[OutputCycle]) -> Vec<String> {
    out.iter()
        .filter(|c| c.fix.kind != FixKind::None)
        .filter_map(|c| c.sentences.iter().find(|s| s.starts_with("$GPGGA")))
        .filter_map(|s| s.split(',').nth(1).map(str::to_string))
        .collect()
}

#[test]
fn a_slow_receiver_across_midnight_and_a_leap_second_keeps_its_times() {
    // 0.2 Hz across midnight, at the 1 Hz output rate: the epochs keep their times and dates,
    // the cycles between them count on, and the date turns with the receiver's.
    let mut core = GatewayCore::new(cfg(1), NaiveDate::from_ymd_opt(1970, 1, 1));
    let epochs: Vec<(i64, String)> = ["235950.00", "235955.00", "000000.00", "000005.00"]
        .iter()
        .zip(["311216", "311216", "010117", "010117"])
        .enumerate()
        .map(|(k, (t, d))| (50 + 5000 * k as i64, dated_epoch(t, d)))
        .collect();
    let out = feed_epochs(&mut core, &epochs, 17_000);
    let times = gga_times(&out);
    for t in ["235950.00", "235955.00", "000000.00", "000005.00"] {
        assert!(times.contains(&t.to_string()), "{t} missing: {times:?}");
    }
    let utcs: Vec<_> = out.iter().filter_map(|c| c.fix.utc).collect();
    assert!(utcs.windows(2).all(|w| w[1] > w[0]), "{utcs:?}");
    // Cycles between the epochs (repeats, then `none`), one a second, on the receiver's time.
    let epoch_times = ["23:59:50", "23:59:55", "00:00:00", "00:00:05"];
    let between = utcs
        .iter()
        .filter(|u| !epoch_times.contains(&u.format("%H:%M:%S%.f").to_string().as_str()))
        .count();
    assert!(between >= 12, "{between} cycles between epochs: {utcs:?}");
    let last_rmc = out
        .iter()
        .rev()
        .find_map(|c| c.sentences.iter().find(|s| s.starts_with("$GPRMC")))
        .expect("RMC");
    assert!(last_rmc.contains(",010117,"), "{last_rmc}");

    // A 1 Hz receiver through a leap second, decoded, clocked and emitted.
    let mut core = GatewayCore::new(cfg(1), None);
    let leap: Vec<(i64, String)> = ["235958.00", "235959.00", "235960.00", "000000.00"]
        .iter()
        .zip(["311216", "311216", "311216", "010117"])
        .enumerate()
        .map(|(k, (t, d))| (50 + 1000 * k as i64, dated_epoch(t, d)))
        .collect();
    let times = gga_times(&feed_epochs(&mut core, &leap, 5000));
    for t in ["235958.00", "235959.00", "235960.00", "000000.00"] {
        assert!(times.contains(&t.to_string()), "{t} missing: {times:?}");
    }
    assert_eq!(core.gateway_stats().time_jumps, 0);
}
