//! The fused output of a replayed drive through a real gpsd (3.22): 30 s of `city-loop`
//! rendered, its receiver silenced for 8 s (a tunnel), `navgate replay --gps on`, and the
//! replay's `output.nmea` written into a pty that gpsd reads. gpsd's TPVs must show dead
//! reckoning (`status: 5`) exactly for the cycles vision carried alone, a TPV for every
//! second of the drive, and our positions.

mod gpsd_harness;

use gpsd_harness::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The receiver is silent from here (UTC hhmmss of the dataset's 10:00:00 start)…
const SILENT_FROM: &str = "100016";
/// …to here, inclusive.
const SILENT_TO: &str = "100023";

fn navgate(args: &[&str], dir: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args(args)
        .arg(dir)
        .output()
        .expect("runs navgate");
    assert!(
        out.status.success(),
        "navgate {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `gps.nmea` without the epochs timed `SILENT_FROM..=SILENT_TO` (their untimed GSA/GSV too).
fn silence_receiver(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).expect("gps.nmea");
    let mut kept = String::new();
    let (mut dropping, mut dropped) = (false, 0);
    for line in text.lines() {
        let time = line
            .split(',')
            .nth(1)
            .filter(|f| f.len() >= 6 && f.as_bytes()[..6].iter().all(u8::is_ascii_digit))
            .filter(|_| !line.contains("GSA") && !line.contains("GSV"))
            .map(|f| &f[..6]);
        if let Some(t) = time {
            dropping = (SILENT_FROM..=SILENT_TO).contains(&t);
        }
        if dropping {
            dropped += 1;
        } else {
            kept.push_str(line);
            kept.push_str("\r\n");
        }
    }
    std::fs::write(path, kept).expect("write gps.nmea");
    dropped
}

#[test]
fn gpsd_reports_dead_reckoning_exactly_while_vision_carries_the_fix() {
    if !have_program("gpsd", "-V") {
        if std::env::var_os("CI").is_some() {
            panic!("gpsd not installed (CI: tests/run-all.sh installs gpsd and gpsd-clients)");
        }
        println!("SKIPPED: gpsd not installed (apt-get install -y gpsd gpsd-clients)");
        return;
    }
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gpsd-replay");
    let _ = std::fs::remove_dir_all(&tmp);
    let data = tmp.join("drive");
    let run = tmp.join("run");
    navgate(
        &["sim", "--scenario", "city-loop", "--seconds", "30", "--out"],
        &data,
    );
    let dropped = silence_receiver(&data.join("gps.nmea"));
    assert!(dropped >= 8 * 3, "{dropped} lines silenced");
    let out = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("replay")
        .arg(&data)
        .args(["--gps", "on", "--out"])
        .arg(&run)
        .output()
        .expect("replay");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let output = std::fs::read_to_string(run.join("output.nmea")).expect("output.nmea");
    let (positioned, dead_reckoning, estimated) = through_gpsd(&output);
    assert!(positioned >= 22, "{positioned} cycles with a position");
    // 8 silent epochs; the output stays `fused` for `fused_within_s` (2.5 s) after the last
    // fused fix, so at least the 6 whole seconds after that are estimated (7 when the first
    // returning fix is refused).
    assert!(
        estimated >= 6,
        "the silent receiver must give estimated cycles: {estimated}"
    );
    println!(
        "gpsd: {positioned} cycles with a position, {dead_reckoning} of them status 5 \
         ({estimated} estimated cycles sent), every second present, positions within 2e-7°"
    );
}

/// A whole replay's `output.nmea` (`NAVGATE_GPSD_OUTPUT=RUN/output.nmea`, e.g. the replayed
/// `city-loop`) through gpsd, checked as above.
#[test]
#[ignore = "needs NAVGATE_GPSD_OUTPUT (a replay run of your choice)"]
fn gpsd_reads_a_whole_replay() {
    let Some(path) = std::env::var_os("NAVGATE_GPSD_OUTPUT") else {
        println!("SKIPPED: NAVGATE_GPSD_OUTPUT not set");
        return;
    };
    let output = std::fs::read_to_string(&path).expect("output.nmea");
    let (positioned, dead_reckoning, estimated) = through_gpsd(&output);
    println!(
        "gpsd: {positioned} cycles with a position, {dead_reckoning} of them status 5 \
         ({estimated} estimated cycles sent), every second present, positions within 2e-7°"
    );
}

/// Writes `output` into gpsd cycle by cycle and checks its TPVs against our GGAs: status 5
/// exactly for quality 6, our position, a cycle every second. Returns (cycles with a
/// position, status-5 TPVs, estimated cycles sent).
fn through_gpsd(output: &str) -> (usize, usize, usize) {
    let ours = our_cycles(output);
    let estimated = ours.values().filter(|(q, _)| *q == 6).count();
    let dir = TempDir::new("gpsd_replay");
    let mut pty = Pty::open();
    let (gpsd, client) = start_gpsd_watched(&dir, &pty.path);
    let dev = pty.path.display().to_string();
    assert!(
        client.wait_for(Duration::from_secs(3), |r| r.devices.contains(&dev)),
        "gpsd did not open {dev}: {}",
        gpsd.log_tail()
    );
    // One cycle at a time: RMC starts each.
    for cycle in output.split("$GPRMC").filter(|c| !c.is_empty()) {
        let text = format!("$GPRMC{cycle}");
        pty.write_all(text.as_bytes(), Duration::from_secs(3))
            .expect("pty write");
        std::thread::sleep(Duration::from_millis(5));
    }
    let last = *ours.keys().last().expect("cycles");
    let day_ms = |t: i64| t.rem_euclid(86_400_000);
    client.wait_for(Duration::from_secs(3), |r| {
        r.tpvs.iter().any(|t| t.t_ms.map(day_ms) == Some(last))
    });
    let rx = client.finish();
    drop(gpsd);
    // The last TPV of each second (gpsd may report a cycle twice once it has learned two
    // cycle enders).
    let mut tpv = BTreeMap::new();
    for t in &rx.tpvs {
        if let Some(ms) = t.t_ms {
            tpv.insert(day_ms(ms), t.clone());
        }
    }
    let mut dead_reckoning = 0;
    let mut previous_quality = 0;
    for (t, (quality, pos)) in &ours {
        let after_none = std::mem::replace(&mut previous_quality, *quality) == 0;
        if *quality == 0 {
            continue;
        }
        let got = tpv
            .get(t)
            .unwrap_or_else(|| panic!("no TPV for the cycle at {t} ms; TPVs {:?}", tpv.keys()));
        assert_eq!(
            got.status == Some(5),
            *quality == 6,
            "cycle at {t} ms, quality {quality}: {}",
            got.raw
        );
        dead_reckoning += usize::from(got.status == Some(5));
        let (lat, lon) = pos.expect("a position");
        let (Some(glat), Some(glon)) = (got.lat, got.lon) else {
            // gpsd reports at the cycle's GGA, before its GSA: the first cycle after a
            // no-fix one still carries the old GSA's mode 1 and no position.
            assert!(
                after_none && got.mode == 1,
                "cycle at {t} ms: no position in {}",
                got.raw
            );
            continue;
        };
        assert!(
            (glat - lat).abs() < 2e-7 && (glon - lon).abs() < 2e-7,
            "cycle at {t} ms: ours ({lat}, {lon}), gpsd ({glat}, {glon})"
        );
    }
    assert_eq!(dead_reckoning, estimated);
    let positioned: Vec<i64> = ours
        .iter()
        .filter(|(_, (q, _))| *q != 0)
        .map(|(t, _)| *t)
        .collect();
    for w in positioned.windows(2) {
        assert_eq!(
            w[1] - w[0],
            1000,
            "a missing second between {} and {}",
            w[0],
            w[1]
        );
    }
    (positioned.len(), dead_reckoning, estimated)
}
