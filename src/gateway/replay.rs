//! Recorded receiver streams through [`GatewayCore`] on a fake clock (golden tests, file input).

use super::{GatewayCore, OutputCycle};
use crate::time::{JumpPolicy, Timestamp};

/// What a replay produced, in order.
#[derive(Debug)]
pub enum ReplayEvent<'a> {
    /// An input line (bytes up to and including its `\n`), at the fake time it finished arriving.
    Input(Timestamp, &'a [u8]),
    /// A cycle the core emitted.
    Cycle(Box<OutputCycle>),
}

/// Tick spacing of the fake clock.
pub const TICK_NS: i64 = 10_000_000;

/// Feeds `bytes` line by line as if they came over a serial line at `baud` (8N1: 10 bits per
/// byte, `t = bytes · 10 / baud`), with ticks every 10 ms of fake time, then ends the stream and
/// runs the clock on for `tail_ns`. Returns the fake time at the end. A fake clock is no
/// evidence against the receiver's time, so every epoch re-anchors the output clock
/// ([`JumpPolicy::Believe`]): each cycle of an epoch carries the time the recording gives it.
pub fn replay(
    core: &mut GatewayCore,
    t0: Timestamp,
    bytes: &[u8],
    baud: u32,
    tail_ns: i64,
    mut on: impl FnMut(ReplayEvent<'_>),
) -> Timestamp {
    core.gateway.set_jump_policy(JumpPolicy::Believe);
    let ns_per_byte = 10_000_000_000 / i64::from(baud.max(1));
    let mut cycles = Vec::new();
    let mut t = t0;
    let mut next_tick = t0;
    let mut run_ticks = |core: &mut GatewayCore,
                         until: Timestamp,
                         next_tick: &mut Timestamp,
                         on: &mut dyn FnMut(ReplayEvent<'_>)| {
        while *next_tick <= until {
            core.tick(*next_tick, &mut cycles);
            for c in cycles.drain(..) {
                on(ReplayEvent::Cycle(Box::new(c)));
            }
            *next_tick = next_tick.add_ns(TICK_NS);
        }
    };
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        t = t.add_ns(ns_per_byte * line.len() as i64);
        run_ticks(core, t, &mut next_tick, &mut on);
        on(ReplayEvent::Input(t, line));
        let mut out = Vec::new();
        core.push_bytes(t, line, &mut out);
        for c in out {
            on(ReplayEvent::Cycle(Box::new(c)));
        }
    }
    let mut out = Vec::new();
    core.finish(t, &mut out);
    for c in out {
        on(ReplayEvent::Cycle(Box::new(c)));
    }
    let end = t.add_ns(tail_ns);
    run_ticks(core, end, &mut next_tick, &mut on);
    end
}
