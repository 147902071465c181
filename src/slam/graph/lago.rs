//! Rotation-first initialisation (after LAGO, Carlone et al. 2012): headings first, as the
//! linear problem `min Σ ω·(θ_j − θ_i − θ_z − 2π·k)²` with the wrap-around integers `k` fixed
//! by a spanning tree, `ω = 1/(Ω⁻¹)_θθ`; then positions, with the headings held, as the linear
//! problem `min Σ (t_j − t_i − R(θ_i)·t_z)ᵀ·W·(t_j − t_i − R(θ_i)·t_z)`,
//! `W = R(θ_i)·(Σ_tt)⁻¹·R(θ_i)ᵀ`. Node 0 keeps its pose.

use super::cholesky::Symbolic;
use super::cost::{heading_information, world_translation_information};
use super::pose2::{wrap_angle, Pose2};
use super::system::BlockSystem;
use super::{GraphError, PoseGraph};
use nalgebra::{Matrix3, Vector2};
use std::collections::VecDeque;
use std::f64::consts::TAU;

/// Headings along a breadth-first spanning tree from node 0 (unwrapped).
fn tree_headings(graph: &PoseGraph) -> Result<Vec<f64>, GraphError> {
    let n = graph.nodes.len();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, e) in graph.edges.iter().enumerate() {
        adj[e.i].push(k);
        adj[e.j].push(k);
    }
    let mut theta = vec![f64::NAN; n];
    theta[0] = graph.nodes[0].theta;
    let mut queue = VecDeque::from([0usize]);
    while let Some(a) = queue.pop_front() {
        for &k in &adj[a] {
            let e = &graph.edges[k];
            let (b, t) = if e.i == a {
                (e.j, theta[a] + e.z.theta)
            } else {
                (e.i, theta[a] - e.z.theta)
            };
            if theta[b].is_nan() {
                theta[b] = t;
                queue.push_back(b);
            }
        }
    }
    match theta.iter().position(|t| t.is_nan()) {
        Some(node) => Err(GraphError::Disconnected { node }),
        None => Ok(theta),
    }
}

/// Poses from the two linear solves (see the module doc).
pub fn initialise(graph: &PoseGraph) -> Result<Vec<Pose2>, GraphError> {
    let n = graph.nodes.len();
    let tree = tree_headings(graph)?;
    let mut sys = BlockSystem::new(n);
    let pairs: Vec<u32> = graph.edges.iter().map(|e| sys.pair(e.i, e.j)).collect();
    let symbolic = Symbolic::analyse(&sys);
    let omega: Vec<f64> = graph.edges.iter().map(heading_information).collect();
    // headings: u = θ − θ_tree, residual u_j − u_i + c, c = θ_tree_j − θ_tree_i − θ_z − 2πk
    for ((e, &p), &w) in graph.edges.iter().zip(&pairs).zip(&omega) {
        let d = tree[e.j] - tree[e.i] - e.z.theta;
        let c = d - TAU * (d / TAU).round();
        let block = Matrix3::identity() * w;
        add_edge_block(&mut sys, e.i, e.j, p, &block);
        if e.i != 0 {
            sys.rhs[e.i].z += w * c;
        }
        if e.j != 0 {
            sys.rhs[e.j].z -= w * c;
        }
    }
    fix_gauge(&mut sys);
    let factor = symbolic
        .factor(&sys)
        .map_err(|node| GraphError::NotPositiveDefinite { node })?;
    let u = symbolic.solve(&factor, &sys.rhs);
    let theta: Vec<f64> = tree.iter().zip(&u).map(|(t, u)| t + u.z).collect();
    // positions: v = t − t_0, residual v_j − v_i − m, m = R(θ_i)·t_z
    sys.clear_values();
    for ((e, &p), &w) in graph.edges.iter().zip(&pairs).zip(&omega) {
        let wt = world_translation_information(e, theta[e.i]);
        let m = super::pose2::rotation(theta[e.i]) * e.z.translation();
        let mut block = Matrix3::zeros();
        block.fixed_view_mut::<2, 2>(0, 0).copy_from(&wt);
        block[(2, 2)] = w;
        add_edge_block(&mut sys, e.i, e.j, p, &block);
        let wm: Vector2<f64> = wt * m;
        if e.i != 0 {
            sys.rhs[e.i].x -= wm.x;
            sys.rhs[e.i].y -= wm.y;
        }
        if e.j != 0 {
            sys.rhs[e.j].x += wm.x;
            sys.rhs[e.j].y += wm.y;
        }
    }
    fix_gauge(&mut sys);
    let factor = symbolic
        .factor(&sys)
        .map_err(|node| GraphError::NotPositiveDefinite { node })?;
    let v = symbolic.solve(&factor, &sys.rhs);
    let t0 = graph.nodes[0];
    Ok((0..n)
        .map(|k| Pose2::new(t0.x + v[k].x, t0.z + v[k].y, wrap_angle(theta[k])))
        .collect())
}

/// The normal-equation blocks of a residual `x_j − x_i` weighted by `w`: `A_ii += w`,
/// `A_jj += w`, `A_ij −= w`; node 0 (the gauge) is left out.
fn add_edge_block(sys: &mut BlockSystem, i: usize, j: usize, p: u32, w: &Matrix3<f64>) {
    if i != 0 {
        sys.diag[i] += w;
    }
    if j != 0 {
        sys.diag[j] += w;
    }
    if i != 0 && j != 0 {
        sys.off[p as usize] -= w;
    }
}

fn fix_gauge(sys: &mut BlockSystem) {
    sys.diag[0] = Matrix3::identity();
    sys.rhs[0] = nalgebra::Vector3::zeros();
}

#[cfg(test)]
mod tests;
