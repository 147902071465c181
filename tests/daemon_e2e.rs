//! `navgate run` end to end: the simulator as camera (a rendered `city-loop` dataset played at
//! its frame times, drive time 110-185 s: GPS, then the 300 m tunnel with a left turn inside,
//! then the exit), the simulated receiver's NMEA written into a pty at its epoch times, and the
//! daemon's output pty carried by this test into a second pty that a real gpsd (3.22) reads.
//!
//! Must hold: a cycle at least every output period (1 s) from the first fix on; gpsd's TPV
//! `status: 5` exactly for our quality-6 cycles, and every tunnel second among them; gpsd's
//! positions equal ours; ours near the ground truth (figures printed); SIGTERM → exit ≤ 2 s
//! with the summary line.

mod daemon_harness;
mod gpsd_harness;

use daemon_harness::*;
use gpsd_harness::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// Drive time the dataset starts and ends at (the tunnel: no fix 150-174 s).
const FROM_S: f64 = 110.0;
const TO_S: f64 = 185.0;
/// The tunnel's silent receiver, drive seconds.
const TUNNEL: (f64, f64) = (151.0, 173.0);

/// Ground truth: (drive time, lat, lon) per frame.
fn truth(dir: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(dir.join("groundtruth.csv")).expect("groundtruth.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            (f[0], f[1], f[2])
        })
        .collect()
}

/// Horizontal distance, metres, between two nearby positions.
fn distance_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let m_lat = 111_132.0;
    let m_lon = 111_320.0 * a.0.to_radians().cos();
    ((a.0 - b.0) * m_lat).hypot((a.1 - b.1) * m_lon)
}

