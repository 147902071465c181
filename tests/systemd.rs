//! The appliance's systemd side: the units pass `systemd-analyze verify`, the gadget script
//! passes shellcheck, its dry run prints the configfs writes, it is idempotent on a directory
//! tree, and `navgate run` speaks the service protocol (READY, WATCHDOG, STOPPING) to a real
//! `$NOTIFY_SOCKET`.

use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_navgate");

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navgate-systemd-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tempdir");
    d
}

fn have(tool: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {tool}"))
        .output()
        .is_ok_and(|o| o.status.success())
}

fn gadget(args: &[&str]) -> std::process::Output {
    Command::new("bash")
        .arg(manifest().join("systemd/usb-gadget.sh"))
        .args(args)
        .output()
        .expect("bash")
}

#[test]
fn units_pass_systemd_analyze_verify() {
    if !have("systemd-analyze") {
        println!("SKIPPED: systemd-analyze not installed");
        return;
    }
    // verify checks that ExecStart's programs exist: point them at this build's.
    let dir = tempdir("units");
    let script = manifest().join("systemd/usb-gadget.sh");
    for (unit, from, to) in [
        (
            "navgate.service",
            "/usr/local/bin/navgate",
            PathBuf::from(BIN),
        ),
        (
            "navgate-gadget.service",
            "/usr/local/lib/navgate/usb-gadget.sh",
            script,
        ),
    ] {
        let text = std::fs::read_to_string(manifest().join("systemd").join(unit)).expect("unit");
        assert!(text.contains(from), "{unit} runs {from}");
        std::fs::write(
            dir.join(unit),
            text.replace(from, &to.display().to_string()),
        )
        .expect("write");
    }
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(dir.join("navgate.service"))
        .arg(dir.join("navgate-gadget.service"))
        .output()
        .expect("systemd-analyze");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.trim().is_empty(), "{out:?}");
    let daemon = std::fs::read_to_string(manifest().join("systemd/navgate.service")).expect("unit");
    for line in [
        "Type=notify",
        "WatchdogSec=",
        "StateDirectory=navgate",
        "ProtectSystem=strict",
        "DeviceAllow=char-ttyGS rw",
        "DeviceAllow=char-video4linux rw",
        "Restart=on-failure",
    ] {
        assert!(daemon.lines().any(|l| l.starts_with(line)), "{line}");
    }
}

