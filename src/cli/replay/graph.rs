//! The replay's high-level files: the corrected map, the loop attempts, the SIFT
//! fingerprints, and the graph's figures for the JSON.

use super::gps::fused_row;
use super::rows::{vision_row, LocalRow};
use crate::drive::TrajectoryRow;
use crate::eval::write_trajectory_csv;
use crate::geo::LocalTangentPlane;
use crate::slam::fusion::frame::GpsFusion;
use crate::slam::highlevel::fingerprint::FingerprintId;
use crate::slam::highlevel::topo::{SiftOutcome, Topo};
use anyhow::Context;
use std::fmt::Write as _;

/// `RUNDIR/corrected/trajectory.csv` (each frame through its node's final pose),
/// `RUNDIR/loops.csv` (every loop attempt, with the nodes' times for scoring) and
/// `RUNDIR/sift.csv` (every SIFT fingerprint: node, time, keypoints, timings).
pub fn write_high_level(
    out_dir: &std::path::Path,
    topo: &Topo,
    outcomes: &[SiftOutcome],
    local_rows: &[LocalRow],
    node_times: &[f64],
    place: Option<(&GpsFusion, &LocalTangentPlane)>,
) -> anyhow::Result<()> {
    let nodes = topo.nodes();
    let rows: Vec<TrajectoryRow> = local_rows
        .iter()
        .filter_map(|r| {
            let w = nodes.get(r.node)?.compose(&r.node_from_vehicle);
            Some(match place {
                Some((g, ltp)) => TrajectoryRow {
                    source: r.source,
                    ..fused_row(r.t_s, &w, r.sigma_m, g, ltp)
                },
                None => vision_row(r.t_s, w.x, w.z, r.sigma_m),
            })
        })
        .collect();
    let dir = out_dir.join("corrected");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    write_trajectory_csv(&dir.join("trajectory.csv"), &rows)?;
    let mut csv =
        String::from("query,candidate,query_t,candidate_t,matches,score,pose_inliers,accepted\n");
    let time = |k: FingerprintId| node_times.get(k.index()).copied().unwrap_or(f64::NAN);
    for a in outcomes.iter().flat_map(|o| &o.attempts) {
        let _ = writeln!(
            csv,
            "{},{},{:.3},{:.3},{},{:.4},{},{}",
            a.query,
            a.candidate,
            time(a.query),
            time(a.candidate),
            a.matches,
            a.score,
            a.pose_inliers,
            u8::from(a.accepted)
        );
    }
    let p = out_dir.join("loops.csv");
    std::fs::write(&p, csv).with_context(|| format!("cannot write {}", p.display()))?;
    let mut csv = String::from("node,t,keypoints,loop_closed,sift_ms,query_ms,mlr_ms\n");
    for o in outcomes {
        let _ = writeln!(
            csv,
            "{},{:.3},{},{},{:.3},{:.3},{:.3}",
            o.node,
            time(o.node),
            o.keypoints,
            u8::from(o.corrected.is_some()),
            o.sift_ms,
            o.query_ms,
            o.mlr_ms
        );
    }
    let p = out_dir.join("sift.csv");
    std::fs::write(&p, csv).with_context(|| format!("cannot write {}", p.display()))?;
    Ok(())
}

/// The high level's figures for the replay's JSON.
pub fn summary(topo: &Topo, outcomes: &[SiftOutcome], dropped: usize) -> serde_json::Value {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| v[v.len() / 2])
    };
    let closed: Vec<&SiftOutcome> = outcomes.iter().filter(|o| o.corrected.is_some()).collect();
    serde_json::json!({
        "nodes": topo.nodes().len(),
        "edges": topo.graph().edges.len(),
        "sift_fingerprints": outcomes.len(),
        "sift_dropped": dropped,
        "loops_closed": closed.len(),
        "median_keypoints": median(outcomes.iter().map(|o| o.keypoints as f64).collect()),
        "median_sift_ms": median(outcomes.iter().map(|o| o.sift_ms).collect()),
        "median_query_ms": median(outcomes.iter().map(|o| o.query_ms).collect()),
        "max_query_ms": outcomes.iter().map(|o| o.query_ms).fold(0.0, f64::max),
        "median_mlr_ms": median(closed.iter().map(|o| o.mlr_ms).collect()),
        "max_mlr_ms": closed.iter().map(|o| o.mlr_ms).fold(0.0, f64::max),
    })
}
