//! [`OutputClock`]: the UTC each output cycle carries.
//!
//! - A cycle that carries a receiver epoch is stamped with **that epoch's UTC**, to the
//!   receiver's precision ([`OutputClock::stamp`]).
//! - A cycle between epochs carries the last receiver UTC moved on by the monotonic clock,
//!   `utc(t) = utc_a + (t − t_a)` with `(utc_a, t_a)` the anchor, re-anchored at every epoch
//!   ([`OutputClock::utc_at`]). `t_a` is the epoch's arrival, so `utc(t)` trails the receiver by
//!   its output latency and reaches the next epoch's UTC only when that epoch is late.
//! - Every stamp is strictly after the previous one (gpsd latches a GGA whose time does not
//!   advance as no fix), except where the receiver's own time went back (a step back within
//!   the tolerance, or a jump back confirmed): the epoch keeps its time there.
//!
//! **Jumps.** An epoch is on its receiver's cadence when `|utc − utc(t)| ≤ 2 s`
//! ([`JUMP_TOLERANCE_NS`]). Off it (a backwards step, a cold start's RTC time, a GPS week
//! rollover, a corrupt sentence with a valid checksum), with [`JumpPolicy::Confirm`] the epoch
//! is *held*: stamped on the old timeline (`utc_a + k·cadence`, the time the receiver's cadence
//! implies) and kept as a suspect; the next epoch re-anchors on the new timeline if it agrees
//! with the suspect (the receiver really moved), else the old timeline goes on (one bad epoch).
//! So the output reaches the receiver's new time one epoch after the receiver is consistent
//! again, and a single wrong epoch never moves it. An epoch of higher [`TimeTrust`] re-anchors at
//! once (a receiver date replaces the system date; the first satellite fix replaces a receiver's
//! RTC time); an epoch of lower trust never moves a timeline of higher trust (a receiver that
//! rebooted without a fix keeps the timeline its last fix gave). Each jump is reported once as a
//! [`ClockEvent`] with both times.

use crate::time::Timestamp;
use chrono::{Duration, NaiveDate, NaiveDateTime};

/// A receiver time further than this from `utc(t)` is off its cadence (a jump), ns.
pub const JUMP_TOLERANCE_NS: i64 = 2_000_000_000;

/// The longest receiver step taken as its cadence (slower receivers have none), ns.
const MAX_CADENCE_NS: i64 = 10_000_000_000;

/// How far an epoch's UTC is trusted, lowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeTrust {
    /// The receiver's time of day on the appliance's system date: no receiver date seen yet.
    SystemDate,
    /// The receiver's date and time from an epoch without a satellite fix (its RTC's).
    Receiver,
    /// The receiver's date and time from an epoch with a measured fix (solved from satellites).
    Fix,
}

/// What the clock does with an epoch off its receiver's cadence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JumpPolicy {
    /// Live input: the monotonic clock is independent evidence; a jump is held until a second
    /// epoch confirms it (module doc).
    Confirm,
    /// A recording on a fake clock: the receiver's time is the only clock there is, so every
    /// epoch re-anchors (jumps are still reported).
    Believe,
}

/// What happened to the timeline, for the log (one event per jump, not per epoch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockEventKind {
    /// The epoch's date is the system's: the receiver has sent none yet.
    SystemDate,
    /// The receiver's date replaced the system date.
    ReceiverDate,
    /// Off the cadence: stamped on the old timeline until a second epoch confirms it.
    Held,
    /// Off the cadence and less trusted than the timeline (no fix): not followed.
    Ignored,
    /// A second epoch confirmed the receiver's new timeline.
    Confirmed,
    /// A more trusted epoch (the first satellite fix) moved the timeline.
    Trusted,
    /// A jump taken as it is ([`JumpPolicy::Believe`]).
    Believed,
}

/// A change of timeline: what the receiver said and what the old timeline expected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClockEvent {
    pub kind: ClockEventKind,
    pub receiver: NaiveDateTime,
    pub expected: Option<NaiveDateTime>,
}

