//! The navigator port: cycles of NMEA sentences written on a thread that never stalls the sender.
//!
//! [`NmeaOutput::send`] never blocks. The writer keeps at most the current cycle: while the port
//! is not writable and a newer cycle waits, the older cycle's unsent whole sentences are dropped
//! (a partly written sentence is finished first, so no torn line reaches the wire). Every
//! sentence ends up counted exactly once as written or dropped.

use super::{open_path, retryable, set_nonblocking, Conn, OutputError};
use crate::serial::baud_rate;
use crate::time::Timestamp;
use crossbeam_channel::{bounded, Receiver, RecvTimeoutError, Sender, TryRecvError, TrySendError};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::termios::BaudRate;
use std::collections::VecDeque;
use std::fs::File;
use std::io;
use std::os::fd::OwnedFd;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

/// Cycles waiting for the writer; beyond this, [`NmeaOutput::send`] drops.
const QUEUE: usize = 4;
/// Longest wait in the writer loop (POLLOUT, queue), so shutdown and newer cycles are seen.
const TICK: Duration = Duration::from_millis(20);
const BACKOFF_MIN: Duration = Duration::from_millis(50);
const BACKOFF_MAX: Duration = Duration::from_secs(1);
/// How long the writer still tries to finish its cycle once every sender is gone.
const LINGER: Duration = Duration::from_millis(500);

/// One output cycle: complete sentences, each ending in `"\r\n"`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cycle {
    pub t: Timestamp,
    pub sentences: Vec<String>,
}

/// Where the navigator's NMEA goes.
#[derive(Debug)]
pub enum OutputTarget {
    /// A tty/pty (raw, `baud`), a FIFO, or else a capture file appended to. A missing path under
    /// `/dev` is a device not yet present and is waited for, never created.
    Path { path: PathBuf, baud: u32 },
    /// A descriptor we own (e.g. a pty master), made non-blocking; its termios is left alone.
    Fd(OwnedFd),
    /// Standard output, blocking writes.
    Stdout,
}

/// Writer statistics; `sentences_written + sentences_dropped` is every sentence sent.
#[derive(Debug, Default)]
pub struct OutputCounters {
    /// Sentences whose last byte was written.
    pub sentences_written: AtomicU64,
    /// Sentences never (completely) written: queue full, stale, port down, or shutdown.
    pub sentences_dropped: AtomicU64,
    pub bytes_written: AtomicU64,
    /// Successful opens by the writer thread (after an error, or a port absent at spawn).
    pub reopens: AtomicU64,
    /// Write or hangup errors (each takes the port down for a backoff).
    pub write_errors: AtomicU64,
}

impl OutputCounters {
    fn dropped(&self, n: usize) {
        if n > 0 {
            self.sentences_dropped
                .fetch_add(n as u64, Ordering::Relaxed);
        }
    }
}

/// Sender side of the navigator port; dropping it lets the writer finish its cycle and exit.
#[derive(Debug)]
pub struct NmeaOutput {
    tx: Sender<Cycle>,
    counters: Arc<OutputCounters>,
    shutdown: Arc<AtomicBool>,
}

impl NmeaOutput {
    /// Opens the target and starts the writer thread, which exits promptly on `shutdown`.
    ///
    /// Fails on a bad baud or an open error that waiting cannot fix; a device that is absent or
    /// a FIFO without a reader is retried by the writer (its cycles counted dropped meanwhile).
    pub fn spawn(
        target: OutputTarget,
        counters: Arc<OutputCounters>,
        shutdown: Arc<AtomicBool>,
    ) -> Result<(NmeaOutput, JoinHandle<()>), OutputError> {
        let (reopen, conn) = match target {
            OutputTarget::Path { path, baud } => {
                let speed = baud_rate(baud).ok_or(OutputError::BadBaud { baud })?;
                let conn = match open_path(&path, speed) {
                    Ok(f) => {
                        info!(path = %path.display(), "navigator output opened");
                        Some(Conn::File(f))
                    }
                    Err(e) if retryable(&e) => {
                        warn!(path = %path.display(), error = %e, "navigator output unavailable; retrying");
                        None
                    }
                    Err(source) => return Err(OutputError::Open { path, source }),
                };
                (Some((path, speed)), conn)
            }
            OutputTarget::Fd(fd) => {
                let file = File::from(fd);
                set_nonblocking(&file).map_err(OutputError::Fd)?;
                (None, Some(Conn::File(file)))
            }
            OutputTarget::Stdout => (None, Some(Conn::Stdout(io::stdout()))),
        };
        let (tx, rx) = bounded(QUEUE);
        let failing = conn.is_none();
        let writer = Writer {
            rx,
            counters: counters.clone(),
            shutdown: shutdown.clone(),
            reopen,
            conn,
            pending: VecDeque::new(),
            offset: 0,
            down_until: None,
            backoff: BACKOFF_MIN,
            failing,
        };
        let handle = thread::Builder::new()
            .name("nmea-writer".into())
            .spawn(move || writer.run())
            .map_err(OutputError::Spawn)?;
        Ok((
            NmeaOutput {
                tx,
                counters,
                shutdown,
            },
            handle,
        ))
    }

