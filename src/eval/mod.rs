//! Scoring a run against a dataset's ground truth (`navgate eval`).
//!
//! A run is `RUNDIR/trajectory.csv` (`t,lat,lon,east,north,sigma_e,sigma_n,source`, positions in
//! the dataset's ground-truth frame; rows: [`crate::drive::TrajectoryRow`]) and optionally
//! `RUNDIR/timing.csv` (`frame,t,total_ms,…`). The dataset's ground truth and GPS log come in as
//! values ([`crate::drive`]): opening the dataset is the edge's (`navgate eval` in `cli`).
//! [`metrics`] and [`outage`] compute the figures (pure), [`csv`] reads and writes the run files,
//! [`report`] ties them together and writes the files, [`markdown`] renders `report.md` and
//! [`plot`] draws `trajectory.svg`.

pub mod csv;
pub mod dead_reckoning;
pub mod markdown;
pub mod metrics;
pub mod outage;
pub mod plot;
pub mod report;

pub use csv::{read_timing_csv, read_trajectory_csv, write_trajectory_csv};
pub use dead_reckoning::trajectory_dead_reckoning;
pub use metrics::{align_se2, Matched, Se2};
pub use outage::Outage;
pub use report::{evaluate, run_eval, Baseline, DatasetTruth, EvalReport, RunInput};

use crate::drive::{GpsLog, Source, TrajectoryRow};
use crate::geo::{LocalTangentPlane, Wgs84};
use std::path::PathBuf;

/// One row of `timing.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingRow {
    pub frame: u64,
    pub t_s: f64,
    pub total_ms: f64,
}

/// Errors of `navgate eval`; each names the file and, where it applies, the line and field.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        /// Not exposed as `source()`: the message already carries it.
        cause: std::io::Error,
    },
    #[error("{path}:{line}: field `{field}`: {detail}")]
    Parse {
        path: PathBuf,
        line: usize,
        field: String,
        detail: String,
    },
    /// No run row with a position falls inside the ground truth's time span.
    #[error(
        "{path}: no row with a position lies within the ground truth's {t0_s:.3}..{t1_s:.3} s"
    )]
    NoOverlap { path: PathBuf, t0_s: f64, t1_s: f64 },
    /// A baseline the dataset cannot provide.
    #[error("{path}: no {baseline} baseline: {detail}")]
    NoBaseline {
        path: PathBuf,
        baseline: &'static str,
        detail: String,
    },
}

/// The receiver's log as a run: valid fixes → `source = gps` at their ENU position in `ltp`
/// (ellipsoidal height `alt_msl + geoid_sep` when both are given, else the origin's), σ from GST
/// (`sigma_e = σ_lon`, `sigma_n = σ_lat`) or NaN; invalid epochs → `source = none`, no position.
pub fn trajectory_from_gps_log(log: &GpsLog, ltp: &LocalTangentPlane) -> Vec<TrajectoryRow> {
    log.fixes
        .iter()
        .map(|tf| {
            let f = &tf.fix;
            match (f.valid, f.lat_deg, f.lon_deg) {
                (true, Some(lat_deg), Some(lon_deg)) => {
                    let h_m = match (f.alt_msl_m, f.geoid_sep_m) {
                        (Some(a), Some(n)) => a + n,
                        _ => ltp.origin().h_m,
                    };
                    let enu = ltp.enu_from_wgs84(Wgs84::new(lat_deg, lon_deg, h_m));
                    TrajectoryRow {
                        t_s: tf.t_s,
                        lat_deg,
                        lon_deg,
                        east_m: enu.e_m,
                        north_m: enu.n_m,
                        sigma_e_m: f.sigma.map_or(f64::NAN, |s| s.lon_m),
                        sigma_n_m: f.sigma.map_or(f64::NAN, |s| s.lat_m),
                        source: Source::Gps,
                    }
                }
                _ => TrajectoryRow::empty(tf.t_s),
            }
        })
        .collect()
}
