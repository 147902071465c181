//! The daemon side of the end-to-end tests: a rendered drive, its receiver's epochs, `navgate
//! run` on ptys with the drive as camera, and a capture of what it sends the navigator.
#![allow(dead_code)]

use crate::gpsd_harness::Pty;
use std::io::{BufRead, BufReader, ErrorKind, Read};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// UTC of drive time 0 in the shipped scenarios (`utc_start` 10:00:00), ms of the day.
pub const UTC_START_MS: i64 = 10 * 3_600_000;

/// Drive seconds of a GGA/RMC time field `hhmmss.ss`.
pub fn drive_s(hms: &str) -> f64 {
    let s = hms[0..2].parse::<f64>().expect("h") * 3600.0
        + hms[2..4].parse::<f64>().expect("m") * 60.0
        + hms[4..].parse::<f64>().expect("s");
    s - UTC_START_MS as f64 / 1000.0
}

/// `navgate sim --scenario city-loop` from drive time `from_s` to `to_s` into `dir`.
pub fn render(dir: &Path, from_s: f64, to_s: f64) {
    let sim = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args(["sim", "--scenario", "city-loop"])
        .args([
            "--from",
            &from_s.to_string(),
            "--seconds",
            &to_s.to_string(),
        ])
        .arg("--out")
        .arg(dir)
        .output()
        .expect("navgate sim");
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
}

/// The receiver's epochs of `dir/gps.nmea`: (drive time, bytes), an epoch starting at each RMC.
pub fn epochs(dir: &Path) -> Vec<(f64, Vec<u8>)> {
    let gps = std::fs::read_to_string(dir.join("gps.nmea")).expect("gps.nmea");
    let mut out: Vec<(f64, Vec<u8>)> = Vec::new();
    for line in gps.lines() {
        if line.starts_with("$GPRMC") {
            out.push((drive_s(line.split(',').nth(1).expect("time")), Vec::new()));
        }
        if let Some(last) = out.last_mut() {
            last.1.extend_from_slice(line.as_bytes());
            last.1.extend_from_slice(b"\r\n");
        }
    }
    out
}

/// Writes each epoch into `pty` at `started + (t − from_s)`, for the epochs `keep` accepts.
pub fn feed(
    pty: &mut Pty,
    epochs: &[(f64, Vec<u8>)],
    started: Instant,
    from_s: f64,
    keep: impl Fn(f64) -> bool,
) {
    for (t, bytes) in epochs.iter().filter(|(t, _)| keep(*t)) {
        wait_until(started + Duration::from_secs_f64((t - from_s).max(0.0)));
        pty.write_all(bytes, Duration::from_secs(2))
            .expect("receiver pty");
    }
}

pub fn wait_until(due: Instant) {
    if let Some(wait) = due.checked_duration_since(Instant::now()) {
        std::thread::sleep(wait);
    }
}

/// A running `navgate run`.
pub struct Daemon {
    child: Child,
    log: Arc<Mutex<String>>,
    log_thread: std::thread::JoinHandle<()>,
    /// When it said it was ready (`camera open`: the camera's first frame is due then).
    pub started: Instant,
}

/// How a daemon ended.
pub struct Ended {
    pub status: ExitStatus,
    /// SIGTERM → exit, seconds.
    pub exit_s: f64,
    pub summary: serde_json::Value,
    pub log: String,
}

impl Daemon {
    /// `navgate run --gps GPS --nmea-out OUT --camera dataset:DIR`, once it has opened the
    /// camera.
    pub fn start(gps: &Path, out: &Path, dataset: &Path) -> Daemon {
        let camera = format!("dataset:{}", dataset.display());
        Daemon::spawn(gps, out, &camera, &[], "camera open")
    }

