//! Trajectory error figures: time matching, SE(2) alignment, error statistics, KITTI-style drift.
//! Pure functions on horizontal positions `[east_m, north_m]`.

use crate::drive::{GroundTruth, Source, TrajectoryRow};

/// A run row matched to the ground truth at the same time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matched {
    pub t_s: f64,
    /// The run's position (after alignment, once [`Se2::apply_all`] has run).
    pub est: [f64; 2],
    /// Ground truth at `t_s`, linear in time between its samples.
    pub gt: [f64; 2],
    /// Ground-truth horizontal path length from its start to `t_s`, metres.
    pub dist_m: f64,
    pub source: Source,
}

impl Matched {
    /// Horizontal error `‖est − gt‖`, metres.
    pub fn error_m(&self) -> f64 {
        (self.est[0] - self.gt[0]).hypot(self.est[1] - self.gt[1])
    }
}

/// Matches each row with a position and a time inside the ground truth's span, sorted by time;
/// also returns how many rows were left out (no position, or outside the span).
pub fn match_rows(gt: &GroundTruth, rows: &[TrajectoryRow]) -> (Vec<Matched>, usize) {
    let mut out = Vec::with_capacity(rows.len());
    for r in rows.iter().filter(|r| r.has_position()) {
        if let (Some(g), Some(dist_m)) = (gt.position_at(r.t_s), gt.distance_at(r.t_s)) {
            out.push(Matched {
                t_s: r.t_s,
                est: [r.east_m, r.north_m],
                gt: g,
                dist_m,
                source: r.source,
            });
        }
    }
    out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let left_out = rows.len() - out.len();
    (out, left_out)
}

/// A rigid planar motion `p ↦ R(θ)·p + t`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Se2 {
    pub theta_rad: f64,
    pub t_m: [f64; 2],
}

impl Se2 {
    pub const IDENTITY: Se2 = Se2 {
        theta_rad: 0.0,
        t_m: [0.0, 0.0],
    };

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta_rad.sin_cos();
        [
            c * p[0] - s * p[1] + self.t_m[0],
            s * p[0] + c * p[1] + self.t_m[1],
        ]
    }

    /// Moves every estimate by this motion.
    pub fn apply_all(&self, matched: &mut [Matched]) {
        for m in matched {
            m.est = self.apply(m.est);
        }
    }
}

/// The rigid motion minimising `Σ‖R·est_i + t − gt_i‖²` (Horn 1987 / Umeyama 1991 without
/// scale, closed form in 2D): with centroids `μ_e`, `μ_g` and centred `a_i = est_i − μ_e`,
/// `b_i = gt_i − μ_g`, `θ = atan2(Σ a_i × b_i, Σ a_i · b_i)` and `t = μ_g − R(θ)·μ_e`.
/// Identity for fewer than two pairs.
pub fn align_se2(matched: &[Matched]) -> Se2 {
    if matched.len() < 2 {
        return Se2::IDENTITY;
    }
    let n = matched.len() as f64;
    let mean = |f: &dyn Fn(&Matched) -> [f64; 2]| {
        let s = matched
            .iter()
            .map(f)
            .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [s[0] / n, s[1] / n]
    };
    let (me, mg) = (mean(&|m| m.est), mean(&|m| m.gt));
    let (mut cross, mut dot) = (0.0, 0.0);
    for m in matched {
        let a = [m.est[0] - me[0], m.est[1] - me[1]];
        let b = [m.gt[0] - mg[0], m.gt[1] - mg[1]];
        cross += a[0] * b[1] - a[1] * b[0];
        dot += a[0] * b[0] + a[1] * b[1];
    }
    let theta_rad = cross.atan2(dot);
    let r = Se2 {
        theta_rad,
        t_m: [0.0, 0.0],
    }
    .apply(me);
    Se2 {
        theta_rad,
        t_m: [mg[0] - r[0], mg[1] - r[1]],
    }
}

/// Mean, median, max and RMS of a set of errors.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorStats {
    pub mean: f64,
    pub median: f64,
    pub max: f64,
    /// `sqrt(Σ e² / n)`: the ATE when the errors are position errors.
    pub rms: f64,
}

/// Statistics of `values` (NaN ignored); `None` when empty.
pub fn error_stats(values: &[f64]) -> Option<ErrorStats> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    Some(ErrorStats {
        mean: v.iter().sum::<f64>() / n,
        median: median_sorted(&v),
        max: v[v.len() - 1],
        rms: (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
    })
}

/// Median of sorted values (mean of the two middle ones for an even count); NaN when empty.
pub fn median_sorted(v: &[f64]) -> f64 {
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Nearest-rank percentile of sorted values: `v[⌈p/100 · n⌉ − 1]`; NaN when empty.
pub fn percentile_sorted(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// Segment lengths of the KITTI odometry benchmark, metres.
pub const DRIFT_LENGTHS_M: [f64; 8] = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0];
/// Spacing of segment starts, seconds (KITTI: every 10th frame at 10 Hz).
pub const DRIFT_START_SPACING_S: f64 = 1.0;

/// Drift over segments of one length.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DriftLength {
    pub length_m: f64,
    pub segments: usize,
    /// Mean relative position error, % of segment length.
    pub mean_pct: f64,
}