    /// Queues `cycle` without blocking; if the queue is full or the writer has stopped, its
    /// sentences are counted dropped.
    pub fn send(&self, cycle: Cycle) {
        if self.shutdown.load(Ordering::Relaxed) {
            self.counters.dropped(cycle.sentences.len());
            return;
        }
        match self.tx.try_send(cycle) {
            Ok(()) => {}
            Err(TrySendError::Full(c) | TrySendError::Disconnected(c)) => {
                self.counters.dropped(c.sentences.len());
            }
        }
    }

    /// Queues `cycle`, waiting up to `timeout` for room: for replays of recorded input, where
    /// every cycle should reach the target. Counted dropped if it still does not fit.
    pub fn send_wait(&self, cycle: Cycle, timeout: Duration) {
        if self.shutdown.load(Ordering::Relaxed) {
            self.counters.dropped(cycle.sentences.len());
            return;
        }
        if let Err(e) = self.tx.send_timeout(cycle, timeout) {
            self.counters.dropped(e.into_inner().sentences.len());
        }
    }

    /// The counters shared with the writer.
    pub fn counters(&self) -> &Arc<OutputCounters> {
        &self.counters
    }
}

/// Result of writing what the port accepts now.
enum Wrote {
    AllDone,
    Blocked,
    Failed(io::Error),
}

struct Writer {
    rx: Receiver<Cycle>,
    counters: Arc<OutputCounters>,
    shutdown: Arc<AtomicBool>,
    /// Path and speed to reopen after an error; `None` for a descriptor or stdout (kept as is).
    reopen: Option<(PathBuf, BaudRate)>,
    conn: Option<Conn>,
    /// Unsent sentences of the current cycle, plus a newer cycle behind a partly written one.
    pending: VecDeque<String>,
    /// Bytes of `pending[0]` already written.
    offset: usize,
    /// Until then the port is unusable (after an error): cycles are dropped.
    down_until: Option<Instant>,
    /// Next pause after an error; reset by a successful write.
    backoff: Duration,
    failing: bool,
}

impl Writer {
    fn run(mut self) {
        let mut linger_until: Option<Instant> = None;
        loop {
            if self.shutdown.load(Ordering::Relaxed)
                || linger_until.is_some_and(|t| Instant::now() >= t)
            {
                break;
            }
            if self.conn.is_none() || self.down_until.is_some() {
                if !self.wait_while_down() {
                    break;
                }
                continue;
            }
            if self.pending.is_empty() {
                match self.rx.recv_timeout(TICK) {
                    Ok(c) => self.pending.extend(c.sentences),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => break,
                }
                continue;
            }
            match self.write_pending() {
                Wrote::AllDone => {}
                Wrote::Failed(e) => self.fail(&e),
                Wrote::Blocked => {
                    if linger_until.is_none() && !self.supersede() {
                        linger_until = Some(Instant::now() + LINGER);
                    }
                    if let Err(e) = self.wait_writable() {
                        self.fail(&e);
                    }
                }
            }
        }
        self.counters.dropped(self.pending.len());
        while let Ok(c) = self.rx.try_recv() {
            self.counters.dropped(c.sentences.len());
        }
    }

