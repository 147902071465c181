//! The replay's progress line on stderr: frames done, of how many, the rate; at most four times
//! a second, and only when stderr is a terminal (or `--progress` asks for it).

use std::io::IsTerminal as _;
use std::time::{Duration, Instant};

/// Shortest time between two progress lines.
const EVERY: Duration = Duration::from_millis(250);

pub struct Progress {
    on: bool,
    total: Option<usize>,
    started: Instant,
    last: Option<Instant>,
    done: u64,
}

impl Progress {
    /// `forced`: `--progress`; `total`: the dataset's frames when known.
    pub fn new(forced: bool, total: Option<usize>) -> Self {
        Self {
            on: forced || std::io::stderr().is_terminal(),
            total,
            started: Instant::now(),
            last: None,
            done: 0,
        }
    }

    /// Frame `frame` is done.
    pub fn frame(&mut self, frame: u64) {
        self.done = frame + 1;
        if !self.on || self.last.is_some_and(|t| t.elapsed() < EVERY) {
            return;
        }
        self.last = Some(Instant::now());
        self.line();
    }

    fn line(&self) {
        let rate = self.done as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        match self.total {
            Some(n) if n > 0 => eprint!(
                "\rreplay: {}/{n} frames ({:.0} %), {rate:.1} frames/s   ",
                self.done,
                100.0 * self.done as f64 / n as f64
            ),
            _ => eprint!("\rreplay: {} frames, {rate:.1} frames/s   ", self.done),
        }
    }

    /// The last line, ended.
    pub fn done(&self) {
        if self.on && self.last.is_some() {
            self.line();
            eprintln!();
        }
    }
}
