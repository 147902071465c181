//! A drive's GPS receiver log (a dataset's `gps.nmea`), decoded from its bytes into fixes on
//! dataset time (reading the file is the dataset reader's: `sensors::dataset`).
//!
//! Dataset time of a fix: `t = UTC − utc_start`. A fix with a time of day but no date (GGA-only
//! logs) takes the date among `utc_start`'s day and its neighbours that puts it nearest the
//! previous fix (nearest `utc_start` for the first one); a fix without any time is dropped and
//! counted in [`GpsLog::untimed`].

use crate::nmea::{EpochDecoder, GpsFix, NmeaStats};
use crate::time::Timestamp;
use chrono::{Duration, NaiveDateTime};

/// A receiver epoch on dataset time; `fix.t` holds the same time as a [`Timestamp`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TimedFix {
    pub t_s: f64,
    pub fix: GpsFix,
}

/// All epochs of a log, in log order.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsLog {
    pub fixes: Vec<TimedFix>,
    /// Decoder counters (bad lines are counted and skipped, never fatal).
    pub stats: NmeaStats,
    /// UTC of dataset time 0.
    pub utc_start: NaiveDateTime,
    /// Epochs dropped for carrying no time of day.
    pub untimed: u64,
}

/// Gap between valid fixes that counts as an outage, as a multiple of their median spacing.
pub const OUTAGE_GAP_FACTOR: f64 = 2.5;

impl GpsLog {
    /// Decodes raw NMEA bytes (checksums required; bad lines counted in [`GpsLog::stats`]).
    pub fn decode(bytes: &[u8], utc_start: NaiveDateTime) -> Self {
        let (raw, decoded, _) = EpochDecoder::decode_all(bytes, false);
        let mut fixes: Vec<TimedFix> = Vec::with_capacity(raw.len());
        let mut untimed = 0;
        for mut fix in raw {
            let prev = fixes.last().map_or(0.0, |f| f.t_s);
            let Some(t_s) = dataset_time_s(&fix, utc_start, prev) else {
                untimed += 1;
                continue;
            };
            fix.t = Timestamp::from_secs_f64(t_s);
            fixes.push(TimedFix { t_s, fix });
        }
        let stats = NmeaStats {
            fixes: fixes.iter().filter(|f| f.fix.valid).count() as u64,
            ..decoded
        };
        Self {
            fixes,
            stats,
            utc_start,
            untimed,
        }
    }

    /// Valid fixes (position present, quality not invalid).
    pub fn valid_fixes(&self) -> impl Iterator<Item = &TimedFix> {
        self.fixes.iter().filter(|f| f.fix.valid)
    }

    /// Spans `(t_start_s, t_end_s)` without a valid fix: between two consecutive valid fixes
    /// with an invalid epoch between them or more than [`OUTAGE_GAP_FACTOR`] × the median
    /// valid-fix spacing apart; before the first and after the last valid fix when invalid
    /// epochs lie there. An outage starts at the last valid fix (the last time the position was
    /// known) and ends at the next one.
    pub fn outages_s(&self) -> Vec<(f64, f64)> {
        let mut epochs: Vec<(f64, bool)> =
            self.fixes.iter().map(|f| (f.t_s, f.fix.valid)).collect();
        epochs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (Some(first), Some(last)) = (epochs.first(), epochs.last()) else {
            return Vec::new();
        };
        let (t_first, t_last) = (first.0, last.0);
        let valid: Vec<f64> = epochs.iter().filter(|e| e.1).map(|e| e.0).collect();
        if valid.is_empty() {
            return vec![(t_first, t_last)];
        }
        let mut spacing: Vec<f64> = valid.windows(2).map(|w| w[1] - w[0]).collect();
        spacing.sort_by(f64::total_cmp);
        let gap_s = spacing
            .get(spacing.len() / 2)
            .map_or(f64::INFINITY, |m| m * OUTAGE_GAP_FACTOR);
        let invalid_between = |a: f64, b: f64| epochs.iter().any(|e| !e.1 && e.0 > a && e.0 < b);
        let mut out = Vec::new();
        let (v0, vn) = (valid[0], valid[valid.len() - 1]);
        if epochs.iter().any(|e| !e.1 && e.0 < v0) {
            out.push((t_first, v0));
        }
        for w in valid.windows(2) {
            if w[1] - w[0] > gap_s || invalid_between(w[0], w[1]) {
                out.push((w[0], w[1]));
            }
        }
        if epochs.iter().any(|e| !e.1 && e.0 > vn) {
            out.push((vn, t_last));
        }
        out
    }
}

