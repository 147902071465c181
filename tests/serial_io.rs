//! Serial I/O edge against real ptys, FIFOs, files and socat: GPS reader and navigator output.

mod gpsd_harness;

use crossbeam_channel::{bounded, Receiver};
use gpsd_harness::Socat;
use navgate::outputs::{Cycle, NmeaOutput, OutputCounters, OutputError, OutputTarget};
use navgate::sensors::{spawn_gps_reader, GpsInputSpec, SensorError, SourceEvent, SourceKind};
use navgate::time::Timestamp;
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::stat::Mode;
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

// ---------- helpers ----------

/// A fresh directory under /tmp, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("navgate-io-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        Self(p)
    }
    fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `$body*hh\r\n` with a correct checksum.
fn nmea(body: &str) -> String {
    let ck = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{ck:02X}\r\n")
}

/// A ~70-byte GGA carrying a sequence number, so order and completeness can be checked.
fn sentence(seq: u64) -> String {
    nmea(&format!(
        "GPGGA,{:06}.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,{seq:07}",
        seq % 240000
    ))
}

/// Whether `line` (without "\r\n") is `$...*hh` with the right checksum.
fn valid_line(line: &str) -> bool {
    let Some(body) = line.strip_prefix('$') else {
        return false;
    };
    let Some((body, ck)) = body.rsplit_once('*') else {
        return false;
    };
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    ck.len() == 2 && u8::from_str_radix(ck, 16) == Ok(sum)
}

fn cycle(first_seq: u64, n: u64) -> Cycle {
    Cycle {
        t: Timestamp::now(),
        sentences: (first_seq..first_seq + n).map(sentence).collect(),
    }
}

const OPENED_FIFO: SourceEvent = SourceEvent::Opened {
    kind: SourceKind::Fifo,
};
const OPENED_TTY: SourceEvent = SourceEvent::Opened {
    kind: SourceKind::Tty,
};

fn gps_spec(path: &Path, baud: u32) -> GpsInputSpec {
    GpsInputSpec {
        path: path.to_path_buf(),
        baud,
    }
}

fn flag() -> Arc<AtomicBool> {
    Arc::new(AtomicBool::new(false))
}

fn make_raw(fd: impl AsFd) {
    let mut t = tcgetattr(fd.as_fd()).expect("tcgetattr");
    cfmakeraw(&mut t);
    tcsetattr(fd.as_fd(), SetArg::TCSANOW, &t).expect("tcsetattr");
}

/// Reads `fd` until `want` bytes arrived or `timeout` passed.
fn read_until(file: &mut File, want: usize, timeout: Duration) -> Vec<u8> {
    let end = Instant::now() + timeout;
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    while out.len() < want && Instant::now() < end {
        let mut fds = [PollFd::new(file.as_fd(), PollFlags::POLLIN)];
        if poll(&mut fds, PollTimeout::from(100u16)).unwrap_or(0) == 0 {
            continue;
        }
        match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => panic!("read: {e}"),
        }
    }
    out
}

/// Next event within `timeout`, skipping none.
fn next_event(rx: &Receiver<SourceEvent>, timeout: Duration) -> Option<SourceEvent> {
    rx.recv_timeout(timeout).ok()
}

/// Collects data bytes until `want` bytes arrived; panics on timeout. Other events are returned.
fn collect_bytes(
    rx: &Receiver<SourceEvent>,
    want: usize,
    timeout: Duration,
) -> (Vec<u8>, Vec<SourceEvent>) {
    let end = Instant::now() + timeout;
    let (mut bytes, mut other) = (Vec::new(), Vec::new());
    while bytes.len() < want {
        let left = end.saturating_duration_since(Instant::now());
        match next_event(rx, left) {
            Some(SourceEvent::Data(c)) => bytes.extend_from_slice(&c.bytes),
            Some(ev) => other.push(ev),
            None => panic!(
                "timed out with {} of {want} bytes; other events {other:?}",
                bytes.len()
            ),
        }
    }
    (bytes, other)
}

/// Waits for an event matching `pred`, panicking after `timeout`.
fn wait_for(
    rx: &Receiver<SourceEvent>,
    timeout: Duration,
    what: &str,
    pred: impl Fn(&SourceEvent) -> bool,
) {
    let end = Instant::now() + timeout;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        match next_event(rx, left) {
            Some(ev) if pred(&ev) => return,
            Some(_) => {}
            None => panic!("timed out waiting for {what}"),
        }
    }
}

