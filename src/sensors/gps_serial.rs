//! GPS byte source: a serial port or pty, a FIFO, or a log file, read on its own thread.
//!
//! Bytes are forwarded unparsed as [`SourceEvent::Data`]; ttys and FIFOs are reopened with
//! exponential backoff after a loss, a regular file is replayed once and ends with
//! [`SourceEvent::Eof`].

use super::SensorError;
use crate::serial::{baud_rate, make_raw_tty};
use crate::time::Timestamp;
use crossbeam_channel::{SendTimeoutError, Sender};
use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::termios::BaudRate;
use std::fs::{self, File, OpenOptions};
use std::io::{self, IsTerminal, Read};
use std::os::fd::{AsFd, AsRawFd};
use std::os::unix::fs::{FileTypeExt, MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

/// Largest read, in bytes.
const READ_CHUNK: usize = 4096;
/// Longest wait in any blocking call, so `shutdown` is seen promptly.
const TICK: Duration = Duration::from_millis(100);
const BACKOFF_MIN: Duration = Duration::from_millis(50);
const BACKOFF_MAX: Duration = Duration::from_secs(1);
/// How often an idle stream checks that its path still names the file it opened.
const IDENTITY_CHECK: Duration = Duration::from_millis(500);

/// Where the GPS bytes come from: a tty (serial port, pty slave), a FIFO or a regular file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GpsInputSpec {
    pub path: PathBuf,
    /// One of [`crate::serial::ALLOWED_BAUDS`]; applied to ttys only.
    pub baud: u32,
}

/// Bytes exactly as read, stamped with the monotonic time of the read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    pub t: Timestamp,
    pub bytes: Vec<u8>,
}

/// What the reader thread reports, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceEvent {
    /// The source was (re)opened.
    Opened {
        kind: SourceKind,
    },
    Data(Chunk),
    /// The tty or FIFO went away; the reader is reopening it with backoff.
    Disconnected {
        reason: String,
    },
    /// A regular file was replayed to its end; the reader has stopped.
    Eof,
}

/// How the source path is read, decided from its metadata at each open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceKind {
    Tty,
    Fifo,
    File,
}

/// Starts the reader thread; it stops within 100 ms of `shutdown`, at its next event once the
/// receiver is gone, or after a file's `Eof`.
///
/// Fails only on a baud rate outside [`crate::serial::ALLOWED_BAUDS`] or if the thread cannot
/// start; a missing path is waited for with backoff.
pub fn spawn_gps_reader(
    spec: GpsInputSpec,
    tx: Sender<SourceEvent>,
    shutdown: Arc<AtomicBool>,
) -> Result<JoinHandle<()>, SensorError> {
    let speed = baud_rate(spec.baud).ok_or(SensorError::BadBaud { baud: spec.baud })?;
    let path = spec.path.clone();
    let reader = Reader {
        path: spec.path,
        baud: spec.baud,
        speed,
        tx,
        shutdown,
    };
    thread::Builder::new()
        .name("gps-reader".into())
        .spawn(move || reader.run())
        .map_err(|source| SensorError::Spawn { path, source })
}

/// An open source.
enum Port {
    /// A tty opened by `serialport` (its reads wait at most [`TICK`]).
    Serial(serialport::TTYPort),
    /// A FIFO, or a tty opened directly when `serialport` refused it.
    Polled(File),
    /// A regular file, read to its end.
    Replay(File),
}

impl Port {
    /// Reads up to `buf.len()` bytes, waiting at most about [`TICK`]; `Ok(None)` when idle.
    fn read_tick(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>> {
        let res = match self {
            Port::Serial(p) => p.read(buf),
            Port::Replay(f) => f.read(buf),
            Port::Polled(f) => {
                let mut fds = [PollFd::new(f.as_fd(), PollFlags::POLLIN)];
                match poll(&mut fds, PollTimeout::from(TICK.as_millis() as u16)) {
                    Ok(0) => return Ok(None),
                    Ok(_) => f.read(buf),
                    Err(nix::errno::Errno::EINTR) => return Ok(None),
                    Err(e) => Err(io::Error::from(e)),
                }
            }
        };
        match res {
            Ok(n) => Ok(Some(n)),
            Err(e) if is_idle(&e) => Ok(None),
            Err(e) => Err(e),
        }
    }
}

fn is_idle(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
    )
}

/// Device and inode the path resolved to when opened.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Identity {
    dev: u64,
    ino: u64,
}

