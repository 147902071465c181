//! Pose-graph optimisation on the shared benchmark graphs (release build, wall clock, one
//! thread): for intel, CSAIL, manhattan (g2o) and the iSAM M3500, Gauss-Newton (the optimum)
//! and MLR, both from the rotation-first initialisation, plus MLR from odometry and the linear
//! correction; on the iSAM M3500 the error against its noise-free ground truth and the
//! incremental update after its last loop edge.
//!
//! Targets: MLR cost within 1 % of Gauss-Newton on all four; M3500 full optimisation ≤ 100 ms
//! median; incremental `add_edge` + `update()` ≤ 5 ms median.
//!
//! Run: `taskset -c 0 cargo bench --bench posegraph` (`POSEGRAPH_BENCH_RUNS=N`, default 15).

use navgate::slam::graph::{
    align, optimise, parse, Edge2, Init, Method, Mlr, MlrOptions, Options, PoseGraph,
};
use std::path::PathBuf;
use std::time::Instant;

fn data(rel: &str) -> Option<PoseGraph> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/pose_graphs")
        .join(rel);
    match std::fs::read_to_string(&path) {
        Ok(text) => Some(parse(&text).expect("a valid pose graph").0),
        Err(_) => {
            println!("SKIPPED: {} not present", path.display());
            None
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median milliseconds of `runs` optimisations of a fresh copy, and the last result.
fn timed(graph: &PoseGraph, options: &Options, runs: usize) -> (f64, PoseGraph, f64) {
    let mut times = Vec::new();
    let mut out = graph.clone();
    let mut cost = 0.0;
    for _ in 0..runs {
        let mut g = graph.clone();
        let t = Instant::now();
        let r = optimise(&mut g, options).expect("optimises");
        times.push(t.elapsed().as_secs_f64() * 1e3);
        cost = r.final_cost;
        out = g;
    }
    (median(times), out, cost)
}

fn is_loop(e: &Edge2) -> bool {
    e.i.abs_diff(e.j) != 1
}

fn main() {
    let runs: usize = std::env::var("POSEGRAPH_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(15);
    let opt = |method, init| Options {
        method,
        init,
        ..Options::default()
    };
    let mut summary = serde_json::Map::new();
    for (name, rel) in [
        ("intel", "se_sync_g2o/2d/intel.g2o"),
        ("CSAIL", "se_sync_g2o/2d/CSAIL.g2o"),
        ("manhattan", "se_sync_g2o/2d/manhattan.g2o"),
        ("M3500-isam", "isam/manhattanOlson3500.txt"),
    ] {
        let Some(g) = data(rel) else { continue };
        let (gn_ms, _, gn) = timed(&g, &opt(Method::GaussNewton, Init::Lago), runs);
        let (mlr_ms, mlr_graph, mlr) = timed(&g, &opt(Method::Mlr, Init::Lago), runs);
        let (_, _, mlr_odo) = timed(&g, &opt(Method::Mlr, Init::Odometry), 1);
        let (_, _, gn_odo) = timed(&g, &opt(Method::GaussNewton, Init::Odometry), 1);
        let (_, _, linear) = timed(&g, &opt(Method::Linear, Init::Odometry), 1);
        let pct = |c: f64| 100.0 * (c / gn - 1.0);
        println!(
            "{name}: {} nodes {} edges | GN {gn:.4} in {gn_ms:.1} ms | MLR {mlr:.4} ({:+.3} %) in {mlr_ms:.1} ms | from odometry: MLR {mlr_odo:.4} ({:+.2} %), GN {gn_odo:.4} ({:+.2} %) | linear {linear:.4} ({:+.1} %)",
            g.nodes.len(),
            g.edges.len(),
            pct(mlr),
            pct(mlr_odo),
            pct(gn_odo),
            pct(linear)
        );
        let mut entry = serde_json::json!({
            "gn_cost": gn, "gn_ms": gn_ms, "mlr_cost": mlr, "mlr_ms": mlr_ms,
            "mlr_vs_gn_pct": pct(mlr), "mlr_odometry_cost": mlr_odo, "gn_odometry_cost": gn_odo,
            "linear_cost": linear,
        });
        if name == "M3500-isam" {
            if let Some(truth) = data("isam/groundtruth/manhattanOlson3500_groundtruth.txt") {
                let mut gn_graph = g.clone();
                optimise(&mut gn_graph, &opt(Method::GaussNewton, Init::Lago)).expect("gn");
                for (who, est) in [("MLR", &mlr_graph), ("GN", &gn_graph)] {
                    let e = align::aligned_errors(&est.nodes, &truth.nodes).expect("same size");
                    println!(
                        "  {who} vs ground truth: RMS position {:.3} m (max {:.3} m), RMS heading {:.3}°",
                        e.rms_position_m,
                        e.max_position_m,
                        e.rms_heading_rad.to_degrees()
                    );
                    entry[format!("{who}_rms_position_m")] = e.rms_position_m.into();
                    entry[format!("{who}_rms_heading_deg")] = e.rms_heading_rad.to_degrees().into();
                }
            }
            for (label, o) in [
                ("MlrOptions::incremental()", MlrOptions::incremental()),
                (
                    "1 iteration, 1 cycle",
                    MlrOptions {
                        max_iterations: 1,
                        max_cycles: 1,
                        ..MlrOptions::default()
                    },
                ),
                (
                    "1 iteration, 8 cycles",
                    MlrOptions {
                        max_iterations: 1,
                        ..MlrOptions::default()
                    },
                ),
                ("MlrOptions::default()", MlrOptions::default()),
            ] {
                let (ms, cost, iterations) = incremental(&g, runs.max(31), &o);
                println!(
                    "  incremental, {label}: add the last loop edge + update(): median {ms:.2} ms, {iterations} iterations, cost {cost:.4} ({:+.3} % vs GN on the full graph)",
                    pct(cost)
                );
                if label.starts_with("MlrOptions::incremental") {
                    entry["incremental_ms"] = ms.into();
                    entry["incremental_cost"] = cost.into();
                }
            }
        }
        summary.insert(name.into(), entry);
    }
    println!("{}", serde_json::Value::Object(summary));
}

/// M3500 minus its last loop edge, optimised by MLR; then the edge is added and `update()`
/// timed from that estimate. Returns (median ms, cost after, iterations).
fn incremental(g: &PoseGraph, runs: usize, options: &MlrOptions) -> (f64, f64, usize) {
    let last = g.edges.iter().rposition(is_loop).expect("a loop edge");
    let mut without = g.clone();
    let edge = without.edges.remove(last);
    optimise(
        &mut without,
        &Options {
            init: Init::Lago,
            ..Options::default()
        },
    )
    .expect("optimises");
    let base = Mlr::new(without).expect("valid");
    let mut times = Vec::new();
    let (mut cost, mut iterations) = (0.0, 0);
    for _ in 0..runs {
        let mut mlr = base.clone();
        let t = Instant::now();
        mlr.add_edge(edge).expect("valid edge");
        let r = mlr.update(options);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        (cost, iterations) = (r.final_cost, r.iterations);
    }
    (median(times), cost, iterations)
}