/// KITTI-style drift. For each start `i` (starts ≥ [`DRIFT_START_SPACING_S`] apart) and length
/// `L`, the end `j` is the first sample with `d_j − d_i ≥ L` (`d`: ground-truth path length) and
/// `e = ‖(est_j − est_i) − (gt_j − gt_i)‖ / (d_j − d_i) · 100 %`.
///
/// Differences from KITTI's devkit (decided here): `trajectory.csv` carries no heading, so the
/// displacements are compared in the world frame instead of the start pose's frame (heading error
/// accumulated before a segment counts too), and the error is divided by the segment's actual
/// length `d_j − d_i ≥ L` rather than `L` (at 1 Hz runs the two differ by a second of travel).
/// Lengths with no segment are left out.
pub fn drift(matched: &[Matched]) -> Vec<DriftLength> {
    let mut starts = Vec::new();
    let mut last_start = f64::NEG_INFINITY;
    for (i, m) in matched.iter().enumerate() {
        if m.t_s >= last_start + DRIFT_START_SPACING_S {
            starts.push(i);
            last_start = m.t_s;
        }
    }
    let mut out = Vec::new();
    for length_m in DRIFT_LENGTHS_M {
        let mut sum = 0.0;
        let mut segments = 0usize;
        for &i in &starts {
            let a = &matched[i];
            let target = a.dist_m + length_m;
            let j = i + matched[i..].partition_point(|m| m.dist_m < target);
            let Some(b) = matched.get(j) else { continue };
            let d = b.dist_m - a.dist_m;
            let de = [
                (b.est[0] - a.est[0]) - (b.gt[0] - a.gt[0]),
                (b.est[1] - a.est[1]) - (b.gt[1] - a.gt[1]),
            ];
            sum += de[0].hypot(de[1]) / d * 100.0;
            segments += 1;
        }
        if segments > 0 {
            out.push(DriftLength {
                length_m,
                segments,
                mean_pct: sum / segments as f64,
            });
        }
    }
    out
}

/// KITTI's headline drift: the mean over every segment of every length, %.
pub fn drift_mean_pct(by_length: &[DriftLength]) -> Option<f64> {
    let n: usize = by_length.iter().map(|d| d.segments).sum();
    (n > 0).then(|| {
        by_length
            .iter()
            .map(|d| d.mean_pct * d.segments as f64)
            .sum::<f64>()
            / n as f64
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(t_s: f64, est: [f64; 2], gt: [f64; 2], dist_m: f64) -> Matched {
        Matched {
            t_s,
            est,
            gt,
            dist_m,
            source: Source::Vision,
        }
    }

    #[test]
    fn alignment_recovers_a_rigid_motion() {
        let truth = Se2 {
            theta_rad: 0.7,
            t_m: [5.0, -2.0],
        };
        let pts = [[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [3.0, 8.0]];
        let matched: Vec<Matched> = pts
            .iter()
            .map(|&p| m(0.0, p, truth.apply(p), 0.0))
            .collect();
        let got = align_se2(&matched);
        assert!(
            (got.theta_rad - 0.7).abs() < 1e-12 && (got.t_m[0] - 5.0).abs() < 1e-12,
            "{got:?}"
        );
        assert!((got.t_m[1] + 2.0).abs() < 1e-12);
    }

    #[test]
    fn statistics_and_percentiles() {
        let s = error_stats(&[3.0, 1.0, 4.0, 2.0]).expect("non-empty");
        assert_eq!((s.mean, s.median, s.max), (2.5, 2.5, 4.0));
        assert!((s.rms - 7.5f64.sqrt()).abs() < 1e-12);
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(percentile_sorted(&v, 99.0), 198.0);
        assert_eq!(percentile_sorted(&v[..10], 99.0), 10.0);
        assert!(error_stats(&[]).is_none());
    }

    #[test]
    fn drift_of_a_scaled_straight_line_is_the_scale_error() {
        // 1 m/s for 400 s along east; the estimate is 3 % long.
        let matched: Vec<Matched> = (0..=400)
            .map(|k| {
                let x = f64::from(k);
                m(x, [1.03 * x, 0.0], [x, 0.0], x)
            })
            .collect();
        let d = drift(&matched);
        assert_eq!(
            d.iter().map(|d| d.length_m).collect::<Vec<_>>(),
            vec![100.0, 200.0, 300.0, 400.0]
        );
        assert_eq!(d[0].segments, 301);
        for l in &d {
            assert!((l.mean_pct - 3.0).abs() < 1e-9, "{l:?}");
        }
        assert!((drift_mean_pct(&d).expect("segments") - 3.0).abs() < 1e-9);
    }
}
