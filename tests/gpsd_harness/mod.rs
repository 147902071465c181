//! The gpsd side of the conformance tests: temporary folders, a pty standing in for the
//! receiver, a real gpsd (3.22) on it, and a JSON client that collects its TPVs.
#![allow(dead_code)]

use chrono::NaiveDateTime;
use nix::fcntl::{fcntl, FcntlArg, FdFlag, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::signal::{kill, Signal};
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
use nix::unistd::Pid;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

// ---------- processes and files ----------

/// A fresh directory under the temp dir, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("navgate-gpsd-{}-{n}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A running gpsd, SIGTERMed (then SIGKILLed) and reaped on drop.
pub struct Gpsd {
    pub child: Child,
    pub args: Vec<String>,
    pub log: PathBuf,
    pub port: u16,
}

impl Gpsd {
    pub fn log_tail(&self) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(15)..].join("\n")
    }
}

impl Drop for Gpsd {
    fn drop(&mut self) {
        if let Ok(pid) = i32::try_from(self.child.id()) {
            let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
        }
        let end = Instant::now() + Duration::from_millis(1500);
        while Instant::now() < end {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn set_cloexec(fd: &OwnedFd) {
    fcntl(fd.as_raw_fd(), FcntlArg::F_SETFD(FdFlag::FD_CLOEXEC)).expect("FD_CLOEXEC");
}

pub fn free_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    l.local_addr().expect("local addr").port()
}

pub fn have_program(name: &str, arg: &str) -> bool {
    Command::new(name)
        .arg(arg)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

/// The pty master (we write the receiver side) and the slave, kept open so the line does not
/// hang up while gpsd opens and configures it.
pub struct Pty {
    pub master: File,
    pub _slave: OwnedFd,
    pub path: PathBuf,
    /// Bytes gpsd wrote to the "receiver" (with `-b` there should be none).
    pub from_gpsd: usize,
}

impl Pty {
    pub fn open() -> Self {
        let pty = nix::pty::openpty(None, None).expect("openpty");
        set_cloexec(&pty.master);
        set_cloexec(&pty.slave);
        let mut t = tcgetattr(pty.slave.as_fd()).expect("tcgetattr");
        cfmakeraw(&mut t);
        tcsetattr(pty.slave.as_fd(), SetArg::TCSANOW, &t).expect("tcsetattr");
        let path = nix::unistd::ttyname(pty.slave.as_fd()).expect("ttyname");
        let fl = fcntl(pty.master.as_raw_fd(), FcntlArg::F_GETFL).expect("F_GETFL");
        let fl = OFlag::from_bits_truncate(fl) | OFlag::O_NONBLOCK;
        fcntl(pty.master.as_raw_fd(), FcntlArg::F_SETFL(fl)).expect("F_SETFL");
        Self {
            master: File::from(pty.master),
            _slave: pty.slave,
            path,
            from_gpsd: 0,
        }
    }

    /// Discards (and counts) whatever gpsd wrote to the device.
    pub fn drain(&mut self) {
        let mut buf = [0u8; 4096];
        loop {
            match self.master.read(&mut buf) {
                Ok(0) => return,
                Ok(n) => self.from_gpsd += n,
                Err(_) => return,
            }
        }
    }

    /// Writes all of `bytes`, never blocking longer than `timeout` overall.
    pub fn write_all(&mut self, mut bytes: &[u8], timeout: Duration) -> Result<(), String> {
        let end = Instant::now() + timeout;
        while !bytes.is_empty() {
            self.drain();
            match self.master.write(bytes) {
                Ok(n) => bytes = &bytes[n..],
                Err(e)
                    if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::Interrupted =>
                {
                    let left = end.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        return Err("pty write timed out (gpsd not reading)".into());
                    }
                    let ms = u16::try_from(left.as_millis().min(100)).unwrap_or(100);
                    let mut fds = [PollFd::new(self.master.as_fd(), PollFlags::POLLOUT)];
                    let _ = poll(&mut fds, PollTimeout::from(ms));
                }
                Err(e) => return Err(format!("pty write: {e}")),
            }
        }
        Ok(())
    }
}

pub fn start_gpsd(dir: &TempDir, pty: &Path) -> Result<Gpsd, String> {
    let port = free_port();
    let sock = dir.0.join("gpsd.sock");
    let log = dir.0.join("gpsd.log");
    let args: Vec<String> = vec![
        "-N".into(), // foreground
        "-n".into(), // read the device without waiting for a client
        "-b".into(), // read-only: never write probes or configuration to the device
        "-s".into(), // fixed speed: no autobaud hunt (a pty has no baud anyway)
        "9600".into(),
        "-S".into(),
        port.to_string(),
        "-F".into(),
        sock.display().to_string(),
        pty.display().to_string(),
    ];
    let logf = File::create(&log).map_err(|e| format!("gpsd log: {e}"))?;
    let logf2 = logf.try_clone().map_err(|e| format!("gpsd log: {e}"))?;
    let child = Command::new("gpsd")
        .args(&args)
        .stdin(Stdio::null())
        .stdout(logf)
        .stderr(logf2)
        .spawn()
        .map_err(|e| format!("spawn gpsd: {e}"))?;
    Ok(Gpsd {
        child,
        args,
        log,
        port,
    })
}

/// A gpsd on `device` with a watching client, three tries (a port taken between the probe and
/// gpsd's bind is the usual failure).
pub fn start_gpsd_watched(dir: &TempDir, device: &Path) -> (Gpsd, Client) {
    (0..3)
        .find_map(|_| {
            let g = start_gpsd(dir, device).ok()?;
            let c = Client::connect(g.port, Duration::from_secs(5)).ok()?;
            Some((g, c))
        })
        .expect("gpsd starts")
}

// ---------- the gpsd client ----------

#[derive(Debug, Clone)]
pub struct Tpv {
    /// `time` in ms since the epoch.
    pub t_ms: Option<i64>,
    pub mode: i64,
    pub status: Option<i64>,
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    pub speed: Option<f64>,
    pub track: Option<f64>,
    pub raw: String,
    /// When the client read it (to tell which receiver epochs had been written by then).
    pub seen: Instant,
}

#[derive(Default)]
pub struct Received {
    pub tpvs: Vec<Tpv>,
    pub classes: BTreeMap<String, usize>,
    pub devices: Vec<String>,
    pub driver: Option<String>,
    pub error: Option<String>,
}

pub fn parse_time_ms(s: &str) -> Option<i64> {
    NaiveDateTime::parse_from_str(s, "%Y-%m-%dT%H:%M:%S%.fZ")
        .ok()
        .map(|t| t.and_utc().timestamp_millis())
}

pub fn on_json(line: &str, rx: &mut Received) {
    let Ok(v) = serde_json::from_str::<Value>(line) else {
        *rx.classes.entry("<bad json>".into()).or_default() += 1;
        return;
    };
    let class = v["class"].as_str().unwrap_or("?").to_string();
    *rx.classes.entry(class.clone()).or_default() += 1;
    match class.as_str() {
        "TPV" => rx.tpvs.push(Tpv {
            t_ms: v["time"].as_str().and_then(parse_time_ms),
            mode: v["mode"].as_i64().unwrap_or(0),
            status: v["status"].as_i64(),
            lat: v["lat"].as_f64(),
            lon: v["lon"].as_f64(),
            speed: v["speed"].as_f64(),
            track: v["track"].as_f64(),
            raw: line.to_string(),
            seen: Instant::now(),
        }),
        "DEVICES" => {
            if let Some(ds) = v["devices"].as_array() {
                rx.devices.extend(
                    ds.iter()
                        .filter_map(|d| d["path"].as_str().map(String::from)),
                );
            }
        }
        "DEVICE" => {
            if let Some(d) = v["driver"].as_str() {
                rx.driver = Some(d.to_string());
            }
        }
        "ERROR" => rx.error = Some(line.to_string()),
        _ => {}
    }
}

/// A watching client: a thread reads gpsd's JSON lines into `rx` until stopped.
pub struct Client {
    pub rx: Arc<Mutex<Received>>,
    pub stop: Arc<AtomicBool>,
    pub thread: Option<thread::JoinHandle<()>>,
}

impl Client {
    pub fn connect(port: u16, timeout: Duration) -> Result<Self, String> {
        let end = Instant::now() + timeout;
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) if Instant::now() < end => {
                    let _ = e;
                    thread::sleep(Duration::from_millis(25));
                }
                Err(e) => return Err(format!("connect to gpsd on 127.0.0.1:{port}: {e}")),
            }
        };
        stream
            .set_read_timeout(Some(Duration::from_millis(100)))
            .map_err(|e| e.to_string())?;
        stream
            .set_write_timeout(Some(Duration::from_secs(2)))
            .map_err(|e| e.to_string())?;
        (&stream)
            .write_all(b"?WATCH={\"enable\":true,\"json\":true}\n")
            .map_err(|e| format!("WATCH: {e}"))?;
        let rx = Arc::new(Mutex::new(Received::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (rx2, stop2) = (rx.clone(), stop.clone());
        let thread = thread::spawn(move || {
            let mut r = BufReader::new(stream);
            let mut line = String::new();
            while !stop2.load(Ordering::Relaxed) {
                match r.read_line(&mut line) {
                    Ok(0) => return,
                    Ok(_) => {
                        if line.ends_with('\n') {
                            if let Ok(mut g) = rx2.lock() {
                                on_json(line.trim_end(), &mut g);
                            }
                            line.clear();
                        }
                    }
                    Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                    Err(_) => return,
                }
            }
        });
        Ok(Self {
            rx,
            stop,
            thread: Some(thread),
        })
    }

    pub fn with<T>(&self, f: impl FnOnce(&Received) -> T) -> T {
        let g = self.rx.lock().expect("client lock");
        f(&g)
    }

    /// Waits until `pred` holds or `timeout` passes.
    pub fn wait_for(&self, timeout: Duration, pred: impl Fn(&Received) -> bool) -> bool {
        let end = Instant::now() + timeout;
        loop {
            if self.with(&pred) {
                return true;
            }
            if Instant::now() >= end {
                return false;
            }
            thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn finish(mut self) -> Received {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        std::mem::take(&mut *self.rx.lock().expect("client lock"))
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

// ---------- our output ----------

/// Our cycles: per UTC time (ms of the day), the GGA quality and position we sent.
pub fn our_cycles(output: &str) -> BTreeMap<i64, (u8, Option<(f64, f64)>)> {
    let mut out = BTreeMap::new();
    for line in output.lines().filter(|l| l.starts_with("$GPGGA")) {
        let f: Vec<&str> = line.split(',').collect();
        let hms = f[1];
        if hms.len() < 6 {
            // A cycle before any receiver time: nothing to match it by.
            continue;
        }
        let ms = (hms[0..2].parse::<i64>().expect("h") * 3600
            + hms[2..4].parse::<i64>().expect("m") * 60)
            * 1000
            + (hms[4..].parse::<f64>().expect("s") * 1000.0).round() as i64;
        let deg = |v: &str, d: usize, hemi: &str| -> Option<f64> {
            let x = v.get(..d)?.parse::<f64>().ok()? + v.get(d..)?.parse::<f64>().ok()? / 60.0;
            Some(if hemi == "S" || hemi == "W" { -x } else { x })
        };
        let pos = deg(f[2], 2, f[3]).zip(deg(f[4], 3, f[5]));
        out.insert(ms, (f[6].parse().expect("quality"), pos));
    }
    out
}

// ---------- a pty pair ----------

/// A socat pty pair `gps` <-> `feed`, stopped with SIGTERM (so it removes its links) on drop.
pub struct Socat(Child);

impl Socat {
    pub fn start(gps: &Path, feed: &Path) -> Socat {
        let spec = |p: &Path| format!("pty,raw,echo=0,link={}", p.display());
        let child = Command::new("socat")
            .args(["-d", "-d", &spec(gps), &spec(feed)])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start socat");
        let end = Instant::now() + Duration::from_secs(5);
        while !(gps.exists() && feed.exists()) {
            assert!(Instant::now() < end, "socat links did not appear");
            std::thread::sleep(Duration::from_millis(10));
        }
        Socat(child)
    }
}

impl Drop for Socat {
    fn drop(&mut self) {
        let pid = nix::unistd::Pid::from_raw(self.0.id() as i32);
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
        let end = Instant::now() + Duration::from_secs(3);
        while Instant::now() < end {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}
