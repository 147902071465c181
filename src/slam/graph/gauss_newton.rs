//! Sparse Gauss-Newton on `F = Σ eᵀ·Ω·e`: solve `A·δ = b` (cost.rs) by sparse block Cholesky,
//! `x ← x ⊞ δ`; a step that raises `F` is retried with Levenberg-Marquardt damping
//! `A_kk + λ·diag(A_kk)`. The reference optimum for the other solvers.

use super::cholesky::Symbolic;
use super::cost::{cost_at, linearise};
use super::system::BlockSystem;
use super::{GraphError, PoseGraph};

/// Runs at most `max_iterations` linear solves; stops when an accepted step lowers `F` by less
/// than `tolerance·F`. Returns `(iterations, converged)`; the graph keeps the best estimate.
pub fn gauss_newton(
    graph: &mut PoseGraph,
    max_iterations: usize,
    tolerance: f64,
) -> Result<(usize, bool), GraphError> {
    let n = graph.nodes.len();
    if n < 2 {
        return Ok((0, true));
    }
    let mut sys = BlockSystem::new(n);
    let pair_of_edge: Vec<u32> = graph.edges.iter().map(|e| sys.pair(e.i, e.j)).collect();
    let symbolic = Symbolic::analyse(&sys);
    let mut cost = linearise(&graph.nodes, &graph.edges, &pair_of_edge, 0, &mut sys);
    let mut undamped = sys.diag.clone();
    let mut lambda = 0.0_f64;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        for (d, u) in sys.diag.iter_mut().zip(&undamped) {
            *d = *u;
            for a in 0..3 {
                d[(a, a)] += lambda * u[(a, a)];
            }
        }
        let factor = match symbolic.factor(&sys) {
            Ok(f) => f,
            Err(node) if lambda >= 1e8 => return Err(GraphError::NotPositiveDefinite { node }),
            Err(_) => {
                lambda = (lambda * 10.0).max(1e-6);
                continue;
            }
        };
        let delta = symbolic.solve(&factor, &sys.rhs);
        let trial: Vec<_> = graph
            .nodes
            .iter()
            .zip(&delta)
            .map(|(p, d)| p.plus(d))
            .collect();
        let trial_cost = cost_at(&trial, &graph.edges);
        if trial_cost < cost {
            let decrease = (cost - trial_cost) / cost.max(f64::MIN_POSITIVE);
            graph.nodes = trial;
            cost = linearise(&graph.nodes, &graph.edges, &pair_of_edge, 0, &mut sys);
            undamped = sys.diag.clone();
            lambda = if lambda <= 1e-6 { 0.0 } else { lambda / 10.0 };
            if decrease < tolerance {
                return Ok((iterations, true));
            }
        } else if lambda >= 1e8 {
            // no step along any damping lowers F: a minimum to working precision
            return Ok((iterations, true));
        } else {
            lambda = if lambda == 0.0 { 1e-4 } else { lambda * 10.0 };
        }
    }
    Ok((iterations, false))
}

#[cfg(test)]
mod tests;
