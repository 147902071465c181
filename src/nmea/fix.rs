//! Sentences of one receiver epoch → one [`GpsFix`].
//!
//! An epoch is the set of sentences sharing the time of day of its position sentences (GGA,
//! RMC, GLL, GNS); GSA/GSV/VTG/GST/ZDA join the epoch in progress. An epoch ends when a position
//! sentence brings a new time, or — once learned — as soon as its last sentence arrives: the
//! *closer* is the `(talker, kind)` that ended the previous epoch and how many times it appeared
//! in it (gpsd's cycle-end detection, extended to multi-constellation receivers that send several
//! `GNGSA` per epoch). Closing early is what keeps the gateway's latency under a millisecond.

mod apply;

use super::parse::{Body, Sentence, SentenceKind};
use crate::time::Timestamp;
use chrono::{NaiveDate, NaiveDateTime, NaiveTime};
use nmea::sentences::FixType;

/// Knots → metres per second (1 kn = 1852 m / 3600 s).
pub const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;

/// GGA quality indicator (field 6), or its equivalent from RMC/GNS mode letters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FixQuality {
    Invalid,
    Gps,
    Dgps,
    Pps,
    Rtk,
    FloatRtk,
    Estimated,
    Manual,
    Simulation,
}

impl FixQuality {
    fn from_crate(t: FixType) -> Self {
        match t {
            FixType::Invalid => Self::Invalid,
            FixType::Gps => Self::Gps,
            FixType::DGps => Self::Dgps,
            FixType::Pps => Self::Pps,
            FixType::Rtk => Self::Rtk,
            FixType::FloatRtk => Self::FloatRtk,
            FixType::Estimated => Self::Estimated,
            FixType::Manual => Self::Manual,
            FixType::Simulation => Self::Simulation,
        }
    }

    /// A position measured by the receiver from satellites (not estimated, manual or simulated).
    pub fn is_measured(self) -> bool {
        matches!(
            self,
            Self::Gps | Self::Dgps | Self::Pps | Self::Rtk | Self::FloatRtk
        )
    }

    /// Differential corrections applied (DGPS, RTK).
    pub fn is_differential(self) -> bool {
        matches!(self, Self::Dgps | Self::Rtk | Self::FloatRtk)
    }
}

/// 1σ position error reported by the receiver's GST sentence, metres.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GstSigma {
    pub lat_m: f64,
    pub lon_m: f64,
    pub alt_m: Option<f64>,
}

/// One receiver epoch, merged from all its sentences.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GpsFix {
    /// Monotonic arrival time of the epoch's last sentence.
    #[serde(skip)]
    pub t: Timestamp,
    pub time_of_day: Option<NaiveTime>,
    /// From RMC or ZDA, else carried from the last date seen (midnight roll-over handled).
    pub date: Option<NaiveDate>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub alt_msl_m: Option<f64>,
    pub geoid_sep_m: Option<f64>,
    pub quality: FixQuality,
    /// Position present and no sentence of the epoch declared it invalid.
    pub valid: bool,
    /// GSA fix dimension: 1 none, 2 = 2D, 3 = 3D.
    pub fix_dim: Option<u8>,
    pub sats_used: Option<u32>,
    pub sats_in_view: Option<u32>,
    pub hdop: Option<f64>,
    pub pdop: Option<f64>,
    pub vdop: Option<f64>,
    pub speed_mps: Option<f64>,
    pub course_deg: Option<f64>,
    pub sigma: Option<GstSigma>,
    pub used_prns: Vec<u32>,
    /// GSA and GSV sentences as received, in order, for pass-through.
    #[serde(skip)]
    pub passthrough: Vec<String>,
}

impl GpsFix {
    /// An epoch with nothing in it yet (no position, quality invalid).
    pub fn empty(t: Timestamp) -> Self {
        Self {
            t,
            time_of_day: None,
            date: None,
            lat_deg: None,
            lon_deg: None,
            alt_msl_m: None,
            geoid_sep_m: None,
            quality: FixQuality::Invalid,
            valid: false,
            fix_dim: None,
            sats_used: None,
            sats_in_view: None,
            hdop: None,
            pdop: None,
            vdop: None,
            speed_mps: None,
            course_deg: None,
            sigma: None,
            used_prns: Vec::new(),
            passthrough: Vec::new(),
        }
    }