impl Identity {
    fn of(meta: &fs::Metadata) -> Self {
        Self {
            dev: meta.dev(),
            ino: meta.ino(),
        }
    }
}

/// How a stream ended.
enum End {
    Stop,
    Eof,
    Lost(String),
}

struct Reader {
    path: PathBuf,
    baud: u32,
    speed: BaudRate,
    tx: Sender<SourceEvent>,
    shutdown: Arc<AtomicBool>,
}

impl Reader {
    fn run(self) {
        let path = self.path.display().to_string();
        let mut backoff = BACKOFF_MIN;
        let mut failing = false;
        loop {
            if self.stopping() {
                return;
            }
            match self.open() {
                Ok((mut port, kind, id)) => {
                    info!(path = %path, ?kind, baud = self.baud, "GPS source opened");
                    failing = false;
                    backoff = BACKOFF_MIN;
                    if !self.send(SourceEvent::Opened { kind }) {
                        return;
                    }
                    match self.pump(&mut port, id) {
                        End::Stop => return,
                        End::Eof => {
                            info!(path = %path, "GPS replay file ended");
                            self.send(SourceEvent::Eof);
                            return;
                        }
                        End::Lost(reason) => {
                            warn!(path = %path, %reason, "GPS source lost");
                            drop(port);
                            if !self.send(SourceEvent::Disconnected { reason }) {
                                return;
                            }
                            if kind == SourceKind::File {
                                return;
                            }
                        }
                    }
                }
                Err(e) if !failing => {
                    warn!(path = %path, error = %e, "GPS source unavailable; retrying");
                    failing = true;
                }
                Err(e) => debug!(path = %path, error = %e, "GPS source still unavailable"),
            }
            if !self.sleep(backoff) {
                return;
            }
            backoff = (backoff * 2).min(BACKOFF_MAX);
        }
    }

    fn stopping(&self) -> bool {
        self.shutdown.load(Ordering::Relaxed)
    }

    /// Sleeps `d` in slices of at most [`TICK`]; false if shutdown was requested.
    fn sleep(&self, d: Duration) -> bool {
        let end = Instant::now() + d;
        loop {
            if self.stopping() {
                return false;
            }
            let now = Instant::now();
            if now >= end {
                return true;
            }
            thread::sleep((end - now).min(TICK));
        }
    }

    /// Blocking send that still sees `shutdown`; false if stopping or the receiver is gone.
    fn send(&self, mut ev: SourceEvent) -> bool {
        loop {
            match self.tx.send_timeout(ev, TICK) {
                Ok(()) => return true,
                Err(SendTimeoutError::Disconnected(_)) => return false,
                Err(SendTimeoutError::Timeout(back)) => {
                    if self.stopping() {
                        return false;
                    }
                    ev = back;
                }
            }
        }
    }

    fn open(&self) -> io::Result<(Port, SourceKind, Identity)> {
        let meta = fs::metadata(&self.path)?;
        let ft = meta.file_type();
        let (port, kind) = if ft.is_char_device() {
            (self.open_tty()?, SourceKind::Tty)
        } else if ft.is_fifo() {
            (Port::Polled(open_fifo(&self.path)?), SourceKind::Fifo)
        } else if ft.is_file() {
            (Port::Replay(File::open(&self.path)?), SourceKind::File)
        } else {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a tty, FIFO or regular file",
            ));
        };
        Ok((port, kind, Identity::of(&meta)))
    }

    /// Opens a tty raw 8N1 with `serialport`, or directly with termios if it refuses the device.
    fn open_tty(&self) -> io::Result<Port> {
        let refused = match self.path.to_str() {
            Some(p) => match serialport::new(p, self.baud)
                .data_bits(serialport::DataBits::Eight)
                .parity(serialport::Parity::None)
                .stop_bits(serialport::StopBits::One)
                .flow_control(serialport::FlowControl::None)
                .timeout(TICK)
                .open_native()
            {
                Ok(port) => return Ok(Port::Serial(port)),
                Err(e) => e.to_string(),
            },
            None => "path is not UTF-8".to_string(),
        };
        let file = open_tty_direct(&self.path, self.speed)?;
        debug!(path = %self.path.display(), %refused, "serialport refused the tty; opened it directly");
        Ok(Port::Polled(file))
    }

    /// Forwards chunks until the stream ends, fails, its path changes, or shutdown.
    fn pump(&self, port: &mut Port, id: Identity) -> End {
        let mut buf = vec![0u8; READ_CHUNK];
        let mut last_check = Instant::now();
        loop {
            if self.stopping() {
                return End::Stop;
            }
            match port.read_tick(&mut buf) {
                Ok(Some(0)) if matches!(port, Port::Replay(_)) => return End::Eof,
                Ok(Some(0)) => return End::Lost("end of stream (writer closed or hangup)".into()),
                Ok(Some(n)) => {
                    let chunk = Chunk {
                        t: Timestamp::now(),
                        bytes: buf[..n].to_vec(),
                    };
                    if !self.send(SourceEvent::Data(chunk)) {
                        return End::Stop;
                    }
                }
                Ok(None) => {}
                Err(e) => return End::Lost(format!("read failed: {e}")),
            }
            if !matches!(port, Port::Replay(_)) && last_check.elapsed() >= IDENTITY_CHECK {
                last_check = Instant::now();
                if let Some(reason) = path_changed(&self.path, id) {
                    return End::Lost(reason);
                }
            }
        }
    }
}

