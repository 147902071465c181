//! The output policy, sans I/O: receiver bytes and clock ticks in, output cycles out.
//!
//! Pass-through (camera `none`): each receiver epoch is validated and re-emitted at once as a
//! cycle of our sentences; between epochs a cycle is due at most `1.25 / rate_hz` after the last
//! one, repeating the latest fix while it is younger than `fix_timeout_ms`, then `none`
//! (quality 0 / RMC V) so the navigator shows the outage. Nothing is extrapolated: position
//! estimates during outages come from the SLAM levels. A cycle that carries a receiver epoch
//! has that epoch's UTC and date; the cycles between carry it on the monotonic clock; a receiver
//! time off its cadence is held until confirmed ([`OutputClock`]; dates: docs/time.md).
//!
//! With a camera ([`Gateway::enable_vision`]) the same schedule carries the SLAM's latest
//! [`Estimate`] instead, chosen by the [`Degradation`] mode at each cycle: `fused`/`vision` →
//! the estimate moved on to the cycle's time (`fused` kind while fixes are being fused, else
//! `estimated`); `predicting` → the same with σ growing; `gps` → the receiver's fix passed
//! through; `none` → no fix. Before the estimate is placed on the globe (the first fixes align
//! it), the receiver's fix passes through.

mod core;
pub mod degrade;
mod epoch_time;
pub mod estimate;
mod replay;

pub use self::core::{GatewayCore, EPOCH_IDLE_NS};
pub use degrade::{Degradation, DegradeConfig, Mode, Transition};
pub use estimate::{estimate_fix, Estimate};
pub use replay::{replay, ReplayEvent};

use crate::nmea::{EmitConfig, FixKind, FixQuality, GpsFix, OutputFix, OutputSigma};
use crate::time::{ClockEvent, JumpPolicy, OutputClock, Timestamp};
use chrono::{NaiveDate, NaiveDateTime};
use epoch_time::EpochDates;

/// Options of the output policy (from the `[output]` and `[gps]` config sections).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GatewayConfig {
    pub emit: EmitConfig,
    /// Output cycles per second: 1, 2, 5 or 10.
    pub rate_hz: u32,
    /// A fix older than this is not repeated; the cycle reports `none`.
    pub fix_timeout_ms: i64,
    /// User equivalent range error: `sqrt(σx² + σy²) = HDOP · UERE` (thesis 5.22-5.23) when the
    /// receiver sends no GST.
    pub uere_m: f64,
    /// Accept sentences without `*hh`.
    pub allow_missing_checksum: bool,
}

/// One output cycle: the fix it reports and its sentences (each ending `\r\n`).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputCycle {
    pub t: Timestamp,
    pub fix: OutputFix,
    pub sentences: Vec<String>,
}

/// Counters of emitted cycles by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct GatewayStats {
    pub cycles: u64,
    pub gps: u64,
    pub fused: u64,
    pub estimated: u64,
    pub none: u64,
    /// Receiver epochs not emitted because they came faster than the output rate.
    pub decimated: u64,
    /// Receiver epochs off their own cadence (a time jump), held epochs, and re-anchors on
    /// a receiver's new time ([`crate::time::ClockStats`]).
    pub time_jumps: u64,
    pub time_held: u64,
    pub time_reanchored: u64,
    /// Late epochs stamped just after a cycle that had already passed their time.
    pub time_restamped: u64,
}

/// Fix kind for a receiver epoch re-emitted as it is.
pub fn passthrough_kind(fix: &GpsFix) -> FixKind {
    match fix.quality {
        _ if !fix.valid => FixKind::None,
        FixQuality::Estimated => FixKind::Estimated,
        q if q.is_measured() => FixKind::Gps,
        _ => FixKind::None,
    }
}

/// σ per axis from GST when present, else `HDOP · UERE / √2` on each horizontal axis.
pub fn fix_sigma(fix: &GpsFix, uere_m: f64) -> Option<OutputSigma> {
    if let Some(g) = fix.sigma {
        return Some(OutputSigma {
            lat_m: g.lat_m,
            lon_m: g.lon_m,
            alt_m: g.alt_m,
        });
    }
    let per_axis = fix.hdop? * uere_m / std::f64::consts::SQRT_2;
    Some(OutputSigma {
        lat_m: per_axis,
        lon_m: per_axis,
        alt_m: fix.vdop.map(|v| v * uere_m),
    })
}

/// The output scheduler and its clock.
#[derive(Debug)]
pub struct Gateway {
    cfg: GatewayConfig,
    clock: OutputClock,
    latest: Option<GpsFix>,
    /// The UTC the latest epoch's cycle carries ([`OutputClock::on_epoch`]).
    latest_utc: Option<NaiveDateTime>,
    latest_unsent: bool,
    last_emit: Option<Timestamp>,
    last_fix_emit: Option<Timestamp>,
    last_fix_slot: Option<i64>,
    receiver_interval_ns: Option<i64>,
    dates: EpochDates,
    vision: Option<VisionSide>,
    pub stats: GatewayStats,
}