impl std::fmt::Display for ClockEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            ClockEventKind::SystemDate => {
                return write!(
                    f,
                    "no date from the receiver yet: output dated {} from the system clock \
                     (the receiver's date replaces it when one arrives)",
                    self.receiver.date()
                )
            }
            ClockEventKind::ReceiverDate => "receiver date replaces the system date",
            ClockEventKind::Held => {
                "receiver time off its cadence: held on the old timeline until a second epoch \
                 confirms it"
            }
            ClockEventKind::Ignored => {
                "receiver time off its cadence without a fix: the timeline of its last fix goes on"
            }
            ClockEventKind::Confirmed => "receiver time confirmed by a second epoch: re-anchored",
            ClockEventKind::Trusted => "first satellite fix after an untrusted time: re-anchored",
            ClockEventKind::Believed => "receiver time jumped (replay): re-anchored",
        };
        write!(f, "{what}: receiver {}", self.receiver)?;
        if let Some(e) = self.expected {
            let d = (self.receiver - e).num_milliseconds() as f64 / 1000.0;
            write!(f, ", expected {e} ({d:+.3} s)")?;
        }
        Ok(())
    }
}

/// Counters of the clock (in the run's summary).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct ClockStats {
    /// Epochs off their receiver's cadence.
    pub jumps: u64,
    /// Epochs stamped on the old timeline instead of their own time.
    pub held: u64,
    /// Times the timeline moved to a receiver's new time.
    pub reanchored: u64,
    /// Epochs stamped 10 ms after a cycle that had overtaken them (a late epoch).
    pub restamped: u64,
}

#[derive(Debug, Clone, Copy)]
struct Anchor {
    utc: NaiveDateTime,
    t: Timestamp,
    trust: TimeTrust,
}

impl Anchor {
    fn arrived(self, t: Timestamp) -> Self {
        Self { t, ..self }
    }
}

/// The output UTC clock (module doc).
#[derive(Debug, Clone)]
pub struct OutputClock {
    policy: JumpPolicy,
    step_ns: i64,
    anchor: Option<Anchor>,
    suspect: Option<Anchor>,
    /// Receiver UTC step between two consecutive epochs on the cadence, ns.
    cadence_ns: Option<i64>,
    /// The anchor is the latest epoch (no held epoch since).
    anchor_is_latest: bool,
    /// The epoch of the current timeline that arrived soonest after its own time (the smallest
    /// `t − utc`): the receiver's latency without its jitter. Two windows of
    /// [`FASTEST_WINDOW_NS`] (this one and the one before), so that the drift between the
    /// monotonic clock and the receiver's (≤ 50 ppm: 3 ms a minute) does not build up.
    fastest: Fastest,
    last_out: Option<NaiveDateTime>,
    /// The next stamp may be earlier than the last one: the timeline was moved back on purpose.
    rewound: bool,
    /// A jump is being held or ignored (its event was reported).
    in_jump: bool,
    events: Vec<ClockEvent>,
    pub stats: ClockStats,
}

/// Length of one window of the fastest epoch (see [`OutputClock`]'s `fastest`).
const FASTEST_WINDOW_NS: i64 = 30_000_000_000;

/// The fastest epoch of this window and of the one before.
#[derive(Debug, Clone, Copy, Default)]
struct Fastest {
    current: Option<Anchor>,
    previous: Option<Anchor>,
    window_start: Option<Timestamp>,
}

impl Fastest {
    fn starting_at(a: Anchor) -> Self {
        Self {
            current: Some(a),
            previous: None,
            window_start: Some(a.t),
        }
    }

    /// `p` came sooner after its time than `q`: `t_p − utc_p < t_q − utc_q`.
    fn sooner(p: Anchor, q: Anchor) -> bool {
        p.t.since_ns(q.t) < delta_ns(p.utc, q.utc)
    }

    fn observe(&mut self, a: Anchor) {
        if self
            .window_start
            .is_none_or(|w| a.t.since_ns(w) >= FASTEST_WINDOW_NS)
        {
            self.previous = self.current;
            self.current = Some(a);
            self.window_start = Some(a.t);
        } else if self.current.is_none_or(|c| Self::sooner(a, c)) {
            self.current = Some(a);
        }
    }

    fn best(&self) -> Option<Anchor> {
        match (self.current, self.previous) {
            (Some(c), Some(p)) if Self::sooner(p, c) => Some(p),
            (c, p) => c.or(p),
        }
    }
}

