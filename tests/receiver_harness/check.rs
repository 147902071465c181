//! What gpsd reported, or what our output carried, against the receiver's own epochs: a
//! position must be an epoch's, and then its time and date must be that epoch's.

use super::epochs::{self, Epoch, DAY_MS};
use super::live::LiveRun;
use super::Log;
use chrono::{DateTime, NaiveDate};
use std::collections::BTreeSet;
use std::time::Duration;

/// Position agreement, degrees (gpsd prints 9 decimals; we send 5 decimals of a minute).
pub const POS_TOL_DEG: f64 = 1e-6;
/// gpsd's time against the epoch's: the brief allows ±0.2 s.
pub const LIVE_TIME_TOL_MS: i64 = 200;
/// Our output's time against the epoch's: the same 10 ms step (we send two decimals), so
/// strictly less than one step; a cycle 10 ms after the epoch's time is not the epoch's.
pub const FILE_TIME_TOL_MS: i64 = 9;
/// gpsd 3.22 moves a date older than its rollover reference forward by 1024 GPS weeks (see
/// tests/real_receivers_disagreements.md); such a date is counted as the receiver's.
pub const ROLLOVER_DAYS: i64 = 1024 * 7;
/// Failures printed per log.
pub const SHOWN: usize = 5;
/// The gateway repeats its latest fix while it is younger than `output.fix_timeout_ms` (1.5 s
/// by default) when no epoch came within 1.25 output periods (`src/gateway/mod.rs`).
pub const HOLD_MS: i64 = 1500;
/// Receiver silence, in output periods, after which a repeat of the latest fix is the design.
pub const SILENT_PERIODS: f64 = 1.2;
/// An epoch cut short is closed by the gateway only after this silence, ms.
pub const IDLE_MS: i64 = navgate::gateway::EPOCH_IDLE_NS / 1_000_000;

/// How long after `epochs[j]` the gateway had the next complete epoch, given the next one
/// arrived `gap_ms` later: that, plus [`IDLE_MS`] if it is cut short; `None` after the last.
fn silence_ms(epochs: &[&Epoch], j: usize, gap_ms: impl Fn(usize) -> i64) -> Option<i64> {
    let next = epochs.get(j + 1)?;
    let idle = if next.cut_short_after(epochs[j]) {
        IDLE_MS
    } else {
        0
    };
    Some(gap_ms(j + 1) + idle)
}

/// Counts of one log (or of all).
#[derive(Debug, Default)]
pub struct Tally {
    /// TPVs (live) or output cycles (file) with a position.
    pub items: usize,
    /// Of them, carrying a receiver epoch's position.
    pub matched: usize,
    /// Of those, with that epoch's time (within the tolerance).
    pub time_ok: usize,
    /// Of those matched, with that epoch's date (or 1024 weeks off, live), or the epoch has
    /// none to check.
    pub date_ok: usize,
    /// Dates counted right that gpsd moved by a multiple of 1024 weeks.
    pub rollover: usize,
    /// Matched items whose epoch has no date in the log (time of day checked only).
    pub no_date: usize,
    /// Position, time and date all the receiver's.
    pub ok: usize,
    /// Repeats of an epoch's fix while the receiver was silent (not in `items`, see
    /// `Verdict::held`).
    pub held: usize,
    /// Epochs of the log (as fed) with a position, and how many of them an item matched.
    pub epochs_with_position: usize,
    pub epochs_matched: usize,
    pub failures: Vec<String>,
}

impl Tally {
    pub fn add(&mut self, o: &Tally) {
        self.items += o.items;
        self.matched += o.matched;
        self.time_ok += o.time_ok;
        self.date_ok += o.date_ok;
        self.rollover += o.rollover;
        self.no_date += o.no_date;
        self.ok += o.ok;
        self.held += o.held;
        self.epochs_with_position += o.epochs_with_position;
        self.epochs_matched += o.epochs_matched;
    }

