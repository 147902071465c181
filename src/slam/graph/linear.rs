//! The linear loop correction (thesis eq. 5.12-5.14): for each loop edge `a → b` (in the order
//! of `b`), the error `Δ = (X_a ∘ Z) − X_b` is spread along the odometry path,
//! `X_k ← X_k + (s_k − s_a)/(s_b − s_a)·Δ` for `a < k ≤ b`, `s_k = Σ_{m ≤ k} tr(Ω_m⁻¹)`
//! (the odometry covariance traces); later nodes follow `X_b` rigidly.

use super::pose2::{wrap_angle, Pose2};
use super::{GraphError, PoseGraph};

/// Odometry edges are `i → i+1` (or `i+1 → i`); every other edge is a loop.
fn is_odometry(i: usize, j: usize) -> bool {
    i.abs_diff(j) == 1
}

/// Applies the correction in place from the current nodes.
pub fn correct(graph: &mut PoseGraph) -> Result<(), GraphError> {
    graph.validate()?;
    let n = graph.nodes.len();
    let mut trace = vec![0.0; n];
    let mut have = vec![false; n];
    for e in &graph.edges {
        if is_odometry(e.i, e.j) {
            let k = e.i.max(e.j);
            if !have[k] {
                let cov = e
                    .information
                    .try_inverse()
                    .ok_or(GraphError::NotPositiveDefinite { node: k })?;
                trace[k] = cov.trace();
                have[k] = true;
            }
        }
    }
    let mut s = vec![0.0; n];
    for k in 1..n {
        s[k] = s[k - 1] + trace[k];
    }
    let mut loops: Vec<_> = graph
        .edges
        .iter()
        .filter(|e| !is_odometry(e.i, e.j))
        .collect();
    loops.sort_by_key(|e| e.i.max(e.j));
    let nodes = &mut graph.nodes;
    for e in loops {
        let (a, b, a_from_b) = if e.i < e.j {
            (e.i, e.j, e.z)
        } else {
            (e.j, e.i, e.z.inverse())
        };
        let predicted = nodes[a].compose(&a_from_b);
        let old_b = nodes[b];
        let delta = nalgebra::Vector3::new(
            predicted.x - old_b.x,
            predicted.z - old_b.z,
            wrap_angle(predicted.theta - old_b.theta),
        );
        let span = s[b] - s[a];
        for k in a + 1..=b {
            let w = if span > 0.0 {
                (s[k] - s[a]) / span
            } else {
                (k - a) as f64 / (b - a) as f64
            };
            nodes[k] = nodes[k].plus(&(delta * w));
        }
        let moved: Pose2 = nodes[b].compose(&old_b.inverse());
        for node in nodes.iter_mut().skip(b + 1) {
            *node = moved.compose(node);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
