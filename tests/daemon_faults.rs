//! `navgate run` under faults, with the simulator as camera (the first 62 s of `city-loop`
//! rendered once) and ptys as receiver and navigator:
//! - the camera stalls 5 s with GPS alive, then again with GPS gone: GPS pass-through, then
//!   filter-only prediction (`estimated`) for `predict_max_ms`, then `none`, and recovery;
//! - the receiver's pty goes away and comes back: fixes resume ≤ 1 s after the data returns;
//! - the navigator reads nothing for 60 s: the frames still reach the SLAM at the camera's
//!   rate (at most 1 % dropped by the capture queue) and the sentences are counted as dropped.
//!
//! The runs may overlap: a recorded drive costs a daemon about a tenth of a core (PNG decoding
//! and the SLAM at 30 frames/s).

mod daemon_harness;
mod gpsd_harness;

use daemon_harness::*;
use gpsd_harness::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// The rendered drive, 0-62 s, shared by the tests.
const DRIVE_S: f64 = 62.0;

fn drive() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("daemon-faults-drive");
        let _ = std::fs::remove_dir_all(&dir);
        render(&dir, 0.0, DRIVE_S);
        dir
    })
}

/// A copy of `src` (images linked) without the frames whose time is in any of `gaps`.
fn with_gaps(src: &Path, dst: &Path, gaps: &[(f64, f64)]) -> usize {
    let _ = std::fs::remove_dir_all(dst);
    for d in ["left", "right"] {
        std::fs::create_dir_all(dst.join(d)).expect("mkdir");
    }
    for f in ["rig.toml", "gps.nmea", "scenario.toml"] {
        std::fs::copy(src.join(f), dst.join(f)).expect("copy");
    }
    let times = std::fs::read_to_string(src.join("times.txt")).expect("times");
    let truth = std::fs::read_to_string(src.join("groundtruth.csv")).expect("truth");
    let mut truth_lines = truth.lines();
    let mut kept_truth = format!("{}\n", truth_lines.next().expect("header"));
    let (mut kept_times, mut n) = (String::new(), 0usize);
    for (k, (t, row)) in times.lines().zip(truth_lines).enumerate() {
        let t_s: f64 = t.parse().expect("time");
        if gaps.iter().any(|(a, b)| (*a..*b).contains(&t_s)) {
            continue;
        }
        for d in ["left", "right"] {
            std::os::unix::fs::symlink(
                src.join(d).join(format!("{k:06}.png")),
                dst.join(d).join(format!("{n:06}.png")),
            )
            .expect("link");
        }
        kept_times.push_str(t);
        kept_times.push('\n');
        kept_truth.push_str(row);
        kept_truth.push('\n');
        n += 1;
    }
    std::fs::write(dst.join("times.txt"), kept_times).expect("times");
    std::fs::write(dst.join("groundtruth.csv"), kept_truth).expect("truth");
    let info = std::fs::read_to_string(src.join("dataset.toml")).expect("dataset.toml");
    let info: String = info
        .lines()
        .map(|l| {
            if l.starts_with("frames") {
                format!("frames = {n}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    std::fs::write(dst.join("dataset.toml"), info).expect("dataset.toml");
    n
}

fn modes(summary: &serde_json::Value) -> Vec<(String, String)> {
    summary["vision"]["transitions"]
        .as_array()
        .expect("transitions")
        .iter()
        .map(|t| {
            (
                t["from"].as_str().unwrap_or("?").to_string(),
                t["to"].as_str().unwrap_or("?").to_string(),
            )
        })
        .collect()
}

/// The GGA qualities sent for drive times in `[a, b]`.
fn qualities_in(q: &[(f64, u8)], a: f64, b: f64) -> Vec<u8> {
    q.iter()
        .filter(|(t, _)| (a..=b).contains(t))
        .map(|(_, q)| *q)
        .collect()
}

#[test]
fn camera_stalls_degrade_honestly_and_recover() {
    let tmp = TempDir::new("faults_stall");
    let data = tmp.0.join("stalled");
    // Stall 1 (20-25 s) with GPS alive; stall 2 (34-42 s) with the receiver silent from 32 s.
    with_gaps(drive(), &data, &[(20.0, 25.0), (34.0, 42.0)]);
    let epochs = epochs(&data);
    let navigator = Pty::open();
    let mut receiver = Pty::open();
    let daemon = Daemon::start(&receiver.path, &navigator.path, &data);
    let capture = Capture::start(&navigator, None);
    feed(&mut receiver, &epochs, daemon.started, 0.0, |t| t < 32.0);
    wait_until(daemon.started + Duration::from_secs(47));
    let ended = daemon.stop();
    let (text, ggas, _) = capture.finish();
    keep("daemon_faults_stall", &text, &ended);
    let q = qualities(&ggas);
    let m = modes(&ended.summary);
    println!("stall: modes {m:?}");
    // In this order (other changes may come between).
    let expected = [
        ("fused", "gps"),
        ("gps", "fused"),
        ("fused", "vision"),
        ("vision", "predicting"),
        ("predicting", "none"),
        ("none", "vision"),
    ];
    let mut rest = m.iter();
    for (a, b) in expected {
        assert!(
            rest.any(|(x, y)| x == a && y == b),
            "no {a} → {b} in order: transitions {m:?}"
        );
    }
    // Stall 1: the receiver's fixes pass through (quality 1), every second.
    let stall1 = qualities_in(&q, 21.0, 24.5);
    assert!(
        stall1.len() >= 4 && stall1.iter().all(|q| *q == 1),
        "{stall1:?}"
    );
    // Stall 2: vision alone, then prediction (both quality 6) until 5 s after the camera went
    // (34 s + 0.5 s timeout), then no fix until frames return at 42 s, then vision again.
    let predicted = qualities_in(&q, 33.0, 39.0);
    assert!(
        predicted.len() >= 6 && predicted.iter().all(|q| *q == 6),
        "{predicted:?}"
    );
    let none = qualities_in(&q, 40.5, 41.8);
    assert!(!none.is_empty() && none.iter().all(|q| *q == 0), "{none:?}");
    let back = qualities_in(&q, 43.5, 46.0);
    assert!(back.len() >= 2 && back.iter().all(|q| *q == 6), "{back:?}");
    println!(
        "stall: qualities 21-24.5 s {stall1:?}, 33-39 s {predicted:?}, 40.5-41.8 s {none:?}, 43.5-46 s {back:?}"
    );
}

#[test]
fn fixes_resume_within_a_second_of_the_receiver_returning() {
    if !have_program("socat", "-V") {
        assert!(std::env::var_os("CI").is_none(), "socat not installed");
        println!("SKIPPED: socat not installed");
        return;
    }
    let tmp = TempDir::new("faults_gps");
    let (gps, feed_path) = (tmp.0.join("gps"), tmp.0.join("feed"));
    let data = drive();
    let epochs = epochs(data);
    let socat = Socat::start(&gps, &feed_path);
    let navigator = Pty::open();
    let daemon = Daemon::start(&gps, &navigator.path, data);
    let capture = Capture::start(&navigator, None);
    let write = |from: f64, to: f64| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(&feed_path)
            .expect("socat feed");
        for (t, bytes) in epochs.iter().filter(|(t, _)| (from..to).contains(t)) {
            wait_until(daemon.started + Duration::from_secs_f64(*t));
            std::io::Write::write_all(&mut f, bytes).expect("feed");
        }
    };
    write(0.0, 20.0);
    drop(socat);
    wait_until(daemon.started + Duration::from_secs(23));
    let socat = Socat::start(&gps, &feed_path);
    // The first epoch after the return: 25 s.
    write(25.0, 26.0);
    let returned = daemon.started + Duration::from_secs(25);
    write(26.0, 32.0);
    std::thread::sleep(Duration::from_millis(500));
    let ended = daemon.stop();
    drop(socat);
    let (text, ggas, _) = capture.finish();
    keep("daemon_faults_gps", &text, &ended);
    let q = qualities(&ggas);
    // Through the gap, vision carries the output.
    let gap = qualities_in(&q, 21.0, 24.5);
    assert!(gap.len() >= 3 && gap.iter().all(|q| *q == 6), "gap {gap:?}");
    // The returning epoch's own cycle (its UTC, a fix), and how long after its bytes.
    let (arrived, _) = ggas
        .iter()
        .find(|(_, l)| l.split(',').nth(1) == Some("100025.00") && l.split(',').nth(6) != Some("0"))
        .unwrap_or_else(|| panic!("no fix cycle for 10:00:25; qualities {q:?}"));
    let took = arrived.saturating_duration_since(returned);
    println!(
        "gps return: fix cycle {:.0} ms after the receiver's data returned; gap qualities {gap:?}",
        took.as_secs_f64() * 1e3
    );
    assert!(took <= Duration::from_secs(1), "{took:?}");
}

#[test]
fn an_unread_navigator_keeps_the_frame_rate() {
    let data = drive();
    let epochs = epochs(data);
    let navigator = Pty::open();
    let mut receiver = Pty::open();
    let daemon = Daemon::start(&receiver.path, &navigator.path, data);
    // Nobody reads the navigator pty for the whole 62 s drive.
    feed(&mut receiver, &epochs, daemon.started, 0.0, |_| true);
    wait_until(daemon.started + Duration::from_secs_f64(DRIVE_S + 0.5));
    let ended = daemon.stop();
    let s = &ended.summary;
    keep("daemon_faults_unread", "", &ended);
    let frames = (DRIVE_S * 30.0) as u64;
    let captured = s["vision"]["frames_captured"].as_u64().expect("frames");
    let slam = s["vision"]["slam"]["frames"].as_u64().expect("slam frames");
    let dropped = s["vision"]["frames_dropped"].as_u64().expect("dropped");
    let sentences_dropped = s["sentences_dropped"].as_u64().expect("sentences");
    println!(
        "unread navigator: {captured} of {frames} frames captured, {slam} through the SLAM, \
         {dropped} dropped; {} sentences written, {sentences_dropped} dropped",
        s["sentences_written"]
    );
    assert_eq!(captured, frames);
    // The capture queue holds 4 frames (133 ms). With three daemons, their feeders and gpsd on
    // two cores, the nice +5 SLAM thread can miss that now and then: CI saw 3 of 1860 dropped.
    // That is load, not the navigator: the writer never waits on the pty (the sentences below are
    // dropped, not queued), so nothing upstream of it can be held up.
    assert!(
        dropped * 100 <= frames,
        "{dropped} of {frames} frames dropped"
    );
    assert!(
        slam + dropped + 4 >= captured,
        "{slam} + {dropped} of {captured}"
    );
    assert!(sentences_dropped > 100, "{s}");
}
