//! `navgate eval DATASET --run RUNDIR|--baseline raw-gps|dead-reckoning [--report DIR]`: a run scored against the dataset's ground
//! truth; a short summary, then one JSON object on the last line.
//!
//! The edge of the evaluation: [`eval_dataset`] opens the dataset and hands its ground truth and
//! GPS log to [`crate::eval::run_eval`] as values.

use super::EvalArgs;
use crate::eval::{run_eval, DatasetTruth, EvalError, EvalReport, RunInput};
use crate::sensors::dataset::{open_dataset, DatasetError};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Errors of [`eval_dataset`]: the dataset's, or the evaluation's.
#[derive(Debug, thiserror::Error)]
pub enum EvalDatasetError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("{path}: the dataset has no ground truth to score against")]
    NoGroundTruth { path: PathBuf },
    #[error(transparent)]
    Eval(#[from] EvalError),
}

/// Opens `dataset`, reads its ground truth (and GPS log), and scores `input` against them
/// ([`run_eval`]); returns the report and the folder its files went to.
pub fn eval_dataset(
    dataset: &Path,
    input: RunInput<'_>,
    report_dir: Option<&Path>,
) -> Result<(EvalReport, PathBuf), EvalDatasetError> {
    let source = open_dataset(dataset)?;
    let ground_truth = source
        .ground_truth()
        .ok_or_else(|| EvalDatasetError::NoGroundTruth {
            path: dataset.to_path_buf(),
        })?;
    let truth = DatasetTruth {
        path: dataset,
        ground_truth,
        gps_log: source.gps_log(),
    };
    Ok(run_eval(truth, input, report_dir)?)
}

pub(super) fn eval(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let input = match (&args.run, args.baseline) {
        (Some(run), _) => RunInput::Dir(run),
        (None, Some(b)) => RunInput::Baseline(b),
        (None, None) => anyhow::bail!("give --run RUNDIR or --baseline NAME"),
    };
    let (report, out_dir) = eval_dataset(&args.dataset, input, args.report.as_deref())?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let e = &report.errors;
    writeln!(
        out,
        "frames {} ({}): mean {:.3} m, median {:.3} m, max {:.3} m, ATE {:.3} m",
        report.matched.len(),
        if report.aligned {
            "SE(2)-aligned"
        } else {
            "unaligned"
        },
        e.mean,
        e.median,
        e.max,
        e.rms
    )?;
    if let Some(d) = report.drift_pct {
        writeln!(
            out,
            "drift {d:.3} % over {} segment lengths",
            report.drift.len()
        )?;
    }
    for (k, o) in report.outages.iter().enumerate() {
        writeln!(
            out,
            "outage {}: {:.1}-{:.1} s, {:.1} m, max error {}",
            k + 1,
            o.t_start_s,
            o.t_end_s,
            o.distance_m,
            o.max_error_m.map_or("n/a".into(), |m| format!("{m:.3} m"))
        )?;
    }
    if let Some(t) = report.timing {
        writeln!(
            out,
            "frame time: median {:.3} ms, p99 {:.3} ms",
            t.median_ms, t.p99_ms
        )?;
    }
    writeln!(out, "report: {}", out_dir.join("report.md").display())?;
    let mut json = report.to_json();
    json["report_dir"] = serde_json::Value::String(out_dir.display().to_string());
    writeln!(out, "{json}")?;
    Ok(ExitCode::SUCCESS)
}