    /// Items not carrying the receiver's position, time and date.
    pub fn failed(&self) -> usize {
        self.items - self.ok
    }

    pub fn share_ok(&self) -> f64 {
        self.ok as f64 / self.items.max(1) as f64
    }

    pub const HEADER: &'static str =
        "  items  pos  time  date    ok  (rollover  no date  held)  epochs w/ pos  matched";

    pub fn row(&self) -> String {
        format!(
            "{:>7} {:>4} {:>5} {:>5} {:>5}  ({:>8} {:>8} {:>5})  {:>13} {:>8}",
            self.items,
            self.matched,
            self.time_ok,
            self.date_ok,
            self.ok,
            self.rollover,
            self.no_date,
            self.held,
            self.epochs_with_position,
            self.epochs_matched
        )
    }

    fn fail(&mut self, what: String) {
        if self.failures.len() < SHOWN {
            self.failures.push(what);
        }
    }

    /// Counts a matched item's verdict.
    fn count(&mut self, v: &Verdict) {
        self.matched += 1;
        self.time_ok += usize::from(v.time_ok);
        self.date_ok += usize::from(v.date_ok);
        self.rollover += usize::from(v.rolled);
        self.no_date += usize::from(v.no_date);
        self.ok += usize::from(v.ok());
    }
}

/// An item (time of day, date) against the epoch whose position it carries.
#[derive(Debug)]
struct Verdict {
    /// Item time − epoch time, ms (across midnight).
    off_ms: Option<i64>,
    time_ok: bool,
    /// The epoch's date (or 1024 weeks off, where allowed), or the epoch has none.
    date_ok: bool,
    rolled: bool,
    no_date: bool,
    /// The item's date − the epoch's, days.
    days: Option<i64>,
}

impl Verdict {
    fn new(
        epoch: &Epoch,
        tod: Option<i64>,
        date: Option<NaiveDate>,
        tol_ms: i64,
        allow_rollover: bool,
    ) -> Verdict {
        let raw = tod.zip(epoch.tod_ms).map(|(a, b)| a - b);
        let off_ms = raw.map(|r| (r + DAY_MS / 2).rem_euclid(DAY_MS) - DAY_MS / 2);
        // Just after midnight on one side, just before it on the other.
        let shift = match raw {
            Some(r) if r < -DAY_MS / 2 => -1,
            Some(r) if r > DAY_MS / 2 => 1,
            _ => 0,
        };
        let days = date
            .zip(epoch.date)
            .map(|(d, e)| (d - e).num_days() - shift);
        let rolled = allow_rollover && days.is_some_and(|d| d != 0 && d % ROLLOVER_DAYS == 0);
        Verdict {
            off_ms,
            time_ok: off_ms.is_some_and(|o| o.abs() <= tol_ms),
            date_ok: epoch.date.is_none() || days == Some(0) || rolled,
            rolled,
            no_date: epoch.date.is_none(),
            days,
        }
    }

    fn ok(&self) -> bool {
        self.time_ok && self.date_ok
    }

    /// A repeat of the epoch's fix by the gateway's hold: the receiver was silent for more than
    /// [`SILENT_PERIODS`] output periods after the epoch (`silence_ms`, `None`: the log ended;
    /// see [`silence_ms`]), and the item's time is one period to [`HOLD_MS`] after the epoch's,
    /// on its date.
    fn held(&self, period_ms: i64, silence_ms: Option<i64>, tol_ms: i64) -> bool {
        let silent = silence_ms.is_none_or(|s| s as f64 > SILENT_PERIODS * period_ms as f64);
        let after = self
            .off_ms
            .is_some_and(|o| o >= period_ms * 9 / 10 - tol_ms && o <= HOLD_MS + tol_ms);
        silent && after && self.date_ok
    }

