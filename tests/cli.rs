//! The CLI contract, through the real binary: last-line JSON, exit codes, config errors, and
//! `navgate run` between two ptys with SIGTERM.

use nix::pty::openpty;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_navgate");

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn last_json(stdout: &[u8]) -> serde_json::Value {
    let text = String::from_utf8_lossy(stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {last:?}"))
}

#[test]
fn nmea_check_counts_and_ends_with_json() {
    let logs: Vec<PathBuf> = ["bt451.nmea", "ac12.nmea", "polarx2.nmea"]
        .iter()
        .map(|f| manifest().join("tests/data").join(f))
        .collect();
    let out = Command::new(BIN)
        .arg("nmea")
        .arg("check")
        .args(&logs)
        .output()
        .expect("run");
    assert!(out.status.success(), "{out:?}");
    let j = last_json(&out.stdout);
    assert_eq!(j["files"], 3);
    let (sentences, ok, bad) = (
        j["sentences"].as_u64().expect("n"),
        j["ok"].as_u64().expect("n"),
        j["bad"].as_u64().expect("n"),
    );
    assert_eq!(sentences, ok + bad);
    assert!(ok > 200 && j["fixes"].as_u64().expect("n") > 10, "{j}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 4, "one line per file, then the JSON");
    assert!(
        text.contains("unsupported"),
        "bad lines are broken down by reason"
    );
}

/// `--show-bad` lists each rejected line as `FILE:LINE: REASON: DETAIL: TEXT` before its file's
/// counts, and the JSON totals break the rejections down by reason.
#[test]
fn nmea_check_show_bad_lists_rejected_lines_with_line_numbers() {
    let dir = tempdir("show-bad");
    let log = dir.join("bad.nmea");
    let rmc = "GPRMC,120000.00,A,4807.03800,N,01131.00000,E,10.0,84.4,140524,,,A";
    let text = [
        "# a comment line, skipped\r\n".to_string(),
        with_cs("GPGGA,120000.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,"),
        "$GPGGA,120001.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,*00\r\n".into(),
        with_cs("PGRME,15.0,M,45.0,M,25.0,M"),
        with_cs("GPGSA,A,9,,,,,,,,,,,,,,,"),
        format!("$GPRMC,12{}", with_cs(rmc)),
        with_cs(rmc),
    ]
    .concat();
    std::fs::write(&log, text).expect("write");
    let run = |show: bool| {
        let mut cmd = Command::new(BIN);
        cmd.args(["nmea", "check"]);
        if show {
            cmd.arg("--show-bad");
        }
        let out = cmd.arg(&log).output().expect("run");
        assert!(out.status.success(), "{out:?}");
        out.stdout
    };
    let stdout = run(true);
    let out = String::from_utf8_lossy(&stdout);
    let lines: Vec<&str> = out.lines().collect();
    let f = log.display();
    let want = [
        format!("{f}:3: checksum: checksum mismatch: $GPGGA,120001.00,"),
        format!("{f}:4: unsupported: proprietary sentence: $PGRME,15.0,M,45.0,M,25.0,M*"),
        format!("{f}:5: field: GSA fix mode is not 1, 2 or 3: $GPGSA,A,9,"),
        format!("{f}:6: framing: line cut by a new start character: $GPRMC,12"),
    ];
    assert_eq!(
        lines.len(),
        want.len() + 2,
        "bad lines, the file's counts, JSON: {out}"
    );
    for (got, want) in lines.iter().zip(&want) {
        assert!(
            got.starts_with(want.as_str()),
            "{got:?} should start with {want:?}"
        );
    }
    assert!(
        lines[4].starts_with(&format!("{f}: sentences 7 ok 3 bad 4")),
        "{out}"
    );
    let j = last_json(&stdout);
    for (reason, n) in [
        ("framing", 1),
        ("checksum", 1),
        ("field", 1),
        ("unsupported", 1),
    ] {
        assert_eq!(j[reason], n, "{reason}: {j}");
    }
    assert_eq!(
        (j["sentences"].as_u64(), j["ok"].as_u64(), j["bad"].as_u64()),
        (Some(7), Some(3), Some(4))
    );
    let quiet = run(false);
    assert_eq!(
        String::from_utf8_lossy(&quiet).lines().count(),
        2,
        "no bad lines without the flag"
    );
    assert_eq!(last_json(&quiet), j);
}

#[test]
fn nmea_check_unreadable_file_exits_1_but_still_reports() {
    let out = Command::new(BIN)
        .args(["nmea", "check", "/nonexistent/x.nmea"])
        .arg(manifest().join("tests/data/ac12.nmea"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(last_json(&out.stdout)["files"], 1);
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.nmea"));
}

#[test]
fn bad_config_names_key_value_and_allowed() {
    let out = Command::new(BIN)
        .arg("run")
        .env("NAVGATE_OUTPUT_RATE_HZ", "3")
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`output.rate_hz` = 3: allowed: 1, 2, 5, 10"),
        "{err}"
    );

    let dir = tempdir("cfg");
    let file = dir.join("bad.toml");
    std::fs::write(&file, "[output]\ntalkr = \"GP\"\n").expect("write");
    let out = Command::new(BIN)
        .arg("run")
        .arg("--config")
        .arg(&file)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("talkr") && err.contains("talker") && err.contains("bad.toml"),
        "{err}"
    );
}

#[test]
fn help_everywhere() {
    for args in [
        &["--help"][..],
        &["run", "--help"],
        &["demo", "--help"],
        &["nmea", "check", "--help"],
    ] {
        let out = Command::new(BIN).args(args).output().expect("run");
        assert!(out.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{args:?}"
        );
    }
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navgate-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("tempdir");
    d
}

fn with_cs(body: &str) -> String {
    let cs = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{cs:02X}\r\n")
}

/// `navgate run` between a GPS pty and a navigator pty: every epoch comes out, a receiver that
/// goes quiet turns into no-fix cycles, garbage is survived, SIGTERM ends it with a JSON summary.
#[test]
fn run_between_ptys_survives_garbage_and_stops_on_sigterm() {
    let gps = openpty(None, None).expect("pty");
    let nav = openpty(None, None).expect("pty");
    let path = |fd: &std::os::fd::OwnedFd| {
        std::fs::read_link(format!("/proc/self/fd/{}", fd.as_raw_fd())).expect("path")
    };
    let (gps_path, nav_path) = (path(&gps.slave), path(&nav.slave));
    let mut t = nix::sys::termios::tcgetattr(&nav.slave).expect("tcgetattr");
    nix::sys::termios::cfmakeraw(&mut t);
    nix::sys::termios::tcsetattr(&nav.slave, nix::sys::termios::SetArg::TCSANOW, &t)
        .expect("tcsetattr");
    let mut child = Command::new(BIN)
        .arg("run")
        .arg("--gps")
        .arg(&gps_path)
        .arg("--nmea-out")
        .arg(&nav_path)
        .env("NAVGATE_OUTPUT_SENTENCES", "GGA,RMC")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut feed = std::fs::File::from(gps.master);
    let mut nav_master = std::fs::File::from(nav.master);
    nix::fcntl::fcntl(
        nav_master.as_raw_fd(),
        nix::fcntl::FcntlArg::F_SETFL(nix::fcntl::OFlag::O_NONBLOCK),
    )
    .expect("nonblock");
    std::thread::sleep(Duration::from_millis(300));
    for s in 0..5u32 {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&[0xB5, 0x62, 0x01, 0x07, 2, 0, b'$', b'\n', 0, 0]);
        bytes.extend_from_slice(b"garbage\xff\xfe$GPGGA,broken*00\r\n");
        bytes.extend_from_slice(
            with_cs(&format!(
                "GPGGA,1200{s:02}.00,4807.03800,N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,"
            ))
            .as_bytes(),
        );
        bytes.extend_from_slice(
            with_cs(&format!(
                "GPRMC,1200{s:02}.00,A,4807.03800,N,01131.00000,E,10.0,84.4,140524,,,A"
            ))
            .as_bytes(),
        );
        feed.write_all(&bytes).expect("feed");
        std::thread::sleep(Duration::from_millis(250));
    }
    // The receiver goes quiet: no-fix cycles must follow within fix timeout + 1.25 periods.
    let quiet_until = Instant::now() + Duration::from_millis(3500);
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    while Instant::now() < quiet_until {
        match nav_master.read(&mut buf) {
            Ok(n) if n > 0 => got.extend_from_slice(&buf[..n]),
            _ => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    let sigterm_at = Instant::now();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .expect("kill");
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(
            sigterm_at.elapsed() < Duration::from_secs(2),
            "did not exit within 2 s of SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stdout = Vec::new();
    child
        .stdout
        .take()
        .expect("stdout")
        .read_to_end(&mut stdout)
        .expect("read");
    assert!(status.success(), "{status:?}");
    let summary = last_json(&stdout);
    let text = String::from_utf8_lossy(&got);
    let ggas: Vec<&str> = text.lines().filter(|l| l.starts_with("$GPGGA,")).collect();
    for s in 0..5 {
        let want = format!("$GPGGA,1200{s:02}.00,4807.03800,N,01131.00000,E,1,");
        assert!(
            ggas.iter().any(|l| l.starts_with(&want)),
            "epoch {s} missing in {ggas:#?}"
        );
    }
    assert!(
        ggas.last().is_some_and(|l| l.contains(",,,,,0,")),
        "quiet receiver must end in no-fix: {ggas:#?}"
    );
    assert!(
        text.lines()
            .all(|l| l.is_empty() || (l.starts_with('$') && l.contains('*'))),
        "torn line: {text}"
    );
    assert!(
        summary["nmea"]["framing"].as_u64().expect("n")
            + summary["nmea"]["checksum"].as_u64().expect("n")
            >= 5,
        "{summary}"
    );
    assert_eq!(summary["nmea"]["fixes"].as_u64(), Some(5), "{summary}");
}

#[test]
fn demo_prints_its_pty_the_fixes_and_a_json_summary() {
    let out = Command::new(BIN)
        .args(["demo", "--speed", "20", "--log"])
        .arg(manifest().join("tests/data/bt451.nmea"))
        .output()
        .expect("demo");
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.lines()
            .any(|l| l.starts_with("corrected NMEA on /dev/pts/")),
        "{text}"
    );
    let gps_lines = text.lines().filter(|l| l.contains(" gps ")).count();
    assert!(gps_lines >= 5, "{text}");
    let j = last_json(&out.stdout);
    assert!(j["gateway"]["gps"].as_u64().expect("n") >= 5, "{j}");
    assert_eq!(j["sentences_dropped"], 0, "{j}");
}
