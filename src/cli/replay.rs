//! `navgate replay DATASET [--gps on|off] [--out RUNDIR] [--timing]`: the SLAM over a recorded
//! dataset as fast as it goes; writes `trajectory.csv` and `timing.csv` into RUNDIR and prints
//! one JSON object as its last line.
//!
//! Frame of the trajectory with `--gps off`: the first camera's ground plane, `east = x`
//! (right), `north = z` (forward), which with `up = −y` is right-handed; `lat`/`lon` are empty
//! (no geodetic anchor). `navgate eval` SE(2)-aligns such a run to the ground truth. With
//! `--gps on` the rows are in the tangent plane of the ground truth's origin (`replay_gps`),
//! with `lat`/`lon`, and `output.nmea` holds what the navigator would have received.

use super::replay_gps::fused_row;
use super::ReplayArgs;
use crate::eval::{write_trajectory_csv, Source, TrajectoryRow};
use crate::geo::LocalTangentPlane;
use crate::pipeline::{replay_dataset, GraphWorker, HighLevelRun};
use crate::sensors::dataset::{open_dataset, write_rgb_png};
use crate::slam::fingerprint::FingerprintConfig;
use crate::slam::gps::GpsConfig;
use crate::slam::gps_fusion::GpsFusion;
use crate::slam::graph::Pose2;
use crate::slam::highlevel::{GraphRequest, HighLevel, HighLevelFrame};
use crate::slam::loop_closure::LoopConfig;
use crate::slam::overlay::overlay;
use crate::slam::topo::{SiftOutcome, Topo};
use crate::slam::{LocalEstimate, LowLevel, LowLevelConfig};
use crate::vision::GrayImage;
use anyhow::{bail, Context};
use std::fmt::Write as _;
use std::io::Write as _;
use std::process::ExitCode;

/// The `timing.csv` header (per frame; milliseconds).
pub const TIMING_HEADER: &str =
    "frame,t,total_ms,selection_ms,measurement_ms,update_ms,initialisation_ms,landmarks,visible,measured,initialised,lost";

