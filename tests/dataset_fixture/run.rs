//! Runs built from a ground truth, scored through `eval_dataset` (`navgate eval`'s), for the eval
//! tests.
#![allow(dead_code)]

use navgate::cli::eval_dataset;
use navgate::drive::{GroundTruth, Source, TrajectoryRow};
use navgate::eval::{write_trajectory_csv, EvalReport, RunInput};
use std::path::{Path, PathBuf};

use super::{fresh_dir, write_ours};

/// Frame times `k / rate` for `k ∈ [0, n)` (exact decimal seconds).
pub fn times(n: u32, rate_hz: f64) -> Vec<f64> {
    (0..n).map(|k| f64::from(k) / rate_hz).collect()
}

pub fn row(t_s: f64, p: [f64; 2], source: Source) -> TrajectoryRow {
    TrajectoryRow {
        t_s,
        lat_deg: f64::NAN,
        lon_deg: f64::NAN,
        east_m: p[0],
        north_m: p[1],
        sigma_e_m: 1.0,
        sigma_n_m: 1.0,
        source,
    }
}

/// A run from the ground truth's poses: `f(k, t, gt position) → (position, source)`.
pub fn run_from(
    gt: &GroundTruth,
    f: impl Fn(usize, f64, [f64; 2]) -> ([f64; 2], Source),
) -> Vec<TrajectoryRow> {
    gt.poses()
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let (q, s) = f(k, p.t_s, [p.east_m, p.north_m]);
            row(p.t_s, q, s)
        })
        .collect()
}

pub fn dataset(name: &str, gt: &GroundTruth, gps: Option<&str>) -> PathBuf {
    let dir = fresh_dir(&format!("eval-{name}/dataset"));
    write_ours(&dir, gt, gps, 64, 48, false);
    dir
}

pub fn score(name: &str, data: &Path, rows: &[TrajectoryRow]) -> EvalReport {
    let run = fresh_dir(&format!("eval-{name}/run"));
    write_trajectory_csv(&run.join("trajectory.csv"), rows).expect("write run");
    eval_dataset(data, RunInput::Dir(&run), None)
        .expect("eval")
        .0
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Minimal XML check: every start tag closed in order, nothing left open.
pub fn balanced(svg: &str) -> Result<usize, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut elements = 0;
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        let j = rest[i..].find('>').ok_or("unterminated tag")? + i;
        let tag = &rest[i + 1..j];
        rest = &rest[j + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
            continue;
        }
        elements += 1;
        let name = tag
            .split_whitespace()
            .next()
            .ok_or("empty tag")?
            .trim_end_matches('/');
        if !tag.ends_with('/') {
            stack.push(name.to_string());
        }
    }
    if stack.is_empty() {
        Ok(elements)
    } else {
        Err(format!("left open: {stack:?}"))
    }
}