    /// Date and time of day, when both are known.
    pub fn utc(&self) -> Option<NaiveDateTime> {
        Some(self.date?.and_time(self.time_of_day?))
    }
}

type Key = ([u8; 2], SentenceKind);

#[derive(Debug)]
struct Epoch {
    fix: GpsFix,
    /// Monotonic arrival of its first sentence.
    started: Timestamp,
    invalid: bool,
    gga_quality: Option<FixQuality>,
    other_quality: Option<FixQuality>,
    zda: Option<NaiveDateTime>,
    counts: Vec<(Key, u16)>,
    last: Option<Key>,
}

impl Epoch {
    fn new(t: Timestamp) -> Self {
        Self {
            fix: GpsFix::empty(t),
            started: t,
            invalid: false,
            gga_quality: None,
            other_quality: None,
            zda: None,
            counts: Vec::new(),
            last: None,
        }
    }

    fn count(&mut self, key: Key) -> u16 {
        if let Some(c) = self.counts.iter_mut().find(|(k, _)| *k == key) {
            c.1 += 1;
            return c.1;
        }
        self.counts.push((key, 1));
        1
    }
}

/// Counters of the accumulator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct EpochStats {
    pub epochs: u64,
    /// Position sentences that arrived after their epoch had been closed early.
    pub late_sentences: u64,
}

/// Merges sentences into epochs; see the module docs for when an epoch closes.
#[derive(Debug, Default)]
pub struct FixAccumulator {
    cur: Option<Epoch>,
    closer: Option<(Key, u16)>,
    last_emitted_tod: Option<NaiveTime>,
    last_date: Option<(NaiveDate, NaiveTime)>,
    pub stats: EpochStats,
}

fn time_of(s: &Sentence) -> Option<NaiveTime> {
    match &s.body {
        Body::Gga(d) => d.fix_time,
        Body::Rmc(d) => d.fix_time,
        Body::Gll(d) => d.fix_time,
        Body::Gns(d) => d.fix_time,
        _ => None,
    }
}

impl FixAccumulator {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sentence received at monotonic `t`; completed epochs are appended to `out`.
    pub fn push(&mut self, s: &Sentence, t: Timestamp, out: &mut Vec<GpsFix>) {
        let tod = time_of(s);
        if let (Some(tod), Some(cur)) = (tod, self.cur.as_ref()) {
            if cur.fix.time_of_day.is_some_and(|c| c != tod) {
                self.learn_closer();
                out.extend(self.complete());
            }
        }
        if self.cur.is_none() && tod.is_some() && tod == self.last_emitted_tod {
            // The epoch was closed before this sentence: the learned closer was wrong.
            self.stats.late_sentences += 1;
            self.closer = None;
            return;
        }
        if self.cur.is_none() && self.trailing_zda(s) {
            return;
        }
        let epoch = self.cur.get_or_insert_with(|| Epoch::new(t));
        epoch.fix.t = t;
        apply::apply(epoch, s);
        let key = (s.talker, s.kind);
        let n = epoch.count(key);
        let gsv_group_done = match &s.body {
            Body::Gsv(g) => g.part == g.total_parts,
            _ => true,
        };
        epoch.last = if gsv_group_done {
            Some(key)
        } else {
            epoch.last
        };
        let has_time = epoch.fix.time_of_day.is_some();
        if has_time && gsv_group_done && self.closer == Some((key, n)) {
            out.extend(self.complete());
        }
    }

    /// A ZDA with the time of the epoch just closed, after its closer (Hemisphere receivers
    /// send one every other epoch, after the VTG that ends the others): it dates that epoch and
    /// the next ones, and starts no epoch of its own (which would be an epoch without a fix).
    fn trailing_zda(&mut self, s: &Sentence) -> bool {
        let (Body::Zda(d), Some(last_tod)) = (&s.body, self.last_emitted_tod) else {
            return false;
        };
        let (Some(tod), Some(day), Some(month), Some(year)) = (d.utc_time, d.day, d.month, d.year)
        else {
            return false;
        };
        if tod != last_tod {
            return false;
        }
        if let Some(date) =
            NaiveDate::from_ymd_opt(i32::from(year), u32::from(month), u32::from(day))
        {
            self.last_date = Some((date, last_tod));
        }
        true
    }

