//! tiny-solver (Levenberg-Marquardt, faer sparse Cholesky, autodiff) beside navgate's MLR and
//! Gauss-Newton on the iSAM M3500, in one run on one core, same start (rotation-first
//! initialisation) and the same objective `F = Σ eᵀ·Ω·e`, evaluated by navgate on each result.
//! tiny-solver gets g2o's SE(2) residual whitened by `R` (`Ω = Rᵀ·R`) as a custom factor,
//! node 0 fixed.
//!
//! Run: `cd benches/peers && RAYON_NUM_THREADS=1 taskset -c 0 cargo run --release`
//! (`PEERS_RUNS=N`, default 7; `PEERS_GRAPH=path` for another graph).

use navgate::slam::graph::{cost::cost_at, lago, optimise, parse, Init, Method, Options, Pose2};
use std::collections::HashMap;
use std::time::Instant;
use tiny_solver::factors::Factor;
use tiny_solver::na;
use tiny_solver::optimizer::Optimizer;

/// `R·t2v(Z⁻¹·(Xi⁻¹·Xj))`, parameters `[x, z, θ]`.
struct WhitenedSe2 {
    z: [f64; 3],
    sqrt_information: na::Matrix3<f64>,
}

impl<T: na::RealField> Factor<T> for WhitenedSe2 {
    fn residual_func(&self, params: &[na::DVector<T>]) -> na::DVector<T> {
        let (xi, xj) = (&params[0], &params[1]);
        let c = |v: f64| T::from_f64(v).expect("f64 converts");
        let (si, ci) = (xi[2].clone().sin(), xi[2].clone().cos());
        let (dx, dz) = (xj[0].clone() - xi[0].clone(), xj[1].clone() - xi[1].clone());
        // R_iᵀ·(t_j − t_i) − t_z, then R_zᵀ
        let ax = ci.clone() * dx.clone() + si.clone() * dz.clone() - c(self.z[0]);
        let az = -si * dx + ci * dz - c(self.z[1]);
        let (sz, cz) = self.z[2].sin_cos();
        let ex = c(cz) * ax.clone() + c(sz) * az.clone();
        let ez = -c(sz) * ax + c(cz) * az;
        let d = xj[2].clone() - xi[2].clone() - c(self.z[2]);
        let et = d.clone().sin().atan2(d.cos());
        let e = [ex, ez, et];
        let r = &self.sqrt_information;
        na::DVector::from_iterator(
            3,
            (0..3).map(|a| (0..3).fold(T::zero(), |s, b| s + c(r[(a, b)]) * e[b].clone())),
        )
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let path = std::env::var("PEERS_GRAPH").unwrap_or_else(|_| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/pose_graphs/isam/manhattanOlson3500.txt"
        )
        .into()
    });
    let runs: usize = std::env::var("PEERS_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    let Ok(text) = std::fs::read_to_string(&path) else {
        println!("SKIPPED: {path} not present");
        return;
    };
    let (graph, _) = parse(&text).expect("a pose graph");
    let start = lago::initialise(&graph).expect("lago");
    let start_cost = cost_at(&start, &graph.edges);

    // navgate, from the same start (LAGO included in the timing, as the CLI does)
    let mut rows = Vec::new();
    for (name, method) in [
        ("navgate MLR", Method::Mlr),
        ("navgate Gauss-Newton", Method::GaussNewton),
    ] {
        let mut times = Vec::new();
        let mut cost = 0.0;
        for _ in 0..runs {
            let mut g = graph.clone();
            let t = Instant::now();
            let r = optimise(
                &mut g,
                &Options {
                    method,
                    init: Init::Lago,
                    ..Options::default()
                },
            )
            .expect("optimises");
            times.push(t.elapsed().as_secs_f64() * 1e3);
            cost = r.final_cost;
        }
        rows.push((name, median(times), cost));
    }

    // tiny-solver: problem built once (not timed), LM from the LAGO start (LAGO time added)
    let lago_ms = median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                let _ = lago::initialise(&graph).expect("lago");
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    );
    let mut problem = tiny_solver::Problem::new();
    for e in &graph.edges {
        let l = e.information.cholesky().expect("SPD").l();
        let r = na::Matrix3::from_fn(|a, b| l[(b, a)]);
        problem.add_residual_block(
            3,
            &[&format!("x{}", e.i), &format!("x{}", e.j)],
            Box::new(WhitenedSe2 {
                z: [e.z.x, e.z.z, e.z.theta],
                sqrt_information: r,
            }),
            None,
        );
    }
    for k in 0..3 {
        problem.fix_variable("x0", k);
    }
    let init: HashMap<String, na::DVector<f64>> = start
        .iter()
        .enumerate()
        .map(|(k, p)| {
            (
                format!("x{k}"),
                na::DVector::from_vec(vec![p.x, p.z, p.theta]),
            )
        })
        .collect();
    let mut times = Vec::new();
    let mut cost = f64::NAN;
    for _ in 0..runs {
        let t = Instant::now();
        let out =
            tiny_solver::LevenbergMarquardtOptimizer::default().optimize(&problem, &init, None);
        times.push(t.elapsed().as_secs_f64() * 1e3 + lago_ms);
        if let Some(out) = out {
            let nodes: Vec<Pose2> = (0..graph.nodes.len())
                .map(|k| {
                    let v = &out[&format!("x{k}")];
                    Pose2::new(v[0], v[1], navgate::slam::graph::wrap_angle(v[2]))
                })
                .collect();
            cost = cost_at(&nodes, &graph.edges);
        }
    }
    rows.push(("tiny-solver 0.18 LM", median(times), cost));

    println!(
        "{path}: {} nodes, {} edges; start (LAGO) cost {start_cost:.4}, LAGO {lago_ms:.1} ms",
        graph.nodes.len(),
        graph.edges.len()
    );
    let best = rows.iter().map(|r| r.2).fold(f64::INFINITY, f64::min);
    for (name, ms, cost) in &rows {
        println!(
            "{name:>22}: median {ms:8.1} ms  cost {cost:.4} ({:+.3} % vs best)",
            100.0 * (cost / best - 1.0)
        );
    }
    let json: serde_json::Value = rows
        .iter()
        .map(|(n, ms, c)| (n.to_string(), serde_json::json!({"ms": ms, "cost": c})))
        .collect::<serde_json::Map<_, _>>()
        .into();
    println!("{json}");
}