/// `UTC − utc_start` in seconds (see the module docs for date-less fixes).
fn dataset_time_s(fix: &GpsFix, utc_start: NaiveDateTime, prev_s: f64) -> Option<f64> {
    let secs = |utc: NaiveDateTime| {
        let d = utc - utc_start;
        d.num_nanoseconds()
            .map(|ns| ns as f64 / 1e9)
            .unwrap_or(d.num_milliseconds() as f64 * 1e-3)
    };
    if let Some(utc) = fix.utc() {
        return Some(secs(utc));
    }
    let tod = fix.time_of_day?;
    let day = utc_start.date();
    [day - Duration::days(1), day, day + Duration::days(1)]
        .into_iter()
        .map(|d| secs(d.and_time(tod)))
        .min_by(|a, b| (a - prev_s).abs().total_cmp(&(b - prev_s).abs()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmea::{EmitConfig, FixKind, NmeaVersion, OutputFix, SentenceSet, Talker};
    use chrono::NaiveDate;

    fn start() -> NaiveDateTime {
        NaiveDate::from_ymd_opt(2024, 5, 14)
            .and_then(|d| d.and_hms_opt(10, 0, 0))
            .expect("valid date")
    }

    /// One GGA+RMC cycle per second; `valid(k)` decides whether epoch k has a fix.
    fn log(n: usize, valid: impl Fn(usize) -> bool, rmc: bool) -> Vec<u8> {
        let cfg = EmitConfig {
            talker: Talker::GP,
            version: NmeaVersion::V23,
            sentences: SentenceSet {
                gga: true,
                rmc,
                ..SentenceSet::default()
            },
            compat_estimated: false,
        };
        let mut out = Vec::new();
        for k in 0..n {
            let f = OutputFix {
                utc: Some(start() + Duration::seconds(k as i64)),
                kind: if valid(k) {
                    FixKind::Gps
                } else {
                    FixKind::None
                },
                differential: false,
                lat_deg: 40.0 + k as f64 * 1e-5,
                lon_deg: -3.0,
                alt_msl_m: Some(600.0),
                geoid_sep_m: Some(50.0),
                sats_used: Some(8),
                hdop: Some(1.0),
                pdop: None,
                vdop: None,
                used_prns: vec![],
                speed_mps: Some(1.0),
                course_deg: Some(0.0),
                sigma: None,
            };
            cfg.emit_cycle(&f, &[], &mut out);
        }
        out.concat().into_bytes()
    }

    #[test]
    fn fixes_land_on_dataset_time_with_and_without_a_date() {
        for rmc in [true, false] {
            let g = GpsLog::decode(
                &log(5, |_| true, rmc),
                start() + Duration::milliseconds(500),
            );
            let t: Vec<f64> = g.fixes.iter().map(|f| f.t_s).collect();
            assert_eq!(t, vec![-0.5, 0.5, 1.5, 2.5, 3.5], "rmc {rmc}");
            assert_eq!(g.stats.fixes, 5);
            assert_eq!(g.fixes[2].fix.t, Timestamp::from_ms(1500));
        }
    }

    #[test]
    fn outages_span_from_last_valid_to_next_valid_fix() {
        let g = GpsLog::decode(&log(12, |k| !(3..6).contains(&k) && k < 10, true), start());
        assert_eq!(g.outages_s(), vec![(2.0, 6.0), (9.0, 11.0)]);
        // A silent gap (no sentences at all) longer than 2.5 median spacings is an outage too.
        let mut bytes = log(3, |_| true, true);
        let later = GpsLog::decode(&log(10, |_| true, true), start());
        assert_eq!(later.outages_s(), vec![]);
        let tail = log(10, |_| true, true);
        let text = String::from_utf8(tail).expect("ascii");
        let keep: String = text.lines().skip(2 * 6).map(|l| format!("{l}\n")).collect();
        bytes.extend_from_slice(keep.as_bytes());
        let g = GpsLog::decode(&bytes, start());
        assert_eq!(g.outages_s(), vec![(2.0, 6.0)]);
    }
}