fn delta_ns(later: NaiveDateTime, earlier: NaiveDateTime) -> i64 {
    (later - earlier).num_nanoseconds().unwrap_or(i64::MAX)
}

impl OutputClock {
    /// `min_step_ms`: the output time's resolution and smallest step (10 ms: NMEA's `.ss`).
    pub fn new(min_step_ms: i64, policy: JumpPolicy) -> Self {
        Self {
            policy,
            step_ns: (min_step_ms * 1_000_000).max(1),
            anchor: None,
            suspect: None,
            cadence_ns: None,
            anchor_is_latest: false,
            fastest: Fastest::default(),
            last_out: None,
            rewound: false,
            in_jump: false,
            events: Vec::new(),
            stats: ClockStats::default(),
        }
    }

    pub fn set_policy(&mut self, policy: JumpPolicy) {
        self.policy = policy;
    }

    /// The receiver's step between epochs, ns, once two consecutive epochs showed it.
    pub fn cadence_ns(&self) -> Option<i64> {
        self.cadence_ns
    }

    /// The timeline's trust (`None` before the first epoch).
    pub fn trust(&self) -> Option<TimeTrust> {
        self.anchor.map(|a| a.trust)
    }

    /// Timeline changes since the last call, in order.
    pub fn take_events(&mut self) -> Vec<ClockEvent> {
        std::mem::take(&mut self.events)
    }

    /// A receiver epoch with UTC `utc` of trust `trust` arrived at monotonic `t`. Returns the
    /// UTC its cycle is to carry: `utc` itself, or the old timeline's time while a jump is held.
    pub fn on_epoch(
        &mut self,
        utc: NaiveDateTime,
        trust: TimeTrust,
        t: Timestamp,
    ) -> NaiveDateTime {
        let new = Anchor { utc, t, trust };
        let Some(a) = self.anchor else {
            if trust == TimeTrust::SystemDate {
                self.event(ClockEventKind::SystemDate, utc, None);
            }
            self.anchor = Some(new);
            self.anchor_is_latest = true;
            self.fastest = Fastest::starting_at(new);
            return utc;
        };
        let expected = a.utc + Duration::nanoseconds(t.since_ns(a.t).max(0));
        let on_cadence = delta_ns(utc, expected).saturating_abs() <= JUMP_TOLERANCE_NS;
        if trust > a.trust {
            if a.trust == TimeTrust::SystemDate {
                self.event(ClockEventKind::ReceiverDate, utc, Some(expected));
            } else if !on_cadence {
                self.event(ClockEventKind::Trusted, utc, Some(expected));
            }
            if !on_cadence {
                self.stats.jumps += 1;
                self.reanchor(new, false);
                return utc;
            }
        }
        if on_cadence {
            if self.anchor_is_latest {
                let step = delta_ns(utc, a.utc);
                if step > 0 && step <= MAX_CADENCE_NS {
                    self.cadence_ns = Some(step);
                }
            }
            if utc < a.utc && self.last_out.is_some_and(|prev| utc < prev) {
                // The receiver's own time stepped back a little (telit-he910: 0.3 s): follow it.
                self.rewound = true;
            }
            self.anchor = Some(Anchor {
                trust: trust.max(a.trust),
                ..new
            });
            self.fastest.observe(new);
            self.anchor_is_latest = true;
            self.suspect = None;
            self.in_jump = false;
            return utc;
        }
        self.stats.jumps += 1;
        if self.policy == JumpPolicy::Believe {
            self.event(ClockEventKind::Believed, utc, Some(expected));
            self.reanchor(new, false);
            return utc;
        }
        let confirmed = self.suspect.is_some_and(|s| {
            let from_suspect = s.utc + Duration::nanoseconds(t.since_ns(s.t).max(0));
            trust >= s.trust
                && trust >= a.trust
                && delta_ns(utc, from_suspect).saturating_abs() <= JUMP_TOLERANCE_NS
        });
        if confirmed {
            self.event(ClockEventKind::Confirmed, utc, Some(expected));
            self.reanchor(new, false);
            return utc;
        }
        if !self.in_jump {
            let kind = if trust < a.trust {
                ClockEventKind::Ignored
            } else {
                ClockEventKind::Held
            };
            self.event(kind, utc, Some(expected));
            self.in_jump = true;
        }
        if trust == a.trust {
            self.suspect = Some(new);
        }
        // The held epoch anchors the old timeline at its arrival, as an epoch on it would.
        let held = self.on_cadence_at(a, t);
        self.anchor = Some(Anchor { utc: held, ..a }.arrived(t));
        self.anchor_is_latest = false;
        self.stats.held += 1;
        held
    }