/// The SLAM side of the output: which sources are alive, and what they said last.
#[derive(Debug)]
struct VisionSide {
    degrade: Degradation,
    estimate: Option<Estimate>,
    /// The receiver's latest valid epoch (satellites, DOPs, altitude for the cycles).
    context: Option<GpsFix>,
    transitions: Vec<Transition>,
}

impl VisionSide {
    fn update(&mut self, t: Timestamp) {
        if let Some(tr) = self.degrade.update(t) {
            self.transitions.push(tr);
        }
    }
}

impl Gateway {
    /// `system_date`: the appliance's date, used only for receivers that have sent no date
    /// (GGA only, no ZDA) until they send one (docs/time.md, "Dates").
    pub fn new(cfg: GatewayConfig, system_date: Option<NaiveDate>) -> Self {
        Self {
            cfg,
            clock: OutputClock::new(10, JumpPolicy::Confirm),
            latest: None,
            latest_utc: None,
            latest_unsent: false,
            last_emit: None,
            last_fix_emit: None,
            last_fix_slot: None,
            receiver_interval_ns: None,
            dates: EpochDates::new(system_date),
            vision: None,
            stats: GatewayStats::default(),
        }
    }

    /// From now on the cycles carry the SLAM's estimate, as the mode allows (module doc).
    pub fn enable_vision(&mut self, cfg: DegradeConfig) {
        self.vision = Some(VisionSide {
            degrade: Degradation::new(cfg),
            estimate: None,
            context: None,
            transitions: Vec::new(),
        });
    }

    /// The SLAM's frame captured at `t`, seen at `now`, with its estimate once it is on the
    /// globe (ignored without [`Self::enable_vision`]).
    pub fn on_frame(&mut self, t: Timestamp, estimate: Option<Estimate>, now: Timestamp) {
        if let Some(v) = &mut self.vision {
            v.degrade.on_frame(t);
            if estimate.is_some() {
                v.estimate = estimate;
            }
            v.update(now);
        }
    }

    /// The current mode (`None` without a camera).
    pub fn mode(&self) -> Option<Mode> {
        self.vision.as_ref().map(|v| v.degrade.mode())
    }

    /// The mode changes since the last call, in order.
    pub fn take_transitions(&mut self) -> Vec<Transition> {
        self.vision
            .as_mut()
            .map(|v| std::mem::take(&mut v.transitions))
            .unwrap_or_default()
    }

    /// How the output clock treats a receiver time off its cadence: [`JumpPolicy::Confirm`] on
    /// live input (the default), [`JumpPolicy::Believe`] on a recording's fake clock.
    pub fn set_jump_policy(&mut self, policy: JumpPolicy) {
        self.clock.set_policy(policy);
    }

    /// The output timeline's changes since the last call (system date in use, receiver time
    /// jumps held, confirmed or ignored), in order, for the log.
    pub fn take_clock_events(&mut self) -> Vec<ClockEvent> {
        self.clock.take_events()
    }

    fn period_ns(&self) -> i64 {
        1_000_000_000 / i64::from(self.cfg.rate_hz.max(1))
    }

    /// When the next cycle is due if no fix arrives first: one period `p` after the last cycle;
    /// but when that falls from a quarter period before the receiver's next epoch is expected to
    /// `grace` after it, `grace` after the epoch is expected, so a tick neither duplicates the fix
    /// just before it nor overtakes the time of an epoch that is a little late.
    /// `grace = max(p/4, min(interval/4, 250 ms))`: a quarter of the receiver's interval, bounded
    /// to what serial lines jitter, and never less than the old quarter period.
    pub fn next_deadline(&self) -> Option<Timestamp> {
        let last = self.last_emit?;
        let p = self.period_ns();
        let base = last.add_ns(p);
        let expected = match (&self.latest, self.receiver_interval_ns) {
            (Some(f), Some(i)) if !self.latest_unsent => Some((f.t.add_ns(i), i)),
            _ => None,
        };
        Some(match expected {
            Some((e, i)) => {
                let grace = (p / 4).max((i / 4).min(250_000_000));
                if e >= base.add_ns(-grace) && e <= base.add_ns(p / 4) {
                    e.add_ns(grace).max(base)
                } else {
                    base
                }
            }
            None => base,
        })
    }

    /// Output slot of a fix: its receiver UTC in whole periods (decimates a fast receiver on
    /// its own time grid, as receivers do), or `None` when it has no time.
    fn slot(&self, fix: &GpsFix) -> Option<i64> {
        use chrono::Timelike;
        let tod = fix.time_of_day?;
        let ns = i64::from(tod.num_seconds_from_midnight()) * 1_000_000_000
            + i64::from(tod.nanosecond());
        Some(ns.div_euclid(self.period_ns()))
    }

