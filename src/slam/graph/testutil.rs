//! Random pose graphs with a known truth, for the tests.

use super::{Edge2, Pose2, PoseGraph};
use crate::rng::SplitMix64;
use nalgebra::Matrix3;

/// A random walk of `n` poses (steps ~1 m, turns up to `max_turn_rad`), odometry edges plus
/// `loops` edges between random pairs, measurements perturbed by `sigma` (x, z in m, θ in rad)
/// with information `1/σ²`. Returns (graph with odometry-chained nodes, true poses).
pub fn random_graph(
    seed: u64,
    n: usize,
    loops: usize,
    sigma: [f64; 3],
    max_turn_rad: f64,
) -> (PoseGraph, Vec<Pose2>) {
    let mut rng = SplitMix64::new(seed, 7);
    let mut truth = vec![Pose2::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(-3.0, 3.0),
    )];
    for _ in 1..n {
        let step = Pose2::new(
            rng.range(0.5, 1.5),
            rng.range(-0.3, 0.3),
            rng.range(-max_turn_rad, max_turn_rad),
        );
        let next = truth[truth.len() - 1].compose(&step);
        truth.push(next);
    }
    let info = Matrix3::from_diagonal(&nalgebra::Vector3::new(
        1.0 / (sigma[0] * sigma[0]).max(1e-12),
        1.0 / (sigma[1] * sigma[1]).max(1e-12),
        1.0 / (sigma[2] * sigma[2]).max(1e-12),
    ));
    let measure = |i: usize, j: usize, rng: &mut SplitMix64| {
        let z = truth[i].between(&truth[j]);
        Edge2 {
            i,
            j,
            z: Pose2::new(
                z.x + sigma[0] * rng.normal(),
                z.z + sigma[1] * rng.normal(),
                z.theta + sigma[2] * rng.normal(),
            ),
            information: info,
        }
    };
    let mut edges: Vec<Edge2> = (1..n).map(|k| measure(k - 1, k, &mut rng)).collect();
    for _ in 0..loops {
        let i = (rng.next_u64() % n as u64) as usize;
        let j = (rng.next_u64() % n as u64) as usize;
        if i.abs_diff(j) > 1 {
            edges.push(measure(i.min(j), i.max(j), &mut rng));
        }
    }
    let mut nodes = vec![truth[0]];
    for e in &edges[..n - 1] {
        let next = nodes[e.i].compose(&e.z);
        nodes.push(next);
    }
    (PoseGraph { nodes, edges }, truth)
}
