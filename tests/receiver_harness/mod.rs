//! The receiver side of `tests/receiver_time.rs`: shared gpsd regression logs split into the
//! receiver's own epochs ([`epochs`]), played live through `navgate run` into a real gpsd
//! ([`live`]), and the checks of what gpsd and our output say against them ([`check`]).
#![allow(dead_code)]

pub mod check;
pub mod epochs;
pub mod live;

use epochs::Epoch;
use std::path::{Path, PathBuf};

/// The logs, from different receivers, and why each is here.
pub const LOGS: [(&str, &str); 9] = [
    (
        "bt451.log",
        "u-blox ANTARIS, 2 Hz, three sessions concatenated (the time steps back 52 min)",
    ),
    (
        "rst39.log",
        "OxTS, 10 Hz GGA with one RMC/ZDA a second (the date carried through 9 GGA epochs)",
    ),
    (
        "ublox-8.log",
        "u-blox 8, GN talker, 2017 (after gpsd's rollover reference)",
    ),
    (
        "telit-he910.log",
        "Telit HE910, 2019, GGA+RMC+GLL, a long log (capped)",
    ),
    (
        "skytraq-dgps.log",
        "SkyTraq, DGPS fixes, RMC+ZDA, millisecond times",
    ),
    ("rx210.log", "RX210, GN talker, a long no-fix start"),
    ("mt3339.log", "MediaTek MT3339, DGPS, millisecond times"),
    (
        "hemi.log",
        "Hemisphere, GGA only at 2 Hz, the date only from a ZDA every other epoch (gpsd reports \
         its fixes with 0 satellites used as mode 1, without a position)",
    ),
    (
        "gp-320fw-2019-04-06-overflow.log",
        "GPS-320FW, stationary (positions repeat), broken lines, just before midnight",
    ),
];

/// At most this many epochs of a log are played live (from its first timed one), so the test
/// stays near a minute and a half.
pub const MAX_LIVE_EPOCHS: usize = 100;

/// `../shared/data/nmea_gpsd/logs` beside the checkout, or `None` after printing why the test
/// skips (under `CI=true` the data must be there).
pub fn logs_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/nmea_gpsd/logs");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!(
            "{} not present (CI must provide the shared data)",
            dir.display()
        );
    }
    println!("SKIPPED: {} not present", dir.display());
    None
}

/// A log, split, with the rates it is replayed at.
pub struct Log {
    pub name: String,
    pub epochs: Vec<Epoch>,
    /// The receiver's epoch interval ([`epochs::nominal_interval_ms`]).
    pub nominal_ms: i64,
    /// `output.rate_hz` (1, 2, 5 or 10) matching the receiver's rate, so that no epoch is
    /// decimated: rst39 runs at 10 Hz, bt451 and hemi at 2 Hz, the others at 1 Hz.
    pub rate_hz: u32,
    /// `gps.baud` for the file replay, whose fake clock takes `bytes · 10 / baud` per line:
    /// the smallest standard rate that brings the largest epoch in half its interval (a 10 Hz
    /// log at 9600 baud would arrive at a third of its own rate).
    pub baud: u32,
}

impl Log {
    pub fn load(dir: &Path, name: &str) -> Log {
        let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let epochs = epochs::split(&bytes);
        let nominal_ms = epochs::nominal_interval_ms(&epochs);
        let rate_hz = [1, 2, 5, 10]
            .into_iter()
            .find(|r| i64::from(*r) * nominal_ms >= 900)
            .unwrap_or(10);
        let largest = epochs.iter().map(|e| e.bytes.len()).max().unwrap_or(0) as i64;
        let baud = [9600, 19200, 38400, 57600, 115200]
            .into_iter()
            .find(|b| largest * 10 * 1000 / i64::from(*b) <= nominal_ms / 2)
            .unwrap_or(115200);
        Log {
            name: name.to_string(),
            epochs,
            nominal_ms,
            rate_hz,
            baud,
        }
    }

    /// The epochs played live: from the first one with a time (a receiver's boot-up chatter
    /// before it has a time carries nothing to check), at most [`MAX_LIVE_EPOCHS`].
    pub fn live_epochs(&self) -> &[Epoch] {
        let first = self
            .epochs
            .iter()
            .position(|e| e.tod_ms.is_some())
            .unwrap_or(self.epochs.len());
        let end = (first + MAX_LIVE_EPOCHS).min(self.epochs.len());
        &self.epochs[first..end]
    }

    /// The log as the gateway gets it: every epoch's bytes (comment lines dropped).
    pub fn bytes(&self) -> Vec<u8> {
        self.epochs.iter().flat_map(|e| e.bytes.clone()).collect()
    }
}

/// The logs of [`LOGS`], loaded: all of them, or those named in `RECEIVER_TIME_LOGS`
/// (comma-separated, e.g. `hemi.log,bt451.log`) to look at a few.
pub fn load_all(dir: &Path) -> Vec<Log> {
    let only = std::env::var("RECEIVER_TIME_LOGS").ok();
    let wanted = |name: &str| {
        only.as_deref()
            .is_none_or(|o| o.split(',').any(|w| w == name))
    };
    let logs: Vec<Log> = LOGS
        .iter()
        .filter(|(name, _)| wanted(name))
        .map(|(name, _)| Log::load(dir, name))
        .collect();
    assert!(
        !logs.is_empty(),
        "RECEIVER_TIME_LOGS={only:?} names none of {LOGS:?}"
    );
    logs
}

/// Runs `f` on every log in its own thread; results in [`LOGS`] order.
pub fn in_parallel<T: Send + 'static>(
    logs: Vec<Log>,
    f: impl Fn(Log) -> T + Send + Sync + Clone + 'static,
) -> Vec<T> {
    let handles: Vec<(String, std::thread::JoinHandle<T>)> = logs
        .into_iter()
        .map(|log| {
            let f = f.clone();
            let name = log.name.clone();
            (name, std::thread::spawn(move || f(log)))
        })
        .collect();
    handles
        .into_iter()
        .map(|(name, h)| {
            h.join().unwrap_or_else(|e| {
                eprintln!("{name}: its thread panicked");
                std::panic::resume_unwind(e)
            })
        })
        .collect()
}
