//! `navgate replay DATASET [--gps on|off] [--out RUNDIR] [--timing]`: the estimator
//! ([`crate::slam::Estimator`]) over a recorded dataset as fast as it goes; writes
//! `trajectory.csv` and `timing.csv` into RUNDIR and prints one JSON object as its last line.
//!
//! The estimator is configured as the daemon's: the `[slam]` and `[fusion]` sections of the
//! built-in default, `--config FILE` and `NAVGATE_SLAM_*`/`NAVGATE_FUSION_*`, then
//! `--measurement`, `--warp`, `--min-visible`, then `--slam`/`--fusion KEY=VALUE`.
//!
//! Frame of the trajectory with `--gps off`: the first camera's ground plane, `east = x`
//! (right), `north = z` (forward), which with `up = −y` is right-handed; `lat`/`lon` are empty
//! (no geodetic anchor). `navgate eval` SE(2)-aligns such a run to the ground truth. With
//! `--gps on` the rows are in the tangent plane of the ground truth's origin ([`gps`]), with
//! `lat`/`lon`, and `output.nmea` holds what the navigator would have received.

mod gps;
mod graph;
mod progress;
mod rows;

use super::ReplayArgs;
use crate::config::Config;
use crate::drive::TrajectoryRow;
use crate::eval::write_trajectory_csv;
use crate::pipeline::replay_dataset;
use crate::sensors::dataset::{open_dataset, write_rgb_png};
use crate::slam::highlevel::GraphRequest;
use crate::slam::lowlevel::overlay::overlay;
use crate::slam::{Estimator, EstimatorConfig};
use anyhow::{bail, Context};
use rows::{LocalRow, Tally};
use std::io::Write as _;
use std::process::ExitCode;

pub(super) fn replay(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let gps_on = args.gps == GpsMode::On;
    let loops = args.loops == LoopsMode::On;
    if gps_on && !loops {
        bail!(
            "--gps on fuses the fixes at both levels: it needs the high level (drop --loops off)"
        );
    }
    let (config, mut cfg) = estimator_config(&args, loops, gps_on)?;
    let mut route = args.route.open(&config)?;
    if let Some(r) = &route {
        r.check_learn(gps_on)?;
        r.configure(&mut cfg);
    }
    // A stored route places the rows on the globe with or without the receiver.
    let placed = gps_on || route.as_ref().is_some_and(|r| r.stored.is_some());
    let source = open_dataset(&args.dataset)?;
    let input = if gps_on {
        Some(gps::input(source.as_ref())?)
    } else {
        None
    };
    let rig = *source.rig();
    let dashboard_rows = source.dashboard_rows();
    let frames_total = source.len();
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| args.dataset.join("runs").join("replay"));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let (mut estimator, mut topo) = Estimator::new(rig, &cfg, dashboard_rows)?;
    if let Some(r) = &route {
        r.attach(&mut estimator, topo.as_mut())?;
    }
    let mut gps_summary = None;
    if let Some(input) = &input {
        estimator.set_origin(input.origin);
        gps_summary = Some(gps::queue(&mut estimator, input));
    }
    let mut tally = Tally::new(frames_total.unwrap_or(0));
    let started = std::time::Instant::now();
    let overlay_dir = out_dir.join("overlay");
    if args.overlay_every.is_some() {
        std::fs::create_dir_all(&overlay_dir)
            .with_context(|| format!("cannot create {}", overlay_dir.display()))?;
    }
    let patch_size = cfg.lowlevel.patch_size;
    let mut overlay_error: Option<anyhow::Error> = None;
    let mut progress = progress::Progress::new(args.progress, frames_total);
    let on_frame = |r: &crate::slam::FrameResult, est: &Estimator, left: &_| {
        let e = &r.local;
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
        match &r.high {
            Some(f) => {
                for req in &f.requests {
                    if let GraphRequest::Node { .. } = req {
                        tally.node_times.push(e.t_s);
                    }
                }
                let row = match (placed, &r.placement) {
                    (true, Some(p)) => rows::placed_row(e.t_s, p),
                    (true, None) => TrajectoryRow::empty(e.t_s),
                    (false, _) => rows::world_row(e, &f.world_from_vehicle),
                };
                tally
                    .local_rows
                    .push(LocalRow::new(e, f, est.odometry_scale(), &row));
                tally.rows.push(row);
            }
            None => tally.rows.push(rows::trajectory_row(e)),
        }
        if let Some(ms) = r.fusion_ms {
            tally.fusion_ms.push(ms);
        }
        if let Some(reset) = r.reset {
            eprintln!(
                "replay: fusion reset at {:.1} s: {} ({:.1} m from the vision, {} refused in {:.1} s)",
                reset.t_s,
                reset.cause.as_str(),
                reset.innovation_m,
                reset.refused,
                reset.refused_s
            );
            tally.resets.push(reset);
        }
        tally.frame(e);
        progress.frame(e.frame);
    };
    let outcome = replay_dataset(source, &mut estimator, topo, on_frame)?;
    progress.done();
    if route.is_some() {
        write_map_events(&out_dir.join("map.csv"), &estimator)?;
    }
    let learnt = match (&mut route, &outcome.topo) {
        (Some(r), Some(topo)) if r.learn => {
            let l = r.learn_and_save(&estimator, topo, &outcome.sift)?;
            eprintln!(
                "replay: route {:?} version {} saved ({} bytes, {:.0} ms)",
                r.name, l.version, l.bytes, l.save_ms
            );
            Some(l)
        }
        _ => None,
    };
    let (graph_json, gps_json) = match &outcome.topo {
        Some(topo) => {
            let place = estimator.fusion().zip(estimator.origin());
            graph::write_high_level(
                &out_dir,
                topo,
                &outcome.sift,
                &tally.local_rows,
                &tally.node_times,
                place,
            )?;
            let gps_json = match (estimator.fusion(), &gps_summary) {
                (Some(g), Some(summary)) => {
                    let mut ms = tally.fusion_ms.clone();
                    ms.sort_by(f64::total_cmp);
                    serde_json::json!({
                        "input": summary,
                        "fusion": g.stats,
                        "resets": tally.resets,
                        "median_fix_ms": ms.get(ms.len() / 2),
                        "max_fix_ms": ms.last(),
                    })
                }
                _ => serde_json::Value::Null,
            };
            (
                graph::summary(topo, &outcome.sift, outcome.sift_dropped),
                gps_json,
            )
        }
        None => (serde_json::Value::Null, serde_json::Value::Null),
    };
    if let Some(e) = overlay_error {
        return Err(e.context("writing the overlay images"));
    }
    let wall_s = started.elapsed().as_secs_f64();
    write_trajectory_csv(&out_dir.join("trajectory.csv"), &tally.rows)?;
    let output_cycles = match (&input, &gps_summary) {
        (Some(input), Some(summary)) => Some(gps::write_output_nmea(
            &out_dir.join("output.nmea"),
            &tally.rows,
            summary,
            &input.receiver,
        )?),
        _ => None,
    };
    if args.timing {
        let p = out_dir.join("timing.csv");
        std::fs::write(&p, &tally.timing)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    let counts = &outcome.counts;
    let mut json = tally.summary(counts.frames);
    json["frames"] = counts.frames.into();
    json["bad_frames"] = counts.bad_frames.into();
    json["high_level"] = graph_json;
    json["gps"] = gps_json;
    json["route"] = match &route {
        Some(r) => serde_json::json!({
            "name": r.name,
            "stored_version": r.stored.as_ref().map(|(_, v)| v.version_id.clone()),
            "use": estimator.stats().route,
            "learnt": learnt,
        }),
        None => serde_json::Value::Null,
    };
    json["output_nmea_cycles"] = serde_json::json!(output_cycles);
    json["wall_s"] = wall_s.into();
    json["out"] = out_dir.display().to_string().into();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(out, "{}", tally.line(counts.frames, wall_s))?;
    writeln!(out, "{json}")?;
    Ok(ExitCode::SUCCESS)
}

