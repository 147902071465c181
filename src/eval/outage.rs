//! GPS outages and the error inside each, against the distance travelled since it began.
//!
//! Outages come from two places, merged where they overlap: spans where the dataset's GPS log
//! has no valid fix ([`GpsLog::outages_s`](crate::drive::GpsLog::outages_s)), and
//! spans of consecutive run rows whose source is `vision` or `none` (from the last row before
//! them to the first row after them, both clipped to the run).

use super::metrics::Matched;
use crate::drive::{GroundTruth, TrajectoryRow};

/// Below this ground-truth distance an outage's error is not expressed as a % of distance.
pub const MIN_OUTAGE_DISTANCE_M: f64 = 1.0;

/// One matched sample inside an outage.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OutageSample {
    pub t_s: f64,
    /// Ground-truth path length since the outage began, metres.
    pub since_start_m: f64,
    pub error_m: f64,
}

/// One outage and the error of the run inside it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outage {
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// Ground-truth path length over the outage, metres.
    pub distance_m: f64,
    pub samples: Vec<OutageSample>,
    /// Largest error inside; `None` without a matched sample.
    pub max_error_m: Option<f64>,
    /// `max_error_m / distance_m · 100`; `None` under [`MIN_OUTAGE_DISTANCE_M`].
    pub max_error_pct: Option<f64>,
    /// Error of the last sample before the outage ends (the tunnel exit: the last position
    /// carried without GPS); `None` without one.
    pub exit_error_m: Option<f64>,
}

impl Outage {
    pub fn duration_s(&self) -> f64 {
        self.t_end_s - self.t_start_s
    }
}

/// Spans of rows with source `vision`/`none`: from the row before to the row after each run of them.
pub fn run_outages_s(rows: &[TrajectoryRow]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < rows.len() {
        if !rows[k].source.is_outage() {
            k += 1;
            continue;
        }
        let first = k;
        while k < rows.len() && rows[k].source.is_outage() {
            k += 1;
        }
        let t0 = rows[first.saturating_sub(1)].t_s;
        let t1 = rows[k.min(rows.len() - 1)].t_s;
        if t1 > t0 {
            out.push((t0, t1));
        }
    }
    out
}

/// Union of intervals, sorted by start; touching or overlapping ones merge.
pub fn merge_spans(mut spans: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    spans.retain(|s| s.1 > s.0);
    spans.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(spans.len());
    for s in spans {
        match out.last_mut() {
            Some(last) if s.0 <= last.1 => last.1 = last.1.max(s.1),
            _ => out.push(s),
        }
    }
    out
}

/// Error of the matched samples with `t_start ≤ t ≤ t_end` against ground-truth distance since
/// `t_start` (the span is clipped to the ground truth's time span for the distances).
pub fn outage_errors(spans: &[(f64, f64)], matched: &[Matched], gt: &GroundTruth) -> Vec<Outage> {
    let Some((g0, g1)) = gt.t_range_s() else {
        return Vec::new();
    };
    let dist = |t: f64| gt.distance_at(t.clamp(g0, g1)).unwrap_or(0.0);
    spans
        .iter()
        .map(|&(t_start_s, t_end_s)| {
            let d0 = dist(t_start_s);
            let samples: Vec<OutageSample> = matched
                .iter()
                .filter(|m| m.t_s >= t_start_s && m.t_s <= t_end_s)
                .map(|m| OutageSample {
                    t_s: m.t_s,
                    since_start_m: m.dist_m - d0,
                    error_m: m.error_m(),
                })
                .collect();
            let distance_m = dist(t_end_s) - d0;
            let max_error_m = samples.iter().map(|s| s.error_m).reduce(f64::max);
            let exit_error_m = samples
                .iter()
                .rev()
                .find(|s| s.t_s < t_end_s)
                .map(|s| s.error_m);
            let max_error_pct = max_error_m
                .filter(|_| distance_m >= MIN_OUTAGE_DISTANCE_M)
                .map(|e| e / distance_m * 100.0);
            Outage {
                t_start_s,
                t_end_s,
                distance_m,
                samples,
                max_error_m,
                max_error_pct,
                exit_error_m,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::Source;

    fn row(t_s: f64, source: Source) -> TrajectoryRow {
        TrajectoryRow {
            t_s,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            east_m: 0.0,
            north_m: 0.0,
            sigma_e_m: f64::NAN,
            sigma_n_m: f64::NAN,
            source,
        }
    }

    #[test]
    fn run_side_outages_reach_from_the_row_before_to_the_row_after() {
        use Source::*;
        let src = [Gps, Fused, Vision, Vision, Fused, None, Gps, Vision];
        let rows: Vec<TrajectoryRow> = src
            .iter()
            .enumerate()
            .map(|(k, s)| row(k as f64, *s))
            .collect();
        assert_eq!(
            run_outages_s(&rows),
            vec![(1.0, 4.0), (4.0, 6.0), (6.0, 7.0)]
        );
        assert_eq!(merge_spans(run_outages_s(&rows)), vec![(1.0, 7.0)]);
        let all_vision: Vec<TrajectoryRow> = (0..3).map(|k| row(f64::from(k), Vision)).collect();
        assert_eq!(run_outages_s(&all_vision), vec![(0.0, 2.0)]);
    }

    #[test]
    fn merge_keeps_disjoint_spans_apart() {
        assert_eq!(
            merge_spans(vec![(5.0, 6.0), (0.0, 2.0), (1.0, 3.0), (4.0, 4.0)]),
            vec![(0.0, 3.0), (5.0, 6.0)]
        );
    }
}
