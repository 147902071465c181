//! The evaluation: figures from ground truth + run ([`evaluate`], pure), and `navgate eval`'s
//! files ([`run_eval`]): `report.md`, `trajectory.svg`, `outage_errors.csv`, `eval.json`. The
//! dataset comes in already read ([`DatasetTruth`]); `navgate eval` opens it.
//!
//! Alignment rule: a run with any `gps` or `fused` row is scored as it is (its frame is the
//! dataset's, fixed by GPS); a run without one (vision-only) is first moved by the SE(2) motion
//! that best fits it to the ground truth ([`align_se2`]), and every figure — errors, ATE, drift,
//! outages — is computed on the aligned positions. `ate_unaligned_m` is always reported.

use super::csv::{read_timing_csv, read_trajectory_csv};
use super::metrics::{
    align_se2, drift, drift_mean_pct, error_stats, match_rows, median_sorted, percentile_sorted,
};
use super::metrics::{DriftLength, ErrorStats, Matched, Se2};
use super::outage::{merge_spans, outage_errors, run_outages_s, Outage};
use super::plot::{trajectory_svg, PlotInput};
use super::{trajectory_dead_reckoning, trajectory_from_gps_log, EvalError, TimingRow};
use crate::drive::{GpsLog, GroundTruth, TrajectoryRow};
use crate::geo::LocalTangentPlane;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Per-frame processing time, from `timing.csv`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TimingStats {
    pub frames: usize,
    pub median_ms: f64,
    /// Nearest-rank 99th percentile.
    pub p99_ms: f64,
    pub max_ms: f64,
}

/// Every figure of one evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalReport {
    /// Run rows matched to the ground truth (positions aligned when [`EvalReport::aligned`]).
    pub matched: Vec<Matched>,
    /// Rows without a position or outside the ground truth's time span.
    pub left_out: usize,
    pub aligned: bool,
    /// The motion applied to the run (identity when not aligned).
    pub alignment: Se2,
    pub errors: ErrorStats,
    pub ate_unaligned_m: f64,
    pub drift: Vec<DriftLength>,
    pub drift_pct: Option<f64>,
    pub outages: Vec<Outage>,
    pub timing: Option<TimingStats>,
    /// The errors at the receiver's valid fix epochs only (the rows within
    /// [`FIX_EPOCH_TOLERANCE_S`] of one): what raw GPS is scored on, so the two compare
    /// like for like; `None` without a GPS log or such rows.
    pub at_fix_epochs: Option<(ErrorStats, usize)>,
}

/// A row is at a fix epoch when this close to it, seconds (under half a 30 Hz frame).
pub const FIX_EPOCH_TOLERANCE_S: f64 = 0.015;

/// Figures of `rows` against `gt`; outages also from `gps_log`. `None` when no row with a
/// position lies inside the ground truth's time span.
pub fn evaluate(
    gt: &GroundTruth,
    gps_log: Option<&GpsLog>,
    rows: &[TrajectoryRow],
    timing: Option<&[TimingRow]>,
) -> Option<EvalReport> {
    let (mut matched, left_out) = match_rows(gt, rows);
    let unaligned: Vec<f64> = matched.iter().map(Matched::error_m).collect();
    let ate_unaligned_m = error_stats(&unaligned)?.rms;
    let aligned = !rows.iter().any(|r| r.source.uses_gps());
    let alignment = if aligned {
        align_se2(&matched)
    } else {
        Se2::IDENTITY
    };
    alignment.apply_all(&mut matched);
    let errors = error_stats(&matched.iter().map(Matched::error_m).collect::<Vec<_>>())?;
    let drift = drift(&matched);
    let mut spans = run_outages_s(rows);
    if let Some(log) = gps_log {
        spans.extend(log.outages_s());
    }
    let outages = outage_errors(&merge_spans(spans), &matched, gt);
    let timing = timing.and_then(timing_stats);
    let at_fix_epochs = gps_log.and_then(|log| {
        let mut epochs: Vec<f64> = log
            .fixes
            .iter()
            .filter(|f| f.fix.valid && f.fix.lat_deg.is_some())
            .map(|f| f.t_s)
            .collect();
        epochs.sort_by(f64::total_cmp);
        let near = |t: f64| {
            let k = epochs.partition_point(|e| *e < t);
            [k.checked_sub(1), Some(k)]
                .into_iter()
                .flatten()
                .filter_map(|i| epochs.get(i))
                .any(|e| (e - t).abs() <= FIX_EPOCH_TOLERANCE_S)
        };
        let errors: Vec<f64> = matched
            .iter()
            .filter(|m| near(m.t_s))
            .map(Matched::error_m)
            .collect();
        error_stats(&errors).map(|s| (s, errors.len()))
    });
    Some(EvalReport {
        drift_pct: drift_mean_pct(&drift),
        matched,
        left_out,
        aligned,
        alignment,
        errors,
        ate_unaligned_m,
        drift,
        outages,
        timing,
        at_fix_epochs,
    })
}

