use super::*;
use crate::slam::graph::testutil::random_graph;
use crate::slam::graph::{gauss_newton::gauss_newton, lago};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn a_relaxation_sweep_never_raises_the_cost(
        seed in 0u64..10_000, n in 3usize..30, loops in 0usize..20, noise in 0.0..0.3f64,
    ) {
        let (g, _) = random_graph(seed, n, loops, [noise, noise, noise], 0.8);
        let mut mlr = Mlr::new(g).expect("valid");
        let mut cost = mlr.graph().cost();
        for _ in 0..4 {
            let next = mlr.relax(1);
            prop_assert!(next <= cost * (1.0 + 1e-12), "{next} > {cost}");
            cost = next;
        }
    }

    #[test]
    fn a_gauss_seidel_sweep_never_raises_the_quadratic_energy(
        seed in 0u64..10_000, n in 3usize..30, loops in 0usize..20,
    ) {
        let (g, _) = random_graph(seed, n, loops, [0.1, 0.1, 0.1], 0.8);
        let mut mlr = Mlr::new(g).expect("valid");
        let nodes = mlr.graph.nodes.clone();
        let sys = &mut mlr.hierarchy.levels[0];
        linearise(&nodes, &mlr.graph.edges, &mlr.pair_of_edge, 0, sys);
        sys.factor_diagonal();
        let mut x = vec![Vector3::zeros(); n];
        let mut energy = sys.energy(&x);
        for s in 0..6 {
            sys.sweep(&mut x, s % 2 == 0);
            let next = sys.energy(&x);
            prop_assert!(next <= energy + 1e-9 * energy.abs().max(1.0), "{next} > {energy}");
            energy = next;
        }
    }
}

#[test]
fn multigrid_solves_the_linear_system() {
    let (g, _) = random_graph(31, 500, 300, [0.05, 0.05, 0.03], 0.4);
    let mut mlr = Mlr::new(g).expect("valid");
    let nodes = mlr.graph.nodes.clone();
    linearise(
        &nodes,
        &mlr.graph.edges,
        &mlr.pair_of_edge,
        0,
        &mut mlr.hierarchy.levels[0],
    );
    mlr.hierarchy.prepare(&nodes);
    assert!(mlr.hierarchy.levels.len() > 3);
    let (x, cycles) = mlr.hierarchy.solve(1, 1, 1e-10, 200);
    let mut r = vec![Vector3::zeros(); x.len()];
    let r2 = mlr.hierarchy.levels[0].residual(&x, &mut r);
    let b2: f64 = mlr.hierarchy.levels[0]
        .rhs
        .iter()
        .map(|v| v.norm_squared())
        .sum();
    assert!(
        r2 <= 1e-20 * b2,
        "after {cycles} cycles: {}",
        (r2 / b2).sqrt()
    );
    let (_, plain) = mlr.hierarchy.solve_vcycles(1, 1, 1e-6, 500);
    assert!(plain < 500, "plain V-cycles converge too");
}

#[test]
fn batch_mlr_reaches_the_gauss_newton_optimum() {
    let (g, _) = random_graph(32, 400, 300, [0.05, 0.05, 0.02], 0.3);
    let start = PoseGraph {
        nodes: lago::initialise(&g).expect("lago"),
        edges: g.edges.clone(),
    };
    let mut reference = start.clone();
    gauss_newton(&mut reference, 100, 1e-12).expect("gn");
    let mut mlr = Mlr::new(start).expect("valid");
    let r = mlr.update(&MlrOptions::default());
    assert!(r.converged && r.final_cost < r.initial_cost);
    let optimum = reference.cost();
    assert!(
        r.final_cost <= optimum * 1.001,
        "{} vs {optimum}",
        r.final_cost
    );
}

#[test]
fn incremental_edges_and_nodes_match_batch() {
    let (g, _) = random_graph(33, 300, 200, [0.05, 0.05, 0.02], 0.3);
    let full = PoseGraph {
        nodes: lago::initialise(&g).expect("lago"),
        edges: g.edges.clone(),
    };
    let mut reference = full.clone();
    gauss_newton(&mut reference, 100, 1e-12).expect("gn");
    // all but the last 20 nodes and their edges, then add them back one by one
    let keep = 280;
    let first = PoseGraph {
        nodes: full.nodes[..keep].to_vec(),
        edges: full
            .edges
            .iter()
            .filter(|e| e.i.max(e.j) < keep)
            .copied()
            .collect(),
    };
    let mut mlr = Mlr::new(first).expect("valid");
    mlr.update(&MlrOptions::default());
    for k in keep..300 {
        let odo = full
            .edges
            .iter()
            .find(|e| e.j == k && e.i == k - 1)
            .expect("odometry");
        let pose = mlr.graph().nodes[k - 1].compose(&odo.z);
        assert_eq!(mlr.add_node(pose), k);
        for e in full.edges.iter().filter(|e| e.i.max(e.j) == k) {
            mlr.add_edge(*e).expect("valid edge");
        }
        mlr.update(&MlrOptions {
            max_iterations: 3,
            ..MlrOptions::default()
        });
    }
    mlr.update(&MlrOptions::default());
    assert_eq!(mlr.graph().edges.len(), full.edges.len());
    let optimum = reference.cost();
    assert!(
        mlr.graph().cost() <= optimum * 1.001,
        "{} vs {optimum}",
        mlr.graph().cost()
    );
    assert!(mlr
        .add_edge(Edge2 {
            i: 0,
            j: 999,
            ..full.edges[0]
        })
        .is_err());
}
