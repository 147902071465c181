//! Scoring a run against a dataset's ground truth (`navgate eval`).
//!
//! A run is `RUNDIR/trajectory.csv` (`t,lat,lon,east,north,sigma_e,sigma_n,source`, positions in
//! the dataset's ground-truth frame) and optionally `RUNDIR/timing.csv` (`frame,t,total_ms,…`).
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

pub use csv::{read_timing_csv, read_trajectory_csv, trajectory_csv, write_trajectory_csv};
pub use dead_reckoning::trajectory_dead_reckoning;
pub use metrics::{align_se2, Matched, Se2};
pub use outage::Outage;
pub use report::{evaluate, run_eval, run_eval_input, Baseline, EvalReport, RunInput};

use crate::geo::{LocalTangentPlane, Wgs84};
use crate::sensors::dataset::{DatasetError, GpsLog};
use std::path::PathBuf;

/// What produced a trajectory row (the `source` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The receiver's fix.
    Gps,
    /// GPS fused with vision.
    Fused,
    /// Vision only (no GPS in use).
    Vision,
    /// Relocalised on a stored route map.
    Map,
    /// Extrapolated from the last fix at constant speed and heading (the navigator baseline).
    DeadReckoning,
    /// No estimate.
    None,
}

impl Source {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Gps => "gps",
            Self::Fused => "fused",
            Self::Vision => "vision",
            Self::Map => "map",
            Self::DeadReckoning => "dead-reckoning",
            Self::None => "none",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "gps" => Self::Gps,
            "fused" => Self::Fused,
            "vision" => Self::Vision,
            "map" => Self::Map,
            "dead-reckoning" => Self::DeadReckoning,
            "none" => Self::None,
            _ => return None,
        })
    }

    /// A row whose position leans on GPS (the run is then scored unaligned).
    pub fn uses_gps(self) -> bool {
        matches!(self, Self::Gps | Self::Fused)
    }

    /// A row produced while GPS was not in use: such rows form run-side outages.
    pub fn is_outage(self) -> bool {
        matches!(self, Self::Vision | Self::DeadReckoning | Self::None)
    }
}

/// One row of `trajectory.csv`. Unknown values are NaN (written as empty fields).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRow {
    /// Dataset time, seconds.
    pub t_s: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub east_m: f64,
    pub north_m: f64,
    /// 1σ east, metres.
    pub sigma_e_m: f64,
    /// 1σ north, metres.
    pub sigma_n_m: f64,
    pub source: Source,
}

impl TrajectoryRow {
    /// A row at `t_s` without any estimate (`source = none`, every value NaN).
    pub fn empty(t_s: f64) -> Self {
        Self {
            t_s,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            east_m: f64::NAN,
            north_m: f64::NAN,
            sigma_e_m: f64::NAN,
            sigma_n_m: f64::NAN,
            source: Source::None,
        }
    }

    /// Whether the row carries a horizontal position.
    pub fn has_position(&self) -> bool {
        self.east_m.is_finite() && self.north_m.is_finite()
    }
}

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
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("{path}: the dataset has no ground truth to score against")]
    NoGroundTruth { path: PathBuf },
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