/// Opens a FIFO for writing once it has a reader (non-blocking open retried), then writes `data`.
fn write_fifo(path: &Path, data: &[u8]) {
    let end = Instant::now() + Duration::from_secs(5);
    let mut f = loop {
        match OpenOptions::new()
            .write(true)
            .custom_flags(nix::libc::O_NONBLOCK)
            .open(path)
        {
            Ok(f) => break f,
            Err(e) if Instant::now() < end => {
                assert_eq!(e.raw_os_error(), Some(nix::libc::ENXIO), "{e}");
                thread::sleep(Duration::from_millis(10));
            }
            Err(e) => panic!("no FIFO reader within 5 s: {e}"),
        }
    };
    f.write_all(data).expect("write FIFO");
}

fn sum(c: &OutputCounters) -> (u64, u64) {
    (
        c.sentences_written.load(Ordering::Relaxed),
        c.sentences_dropped.load(Ordering::Relaxed),
    )
}

/// Waits until written + dropped stops changing for 300 ms (bounded by 10 s).
fn quiesce(c: &OutputCounters) -> (u64, u64) {
    let end = Instant::now() + Duration::from_secs(10);
    let mut last = sum(c);
    let mut since = Instant::now();
    while Instant::now() < end && since.elapsed() < Duration::from_millis(300) {
        thread::sleep(Duration::from_millis(20));
        let now = sum(c);
        if now != last {
            last = now;
            since = Instant::now();
        }
    }
    last
}

fn stop_and_join(shutdown: &AtomicBool, h: thread::JoinHandle<()>) -> Duration {
    shutdown.store(true, Ordering::Relaxed);
    let t0 = Instant::now();
    let end = t0 + Duration::from_secs(5);
    while !h.is_finished() && Instant::now() < end {
        thread::sleep(Duration::from_millis(5));
    }
    let took = t0.elapsed();
    assert!(
        h.is_finished(),
        "thread did not exit within 5 s of shutdown"
    );
    h.join().expect("thread panicked");
    took
}

// ---------- navigator output ----------

/// Sends 10 000 cycles of 3 sentences into a target nobody reads; returns (max send, counters).
fn flood_unread(target: OutputTarget) -> (Duration, Arc<OutputCounters>) {
    let counters = Arc::new(OutputCounters::default());
    let shutdown = flag();
    let (out, h) = NmeaOutput::spawn(target, counters.clone(), shutdown.clone()).expect("spawn");
    let mut max = Duration::ZERO;
    for i in 0..10_000u64 {
        let c = cycle(i * 3, 3);
        let t0 = Instant::now();
        out.send(c);
        max = max.max(t0.elapsed());
    }
    let sent = 30_000;
    let (w, d) = quiesce(&counters);
    assert!(
        w + d <= sent && w + d >= sent - 5 * 3,
        "written {w} + dropped {d} vs sent {sent}"
    );
    let took = stop_and_join(&shutdown, h);
    assert!(
        took < Duration::from_millis(500),
        "writer took {took:?} to exit"
    );
    let (w, d) = sum(&counters);
    assert_eq!(w + d, sent, "every sentence is written or dropped");
    assert!(d > 0, "an unread port must drop");
    println!(
        "max send {max:?}, written {w}, dropped {d}, bytes {}, exit {took:?}",
        counters.bytes_written.load(Ordering::Relaxed)
    );
    assert!(max < Duration::from_millis(50), "send blocked for {max:?}");
    drop(out);
    (max, counters)
}

#[test]
fn unread_pty_master_fd_never_blocks_send() {
    let pty = nix::pty::openpty(None, None).expect("openpty");
    make_raw(&pty.slave);
    let (_, c) = flood_unread(OutputTarget::Fd(pty.master));
    assert_eq!(c.write_errors.load(Ordering::Relaxed), 0);
    drop(pty.slave);
}