    fn why(&self) -> String {
        let mut why = Vec::new();
        match self.off_ms {
            None => why.push("no time".to_string()),
            Some(o) if !self.time_ok => why.push(format!("time {:+.3} s", o as f64 / 1e3)),
            _ => {}
        }
        if !self.date_ok {
            why.push(match self.days {
                Some(n) => format!("date {n:+} days"),
                None => "no date".into(),
            });
        }
        why.join(", ")
    }
}

/// `2009-12-09 14:33:06.50` (or `-` for what is missing).
pub fn show(date: Option<NaiveDate>, tod: Option<i64>) -> String {
    let d = date.map_or("-".to_string(), |d| d.to_string());
    let t = tod.map_or("-".to_string(), |t| {
        format!(
            "{:02}:{:02}:{:06.3}",
            t / 3_600_000,
            t / 60_000 % 60,
            (t % 60_000) as f64 / 1e3
        )
    });
    format!("{d} {t}")
}

/// gpsd's TPVs of a live run: each with a position is matched to the epoch with that position
/// among those written in the `max(3 s, 3 intervals)` before gpsd reported it (the nearest in
/// time where positions repeat), and must carry its UTC within ±0.2 s and its date, unless it
/// is the gateway's repeat of a held fix while the receiver was silent (`Verdict::held`: after
/// the last epoch, say).
pub fn live(run: &LiveRun) -> Tally {
    let mut t = Tally::default();
    let late = Duration::from_millis(u64::try_from((3 * run.nominal_ms).max(3000)).unwrap_or(3000));
    let period_ms = 1000 / i64::from(run.rate_hz);
    let fed: Vec<&Epoch> = run.fed.iter().map(|(e, _)| e).collect();
    let mut reported = BTreeSet::new();
    for tpv in &run.tpvs {
        let (Some(lat), Some(lon)) = (tpv.lat, tpv.lon) else {
            continue;
        };
        t.items += 1;
        let tod = tpv.t_ms.map(|ms| ms.rem_euclid(DAY_MS));
        let date = tpv
            .t_ms
            .and_then(DateTime::from_timestamp_millis)
            .map(|d| d.date_naive());
        let gpsd = show(date, tod);
        let nearest = run
            .fed
            .iter()
            .enumerate()
            .filter(|(_, (e, at))| {
                tpv.seen >= *at
                    && tpv.seen.duration_since(*at) <= late
                    && e.has_position((lat, lon), POS_TOL_DEG)
            })
            .min_by_key(|(_, (e, _))| distance_ms(e.tod_ms, tod));
        let Some((j, (epoch, at))) = nearest else {
            t.fail(format!(
                "gpsd {gpsd} at {lat:.7},{lon:.7}: no epoch with this position written in the \
                 {:.1} s before",
                late.as_secs_f64()
            ));
            continue;
        };
        reported.insert(j);
        let v = Verdict::new(epoch, tod, date, LIVE_TIME_TOL_MS, true);
        let silence = silence_ms(&fed, j, |n| ms(run.fed[n].1.duration_since(*at)));
        if !v.ok() && v.held(period_ms, silence, LIVE_TIME_TOL_MS) {
            t.items -= 1;
            t.held += 1;
            continue;
        }
        t.count(&v);
        if !v.ok() {
            t.fail(format!(
                "gpsd {gpsd}, receiver epoch #{j} {} (written {:.2} s before): {}",
                show(epoch.date, epoch.tod_ms),
                tpv.seen.duration_since(*at).as_secs_f64(),
                v.why()
            ));
        }
    }
    t.epochs_with_position = run
        .fed
        .iter()
        .filter(|(e, _)| !e.positions.is_empty())
        .count();
    t.epochs_matched = reported.len();
    t
}

fn ms(d: Duration) -> i64 {
    i64::try_from(d.as_millis()).unwrap_or(i64::MAX)
}

fn distance_ms(a: Option<i64>, b: Option<i64>) -> i64 {
    match (a, b) {
        (Some(a), Some(b)) => ((b - a).rem_euclid(DAY_MS)).min((a - b).rem_euclid(DAY_MS)),
        _ => DAY_MS,
    }
}