/// Median, p99 and max of `total_ms`; `None` without rows.
pub fn timing_stats(rows: &[TimingRow]) -> Option<TimingStats> {
    let mut v: Vec<f64> = rows
        .iter()
        .map(|r| r.total_ms)
        .filter(|v| v.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    let max_ms = *v.last()?;
    Some(TimingStats {
        frames: v.len(),
        median_ms: median_sorted(&v),
        p99_ms: percentile_sorted(&v, 99.0),
        max_ms,
    })
}

impl EvalReport {
    /// Largest error inside any outage.
    pub fn outage_error_max_m(&self) -> Option<f64> {
        self.outages
            .iter()
            .filter_map(|o| o.max_error_m)
            .reduce(f64::max)
    }

    /// Largest per-outage `max error / distance · 100`.
    pub fn outage_error_pct_max(&self) -> Option<f64> {
        self.outages
            .iter()
            .filter_map(|o| o.max_error_pct)
            .reduce(f64::max)
    }

    /// The JSON object `navgate eval` prints last (null where a figure does not apply).
    pub fn to_json(&self) -> serde_json::Value {
        let drift_100 = self
            .drift
            .iter()
            .find(|d| d.length_m == 100.0)
            .map(|d| d.mean_pct);
        serde_json::json!({
            "frames": self.matched.len(),
            "left_out_rows": self.left_out,
            "aligned": self.aligned,
            "align_theta_rad": self.alignment.theta_rad,
            "mean_error_m": self.errors.mean,
            "mean_error_at_fixes_m": self.at_fix_epochs.map(|e| e.0.mean),
            "fix_epochs": self.at_fix_epochs.map(|e| e.1),
            "median_error_m": self.errors.median,
            "max_error_m": self.errors.max,
            "ate_m": self.errors.rms,
            "ate_unaligned_m": self.ate_unaligned_m,
            "drift_pct": self.drift_pct,
            "drift_100m_pct": drift_100,
            "outages": self.outages.len(),
            "outage_error_max_m": self.outage_error_max_m(),
            "outage_error_pct_max": self.outage_error_pct_max(),
            "outage_exit_errors_m": self.outages.iter().map(|o| o.exit_error_m).collect::<Vec<_>>(),
            // Each outage with its length, so that an exit can be judged against the distance
            // carried (the fusion suite's criterion: ≤ 1 % of the distance + 2 m).
            "outage_list": self.outages.iter().map(|o| serde_json::json!({
                "t_start_s": o.t_start_s,
                "t_end_s": o.t_end_s,
                "distance_m": o.distance_m,
                "max_error_m": o.max_error_m,
                "exit_error_m": o.exit_error_m,
            })).collect::<Vec<_>>(),
            "median_frame_ms": self.timing.map(|t| t.median_ms),
            "p99_frame_ms": self.timing.map(|t| t.p99_ms),
        })
    }
}

/// Splits positions into polylines at rows without one.
fn polylines(points: impl Iterator<Item = Option<[f64; 2]>>) -> Vec<Vec<[f64; 2]>> {
    let mut out: Vec<Vec<[f64; 2]>> = vec![Vec::new()];
    for p in points {
        match (p, out.last_mut()) {
            (Some(p), Some(cur)) => cur.push(p),
            (None, Some(cur)) if !cur.is_empty() => out.push(Vec::new()),
            _ => {}
        }
    }
    out.retain(|l| !l.is_empty());
    out
}

/// What `navgate eval` scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunInput<'a> {
    /// A run folder: `trajectory.csv` and optionally `timing.csv`.
    Dir(&'a Path),
    /// A baseline computed from the dataset itself.
    Baseline(Baseline),
}

/// Reference trajectories computed from a dataset's own recordings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Baseline {
    /// The receiver's fixes as received (`gps.nmea` through [`trajectory_from_gps_log`]).
    RawGps,
    /// The fixes with constant speed and heading through every gap, as a navigator alone does
    /// ([`super::dead_reckoning`]).
    DeadReckoning,
}

impl Baseline {
    pub fn as_str(self) -> &'static str {
        match self {
            Baseline::RawGps => "raw-gps",
            Baseline::DeadReckoning => "dead-reckoning",
        }
    }
}

/// The dataset a run is scored against, already read: its folder (named in the report, and
/// home of the baselines' reports), its ground truth and its GPS log.
#[derive(Debug, Clone, Copy)]
pub struct DatasetTruth<'a> {
    pub path: &'a Path,
    pub ground_truth: &'a GroundTruth,
    pub gps_log: Option<&'a GpsLog>,
}