    /// The stamp of an epoch's cycle, `utc` as [`Self::on_epoch`] returned it: `utc`, unless a
    /// cycle between epochs already went out at or after it (the epoch came late), then one step
    /// after that cycle.
    pub fn stamp(&mut self, utc: NaiveDateTime) -> NaiveDateTime {
        let out = match self.last_out {
            Some(prev) if utc == prev || (utc < prev && !self.rewound) => {
                self.stats.restamped += 1;
                prev + Duration::nanoseconds(self.step_ns)
            }
            _ => utc,
        };
        self.emitted(out)
    }

    /// The UTC of a cycle between epochs at monotonic `t` (`None` before the first epoch):
    /// `utc_a + (t − t_a)` rounded down to the step, strictly after the previous output.
    pub fn utc_at(&mut self, t: Timestamp) -> Option<NaiveDateTime> {
        let a = self.anchor?;
        let raw = a.utc + Duration::nanoseconds(t.since_ns(a.t).max(0));
        let raw_ns = raw.and_utc().timestamp_nanos_opt().unwrap_or(0);
        let floored = raw - Duration::nanoseconds(raw_ns.rem_euclid(self.step_ns));
        let out = match self.last_out {
            Some(prev) if floored == prev || (floored < prev && !self.rewound) => {
                prev + Duration::nanoseconds(self.step_ns)
            }
            _ => floored,
        };
        Some(self.emitted(out))
    }

    fn emitted(&mut self, out: NaiveDateTime) -> NaiveDateTime {
        self.rewound = false;
        self.last_out = Some(out);
        out
    }

    /// The old timeline's time for an epoch at `t`: `utc_a + k·cadence` when the cadence is
    /// known, else `utc_a + elapsed`. `k = max(1, ⌊(u − utc_a) / cadence⌋)` with
    /// `u = utc_f + (t − t_f)` the time the epoch would have if it had come as soon after it as
    /// the fastest epoch `f` of the timeline: an epoch is never earlier than that, and later by
    /// the receiver's jitter only, so `k` is exact while the jitter stays under one cadence.
    fn on_cadence_at(&self, a: Anchor, t: Timestamp) -> NaiveDateTime {
        let elapsed = t.since_ns(a.t).max(0);
        let on_grid = match (self.cadence_ns, self.fastest.best()) {
            (Some(c), Some(f)) => {
                let u_from_a = delta_ns(f.utc, a.utc).saturating_add(t.since_ns(f.t));
                (u_from_a / c).max(1).saturating_mul(c)
            }
            _ => elapsed,
        };
        a.utc + Duration::nanoseconds(on_grid)
    }

    fn reanchor(&mut self, new: Anchor, on_cadence: bool) {
        if !on_cadence {
            self.stats.reanchored += 1;
        }
        if self.last_out.is_some_and(|prev| new.utc < prev) {
            self.rewound = true;
        }
        self.anchor = Some(new);
        self.anchor_is_latest = true;
        self.fastest = Fastest::starting_at(new);
        self.suspect = None;
        self.in_jump = false;
    }

    fn event(
        &mut self,
        kind: ClockEventKind,
        receiver: NaiveDateTime,
        expected: Option<NaiveDateTime>,
    ) {
        self.events.push(ClockEvent {
            kind,
            receiver,
            expected,
        });
    }
}

/// The date of `tod` carried on from `(date, last_tod)`: the next day when the time of day
/// fell by more than 12 h (midnight passed), else the same day.
pub fn carry_date(
    date: NaiveDate,
    last_tod: chrono::NaiveTime,
    tod: chrono::NaiveTime,
) -> NaiveDate {
    let rolled = tod < last_tod && (last_tod - tod) > Duration::hours(12);
    if rolled {
        date.succ_opt().unwrap_or(date)
    } else {
        date
    }
}

#[cfg(test)]
mod tests;
