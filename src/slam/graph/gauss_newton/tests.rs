use super::*;
use crate::slam::graph::cost::{residual_jacobians, total_cost};
use crate::slam::graph::testutil::random_graph;
use nalgebra::Vector3;

#[test]
fn noise_free_graph_reaches_the_truth_at_zero_cost() {
    let (mut g, truth) = random_graph(11, 40, 30, [0.0, 0.0, 0.0], 0.4);
    // start away from the truth: perturb every node but the gauge
    for (k, p) in g.nodes.iter_mut().enumerate().skip(1) {
        *p = p.plus(&Vector3::new(
            0.05 * (k as f64).sin(),
            0.05 * (k as f64).cos(),
            0.02,
        ));
    }
    assert!(total_cost(&g) > 1e3);
    let (_, converged) = gauss_newton(&mut g, 50, 1e-12).expect("solves");
    assert!(converged);
    assert!(total_cost(&g) < 1e-12, "{}", total_cost(&g));
    for (p, t) in g.nodes.iter().zip(&truth) {
        assert!(
            (p.x - t.x).abs() < 1e-6 && (p.z - t.z).abs() < 1e-6,
            "{p:?} vs {t:?}"
        );
    }
}

/// `g = Σ Jᵀ·Ω·e`, zero at a minimum (node 0 held).
fn gradient_norm(g: &PoseGraph) -> f64 {
    let mut grad = vec![Vector3::zeros(); g.nodes.len()];
    for e in &g.edges {
        let (r, ji, jj) = residual_jacobians(&g.nodes[e.i], &g.nodes[e.j], &e.z);
        grad[e.i] += ji.transpose() * e.information * r;
        grad[e.j] += jj.transpose() * e.information * r;
    }
    grad.iter().skip(1).map(|v| v.norm()).fold(0.0, f64::max)
}

#[test]
fn noisy_graph_ends_at_a_stationary_point_below_the_truths_cost() {
    let (mut g, truth) = random_graph(12, 80, 60, [0.05, 0.05, 0.02], 0.3);
    let truth_cost = crate::slam::graph::cost::cost_at(&truth, &g.edges);
    let before = gradient_norm(&g);
    let (iterations, converged) = gauss_newton(&mut g, 100, 1e-14).expect("solves");
    assert!(converged && iterations < 100);
    assert!(
        total_cost(&g) <= truth_cost,
        "{} > {truth_cost}",
        total_cost(&g)
    );
    let after = gradient_norm(&g);
    assert!(
        after < 1e-6 * before.max(1.0),
        "gradient {after} (from {before})"
    );
}