    /// Writes pending sentences until done, the port would block, or it fails.
    fn write_pending(&mut self) -> Wrote {
        let Some(conn) = self.conn.as_mut() else {
            return Wrote::Blocked;
        };
        while let Some(s) = self.pending.front() {
            let bytes = &s.as_bytes()[self.offset..];
            match conn.write(bytes) {
                Ok(0) => return Wrote::Blocked,
                Ok(n) => {
                    self.backoff = BACKOFF_MIN;
                    self.counters
                        .bytes_written
                        .fetch_add(n as u64, Ordering::Relaxed);
                    self.offset += n;
                    if n == bytes.len() {
                        self.pending.pop_front();
                        self.offset = 0;
                        self.counters
                            .sentences_written
                            .fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Wrote::Blocked,
                Err(e) => return Wrote::Failed(e),
            }
        }
        Wrote::AllDone
    }

    /// If newer cycles wait, drops the unsent whole sentences (keeping a partly written one) and
    /// all but the newest cycle, which becomes current. False once every sender is gone.
    fn supersede(&mut self) -> bool {
        let mut newest = None;
        let alive = loop {
            match self.rx.try_recv() {
                Ok(c) => {
                    if let Some(old) = newest.replace(c) {
                        self.counters.dropped(old.sentences.len());
                    }
                }
                Err(TryRecvError::Empty) => break true,
                Err(TryRecvError::Disconnected) => break false,
            }
        };
        if let Some(c) = newest {
            let keep = usize::from(self.offset > 0).min(self.pending.len());
            self.counters.dropped(self.pending.len() - keep);
            self.pending.truncate(keep);
            self.pending.extend(c.sentences);
        }
        alive
    }

    /// Waits up to [`TICK`] for the port to accept bytes; a hangup without POLLOUT is an error.
    fn wait_writable(&self) -> io::Result<()> {
        let Some(conn) = self.conn.as_ref() else {
            return Ok(());
        };
        let mut fds = [PollFd::new(conn.fd(), PollFlags::POLLOUT)];
        match poll(&mut fds, PollTimeout::from(TICK.as_millis() as u16)) {
            Ok(0) | Err(nix::errno::Errno::EINTR) => Ok(()),
            Ok(_) => {
                let rev = fds[0].revents().unwrap_or(PollFlags::empty());
                let bad = PollFlags::POLLHUP | PollFlags::POLLERR | PollFlags::POLLNVAL;
                if !rev.contains(PollFlags::POLLOUT) && rev.intersects(bad) {
                    Err(io::Error::new(
                        io::ErrorKind::BrokenPipe,
                        format!("port hung up ({rev:?})"),
                    ))
                } else {
                    Ok(())
                }
            }
            Err(e) => Err(io::Error::from(e)),
        }
    }

    /// A write error: drops the pending sentences and takes the port down for the backoff.
    fn fail(&mut self, e: &io::Error) {
        self.counters.write_errors.fetch_add(1, Ordering::Relaxed);
        self.counters.dropped(self.pending.len());
        self.pending.clear();
        self.offset = 0;
        let what = self.reopen.as_ref().map_or_else(
            || "descriptor".to_string(),
            |(p, _)| p.display().to_string(),
        );
        warn!(output = %what, error = %e, "navigator output lost; dropping and retrying");
        if self.reopen.is_some() {
            self.conn = None;
        }
        self.back_off();
    }

    /// Takes the port down for the current backoff, and doubles it (up to [`BACKOFF_MAX`]).
    fn back_off(&mut self) {
        self.down_until = Some(Instant::now() + self.backoff);
        self.backoff = (self.backoff * 2).min(BACKOFF_MAX);
    }

    /// While the port is down: drops arriving cycles, and reopens (or resumes) after the backoff.
    /// False once every sender is gone.
    fn wait_while_down(&mut self) -> bool {
        let now = Instant::now();
        let until = self.down_until.unwrap_or(now);
        if now < until {
            return match self.rx.recv_timeout((until - now).min(TICK)) {
                Ok(c) => {
                    self.counters.dropped(c.sentences.len());
                    true
                }
                Err(RecvTimeoutError::Timeout) => true,
                Err(RecvTimeoutError::Disconnected) => false,
            };
        }
        let Some((path, speed)) = self.reopen.as_ref() else {
            self.down_until = None;
            return true;
        };
        match open_path(path, *speed) {
            Ok(c) => {
                info!(path = %path.display(), "navigator output reopened");
                self.conn = Some(Conn::File(c));
                self.counters.reopens.fetch_add(1, Ordering::Relaxed);
                self.down_until = None;
                self.failing = false;
            }
            Err(e) => {
                if self.failing {
                    debug!(path = %path.display(), error = %e, "navigator output still unavailable");
                } else {
                    warn!(path = %path.display(), error = %e, "navigator output unavailable; retrying");
                    self.failing = true;
                }
                self.back_off();
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cyc(s: &[&str]) -> Cycle {
        Cycle {
            t: Timestamp::now(),
            sentences: s.iter().map(|x| x.to_string()).collect(),
        }
    }

    #[test]
    fn newer_cycle_drops_unsent_whole_sentences_but_finishes_a_partial_one() {
        let (tx, rx) = bounded(QUEUE);
        let counters = Arc::new(OutputCounters::default());
        let mut w = Writer {
            rx,
            counters: counters.clone(),
            shutdown: Arc::new(AtomicBool::new(false)),
            reopen: None,
            conn: None,
            pending: ["a", "b", "c"].map(String::from).into(),
            offset: 1,
            down_until: None,
            backoff: BACKOFF_MIN,
            failing: false,
        };
        let dropped = || counters.sentences_dropped.load(Ordering::Relaxed);
        assert!(w.supersede(), "nothing newer: kept");
        assert_eq!((w.pending.len(), dropped()), (3, 0));
        tx.send(cyc(&["d"])).expect("queue");
        tx.send(cyc(&["e", "f"])).expect("queue");
        assert!(w.supersede());
        assert_eq!(
            w.pending,
            ["a", "e", "f"],
            "partial `a` kept, `b c` and cycle `d` stale"
        );
        assert_eq!(dropped(), 3);
        w.offset = 0;
        tx.send(cyc(&["g"])).expect("queue");
        assert!(w.supersede());
        assert_eq!(w.pending, ["g"]);
        assert_eq!(dropped(), 6);
        drop(tx);
        assert!(!w.supersede(), "senders gone");
    }
}