#[test]
fn gadget_script_passes_shellcheck() {
    if !have("shellcheck") {
        println!("SKIPPED: shellcheck not installed");
        return;
    }
    let out = Command::new("shellcheck")
        .arg(manifest().join("systemd/usb-gadget.sh"))
        .output()
        .expect("shellcheck");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn dry_run_prints_the_configfs_writes() {
    let out = gadget(&["setup", "--dry-run", "--udc", "dummy_udc.0"]);
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    let g = "/sys/kernel/config/usb_gadget/navgate";
    for line in [
        format!("mkdir {g}"),
        format!("write {g}/idVendor 0x1d6b"),
        format!("write {g}/idProduct 0x0104"),
        format!("mkdir {g}/functions/acm.usb0"),
        format!("write {g}/functions/acm.usb0/protocol 0"),
        format!("link {g}/configs/c.1/acm.usb0 -> {g}/functions/acm.usb0"),
        format!("write {g}/UDC dummy_udc.0"),
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing `{line}` in:\n{text}"
        );
    }
    assert_eq!(
        text.lines().last(),
        Some(format!("write {g}/UDC dummy_udc.0").as_str())
    );
    let out = gadget(&["teardown", "--dry-run"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(
        text.lines().next(),
        Some(format!("write {g}/UDC ").as_str())
    );
    assert_eq!(text.lines().last(), Some(format!("rmdir {g}").as_str()));
    let bad = gadget(&["setup", "--bogus"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--bogus"));
}

fn status(root: &Path) -> String {
    let out = gadget(&["status", "--configfs", root.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{out:?}");
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

#[test]
fn setup_and_teardown_are_idempotent_on_a_directory_tree() {
    let root = tempdir("configfs");
    let r = root.to_str().expect("utf-8");
    std::fs::create_dir_all(root.join("usb_gadget")).expect("mkdir");
    assert_eq!(status(&root), "absent");
    for _ in 0..2 {
        let out = gadget(&["setup", "--configfs", r, "--udc", "dummy_udc.0"]);
        assert!(out.status.success(), "{out:?}");
        assert_eq!(status(&root), "bound to dummy_udc.0");
    }
    let g = root.join("usb_gadget/navgate");
    let read = |p: &str| {
        std::fs::read_to_string(g.join(p))
            .expect(p)
            .trim()
            .to_string()
    };
    assert_eq!(read("idVendor"), "0x1d6b");
    assert_eq!(read("strings/0x409/manufacturer"), "navgate");
    assert_eq!(
        std::fs::read_link(g.join("configs/c.1/acm.usb0")).expect("link"),
        g.join("functions/acm.usb0")
    );
    // A kernel without the ACM `protocol` attribute does not get one written.
    assert!(!g.join("functions/acm.usb0/protocol").exists());
    for _ in 0..2 {
        let out = gadget(&["teardown", "--configfs", r]);
        assert!(out.status.success(), "{out:?}");
        assert_eq!(status(&root), "absent");
    }
    // Where the kernel offers `protocol`, setup sets it to 0.
    std::fs::create_dir_all(g.join("functions/acm.usb0")).expect("mkdir");
    std::fs::write(g.join("functions/acm.usb0/protocol"), "1\n").expect("write");
    let out = gadget(&["setup", "--configfs", r, "--udc", "dummy_udc.0"]);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(read("functions/acm.usb0/protocol"), "0");
    let _ = std::fs::remove_dir_all(&root);
}

/// `navgate run` under a stand-in service manager: a datagram socket as `$NOTIFY_SOCKET` and a
/// 0.5 s `$WATCHDOG_USEC`. It must say READY=1, ping WATCHDOG=1 at least every half period,
/// and on SIGTERM say STOPPING=1 and exit within 2 s.
#[test]
fn run_speaks_the_service_protocol() {
    let dir = tempdir("notify");
    let socket_path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).expect("bind");
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .expect("timeout");
    let gps = nix::pty::openpty(None, None).expect("pty");
    let gps_path =
        std::fs::read_link(format!("/proc/self/fd/{}", gps.slave.as_raw_fd())).expect("pty path");
    let mut child = Command::new(BIN)
        .arg("run")
        .arg("--gps")
        .arg(&gps_path)
        .arg("--nmea-out")
        .arg("-")
        .env("NOTIFY_SOCKET", &socket_path)
        .env("WATCHDOG_USEC", "500000")
        .env_remove("WATCHDOG_PID")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let started = Instant::now();
    let mut messages: Vec<(Duration, String)> = Vec::new();
    let mut buf = [0u8; 512];
    while started.elapsed() < Duration::from_secs(3) {
        if let Ok(n) = socket.recv(&mut buf) {
            messages.push((
                started.elapsed(),
                String::from_utf8_lossy(&buf[..n]).to_string(),
            ));
        }
    }
    let sigterm_at = Instant::now();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .expect("kill");
    let exit = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(
            sigterm_at.elapsed() < Duration::from_secs(2),
            "no exit within 2 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    while let Ok(n) = socket.recv(&mut buf) {
        messages.push((
            started.elapsed(),
            String::from_utf8_lossy(&buf[..n]).to_string(),
        ));
    }
    assert!(exit.success(), "{exit:?}");
    let ready = messages
        .iter()
        .position(|(_, m)| m.lines().any(|l| l == "READY=1"))
        .unwrap_or_else(|| panic!("no READY=1: {messages:?}"));
    let pings: Vec<Duration> = messages[ready..]
        .iter()
        .filter(|(_, m)| m == "WATCHDOG=1")
        .map(|(t, _)| *t)
        .collect();
    assert!(
        pings.len() >= 8,
        "{} pings in ~3 s: {messages:?}",
        pings.len()
    );
    let longest = pings.windows(2).map(|w| w[1] - w[0]).max().expect("pings");
    assert!(
        longest <= Duration::from_millis(400),
        "longest gap {longest:?}"
    );
    assert_eq!(
        messages.last().map(|(_, m)| m.as_str()),
        Some("STOPPING=1"),
        "{messages:?}"
    );
    drop(gps);
    let _ = std::fs::remove_dir_all(&dir);
}
