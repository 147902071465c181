//! A log played live: its epochs written into the receiver pty of `navgate run --camera none`
//! at the log's own rate, and a real gpsd (3.22) reading what the daemon sends the navigator.

use super::epochs::{self, Epoch};
use super::Log;
use crate::daemon_harness::{wait_until, Capture, Daemon};
use crate::gpsd_harness::{start_gpsd_watched, Pty, TempDir, Tpv};
use std::collections::BTreeMap;
use std::process::Command;
use std::time::{Duration, Instant};

/// What one live run gave.
pub struct LiveRun {
    pub name: String,
    pub rate_hz: u32,
    pub nominal_ms: i64,
    /// The epochs fed, in order, each with the moment its write began.
    pub fed: Vec<(Epoch, Instant)>,
    pub tpvs: Vec<Tpv>,
    pub classes: BTreeMap<String, usize>,
    /// What the daemon sent the navigator (and gpsd read).
    pub ours: String,
    pub gpsd_log: String,
    pub summary: serde_json::Value,
    pub daemon_log: String,
}

/// Plays `log` ([`Log::live_epochs`], on [`epochs::schedule`]) through `navgate run` at
/// `output.rate_hz = log.rate_hz` into gpsd, and collects gpsd's TPVs.
pub fn run(log: &Log) -> LiveRun {
    play(log, true)
}

/// The same without navgate: the receiver's own sentences straight into gpsd (what gpsd makes
/// of the receiver's time, the reference for [`run`]).
pub fn run_direct(log: &Log) -> LiveRun {
    play(log, false)
}

fn play(log: &Log, via_navgate: bool) -> LiveRun {
    let tmp = TempDir::new(&format!("receiver_time-{}", log.name));
    let navigator = Pty::open();
    let mut wire = Pty::open();
    let (gpsd, client) = start_gpsd_watched(&tmp, &wire.path);
    let dev = wire.path.display().to_string();
    assert!(
        client.wait_for(Duration::from_secs(5), |r| r.devices.contains(&dev)),
        "{}: gpsd did not open {dev}: {}",
        log.name,
        gpsd.log_tail()
    );
    let mut receiver = Pty::open();
    let env = [("NAVGATE_OUTPUT_RATE_HZ", log.rate_hz.to_string())];
    let (daemon, capture) = if via_navgate {
        let d = Daemon::spawn(
            &receiver.path,
            &navigator.path,
            "none",
            &env,
            "GPS input open",
        );
        (Some(d), Some(Capture::start(&navigator, Some(wire))))
    } else {
        // gpsd reads the receiver side itself.
        std::mem::swap(&mut receiver, &mut wire);
        (None, None)
    };
    let epochs = log.live_epochs();
    let offsets = epochs::schedule(epochs, log.nominal_ms);
    let start = Instant::now() + Duration::from_millis(300);
    let mut fed = Vec::with_capacity(epochs.len());
    for (e, off) in epochs.iter().zip(&offsets) {
        let due = start + Duration::from_millis(u64::try_from(*off).expect("offsets grow"));
        wait_until(due);
        let at = Instant::now();
        receiver
            .write_all(&e.bytes, Duration::from_secs(2))
            .unwrap_or_else(|err| panic!("{}: receiver pty: {err}", log.name));
        fed.push((e.clone(), at));
    }
    // The last epoch's cycle, and gpsd's report of it.
    std::thread::sleep(Duration::from_millis(1500).max(Duration::from_millis(
        u64::try_from(3 * log.nominal_ms).unwrap_or(1500),
    )));
    let ended = daemon.map(Daemon::stop);
    let (ours, _, _wire) = capture.map_or((String::new(), Vec::new(), None), Capture::finish);
    let rx = client.finish();
    let gpsd_log = gpsd.log_tail();
    drop(gpsd);
    LiveRun {
        name: log.name.clone(),
        rate_hz: log.rate_hz,
        nominal_ms: log.nominal_ms,
        fed,
        tpvs: rx.tpvs,
        classes: rx.classes,
        ours,
        gpsd_log,
        summary: ended
            .as_ref()
            .map_or(serde_json::Value::Null, |e| e.summary.clone()),
        daemon_log: ended.map_or(String::new(), |e| e.log),
    }
}

/// `navgate run --gps FILE --nmea-out OUT --camera none` over the log's bytes (replayed on the
/// 10 ms fake clock at `gps.baud = log.baud`, `output.rate_hz = log.rate_hz`); returns OUT.
pub fn file_replay(log: &Log) -> String {
    let tmp = TempDir::new(&format!("receiver_time-file-{}", log.name));
    let input = tmp.0.join("gps.nmea");
    let out = tmp.0.join("out.nmea");
    std::fs::write(&input, log.bytes()).expect("write the log");
    let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("run")
        .arg("--gps")
        .arg(&input)
        .arg("--nmea-out")
        .arg(&out)
        .args(["--camera", "none"])
        .env("NAVGATE_OUTPUT_RATE_HZ", log.rate_hz.to_string())
        .env("NAVGATE_GPS_BAUD", log.baud.to_string())
        .output()
        .expect("navgate run");
    assert!(
        run.status.success(),
        "{}: navgate run: {}\n{}",
        log.name,
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{}: {}: {e}", log.name, out.display()))
}