#[test]
fn unread_pty_slave_path_never_blocks_send() {
    let pty = nix::pty::openpty(None, None).expect("openpty");
    let path = nix::unistd::ttyname(&pty.slave).expect("ttyname");
    let (_, c) = flood_unread(OutputTarget::Path { path, baud: 9600 });
    assert_eq!(c.write_errors.load(Ordering::Relaxed), 0);
    drop(pty);
}

/// 200 paced cycles through `target`, read on `read_end`: every sentence intact and in order.
fn paced_delivery(target: OutputTarget, read_end: OwnedFd) {
    let counters = Arc::new(OutputCounters::default());
    let shutdown = flag();
    let (out, h) = NmeaOutput::spawn(target, counters.clone(), shutdown.clone()).expect("spawn");
    let expected: String = (0..600).map(sentence).collect();
    let want = expected.len();
    let reader =
        thread::spawn(move || read_until(&mut File::from(read_end), want, Duration::from_secs(20)));
    for i in 0..200u64 {
        out.send(cycle(i * 3, 3));
        thread::sleep(Duration::from_millis(5));
    }
    let got = String::from_utf8(reader.join().expect("reader")).expect("utf8");
    let lines: Vec<&str> = got.split_terminator("\r\n").collect();
    assert!(
        lines.iter().all(|l| valid_line(l)),
        "torn or corrupt line in output"
    );
    assert_eq!(lines.len(), 600);
    assert!(got == expected, "sentences out of order or altered");
    let (w, d) = quiesce(&counters);
    assert_eq!((w, d), (600, 0));
    assert_eq!(counters.bytes_written.load(Ordering::Relaxed), want as u64);
    stop_and_join(&shutdown, h);
}

#[test]
fn read_pty_slave_path_delivers_all_sentences_intact_in_order() {
    let pty = nix::pty::openpty(None, None).expect("openpty");
    let path = nix::unistd::ttyname(&pty.slave).expect("ttyname");
    paced_delivery(OutputTarget::Path { path, baud: 115200 }, pty.master);
    drop(pty.slave);
}

#[test]
fn read_pty_master_fd_delivers_all_sentences_intact_in_order() {
    let pty = nix::pty::openpty(None, None).expect("openpty");
    make_raw(&pty.slave);
    paced_delivery(OutputTarget::Fd(pty.master), pty.slave);
}