#[test]
fn the_daemon_carries_the_navigator_through_the_tunnel() {
    if !have_program("gpsd", "-V") {
        if std::env::var_os("CI").is_some() {
            panic!("gpsd not installed (CI: tests/run-all.sh installs gpsd and gpsd-clients)");
        }
        println!("SKIPPED: gpsd not installed (apt-get install -y gpsd gpsd-clients)");
        return;
    }
    let tmp = TempDir::new("daemon_e2e");
    let data = tmp.0.join("drive");
    render(&data, FROM_S, TO_S);
    let epochs = epochs(&data);
    assert!(epochs.len() >= 70, "{} epochs", epochs.len());
    let truth = truth(&data);

    // gpsd on the navigator's side of the wire, which this test carries.
    let navigator = Pty::open();
    let wire = Pty::open();
    let (gpsd, client) = start_gpsd_watched(&tmp, &wire.path);
    let mut receiver = Pty::open();
    let daemon = Daemon::start(&receiver.path, &navigator.path, &data);
    let capture = Capture::start(&navigator, Some(wire));
    feed(&mut receiver, &epochs, daemon.started, FROM_S, |_| true);
    std::thread::sleep(Duration::from_millis(1500));
    let ended = daemon.stop();
    let (ours_text, _, _wire) = capture.finish();
    let rx = client.finish();
    let gpsd_log = gpsd.log_tail();
    drop(gpsd);
    keep("daemon_e2e", &ours_text, &ended);
    let exit_s = ended.exit_s;
    assert!(exit_s <= 2.0, "SIGTERM → exit took {exit_s:.2} s");
    let summary = ended.summary;

    // Our cycles: one at least every period from the first fix on.
    let ours = our_cycles(&ours_text);
    let positioned: Vec<(i64, u8, (f64, f64))> = ours
        .iter()
        .filter_map(|(t, (q, p))| p.filter(|_| *q != 0).map(|p| (*t, *q, p)))
        .collect();
    assert!(
        positioned.len() >= 70,
        "{} positioned cycles",
        positioned.len()
    );
    for w in positioned.windows(2) {
        assert!(
            w[1].0 - w[0].0 <= 1_300,
            "a gap of {} ms after {} ms",
            w[1].0 - w[0].0,
            w[0].0
        );
    }
    // The tunnel: every second carried, as estimated.
    let drive_s = |ms: i64| (ms - UTC_START_MS) as f64 / 1000.0;
    let in_tunnel: Vec<&(i64, u8, (f64, f64))> = positioned
        .iter()
        .filter(|(t, _, _)| (TUNNEL.0..=TUNNEL.1).contains(&drive_s(*t)))
        .collect();
    assert!(
        in_tunnel.len() >= 20 && in_tunnel.iter().all(|(_, q, _)| *q == 6),
        "tunnel cycles: {:?}",
        in_tunnel
            .iter()
            .map(|(t, q, _)| (drive_s(*t), *q))
            .collect::<Vec<_>>()
    );
    // gpsd: status 5 exactly for quality 6, our positions.
    let mut tpv = BTreeMap::new();
    for t in &rx.tpvs {
        if let Some(ms) = t.t_ms {
            tpv.insert(ms.rem_euclid(86_400_000), t.clone());
        }
    }
    let (mut matched, mut dead_reckoning) = (0, 0);
    for (t, q, (lat, lon)) in &positioned {
        let Some(got) = tpv.get(t) else { continue };
        let (Some(glat), Some(glon)) = (got.lat, got.lon) else {
            continue;
        };
        matched += 1;
        assert_eq!(
            got.status == Some(5),
            *q == 6,
            "cycle at {t} ms: {}",
            got.raw
        );
        dead_reckoning += usize::from(got.status == Some(5));
        assert!(
            (glat - lat).abs() < 2e-7 && (glon - lon).abs() < 2e-7,
            "cycle at {t} ms: ours ({lat}, {lon}), gpsd ({glat}, {glon})"
        );
    }
    assert!(
        matched + 3 >= positioned.len(),
        "gpsd reported {matched} of our {} cycles: {}",
        positioned.len(),
        gpsd_log
    );
    assert!(dead_reckoning >= 20, "{dead_reckoning} status-5 TPVs");
    // Ours against the ground truth.
    let gt = |s: f64| -> Option<(f64, f64)> {
        let k = truth.partition_point(|r| r.0 < s);
        truth.get(k).map(|r| (r.1, r.2))
    };
    let mut errors: Vec<(f64, u8, f64)> = positioned
        .iter()
        .filter_map(|(t, q, p)| gt(drive_s(*t)).map(|g| (drive_s(*t), *q, distance_m(*p, g))))
        .collect();
    errors.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let all: Vec<f64> = errors.iter().map(|e| e.2).collect();
    let tunnel: Vec<f64> = errors.iter().filter(|e| e.1 == 6).map(|e| e.2).collect();
    let exit = errors
        .iter()
        .find(|e| e.0 > TUNNEL.1 && e.1 != 6)
        .map(|e| e.2)
        .unwrap_or(f64::NAN);
    let max_tunnel = tunnel.iter().cloned().fold(0.0, f64::max);
    println!(
        "daemon e2e: {} cycles ({} estimated), gpsd matched {matched} ({dead_reckoning} status 5); \
         error vs truth mean {:.2} m, in the tunnel mean {:.2} m max {:.2} m, first fused after it {:.2} m; \
         SIGTERM → exit {exit_s:.2} s; frames {} dropped {}",
        positioned.len(),
        tunnel.len(),
        mean(&all),
        mean(&tunnel),
        max_tunnel,
        exit,
        summary["vision"]["frames_captured"],
        summary["vision"]["frames_dropped"],
    );
    assert!(
        mean(&all) < 5.0,
        "mean error {:.2} m: {errors:?}",
        mean(&all)
    );
    assert!(
        max_tunnel < 30.0,
        "tunnel error up to {max_tunnel:.2} m: {errors:?}"
    );
    assert!(
        summary["vision"]["outages"].as_u64() >= Some(1),
        "{summary}"
    );
}