pub(super) fn replay(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let gps_on = args.gps == GpsMode::On;
    if gps_on && args.loops == LoopsMode::Off {
        bail!(
            "--gps on fuses the fixes at both levels: it needs the high level (drop --loops off)"
        );
    }
    let source = open_dataset(&args.dataset)?;
    // The receiver's epochs, for the output's satellites and altitude (`--gps on`).
    let receiver = match (gps_on, source.gps_log()) {
        (true, Some(log)) => log.fixes.clone(),
        _ => Vec::new(),
    };
    let gps = if gps_on {
        let cfg = with_overrides(&GpsConfig::default(), &args.fusion, "--fusion")?;
        Some(super::replay_gps::gps_fusion(source.as_ref(), cfg)?)
    } else {
        None
    };
    let rig = *source.rig();
    let dashboard_rows = source.dashboard_rows();
    let frames_total = source.len();
    let mut cfg = LowLevelConfig::default();
    if let Some(m) = args.measurement {
        cfg.measurement = m;
    }
    if let Some(w) = args.warp {
        cfg.warp = w;
    }
    if let Some(n) = args.min_visible {
        cfg.min_visible = n;
    }
    let loops = args.loops == LoopsMode::On;
    let fingerprints = FingerprintConfig::default();
    if loops {
        cfg = cfg.under_high_level(fingerprints.ordinary_spacing_m);
    }
    if !args.slam.is_empty() {
        cfg = with_overrides(&cfg, &args.slam, "--slam")?;
    }
    cfg.validate()?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| args.dataset.join("runs").join("replay"));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;

    let mut slam = LowLevel::new(rig, cfg, dashboard_rows);
    let mut high = if loops {
        let topo = Topo::new(rig, slam.init_params(), LoopConfig::default());
        Some(HighLevelRun {
            front: HighLevel::new(fingerprints),
            worker: GraphWorker::spawn(topo)?,
            gps: gps.as_ref().map(|g| g.0.clone()),
            gps_fix_ms: Vec::new(),
        })
    } else {
        None
    };
    let ltp = gps.as_ref().map(|g| g.1);
    // Per frame with the high level: where it was, for the corrected map.
    let mut local_rows: Vec<LocalRow> = Vec::new();
    let mut node_times: Vec<f64> = vec![0.0];
    let mut rows: Vec<TrajectoryRow> = Vec::with_capacity(frames_total.unwrap_or(0));
    let mut timing = String::from(TIMING_HEADER);
    timing.push('\n');
    let mut totals_ms: Vec<f64> = Vec::new();
    let (mut landmarks_sum, mut measured_sum, mut lost_frames) = (0usize, 0usize, 0usize);
    let (mut nis_sum, mut nis_dof) = (0.0f64, 0usize);
    let mut task_sums = [0.0f64; 4];
    let started = std::time::Instant::now();
    let overlay_dir = out_dir.join("overlay");
    if args.overlay_every.is_some() {
        std::fs::create_dir_all(&overlay_dir)
            .with_context(|| format!("cannot create {}", overlay_dir.display()))?;
    }
    let patch_size = slam.config().patch_size;
    let mut overlay_error: Option<anyhow::Error> = None;
    let on_estimate = |e: &LocalEstimate,
                       left: &GrayImage,
                       hl: Option<(&HighLevelFrame, &HighLevelRun)>| {
        if args
            .overlay_every
            .is_some_and(|n| n > 0 && e.frame % n == 0)
        {
            let img = overlay(left, e, patch_size, dashboard_rows);
            let p = overlay_dir.join(format!("{:06}.png", e.frame));
            if let Err(err) = write_rgb_png(&p, img.width, img.height, &img.data) {
                overlay_error.get_or_insert(err.into());
            }
        }
        match hl {
            Some((f, run)) => {
                for r in &f.requests {
                    if let GraphRequest::Node { .. } = r {
                        node_times.push(e.t_s);
                    }
                }
                let row = match (&run.gps, &ltp) {
                    (Some(g), Some(ltp)) => {
                        let sigma = g.vehicle_sigma_enu_m(
                            &run.front.world_from_node()[f.node],
                            e,
                            run.front.odometry_scale(),
                        );
                        fused_row(e.t_s, &f.world_from_vehicle, sigma, g, ltp)
                    }
                    _ => world_row(e, &f.world_from_vehicle),
                };
                let local = crate::slam::highlevel::scaled(
                    Pose2::from_vector(&crate::slam::handover::planar_pose(&e.submap_from_vehicle)),
                    run.front.odometry_scale(),
                );
                local_rows.push(LocalRow {
                    t_s: e.t_s,
                    node: f.node,
                    node_from_vehicle: local,
                    sigma_m: (row.sigma_e_m, row.sigma_n_m),
                    source: row.source,
                });
                rows.push(row);
            }
            None => rows.push(trajectory_row(e)),
        }
        let t = &e.times;
        let _ = writeln!(
            timing,
            "{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{},{},{}",
            e.frame,
            e.t_s,
            t.total_ms,
            t.selection_ms,
            t.measurement_ms,
            t.update_ms,
            t.initialisation_ms,
            e.landmarks.len(),
            e.visible,
            e.measured,
            e.initialised,
            u8::from(e.lost)
        );
        totals_ms.push(t.total_ms);
        for (s, v) in task_sums.iter_mut().zip([
            t.selection_ms,
            t.measurement_ms,
            t.update_ms,
            t.initialisation_ms,
        ]) {
            *s += v;
        }
        landmarks_sum += e.landmarks.len();
        measured_sum += e.measured;
        if let Some(u) = e.update {
            nis_sum += u.nis;
            nis_dof += u.dof;
        }
        lost_frames += usize::from(e.lost);
        if args.progress && e.frame % 300 == 0 {
            eprint!("\rreplay: frame {} ", e.frame);
        }
    };
    let counts = replay_dataset(source, &mut slam, high.as_mut(), on_estimate)?;
    let (graph_json, gps_json) = match high {
        Some(h) => {
            let (topo, outcomes, dropped) = h.worker.finish()?;
            let place = h.gps.as_ref().zip(ltp.as_ref());
            write_high_level(&out_dir, &topo, &outcomes, &local_rows, &node_times, place)?;
            let gps_json = match (&h.gps, &gps) {
                (Some(g), Some((_, _, input))) => {
                    let mut ms = h.gps_fix_ms.clone();
                    ms.sort_by(f64::total_cmp);
                    serde_json::json!({
                        "input": input,
                        "fusion": g.stats,
                        "median_fix_ms": ms.get(ms.len() / 2),
                        "max_fix_ms": ms.last(),
                    })
                }
                _ => serde_json::Value::Null,
            };
            (graph_summary(&topo, &outcomes, dropped), gps_json)
        }
        None => (serde_json::Value::Null, serde_json::Value::Null),
    };
    if args.progress {
        eprintln!();
    }
    if let Some(e) = overlay_error {
        return Err(e.context("writing the overlay images"));
    }
    let wall_s = started.elapsed().as_secs_f64();
    write_trajectory_csv(&out_dir.join("trajectory.csv"), &rows)?;
    let output_cycles = match &gps {
        Some((_, _, input)) => Some(super::replay_gps::write_output_nmea(
            &out_dir.join("output.nmea"),
            &rows,
            input,
            &receiver,
        )?),
        None => None,
    };
    if args.timing {
        let p = out_dir.join("timing.csv");
        std::fs::write(&p, &timing).with_context(|| format!("cannot write {}", p.display()))?;
    }
    let n = counts.frames.max(1) as f64;
    let mut sorted = totals_ms.clone();
    sorted.sort_by(f64::total_cmp);
    let pick = |q: f64| {
        (!sorted.is_empty()).then(|| {
            let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
            sorted[k - 1]
        })
    };
    let json = serde_json::json!({
        "frames": counts.frames,
        "bad_frames": counts.bad_frames,
        "median_frame_ms": pick(0.5),
        "p99_frame_ms": pick(0.99),
        "mean_selection_ms": task_sums[0] / n,
        "mean_measurement_ms": task_sums[1] / n,
        "mean_update_ms": task_sums[2] / n,
        "mean_initialisation_ms": task_sums[3] / n,
        "landmarks_mean": landmarks_sum as f64 / n,
        "measured_mean": measured_sum as f64 / n,
        // Σ NIS / Σ dof over all updates: ≈ 1 when `pixel_sigma` is the matcher's real noise.
        "nis_per_dof": (nis_dof > 0).then(|| nis_sum / nis_dof as f64),
        "lost_frames": lost_frames,
        "high_level": graph_json,
        "gps": gps_json,
        "output_nmea_cycles": output_cycles,
        "wall_s": wall_s,
        "out": out_dir.display().to_string(),
    });
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(
        out,
        "replay: {} frames in {:.1} s, median {:.3} ms/frame, {:.1} landmarks ({:.1} measured), {} lost",
        counts.frames,
        wall_s,
        pick(0.5).unwrap_or(f64::NAN),
        landmarks_sum as f64 / n,
        measured_sum as f64 / n,
        lost_frames
    )?;
    writeln!(out, "{json}")?;
    Ok(ExitCode::SUCCESS)
}