    /// Ends the epoch in progress (end of stream, or the receiver went quiet).
    pub fn flush(&mut self) -> Option<GpsFix> {
        self.complete()
    }

    /// The epoch in progress ends a receiver cycle: remember its last sentence and count.
    fn learn_closer(&mut self) {
        if let Some(cur) = &self.cur {
            self.closer = cur
                .last
                .and_then(|k| cur.counts.iter().find(|(c, _)| *c == k).copied());
        }
    }

    /// Ends the epoch in progress if its last sentence is older than `idle_ns` at `t`.
    pub fn flush_if_idle(&mut self, t: Timestamp, idle_ns: i64) -> Option<GpsFix> {
        let stale = self
            .cur
            .as_ref()
            .is_some_and(|e| t.since_ns(e.fix.t) > idle_ns);
        if stale {
            // Silence after the last sentence marks the end of the receiver's cycle too.
            self.learn_closer();
            self.complete()
        } else {
            None
        }
    }

    /// When the epoch in progress began to arrive, if it has a time of day (a position
    /// sentence): its fix is on the way, closed at its last sentence or after the idle time.
    pub fn arriving_since(&self) -> Option<Timestamp> {
        self.cur
            .as_ref()
            .filter(|e| e.fix.time_of_day.is_some())
            .map(|e| e.started)
    }

    /// The epoch in progress as [`Self::flush`] would return it now (quality, validity and date
    /// resolved) without ending it; `None` between epochs. Clones: for tests and diagnostics.
    pub fn peek(&self) -> Option<GpsFix> {
        let e = self.cur.as_ref()?;
        let mut fix = e.fix.clone();
        self.resolve(e, &mut fix);
        Some(fix)
    }

    /// Derives the epoch-level fields of `fix` (the fix of epoch `e`).
    fn resolve(&self, e: &Epoch, fix: &mut GpsFix) {
        fix.quality = e
            .gga_quality
            .or(e.other_quality)
            .unwrap_or(FixQuality::Invalid);
        fix.valid = !e.invalid
            && fix.lat_deg.is_some()
            && fix.lon_deg.is_some()
            && fix.quality != FixQuality::Invalid;
        if fix.sats_used.is_none() && !fix.used_prns.is_empty() {
            fix.sats_used = Some(fix.used_prns.len() as u32);
        }
        if let Some(tod) = fix.time_of_day {
            fix.date = fix
                .date
                .or_else(|| e.zda.map(|z| nearest_date(z, tod)))
                .or_else(|| {
                    let (d, last_tod) = self.last_date?;
                    Some(crate::time::carry_date(d, last_tod, tod))
                });
        }
    }

    fn complete(&mut self) -> Option<GpsFix> {
        let mut e = self.cur.take()?;
        let t = e.fix.t;
        let mut fix = std::mem::replace(&mut e.fix, GpsFix::empty(t));
        self.resolve(&e, &mut fix);
        if let Some(tod) = fix.time_of_day {
            if let Some(d) = fix.date {
                self.last_date = Some((d, tod));
            }
            self.last_emitted_tod = Some(tod);
        }
        self.stats.epochs += 1;
        Some(fix)
    }
}

/// The date `d ∈ {D−1, D, D+1}` (D = ZDA's date) that puts `tod` closest to ZDA's time.
fn nearest_date(zda: NaiveDateTime, tod: NaiveTime) -> NaiveDate {
    let d = zda.date();
    [d.pred_opt(), Some(d), d.succ_opt()]
        .into_iter()
        .flatten()
        .min_by_key(|c| (c.and_time(tod) - zda).num_milliseconds().abs())
        .unwrap_or(d)
}

#[cfg(test)]
mod tests;