#[test]
fn fifo_output_waits_for_reader_and_reopens_after_it_leaves() {
    let dir = TempDir::new("fifo-out");
    let path = dir.join("nav");
    nix::unistd::mkfifo(&path, Mode::from_bits_truncate(0o600)).expect("mkfifo");
    let counters = Arc::new(OutputCounters::default());
    let shutdown = flag();
    let target = OutputTarget::Path {
        path: path.clone(),
        baud: 4800,
    };
    let (out, h) = NmeaOutput::spawn(target, counters.clone(), shutdown.clone()).expect("spawn");
    for i in 0..5 {
        out.send(cycle(i * 3, 3));
        thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(quiesce(&counters), (0, 15), "no reader: everything dropped");
    for round in 0..2 {
        let mut rd = OpenOptions::new()
            .read(true)
            .custom_flags(nix::libc::O_NONBLOCK)
            .open(&path)
            .expect("open reader");
        // Keep sending until one whole sentence arrives (the writer reopens within its backoff).
        let end = Instant::now() + Duration::from_secs(5);
        let mut got = Vec::new();
        let mut seq = 1000 * (round + 1);
        while !got.windows(2).any(|w| w == b"\r\n") && Instant::now() < end {
            out.send(cycle(seq, 1));
            seq += 1;
            got.extend(read_until(&mut rd, 1, Duration::from_millis(50)));
        }
        let text = String::from_utf8(got).expect("utf8");
        let first = text.split_terminator("\r\n").next().unwrap_or_default();
        assert!(valid_line(first), "round {round}: got {text:?}");
        drop(rd);
        // With no reader left, the next write fails (EPIPE): counted, and the FIFO is reopened.
        let end = Instant::now() + Duration::from_secs(5);
        while counters.write_errors.load(Ordering::Relaxed) <= round && Instant::now() < end {
            out.send(cycle(seq, 1));
            seq += 1;
            thread::sleep(Duration::from_millis(20));
        }
        assert_eq!(counters.write_errors.load(Ordering::Relaxed), round + 1);
    }
    // Opened in the writer after ENXIO at spawn, and again after each EPIPE.
    assert!(counters.reopens.load(Ordering::Relaxed) >= 2);
    stop_and_join(&shutdown, h);
}

#[test]
fn capture_file_gets_whole_sentences_appended() {
    let dir = TempDir::new("capture");
    let path = dir.join("out.nmea");
    std::fs::write(&path, sentence(0)).expect("seed file");
    let counters = Arc::new(OutputCounters::default());
    let shutdown = flag();
    let target = OutputTarget::Path {
        path: path.clone(),
        baud: 9600,
    };
    let (out, h) = NmeaOutput::spawn(target, counters.clone(), shutdown.clone()).expect("spawn");
    for i in 0..10 {
        out.send(cycle(1 + i * 3, 3));
        thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(quiesce(&counters), (30, 0));
    stop_and_join(&shutdown, h);
    let expected: String = (0..31).map(sentence).collect();
    assert_eq!(
        std::fs::read_to_string(&path).expect("read capture"),
        expected
    );
}

#[test]
fn output_rejects_bad_baud_naming_it() {
    let target = OutputTarget::Path {
        path: "/dev/null".into(),
        baud: 1234,
    };
    match NmeaOutput::spawn(target, Arc::default(), flag()) {
        Err(e @ OutputError::BadBaud { baud: 1234 }) => {
            assert!(e.to_string().contains("1234"), "{e}")
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("baud 1234 accepted"),
    }
}

// ---------- GPS reader ----------

#[test]
fn gps_reader_rejects_bad_baud_naming_it() {
    let (tx, _rx) = bounded(1);
    let spec = GpsInputSpec {
        path: "/dev/null".into(),
        baud: 1234,
    };
    match spawn_gps_reader(spec, tx, flag()) {
        Err(e @ SensorError::BadBaud { baud: 1234 }) => {
            assert!(e.to_string().contains("1234"), "{e}")
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("baud 1234 accepted"),
    }
}

#[test]
fn regular_file_replays_in_order_then_eof() {
    let dir = TempDir::new("replay");
    let path = dir.join("log.nmea");
    let data: String = (0..400).map(sentence).collect(); // ~28 KB: several chunks
    std::fs::write(&path, &data).expect("write log");
    let (tx, rx) = bounded(2);
    let h = spawn_gps_reader(GpsInputSpec { path, baud: 4800 }, tx, flag()).expect("spawn");
    let mut events = Vec::new();
    let end = Instant::now() + Duration::from_secs(10);
    while !matches!(events.last(), Some(SourceEvent::Eof)) {
        let left = end.saturating_duration_since(Instant::now());
        events.push(next_event(&rx, left).expect("timed out before Eof"));
    }
    assert_eq!(
        events.first(),
        Some(&SourceEvent::Opened {
            kind: SourceKind::File
        })
    );
    let mut bytes = Vec::new();
    let mut last_t = Timestamp(i64::MIN);
    for ev in &events[1..events.len() - 1] {
        let SourceEvent::Data(c) = ev else {
            panic!("unexpected {ev:?}")
        };
        assert!(c.bytes.len() <= 4096 && c.t >= last_t);
        last_t = c.t;
        bytes.extend_from_slice(&c.bytes);
    }
    assert!(bytes == data.as_bytes(), "replayed bytes differ");
    let t0 = Instant::now();
    while !h.is_finished() && t0.elapsed() < Duration::from_secs(2) {
        thread::sleep(Duration::from_millis(5));
    }
    assert!(h.is_finished(), "reader did not stop after Eof");
}

#[test]
fn fifo_reader_reopens_after_writer_closes() {
    let dir = TempDir::new("fifo-in");
    let path = dir.join("gps");
    nix::unistd::mkfifo(&path, Mode::from_bits_truncate(0o600)).expect("mkfifo");
    let (tx, rx) = bounded(16);
    let shutdown = flag();
    let h = spawn_gps_reader(gps_spec(&path, 9600), tx, shutdown.clone()).expect("spawn");
    wait_for(&rx, Duration::from_secs(5), "Opened(Fifo)", |e| {
        *e == OPENED_FIFO
    });
    // No writer yet: the reader waits quietly (no hangup loop).
    assert_eq!(next_event(&rx, Duration::from_millis(300)), None);
    let first = sentence(1);
    write_fifo(&path, first.as_bytes());
    let (got, _) = collect_bytes(&rx, first.len(), Duration::from_secs(5));
    assert_eq!(got, first.as_bytes());
    wait_for(&rx, Duration::from_secs(5), "Disconnected", |e| {
        matches!(e, SourceEvent::Disconnected { .. })
    });
    let second = sentence(2);
    write_fifo(&path, second.as_bytes());
    let (got, other) = collect_bytes(&rx, second.len(), Duration::from_secs(5));
    assert_eq!(got, second.as_bytes());
    assert!(other.contains(&OPENED_FIFO), "{other:?}");
    let took = stop_and_join(&shutdown, h);
    assert!(
        took < Duration::from_millis(500),
        "reader took {took:?} to exit"
    );
}

#[test]
fn fifo_reader_notices_its_path_removed() {
    let dir = TempDir::new("fifo-rm");
    let path = dir.join("gps");
    nix::unistd::mkfifo(&path, Mode::from_bits_truncate(0o600)).expect("mkfifo");
    let (tx, rx) = bounded(16);
    let shutdown = flag();
    let h = spawn_gps_reader(gps_spec(&path, 9600), tx, shutdown.clone()).expect("spawn");
    wait_for(&rx, Duration::from_secs(5), "Opened(Fifo)", |e| {
        *e == OPENED_FIFO
    });
    std::fs::remove_file(&path).expect("remove FIFO");
    wait_for(
        &rx,
        Duration::from_secs(5),
        "Disconnected",
        |e| matches!(e, SourceEvent::Disconnected { reason } if reason.contains("gone")),
    );
    nix::unistd::mkfifo(&path, Mode::from_bits_truncate(0o600)).expect("mkfifo again");
    wait_for(&rx, Duration::from_secs(5), "reopen", |e| *e == OPENED_FIFO);
    stop_and_join(&shutdown, h);
}

#[test]
fn gps_reader_reconnects_after_socat_restart() {
    if Command::new("socat")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_err()
    {
        println!("SKIPPED: socat not installed");
        return;
    }
    let dir = TempDir::new("socat");
    let (gps, feed) = (dir.join("gps"), dir.join("feed"));
    let socat = Socat::start(&gps, &feed);
    let (tx, rx) = bounded(16);
    let shutdown = flag();
    let h = spawn_gps_reader(gps_spec(&gps, 9600), tx, shutdown.clone()).expect("spawn");
    wait_for(&rx, Duration::from_secs(5), "Opened(Tty)", |e| {
        *e == OPENED_TTY
    });
    let first: String = (0..5).map(sentence).collect();
    let mut w = OpenOptions::new()
        .write(true)
        .open(&feed)
        .expect("open feed");
    w.write_all(first.as_bytes()).expect("write feed");
    let (got, _) = collect_bytes(&rx, first.len(), Duration::from_secs(5));
    assert!(got == first.as_bytes(), "first bytes differ");

    drop(w);
    drop(socat);
    assert!(!gps.exists(), "socat removed its link");
    wait_for(&rx, Duration::from_secs(5), "Disconnected", |e| {
        matches!(e, SourceEvent::Disconnected { .. })
    });

    thread::sleep(Duration::from_millis(300)); // let the backoff grow a little
    let socat = Socat::start(&gps, &feed);
    let restarted = Instant::now();
    wait_for(&rx, Duration::from_secs(5), "reopen", |e| *e == OPENED_TTY);
    let second: String = (100..105).map(sentence).collect();
    let mut w = OpenOptions::new()
        .write(true)
        .open(&feed)
        .expect("open feed");
    w.write_all(second.as_bytes()).expect("write feed");
    let (got, _) = collect_bytes(&rx, second.len(), Duration::from_secs(5));
    let took = restarted.elapsed();
    assert!(got == second.as_bytes(), "bytes after reconnect differ");
    println!("reconnect: new bytes delivered {took:?} after socat restart");
    assert!(took < Duration::from_secs(3), "reconnect took {took:?}");
    let exit = stop_and_join(&shutdown, h);
    assert!(
        exit < Duration::from_millis(500),
        "reader took {exit:?} to exit"
    );
    drop(w);
    drop(socat);
}
