//! Time types: monotonic [`Timestamp`] in nanoseconds and the output UTC clock.
//!
//! Two clocks meet in a gateway: the receiver's UTC (what the navigator is shown) and the
//! appliance's monotonic clock (what measures age and elapsed time; never jumps).

use chrono::{Duration, NaiveDateTime};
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

/// UTC shown to the navigator: the last receiver UTC carried forward on the monotonic clock.
///
/// `utc(t) = utc_gps + (t − t_gps)`, and every value returned is strictly later than the previous
/// one by at least `min_step` (gpsd latches a GGA whose time does not advance as no fix).
#[derive(Debug, Clone)]
pub struct OutputClock {
    anchor: Option<(NaiveDateTime, Timestamp)>,
    last_out: Option<NaiveDateTime>,
    min_step: Duration,
}

impl OutputClock {
    /// `min_step_ms`: smallest step between consecutive outputs (10 ms = the 2-decimal NMEA time).
    pub fn new(min_step_ms: i64) -> Self {
        Self {
            anchor: None,
            last_out: None,
            min_step: Duration::milliseconds(min_step_ms),
        }
    }

    /// A receiver UTC observed at monotonic `t`: re-anchors the clock.
    pub fn observe(&mut self, utc: NaiveDateTime, t: Timestamp) {
        self.anchor = Some((utc, t));
    }

    /// Whether any receiver UTC has been seen.
    pub fn is_anchored(&self) -> bool {
        self.anchor.is_some()
    }

    /// The UTC for an output cycle at monotonic `t`, or `None` before the first receiver time.
    /// Rounded down to `min_step`, and strictly after the previous output.
    pub fn utc_at(&mut self, t: Timestamp) -> Option<NaiveDateTime> {
        let (utc0, t0) = self.anchor?;
        let step_ns = self.min_step.num_nanoseconds().unwrap_or(10_000_000).max(1);
        let elapsed_ns = t.since_ns(t0).max(0);
        let raw = utc0 + Duration::nanoseconds(elapsed_ns);
        let raw_ns = raw.and_utc().timestamp_nanos_opt().unwrap_or(0);
        let floored = raw - Duration::nanoseconds(raw_ns.rem_euclid(step_ns));
        let out = match self.last_out {
            Some(prev) if floored <= prev => prev + self.min_step,
            _ => floored,
        };
        self.last_out = Some(out);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::NaiveDate;

    fn utc(h: u32, m: u32, s: u32, ms: u32) -> NaiveDateTime {
        NaiveDate::from_ymd_opt(2024, 5, 14)
            .and_then(|d| d.and_hms_milli_opt(h, m, s, ms))
            .expect("valid date")
    }

    #[test]
    fn carries_receiver_time_forward_on_monotonic_clock() {
        let mut c = OutputClock::new(10);
        assert_eq!(c.utc_at(Timestamp::from_ms(0)), None);
        c.observe(utc(12, 0, 0, 0), Timestamp::from_ms(1000));
        assert_eq!(c.utc_at(Timestamp::from_ms(1000)), Some(utc(12, 0, 0, 0)));
        assert_eq!(c.utc_at(Timestamp::from_ms(3504)), Some(utc(12, 0, 2, 500)));
    }

    #[test]
    fn output_time_always_advances() {
        let mut c = OutputClock::new(10);
        c.observe(utc(12, 0, 0, 0), Timestamp::from_ms(0));
        let a = c.utc_at(Timestamp::from_ms(5)).expect("anchored");
        let b = c.utc_at(Timestamp::from_ms(5)).expect("anchored");
        assert!(b > a);
        // A receiver time that jumps backwards still never repeats an output time.
        c.observe(utc(11, 59, 59, 0), Timestamp::from_ms(6));
        let d = c.utc_at(Timestamp::from_ms(6)).expect("anchored");
        assert!(d > b);
    }
}