    /// A receiver epoch completed at `now`: emitted at once, unless the previous fix cycle is
    /// less than ¾ period old (a receiver faster than the output rate), then on the next tick.
    pub fn on_fix(&mut self, fix: GpsFix, now: Timestamp) -> Option<OutputCycle> {
        let measured = passthrough_kind(&fix) == FixKind::Gps;
        self.latest_utc = self
            .dates
            .utc_of(&fix, measured)
            .map(|(utc, trust)| self.clock.on_epoch(utc, trust, fix.t));
        if let Some(prev) = &self.latest {
            let dt = fix.t.since_ns(prev.t);
            if dt > 0 {
                self.receiver_interval_ns = Some(dt);
            }
        }
        let slot = self.slot(&fix);
        let too_soon = match (slot, self.last_fix_slot) {
            (Some(s), Some(l)) => s == l,
            _ => self
                .last_fix_emit
                .is_some_and(|l| now.since_ns(l) < self.period_ns() * 3 / 4),
        };
        if !too_soon {
            self.last_fix_slot = slot;
        }
        if too_soon && self.latest_unsent {
            self.stats.decimated += 1;
        }
        if let Some(v) = &mut self.vision {
            if passthrough_kind(&fix) == FixKind::Gps {
                v.degrade.on_fix(fix.t);
                v.context = Some(fix.clone());
            } else {
                v.degrade.on_no_fix();
            }
            v.update(now);
        }
        self.latest = Some(fix);
        self.latest_unsent = true;
        if too_soon {
            return None;
        }
        Some(self.cycle(now))
    }

    /// Emits a cycle if one is due at `t`.
    pub fn on_tick(&mut self, t: Timestamp) -> Option<OutputCycle> {
        match self.next_deadline() {
            Some(d) if t >= d => Some(self.cycle(t)),
            None => Some(self.cycle(t)),
            _ => None,
        }
    }

    fn cycle(&mut self, t: Timestamp) -> OutputCycle {
        let fresh = self.latest_unsent;
        let timeout_ns = self.cfg.fix_timeout_ms * 1_000_000;
        let usable = self
            .latest
            .as_ref()
            .filter(|f| t.since_ns(f.t) <= timeout_ns);
        // A fresh epoch goes out with its own UTC; other cycles carry it on the monotonic clock.
        let utc = match (usable.filter(|_| fresh), self.latest_utc) {
            (Some(_), Some(epoch_utc)) => Some(self.clock.stamp(epoch_utc)),
            _ => self.clock.utc_at(t),
        };
        if fresh {
            self.last_fix_emit = Some(t);
        }
        let mut out = match usable {
            Some(f) => {
                OutputFix::from_gps_fix(f, utc, passthrough_kind(f), fix_sigma(f, self.cfg.uere_m))
            }
            None => OutputFix::none(utc),
        };
        if let Some(v) = &mut self.vision {
            v.update(t);
            let mode = v.degrade.mode();
            let estimated = match (mode, &v.estimate) {
                (Mode::Fused | Mode::Vision | Mode::Predicting, Some(e)) => {
                    let kind = match mode {
                        Mode::Fused if e.gps_fused => FixKind::Fused,
                        _ => FixKind::Estimated,
                    };
                    let predicting = mode == Mode::Predicting;
                    Some(estimate_fix(
                        e,
                        t,
                        utc,
                        kind,
                        v.context.as_ref(),
                        predicting,
                    ))
                }
                _ => None,
            };
            match (mode, estimated) {
                (_, Some(f)) => out = f,
                // The receiver carries the output: the camera is lost, or the estimate is not
                // on the globe yet.
                (Mode::Gps | Mode::Fused, None) => {}
                (Mode::Vision | Mode::Predicting | Mode::None, None) => out = OutputFix::none(utc),
            }
        }
        if out.kind == FixKind::None {
            out = OutputFix {
                sats_used: out.sats_used,
                ..OutputFix::none(utc)
            };
        }
        let empty = Vec::new();
        let passthrough = match (&self.latest, fresh) {
            (Some(f), true) => &f.passthrough,
            _ => &empty,
        };
        let mut sentences = Vec::with_capacity(8);
        self.cfg.emit.emit_cycle(&out, passthrough, &mut sentences);
        self.latest_unsent = false;
        self.last_emit = Some(t);
        self.stats.cycles += 1;
        let c = self.clock.stats;
        self.stats.time_jumps = c.jumps;
        self.stats.time_held = c.held;
        self.stats.time_reanchored = c.reanchored;
        self.stats.time_restamped = c.restamped;
        match out.kind {
            FixKind::Gps => self.stats.gps += 1,
            FixKind::Fused => self.stats.fused += 1,
            FixKind::Estimated => self.stats.estimated += 1,
            FixKind::None => self.stats.none += 1,
        }
        OutputCycle {
            t,
            fix: out,
            sentences,
        }
    }
}

#[cfg(test)]
mod tests;