/// `RUNDIR/map.csv`: every match of a live fingerprint in the stored route and what became
/// of it.
fn write_map_events(path: &std::path::Path, estimator: &Estimator) -> anyhow::Result<()> {
    let mut csv = String::from(
        "t,live_node,stored_node,experience,inliers,global,innovation_m,nis,outcome\n",
    );
    for e in estimator.map_events() {
        let outcome = serde_json::to_value(e.outcome)?;
        csv.push_str(&format!(
            "{:.3},{},{},{},{},{},{:.3},{:.2},{}\n",
            e.t_s,
            e.live_node,
            e.stored_node,
            e.experience,
            e.inliers,
            e.global,
            e.innovation_m,
            e.nis,
            outcome.as_str().unwrap_or("")
        ));
    }
    std::fs::write(path, csv).with_context(|| format!("cannot write {}", path.display()))
}

/// The estimator as the daemon's config gives it (see the module doc), for the levels that run.
fn estimator_config(
    args: &ReplayArgs,
    loops: bool,
    gps_on: bool,
) -> anyhow::Result<(Config, EstimatorConfig)> {
    let mut overrides: Vec<(String, String)> = Vec::new();
    if let Some(m) = args.measurement {
        overrides.push(("slam.measurement".into(), serde_text(&m)));
    }
    if let Some(w) = args.warp {
        overrides.push(("slam.warp".into(), serde_text(&w)));
    }
    if let Some(n) = args.min_visible {
        overrides.push(("slam.min_visible".into(), n.to_string()));
    }
    for (flag, section, pairs) in [
        ("--slam", "slam", &args.slam),
        ("--fusion", "fusion", &args.fusion),
    ] {
        for pair in pairs {
            let Some((key, value)) = pair.split_once('=') else {
                bail!("{flag} {pair}: expected KEY=VALUE");
            };
            overrides.push((
                format!("{section}.{}", key.trim()),
                value.trim().to_string(),
            ));
        }
    }
    let overrides: Vec<(&str, String)> = overrides
        .iter()
        .map(|(k, v)| (k.as_str(), v.clone()))
        .collect();
    let config = Config::load(args.config.as_deref(), std::env::vars(), &overrides)?;
    let estimator = config.estimator(loops, gps_on)?;
    Ok((config, estimator))
}

/// A typed flag's value as the config's text (its serde name).
fn serde_text<T: serde::Serialize>(value: &T) -> String {
    match toml::Value::try_from(value) {
        Ok(toml::Value::String(s)) => s,
        Ok(v) => v.to_string(),
        Err(e) => e.to_string(),
    }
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
