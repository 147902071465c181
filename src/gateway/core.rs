//! [`GatewayCore`]: decoder → epochs → output policy, as one value.

use super::{
    DegradeConfig, Estimate, Gateway, GatewayConfig, GatewayStats, Mode, OutputCycle, Transition,
};
use crate::nmea::{BadSentence, EpochDecoder, GpsFix, NmeaStats};
use crate::time::Timestamp;
use chrono::NaiveDate;

/// Everything the real-time loop does with receiver bytes, as a value: decoder → epochs →
/// output policy. The pipeline thread and the golden replay drive the same code.
#[derive(Debug)]
pub struct GatewayCore {
    input: EpochDecoder,
    pub(super) gateway: Gateway,
    fixes: Vec<GpsFix>,
    /// Called with each rejected line (for logging); `None` ignores them.
    pub last_bad: Option<BadSentence>,
    /// Completed epochs kept for the SLAM (see [`GatewayCore::keep_fixes`]).
    kept: Option<Vec<GpsFix>>,
}

/// An epoch in progress is closed after this much silence (receivers whose cycle end is not
/// learned yet, or that stopped mid-epoch).
pub const EPOCH_IDLE_NS: i64 = 300_000_000;

impl GatewayCore {
    /// `system_date`: see [`Gateway::new`].
    pub fn new(cfg: GatewayConfig, system_date: Option<NaiveDate>) -> Self {
        Self {
            input: EpochDecoder::new(cfg.allow_missing_checksum),
            gateway: Gateway::new(cfg, system_date),
            fixes: Vec::new(),
            last_bad: None,
            kept: None,
        }
    }

    /// From now on every completed epoch is also kept for [`GatewayCore::take_kept_fixes`]
    /// (the SLAM's GPS input).
    pub fn keep_fixes(&mut self) {
        self.kept.get_or_insert_with(Vec::new);
    }

    /// The epochs completed since the last call, in order.
    pub fn take_kept_fixes(&mut self) -> Vec<GpsFix> {
        self.kept.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Receiver bytes read at `t`; every cycle they complete is appended to `out`.
    pub fn push_bytes(&mut self, t: Timestamp, bytes: &[u8], out: &mut Vec<OutputCycle>) {
        let last_bad = &mut self.last_bad;
        self.input
            .push(t, bytes, &mut self.fixes, |bad| *last_bad = Some(bad));
        self.emit_fixes(t, out);
    }

    /// Clock tick at `t`: closes an idle epoch, then emits a cycle if one is due — but not while
    /// a receiver epoch with a time is arriving (for at most [`EPOCH_IDLE_NS`]): its own cycle
    /// follows when it closes, and a tick now would carry a time past the epoch's.
    pub fn tick(&mut self, t: Timestamp, out: &mut Vec<OutputCycle>) {
        if let Some(f) = self.input.flush_if_idle(t, EPOCH_IDLE_NS) {
            self.fixes.push(f);
            self.emit_fixes(t, out);
        }
        let arriving = self
            .input
            .arriving_since()
            .is_some_and(|since| t.since_ns(since) <= EPOCH_IDLE_NS);
        if !arriving {
            out.extend(self.gateway.on_tick(t));
        }
    }

    /// End of the input stream: the pending line and epoch are processed.
    pub fn finish(&mut self, t: Timestamp, out: &mut Vec<OutputCycle>) {
        let last_bad = &mut self.last_bad;
        self.input
            .finish(t, &mut self.fixes, |bad| *last_bad = Some(bad));
        self.emit_fixes(t, out);
    }

    /// From now on the cycles carry the SLAM's estimate ([`Gateway::enable_vision`]).
    pub fn enable_vision(&mut self, cfg: DegradeConfig) {
        self.gateway.enable_vision(cfg);
    }

    /// The SLAM's frame captured at `t`, seen at `now` ([`Gateway::on_frame`]).
    pub fn on_frame(&mut self, t: Timestamp, estimate: Option<Estimate>, now: Timestamp) {
        self.gateway.on_frame(t, estimate, now);
    }

    /// The current mode (`None` without a camera).
    pub fn mode(&self) -> Option<Mode> {
        self.gateway.mode()
    }

    /// The mode changes since the last call, in order.
    pub fn take_transitions(&mut self) -> Vec<Transition> {
        self.gateway.take_transitions()
    }

    /// Counters of the emitted cycles.
    pub fn gateway_stats(&self) -> GatewayStats {
        self.gateway.stats
    }

    /// The output clock's timeline changes since the last call ([`Gateway::take_clock_events`]).
    pub fn take_clock_events(&mut self) -> Vec<crate::time::ClockEvent> {
        self.gateway.take_clock_events()
    }

    /// When [`GatewayCore::tick`] next has work.
    pub fn next_deadline(&self) -> Option<Timestamp> {
        self.gateway.next_deadline()
    }

    pub fn stats(&self) -> NmeaStats {
        NmeaStats {
            fixes: self.input.epoch_stats().epochs,
            ..self.input.nmea_stats()
        }
    }

    fn emit_fixes(&mut self, now: Timestamp, out: &mut Vec<OutputCycle>) {
        for f in self.fixes.drain(..) {
            if let Some(k) = &mut self.kept {
                k.push(f.clone());
            }
            out.extend(self.gateway.on_fix(f, now));
        }
    }
}
