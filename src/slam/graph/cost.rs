//! The pose-graph cost `F = Σ eᵀ·Ω·e` (thesis eq. 5.18-5.20) with g2o's SE(2) residual, its
//! Jacobians, and the Gauss-Newton linearisation `A·δ = b`, `A = Σ Jᵀ·Ω·J`, `b = −Σ Jᵀ·Ω·e`.

use super::pose2::{rotation, wrap_angle, Pose2};
use super::system::BlockSystem;
use super::{Edge2, PoseGraph};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// `e = t2v(Z⁻¹·(Xi⁻¹·Xj))`, angle wrapped to (−π, π]:
/// `e_t = R_zᵀ·(R_iᵀ·(t_j − t_i) − t_z)`, `e_θ = wrap(θ_j − θ_i − θ_z)`.
pub fn residual(xi: &Pose2, xj: &Pose2, z: &Pose2) -> Vector3<f64> {
    let rz_t = z.rotation().transpose();
    let ri_t = xi.rotation().transpose();
    let et = rz_t * (ri_t * (xj.translation() - xi.translation()) - z.translation());
    Vector3::new(et.x, et.y, wrap_angle(xj.theta - xi.theta - z.theta))
}

/// `(e, ∂e/∂xi, ∂e/∂xj)` with respect to the additive parameters `(x, z, θ)`:
/// `∂e_t/∂t_i = −R_zᵀ·R_iᵀ`, `∂e_t/∂θ_i = R_zᵀ·(dR_iᵀ/dθ)·(t_j − t_i)`, `∂e_θ/∂θ_i = −1`,
/// `∂e_t/∂t_j = R_zᵀ·R_iᵀ`, `∂e_θ/∂θ_j = 1`.
pub fn residual_jacobians(
    xi: &Pose2,
    xj: &Pose2,
    z: &Pose2,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let rz_t = z.rotation().transpose();
    let ri_t = xi.rotation().transpose();
    let (s, c) = xi.theta.sin_cos();
    let d_ri_t_d_theta = Matrix2::new(-s, c, -c, -s);
    let dt: Vector2<f64> = xj.translation() - xi.translation();
    let et = rz_t * (ri_t * dt - z.translation());
    let e = Vector3::new(et.x, et.y, wrap_angle(xj.theta - xi.theta - z.theta));
    let rot = rz_t * ri_t;
    let d_theta_i = rz_t * d_ri_t_d_theta * dt;
    let d_e_d_xi = Matrix3::new(
        -rot[(0, 0)],
        -rot[(0, 1)],
        d_theta_i.x,
        -rot[(1, 0)],
        -rot[(1, 1)],
        d_theta_i.y,
        0.0,
        0.0,
        -1.0,
    );
    let d_e_d_xj = Matrix3::new(
        rot[(0, 0)],
        rot[(0, 1)],
        0.0,
        rot[(1, 0)],
        rot[(1, 1)],
        0.0,
        0.0,
        0.0,
        1.0,
    );
    (e, d_e_d_xi, d_e_d_xj)
}

/// `eᵀ·Ω·e` of one edge at the poses `nodes`.
pub fn edge_cost(nodes: &[Pose2], edge: &Edge2) -> f64 {
    let e = residual(&nodes[edge.i], &nodes[edge.j], &edge.z);
    e.dot(&(edge.information * e))
}

/// `F = Σ eᵀ·Ω·e` over all edges (thesis eq. 5.20; g2o's χ²).
pub fn total_cost(graph: &PoseGraph) -> f64 {
    cost_at(&graph.nodes, &graph.edges)
}

/// `F` of `edges` at the poses `nodes`.
pub fn cost_at(nodes: &[Pose2], edges: &[Edge2]) -> f64 {
    edges.iter().map(|e| edge_cost(nodes, e)).sum()
}

/// The cost of the edges touching node `k`, given their indices.
pub(crate) fn local_cost(nodes: &[Pose2], edges: &[Edge2], touching: &[u32]) -> f64 {
    touching
        .iter()
        .map(|&p| edge_cost(nodes, &edges[p as usize]))
        .sum()
}

/// Fills `sys` (whose pattern holds one pair per edge, `pair_of_edge`) with `A = Σ Jᵀ·Ω·J`,
/// `b = −Σ Jᵀ·Ω·e` at `nodes`; node `fixed` is the gauge: its row and column are the identity
/// with `b = 0`. Returns the cost `F` at `nodes`.
pub(crate) fn linearise(
    nodes: &[Pose2],
    edges: &[Edge2],
    pair_of_edge: &[u32],
    fixed: usize,
    sys: &mut BlockSystem,
) -> f64 {
    sys.clear_values();
    let mut cost = 0.0;
    for (edge, &p) in edges.iter().zip(pair_of_edge) {
        let (e, ji, jj) = residual_jacobians(&nodes[edge.i], &nodes[edge.j], &edge.z);
        let oe = edge.information * e;
        cost += e.dot(&oe);
        let ji_t_o = ji.transpose() * edge.information;
        let jj_t_o = jj.transpose() * edge.information;
        if edge.i != fixed {
            sys.diag[edge.i] += ji_t_o * ji;
            sys.rhs[edge.i] -= ji.transpose() * oe;
        }
        if edge.j != fixed {
            sys.diag[edge.j] += jj_t_o * jj;
            sys.rhs[edge.j] -= jj.transpose() * oe;
        }
        if edge.i != fixed && edge.j != fixed {
            // pair (a, b) with a < b holds A_ab
            let (a, _) = sys.pairs[p as usize];
            let block = if a as usize == edge.i {
                ji_t_o * jj
            } else {
                jj_t_o * ji
            };
            sys.off[p as usize] += block;
        }
    }
    sys.diag[fixed] = Matrix3::identity();
    sys.rhs[fixed] = Vector3::zeros();
    cost
}

/// `Ω` rotated into the world frame for a translation `t_j − t_i = R(θ_i)·t_z`: the marginal
/// translation information `(Σ_tt)⁻¹`, `Σ = Ω⁻¹`, as `R(θ_i)·(Σ_tt)⁻¹·R(θ_i)ᵀ`.
pub(crate) fn world_translation_information(edge: &Edge2, theta_i: f64) -> Matrix2<f64> {
    let cov = edge
        .information
        .try_inverse()
        .unwrap_or_else(Matrix3::identity);
    let cov_tt = cov.fixed_view::<2, 2>(0, 0).into_owned();
    let info_tt = cov_tt.try_inverse().unwrap_or_else(Matrix2::identity);
    let r = rotation(theta_i);
    r * info_tt * r.transpose()
}

/// The heading's marginal information `1 / (Ω⁻¹)_θθ`.
pub(crate) fn heading_information(edge: &Edge2) -> f64 {
    edge.information
        .try_inverse()
        .map_or(edge.information[(2, 2)], |c| 1.0 / c[(2, 2)])
}

#[cfg(test)]
mod tests;
