//! 2D pose graphs of the high level (thesis §5.6): nodes are planar poses `(x, z, θ)`, edges
//! relative-pose measurements `Z` with information `Ω`; the optimum minimises
//! `F = Σ eᵀ·Ω·e`, `e = t2v(Z⁻¹·(Xi⁻¹·Xj))` (eq. 5.18-5.20). Pure: no I/O.
//!
//! # Layout
//! - [`pose2`]: `Pose2` and the SE(2) algebra (eq. 5.15-5.17).
//! - [`cost`]: residual, Jacobians, cost and the linearisation `A·δ = b` (3x3 blocks).
//! - `system`: the block system and Gauss-Seidel relaxation; `cholesky`: sparse block Cholesky
//!   with a minimum-degree ordering.
//! - [`gauss_newton`]: the reference optimum (Gauss-Newton, Levenberg-Marquardt safeguard).
//! - [`mlr`]: multilevel relaxation (Frese, Larsson, Duckett 2005), batch and incremental
//!   ([`Mlr`]); `multigrid`: its hierarchy and V-cycle.
//! - [`linear`]: the linear loop correction by covariance traces (eq. 5.12-5.14).
//! - [`lago`]: rotation-first initialisation (headings, then positions, both linear).
//! - [`align`]: errors against a ground truth after the best rigid alignment.
//! - [`formats`]: g2o / TORO / iSAM readers, g2o writer.

pub mod align;
pub mod cost;
pub mod formats;
pub mod gauss_newton;
pub mod lago;
pub mod linear;
pub mod mlr;
pub mod pose2;

mod cholesky;
mod multigrid;
mod system;
#[cfg(test)]
pub(crate) mod testutil;

pub use formats::{parse, parse_as, write_g2o, Format};
pub use mlr::{Mlr, MlrOptions};
pub use pose2::{wrap_angle, Pose2};

use nalgebra::Matrix3;

/// A relative-pose measurement `Z = i_from_j` between nodes `i` and `j` with information `Ω`
/// (inverse covariance over the residual `(x, z, θ)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge2 {
    pub i: usize,
    pub j: usize,
    pub z: Pose2,
    pub information: Matrix3<f64>,
}

/// Nodes (`world_from_node`, node 0 is the gauge and stays fixed) and edges.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseGraph {
    pub nodes: Vec<Pose2>,
    pub edges: Vec<Edge2>,
}

/// Errors of the readers and solvers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("line {line}: {message}")]
    Parse { line: usize, message: String },
    #[error(
        "no VERTEX_SE2/EDGE_SE2 (g2o), VERTEX2/EDGE2 (TORO) or ODOMETRY/LOOP/EDGE2 (iSAM) lines"
    )]
    UnknownFormat,
    #[error("edge {edge}: node {node} out of range (graph has {nodes} nodes)")]
    NodeOutOfRange {
        edge: usize,
        node: usize,
        nodes: usize,
    },
    #[error("edge {edge}: both ends are node {node}")]
    SelfLoop { edge: usize, node: usize },
    #[error("edge {edge}: information is not symmetric positive definite")]
    BadInformation { edge: usize },
    #[error("node {node}: no path of edges to node 0")]
    Disconnected { node: usize },
    #[error(
        "node {node}: no odometry edge from node {node} − 1 to initialise it (no vertices given)"
    )]
    MissingOdometry { node: usize },
    #[error("the system is not positive definite at node {node}")]
    NotPositiveDefinite { node: usize },
}

/// Which solver [`optimise`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Multilevel relaxation (thesis §5.6).
    Mlr,
    /// Sparse Gauss-Newton with a Levenberg-Marquardt safeguard: the reference optimum.
    GaussNewton,
    /// The linear loop correction (eq. 5.12-5.14), one pass.
    Linear,
}

/// The initial estimate the solver starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Init {
    /// The nodes as given (odometry-chained when the file had no vertices).
    Odometry,
    /// Rotation-first: headings, then positions, by linear least squares ([`lago`]).
    Lago,
    /// [`Init::Lago`] when it lowers the cost of the given nodes, else [`Init::Odometry`].
    Auto,
}

/// Options of [`optimise`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    pub method: Method,
    pub init: Init,
    /// Gauss-Newton / MLR outer iterations (relinearisations).
    pub max_iterations: usize,
    /// Gauss-Newton stops when an iteration lowers `F` by less than this fraction (MLR:
    /// `mlr.tolerance`).
    pub tolerance: f64,
    pub mlr: MlrOptions,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::Mlr,
            init: Init::Auto,
            max_iterations: 100,
            tolerance: 1e-6,
            mlr: MlrOptions::default(),
        }
    }
}

/// What a solver did. The graph holds the best estimate found, also when it stopped early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// `F` of the nodes as given.
    pub initial_cost: f64,
    /// `F` after the initialisation (equal to `initial_cost` without one).
    pub init_cost: f64,
    pub final_cost: f64,
    pub iterations: usize,
    pub converged: bool,
    /// Whether the rotation-first initialisation was used.
    pub lago: bool,
}

impl PoseGraph {
    /// `F` at the current nodes.
    pub fn cost(&self) -> f64 {
        cost::total_cost(self)
    }

    /// Checks node indices, self-loops and that every `Ω` is symmetric positive definite.
    pub fn validate(&self) -> Result<(), GraphError> {
        let n = self.nodes.len();
        for (k, e) in self.edges.iter().enumerate() {
            validate_edge(k, e, n)?;
        }
        Ok(())
    }
}

pub(crate) fn validate_edge(k: usize, e: &Edge2, n: usize) -> Result<(), GraphError> {
    for node in [e.i, e.j] {
        if node >= n {
            return Err(GraphError::NodeOutOfRange {
                edge: k,
                node,
                nodes: n,
            });
        }
    }
    if e.i == e.j {
        return Err(GraphError::SelfLoop { edge: k, node: e.i });
    }
    let o = &e.information;
    let symmetric = (o - o.transpose()).amax() <= 1e-9 * o.amax().max(1.0);
    if !symmetric || !o.iter().all(|v| v.is_finite()) || o.cholesky().is_none() {
        return Err(GraphError::BadInformation { edge: k });
    }
    Ok(())
}

/// Optimises `graph` in place with `options.method` from `options.init`.
pub fn optimise(graph: &mut PoseGraph, options: &Options) -> Result<Report, GraphError> {
    graph.validate()?;
    let initial_cost = graph.cost();
    let mut init_cost = initial_cost;
    let mut used_lago = false;
    if options.init != Init::Odometry && graph.nodes.len() > 1 {
        let nodes = lago::initialise(graph)?;
        let lago_cost = cost::cost_at(&nodes, &graph.edges);
        if options.init == Init::Lago || lago_cost < initial_cost {
            graph.nodes = nodes;
            init_cost = lago_cost;
            used_lago = true;
        }
    }
    let (iterations, converged) = match options.method {
        Method::GaussNewton => {
            gauss_newton::gauss_newton(graph, options.max_iterations, options.tolerance)?
        }
        Method::Mlr => {
            let mut mlr = Mlr::new(std::mem::take(graph))?;
            let r = mlr.update(&MlrOptions {
                max_iterations: options.max_iterations,
                ..options.mlr
            });
            *graph = mlr.into_graph();
            (r.iterations, r.converged)
        }
        Method::Linear => {
            linear::correct(graph)?;
            (1, true)
        }
    };
    Ok(Report {
        initial_cost,
        init_cost,
        final_cost: graph.cost(),
        iterations,
        converged,
        lago: used_lago,
    })
}
