//! Time types: monotonic [`Timestamp`] in nanoseconds and the output UTC clock.
//!
//! Two clocks meet in a gateway: the receiver's UTC (what the navigator is shown) and the
//! appliance's monotonic clock (what measures age and elapsed time; never jumps).
//! [`OutputClock`] joins them: each receiver epoch is stamped with its own UTC, the cycles
//! between epochs with the last receiver UTC carried on the monotonic clock, and a receiver time
//! off its own cadence is held until a second epoch confirms it.

mod output_clock;

pub use output_clock::{
    carry_date, ClockEvent, ClockEventKind, ClockStats, JumpPolicy, OutputClock, TimeTrust,
    JUMP_TOLERANCE_NS,
};

use std::time::Instant;

/// Monotonic time in nanoseconds since an arbitrary origin (the process's first call to
/// [`Timestamp::now`], or 0 in replays and tests that drive a fake clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp(pub i64);

impl Timestamp {
    /// Nanoseconds.
    pub const fn from_ns(t_ns: i64) -> Self {
        Self(t_ns)
    }
    /// Milliseconds.
    pub const fn from_ms(t_ms: i64) -> Self {
        Self(t_ms * 1_000_000)
    }
    /// Seconds (float).
    pub fn from_secs_f64(t_s: f64) -> Self {
        Self((t_s * 1e9).round() as i64)
    }
    pub const fn as_ns(self) -> i64 {
        self.0
    }
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }
    /// `self - earlier` in nanoseconds (negative if `earlier` is later).
    pub const fn since_ns(self, earlier: Timestamp) -> i64 {
        self.0 - earlier.0
    }
    pub const fn add_ns(self, d_ns: i64) -> Self {
        Self(self.0 + d_ns)
    }
    /// Monotonic now, from a process-wide origin.
    pub fn now() -> Self {
        static ORIGIN: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
        let origin = *ORIGIN.get_or_init(Instant::now);
        Self(Instant::now().duration_since(origin).as_nanos() as i64)
    }
}

/// Lowers the calling thread's scheduling priority by `nice` steps (Linux: a thread's nice
/// value is its own). The daemon's bulk stages (camera capture, SLAM, MLR) run below the
/// real-time path GPS reader → core → NMEA writer, so a fix's cycle never waits for a frame.
/// Raising the nice value needs no privilege; a failure leaves the priority as it was.
pub fn lower_thread_priority(nice: i32) -> bool {
    // SAFETY: gettid and setpriority take no pointers; they only read and set the calling
    // thread's own scheduling attribute.
    unsafe {
        let tid = nix::libc::gettid();
        let current = nix::libc::getpriority(nix::libc::PRIO_PROCESS, tid as nix::libc::id_t);
        nix::libc::setpriority(
            nix::libc::PRIO_PROCESS,
            tid as nix::libc::id_t,
            (current + nice).min(19),
        ) == 0
    }
}