    /// `navgate run --gps GPS --nmea-out OUT --camera CAMERA` with `env` added (config
    /// overrides such as `NAVGATE_OUTPUT_RATE_HZ`), once its log has shown `ready` (e.g.
    /// `camera open`, or `GPS input open` for `--camera none`).
    pub fn spawn(
        gps: &Path,
        out: &Path,
        camera: &str,
        env: &[(&str, String)],
        ready: &str,
    ) -> Daemon {
        let mut child = Command::new(env!("CARGO_BIN_EXE_navgate"))
            .arg("run")
            .arg("--gps")
            .arg(gps)
            .arg("--nmea-out")
            .arg(out)
            .arg("--camera")
            .arg(camera)
            .env("NAVGATE_LOG_LEVEL", "info")
            .envs(env.iter().map(|(k, v)| (k, v)))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("navgate run");
        let (open_tx, open_rx) = mpsc::channel();
        let log = Arc::new(Mutex::new(String::new()));
        let stderr = child.stderr.take().expect("stderr");
        let log_w = log.clone();
        let ready_w = ready.to_string();
        let log_thread = std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if line.contains(&ready_w) {
                    let _ = open_tx.send(Instant::now());
                }
                let mut l = log_w.lock().expect("log");
                l.push_str(&line);
                l.push('\n');
            }
        });
        let started = open_rx
            .recv_timeout(Duration::from_secs(30))
            .unwrap_or_else(|_| panic!("no `{ready}`: {}", log.lock().expect("log")));
        Daemon {
            child,
            log,
            log_thread,
            started,
        }
    }

    /// SIGTERM, then the exit and the summary line.
    pub fn stop(mut self) -> Ended {
        let term = Instant::now();
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )
        .expect("SIGTERM");
        let status = self.child.wait().expect("wait");
        let exit_s = term.elapsed().as_secs_f64();
        let mut stdout = String::new();
        self.child
            .stdout
            .take()
            .expect("stdout")
            .read_to_string(&mut stdout)
            .expect("stdout");
        let _ = self.log_thread.join();
        let log = self.log.lock().expect("log").clone();
        assert!(status.success(), "navgate run: {status}\n{log}");
        let summary = serde_json::from_str(stdout.lines().last().unwrap_or("{}"))
            .unwrap_or_else(|e| panic!("summary line: {e}: {stdout}"));
        Ended {
            status,
            exit_s,
            summary,
            log,
        }
    }
}

/// Everything sent, each GGA with the moment it was read in full, and the forwarding pty.
pub type Captured = (String, Vec<(Instant, String)>, Option<Pty>);

/// What the daemon sent the navigator, each GGA with the moment it was read in full.
pub struct Capture {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<Captured>,
}

impl Capture {
    /// Reads `navigator`'s master; with `forward`, also writes everything on into that pty.
    pub fn start(navigator: &Pty, mut forward: Option<Pty>) -> Capture {
        let mut from_us = navigator.master.try_clone().expect("navigator master");
        let stop = Arc::new(AtomicBool::new(false));
        let stop_r = stop.clone();
        let thread = std::thread::spawn(move || {
            let (mut text, mut ggas, mut line) = (String::new(), Vec::new(), String::new());
            let mut buf = [0u8; 4096];
            while !stop_r.load(Ordering::Relaxed) {
                match from_us.read(&mut buf) {
                    Ok(0) => std::thread::sleep(Duration::from_millis(2)),
                    Ok(n) => {
                        let now = Instant::now();
                        let chunk = String::from_utf8_lossy(&buf[..n]).into_owned();
                        for c in chunk.chars() {
                            line.push(c);
                            if c == '\n' {
                                if line.starts_with("$GPGGA") {
                                    ggas.push((now, line.clone()));
                                }
                                line.clear();
                            }
                        }
                        text.push_str(&chunk);
                        if let Some(p) = forward.as_mut() {
                            p.write_all(&buf[..n], Duration::from_secs(2))
                                .expect("forwarding");
                        }
                    }
                    Err(e) if e.kind() == ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(2))
                    }
                    Err(e) => panic!("navigator pty: {e}"),
                }
            }
            (text, ggas, forward)
        });
        Capture { stop, thread }
    }

    /// What was captured (see [`Captured`]).
    pub fn finish(self) -> Captured {
        std::thread::sleep(Duration::from_millis(300));
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().expect("capture thread")
    }
}

/// `(drive time, GGA quality)` of each GGA with a time.
pub fn qualities(ggas: &[(Instant, String)]) -> Vec<(f64, u8)> {
    ggas.iter()
        .filter_map(|(_, l)| {
            let f: Vec<&str> = l.split(',').collect();
            let hms = f.get(1).filter(|h| h.len() >= 6)?;
            Some((drive_s(hms), f.get(6)?.parse().ok()?))
        })
        .collect()
}

/// Saves a run's output and log under the target's temp dir for a look after a failure.
pub fn keep(name: &str, output: &str, ended: &Ended) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join("output.nmea"), output);
    let _ = std::fs::write(dir.join("navgate.log"), &ended.log);
    let _ = std::fs::write(dir.join("summary.json"), ended.summary.to_string());
}