/// `cfg` with `key=value` pairs (TOML values) applied; unknown keys and bad values are errors
/// that name the flag and the key.
fn with_overrides<T>(cfg: &T, pairs: &[String], flag: &str) -> anyhow::Result<T>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut table = toml::Table::try_from(cfg).context("parameters")?;
    for pair in pairs {
        let Some((key, value)) = pair.split_once('=') else {
            bail!("{flag} {pair}: expected KEY=VALUE");
        };
        let key = key.trim();
        let parsed: toml::Table = toml::from_str(&format!("v = {}", value.trim()))
            .with_context(|| format!("{flag} {key}: `{}` is not a TOML value", value.trim()))?;
        if !table.contains_key(key) {
            let keys: Vec<&str> = table.keys().map(String::as_str).collect();
            bail!("{flag} {key}: unknown key; known: {}", keys.join(", "));
        }
        table.insert(key.to_string(), parsed["v"].clone());
    }
    table
        .try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("{flag}: {}", e.message()))
}

/// Where one frame of the high level was: its node, its pose in the node, and what its row
/// said.
struct LocalRow {
    t_s: f64,
    node: usize,
    node_from_vehicle: Pose2,
    sigma_m: (f64, f64),
    source: Source,
}

/// A vision-only row at `(east, north)` with σ `(σ_e, σ_n)`, no geodetic position.
fn vision_row(t_s: f64, east_m: f64, north_m: f64, sigma_m: (f64, f64)) -> TrajectoryRow {
    TrajectoryRow {
        t_s,
        lat_deg: f64::NAN,
        lon_deg: f64::NAN,
        east_m,
        north_m,
        sigma_e_m: sigma_m.0,
        sigma_n_m: sigma_m.1,
        source: Source::Vision,
    }
}

/// `(σ_x, σ_z)` of the low level's coupling-summed start-frame planar covariance.
fn start_sigma(e: &LocalEstimate) -> (f64, f64) {
    let c = &e.start_pose_covariance_planar;
    (c[(0, 0)].max(0.0).sqrt(), c[(1, 1)].max(0.0).sqrt())
}

/// A row of the low level alone: ground-plane `(x, z)` of the left camera in the start frame
/// (through the sub-map chain).
fn trajectory_row(e: &LocalEstimate) -> TrajectoryRow {
    let p = (e.start_from_submap * e.submap_from_vehicle)
        .translation
        .vector;
    vision_row(e.t_s, p.x, p.z, start_sigma(e))
}

/// A row of the world-frame trajectory (the high level's).
fn world_row(e: &LocalEstimate, world_from_vehicle: &Pose2) -> TrajectoryRow {
    vision_row(
        e.t_s,
        world_from_vehicle.x,
        world_from_vehicle.z,
        start_sigma(e),
    )
}

/// `RUNDIR/corrected/trajectory.csv` (each frame through its node's final pose),
/// `RUNDIR/loops.csv` (every loop attempt, with the nodes' times for scoring) and
/// `RUNDIR/sift.csv` (every SIFT fingerprint: node, time, keypoints, timings).
fn write_high_level(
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
    let time = |k: usize| node_times.get(k).copied().unwrap_or(f64::NAN);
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
fn graph_summary(topo: &Topo, outcomes: &[SiftOutcome], dropped: usize) -> serde_json::Value {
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

/// `--loops`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LoopsMode {
    On,
    Off,
}

/// `--gps`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GpsMode {
    On,
    Off,
}