/// Opens a tty raw 8N1 at `speed` with termios alone (non-blocking; reads are polled).
fn open_tty_direct(path: &Path, speed: BaudRate) -> io::Result<File> {
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags((OFlag::O_NOCTTY | OFlag::O_NONBLOCK).bits())
        .open(path)?;
    if !file.is_terminal() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "character device is not a tty",
        ));
    }
    make_raw_tty(&file, speed)?;
    Ok(file)
}

/// Opens a FIFO for reading without waiting for a writer, then makes reads blocking (we poll).
fn open_fifo(path: &Path) -> io::Result<File> {
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(OFlag::O_NONBLOCK.bits())
        .open(path)?;
    let flags = OFlag::from_bits_truncate(fcntl(file.as_raw_fd(), FcntlArg::F_GETFL)?);
    fcntl(
        file.as_raw_fd(),
        FcntlArg::F_SETFL(flags & !OFlag::O_NONBLOCK),
    )?;
    Ok(file)
}

/// Why the path no longer names the opened file, if it does not.
fn path_changed(path: &Path, id: Identity) -> Option<String> {
    match fs::metadata(path) {
        Ok(meta) if Identity::of(&meta) == id => None,
        Ok(_) => Some("path now names a different file".into()),
        Err(e) => Some(format!("path is gone: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crossbeam_channel::bounded;

    #[test]
    fn rejects_bad_baud_naming_it() {
        let (tx, _rx) = bounded(1);
        let spec = GpsInputSpec {
            path: "/nonexistent".into(),
            baud: 14400,
        };
        let err = spawn_gps_reader(spec, tx, Arc::new(AtomicBool::new(false)))
            .expect_err("14400 is not allowed");
        assert!(err.to_string().contains("14400"), "{err}");
    }

    #[test]
    fn direct_tty_open_reads_raw_bytes_and_sees_hangup() {
        let pty = nix::pty::openpty(None, None).expect("openpty");
        let path = nix::unistd::ttyname(&pty.slave).expect("ttyname");
        let mut port = Port::Polled(open_tty_direct(&path, BaudRate::B4800).expect("open"));
        let mut buf = [0u8; 64];
        assert_eq!(port.read_tick(&mut buf).expect("idle"), None);
        nix::unistd::write(&pty.master, b"$GPTXT*00\r\n").expect("write master");
        assert_eq!(port.read_tick(&mut buf).expect("read"), Some(11));
        assert_eq!(&buf[..11], b"$GPTXT*00\r\n", "raw: no CR/LF translation");
        drop(pty.master);
        let r = port.read_tick(&mut buf);
        assert!(
            matches!(r, Ok(Some(0)) | Err(_)),
            "hangup ends the stream: {r:?}"
        );
        assert!(open_tty_direct(Path::new("/dev/null"), BaudRate::B4800).is_err());
    }

    #[test]
    fn missing_path_waits_and_stops_on_shutdown() {
        let (tx, rx) = bounded(4);
        let stop = Arc::new(AtomicBool::new(false));
        let spec = GpsInputSpec {
            path: "/nonexistent/navgate-gps".into(),
            baud: 9600,
        };
        let h = spawn_gps_reader(spec, tx, stop.clone()).expect("spawn");
        thread::sleep(Duration::from_millis(300));
        assert!(rx.try_recv().is_err(), "no event while the path is missing");
        stop.store(true, Ordering::Relaxed);
        let t0 = Instant::now();
        h.join().expect("reader thread");
        assert!(
            t0.elapsed() < Duration::from_millis(500),
            "{:?}",
            t0.elapsed()
        );
    }
}