/// One output cycle of ours: from an RMC to the next (a second GGA also starts one).
#[derive(Debug, Default)]
pub struct OutCycle {
    pub tod: Option<i64>,
    pub date: Option<NaiveDate>,
    pub pos: Option<(f64, f64)>,
    has_gga: bool,
}

/// Our cycles in `output`: time and position from the GGA (its quality ≠ 0) or the RMC
/// (status `A`), the date from the RMC.
pub fn out_cycles(output: &str) -> Vec<OutCycle> {
    let mut out: Vec<OutCycle> = Vec::new();
    for line in output.lines() {
        let f: Vec<&str> = line.trim().split(',').collect();
        let kind = f[0].get(3..6).unwrap_or("");
        let field = |i: usize| f.get(i).copied().unwrap_or("");
        let start = kind == "RMC" || (kind == "GGA" && out.last().is_none_or(|c| c.has_gga));
        if start {
            out.push(OutCycle::default());
        }
        let Some(c) = out.last_mut() else { continue };
        match kind {
            "RMC" => {
                c.tod = c.tod.or(epochs::tod_ms(field(1)));
                c.date = epochs::rmc_date(field(9));
                if field(2) == "A" {
                    c.pos = c.pos.or(f.get(3..).and_then(epochs::position));
                }
            }
            "GGA" => {
                c.has_gga = true;
                c.tod = c.tod.or(epochs::tod_ms(field(1)));
                if !matches!(field(6), "" | "0") {
                    c.pos = f.get(2..).and_then(epochs::position).or(c.pos);
                }
            }
            _ => {}
        }
    }
    out
}

/// Our file-replay cycles against all epochs of the log: each cycle with a position is matched
/// to the epoch with that position at or after the last epoch matched (nearest in time where
/// positions repeat) and must carry its time (same 10 ms) and date exactly, unless it is the
/// gateway's repeat of a held fix (`Verdict::held`; the log's end, say).
pub fn file(log: &Log, output: &str) -> Tally {
    let epochs = &log.epochs;
    let all: Vec<&Epoch> = epochs.iter().collect();
    let period_ms = 1000 / i64::from(log.rate_hz);
    let mut t = Tally::default();
    let mut cursor = 0;
    let mut matched = BTreeSet::new();
    for c in out_cycles(output) {
        let Some(pos) = c.pos else { continue };
        t.items += 1;
        let nearest = epochs
            .iter()
            .enumerate()
            .skip(cursor)
            .filter(|(_, e)| e.has_position(pos, POS_TOL_DEG))
            .min_by_key(|(_, e)| distance_ms(e.tod_ms, c.tod));
        let ours = show(c.date, c.tod);
        let Some((j, epoch)) = nearest else {
            t.fail(format!(
                "cycle {ours} at {:.7},{:.7}: no epoch from #{cursor} on has this position",
                pos.0, pos.1
            ));
            continue;
        };
        matched.insert(j);
        let v = Verdict::new(epoch, c.tod, c.date, FILE_TIME_TOL_MS, false);
        // The next epoch takes `bytes · 10 / baud` of fake time to arrive.
        let silence = silence_ms(&all, j, |n| {
            epochs[n].bytes.len() as i64 * 10_000 / i64::from(log.baud)
        });
        if !v.ok() && v.held(period_ms, silence, FILE_TIME_TOL_MS) {
            t.items -= 1;
            t.held += 1;
            continue;
        }
        t.count(&v);
        if v.ok() {
            cursor = j;
        } else {
            t.fail(format!(
                "cycle {ours}, receiver epoch #{j} {}: {}",
                show(epoch.date, epoch.tod_ms),
                v.why()
            ));
        }
    }
    t.epochs_with_position = epochs.iter().filter(|e| !e.positions.is_empty()).count();
    t.epochs_matched = matched.len();
    t
}