/// `navgate eval` once the dataset is read: reads the run (for [`RunInput::Dir`]), evaluates,
/// and writes `report.md`, `trajectory.svg`, `outage_errors.csv` and `eval.json` into
/// `report_dir` (default: the run folder; for a baseline `DATASET/eval-<baseline>`).
pub fn run_eval(
    truth: DatasetTruth<'_>,
    input: RunInput<'_>,
    report_dir: Option<&Path>,
) -> Result<(EvalReport, PathBuf), EvalError> {
    let DatasetTruth {
        path: dataset,
        ground_truth: gt,
        gps_log,
    } = truth;
    let ltp = gt.origin().and_then(|o| LocalTangentPlane::new(o).ok());
    let (rows, timing, traj_path, run_label, default_out) = match input {
        RunInput::Dir(run_dir) => {
            let traj_path = run_dir.join("trajectory.csv");
            let rows = read_trajectory_csv(&traj_path)?;
            let timing_path = run_dir.join("timing.csv");
            let timing = if timing_path.is_file() {
                Some(read_timing_csv(&timing_path)?)
            } else {
                None
            };
            let label = run_dir.display().to_string();
            (rows, timing, traj_path, label, run_dir.to_path_buf())
        }
        RunInput::Baseline(b) => {
            let gps_path = dataset.join("gps.nmea");
            let rows = match (gps_log, ltp.as_ref()) {
                (Some(log), Some(ltp)) => match b {
                    Baseline::RawGps => trajectory_from_gps_log(log, ltp),
                    Baseline::DeadReckoning => trajectory_dead_reckoning(log, ltp),
                },
                _ => {
                    return Err(EvalError::NoBaseline {
                        path: dataset.to_path_buf(),
                        baseline: b.as_str(),
                        detail: "needs a GPS log and a geodetic origin".into(),
                    })
                }
            };
            let label = format!("baseline {}", b.as_str());
            let out = dataset.join(format!("eval-{}", b.as_str()));
            (rows, None, gps_path, label, out)
        }
    };
    let (t0_s, t1_s) = gt.t_range_s().unwrap_or((f64::NAN, f64::NAN));
    let report = evaluate(gt, gps_log, &rows, timing.as_deref()).ok_or(EvalError::NoOverlap {
        path: traj_path.clone(),
        t0_s,
        t1_s,
    })?;
    let out_dir = report_dir.map_or(default_out, Path::to_path_buf);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |cause| EvalError::Io { path, cause }
    };
    std::fs::create_dir_all(&out_dir).map_err(io(&out_dir))?;
    let write = |name: &str, text: &str| {
        let p = out_dir.join(name);
        std::fs::write(&p, text).map_err(io(&p))
    };
    write(
        "report.md",
        &report.to_markdown(&dataset.display().to_string(), &run_label),
    )?;
    let raw_gps = match (gps_log, ltp.as_ref()) {
        (Some(log), Some(ltp)) => polylines(
            trajectory_from_gps_log(log, ltp)
                .iter()
                .map(|r| r.has_position().then_some([r.east_m, r.north_m])),
        ),
        _ => Vec::new(),
    };
    let estimate = polylines(rows.iter().map(|r| {
        r.has_position()
            .then(|| report.alignment.apply([r.east_m, r.north_m]))
    }));
    let ground_truth: Vec<[f64; 2]> = gt.poses().iter().map(|p| [p.east_m, p.north_m]).collect();
    let outage_paths: Vec<Vec<[f64; 2]>> = report
        .outages
        .iter()
        .map(|o| {
            let inside = gt
                .poses()
                .iter()
                .filter(|p| p.t_s > o.t_start_s && p.t_s < o.t_end_s);
            let ends = [o.t_start_s, o.t_end_s].map(|t| gt.position_at(t));
            ends[0]
                .into_iter()
                .chain(inside.map(|p| [p.east_m, p.north_m]))
                .chain(ends[1])
                .collect()
        })
        .collect();
    let svg = trajectory_svg(&PlotInput {
        title: &format!("{} — {run_label}", dataset.display()),
        ground_truth: &ground_truth,
        raw_gps: &raw_gps,
        estimate: &estimate,
        outages: &outage_paths,
    });
    write("trajectory.svg", &svg)?;
    let mut csv = String::from("outage,t,since_start_m,error_m\n");
    for (k, o) in report.outages.iter().enumerate() {
        for x in &o.samples {
            let _ = writeln!(csv, "{},{},{},{}", k + 1, x.t_s, x.since_start_m, x.error_m);
        }
    }
    write("outage_errors.csv", &csv)?;
    write("eval.json", &format!("{}\n", report.to_json()))?;
    Ok((report, out_dir))
}
