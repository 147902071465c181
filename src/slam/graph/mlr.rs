//! Multilevel relaxation (Frese, Larsson, Duckett 2005; thesis §5.6, eq. 5.18-5.20): linearise
//! `F` into `A·δ = b`, solve it approximately by V-cycles on the node hierarchy
//! (`multigrid`), step `x ← x ⊞ α·δ` with `α` halved until `F` falls, repeat. [`Mlr`] keeps the
//! hierarchy so that a new edge costs one or two cycles from the current estimate.

use super::cost::{cost_at, linearise, local_cost, residual_jacobians};
use super::multigrid::Hierarchy;
use super::pose2::Pose2;
use super::system::BlockSystem;
use super::{validate_edge, Edge2, GraphError, PoseGraph, Report};
use nalgebra::{Matrix3, Vector3};

/// Parameters of [`Mlr::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlrOptions {
    /// Relinearisations at most.
    pub max_iterations: usize,
    /// Stop when an iteration lowers `F` by less than this fraction.
    pub tolerance: f64,
    /// V-cycles per linearisation at most.
    pub max_cycles: usize,
    /// Stop the cycles when `‖b − A·δ‖ ≤ linear_tolerance·‖b‖`.
    pub linear_tolerance: f64,
    /// Gauss-Seidel sweeps before and after the coarse correction.
    pub pre_sweeps: usize,
    pub post_sweeps: usize,
    /// A level with at most this many nodes is solved by dense Cholesky.
    pub coarsest_nodes: usize,
}

impl Default for MlrOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-4,
            max_cycles: 8,
            linear_tolerance: 1e-3,
            pre_sweeps: 1,
            post_sweeps: 1,
            coarsest_nodes: 24,
        }
    }
}

impl MlrOptions {
    /// After one new edge: one relinearisation, at most three preconditioned V-cycles.
    pub fn incremental() -> Self {
        Self {
            max_iterations: 1,
            max_cycles: 3,
            linear_tolerance: 1e-2,
            ..Self::default()
        }
    }
}

/// An incremental MLR optimiser owning its graph. Node 0 is the gauge.
#[derive(Debug, Clone)]
pub struct Mlr {
    graph: PoseGraph,
    pair_of_edge: Vec<u32>,
    edges_of_node: Vec<Vec<u32>>,
    hierarchy: Hierarchy,
}

impl Mlr {
    /// Takes a validated graph; builds the hierarchy's patterns.
    pub fn new(graph: PoseGraph) -> Result<Self, GraphError> {
        graph.validate()?;
        let mut mlr = Mlr {
            hierarchy: Hierarchy::new(
                BlockSystem::new(graph.nodes.len()),
                MlrOptions::default().coarsest_nodes,
                0,
            ),
            graph: PoseGraph {
                nodes: graph.nodes,
                edges: Vec::with_capacity(graph.edges.len()),
            },
            pair_of_edge: Vec::new(),
            edges_of_node: Vec::new(),
        };
        mlr.edges_of_node = vec![Vec::new(); mlr.graph.nodes.len()];
        for e in graph.edges {
            mlr.push_edge(e);
        }
        mlr.hierarchy.sync();
        Ok(mlr)
    }

    pub fn graph(&self) -> &PoseGraph {
        &self.graph
    }

    pub fn into_graph(self) -> PoseGraph {
        self.graph
    }

    /// Appends a node at `world_from_node`; returns its index.
    pub fn add_node(&mut self, world_from_node: Pose2) -> usize {
        self.graph.nodes.push(world_from_node);
        self.edges_of_node.push(Vec::new());
        self.hierarchy.levels[0].resize(self.graph.nodes.len());
        self.hierarchy.sync();
        self.graph.nodes.len() - 1
    }

    /// Appends an edge between existing nodes (validated); call [`Mlr::update`] after.
    pub fn add_edge(&mut self, edge: Edge2) -> Result<(), GraphError> {
        validate_edge(self.graph.edges.len(), &edge, self.graph.nodes.len())?;
        self.push_edge(edge);
        self.hierarchy.sync();
        Ok(())
    }

    fn push_edge(&mut self, e: Edge2) {
        let k = self.graph.edges.len() as u32;
        self.pair_of_edge
            .push(self.hierarchy.levels[0].pair(e.i, e.j));
        self.edges_of_node[e.i].push(k);
        self.edges_of_node[e.j].push(k);
        self.graph.edges.push(e);
    }

    /// Optimises from the current estimate (see the module doc). The graph keeps the best
    /// estimate; `converged` when the last iteration lowered `F` by less than `tolerance·F`.
    pub fn update(&mut self, o: &MlrOptions) -> Report {
        if self.hierarchy.coarsest_nodes() != o.coarsest_nodes.max(1) {
            self.hierarchy.set_coarsest_nodes(o.coarsest_nodes);
        }
        let initial_cost = cost_at(&self.graph.nodes, &self.graph.edges);
        let mut cost = initial_cost;
        let mut iterations = 0;
        let mut converged = self.graph.nodes.len() < 2;
        while !converged && iterations < o.max_iterations {
            iterations += 1;
            let nodes = &self.graph.nodes;
            linearise(
                nodes,
                &self.graph.edges,
                &self.pair_of_edge,
                0,
                &mut self.hierarchy.levels[0],
            );
            self.hierarchy.prepare(nodes);
            let (delta, _) = self.hierarchy.solve(
                o.pre_sweeps,
                o.post_sweeps,
                o.linear_tolerance,
                o.max_cycles.max(1),
            );
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..8 {
                let trial: Vec<Pose2> = nodes
                    .iter()
                    .zip(&delta)
                    .map(|(p, d)| p.plus(&(d * alpha)))
                    .collect();
                let c = cost_at(&trial, &self.graph.edges);
                if c < cost {
                    accepted = Some((trial, c));
                    break;
                }
                alpha *= 0.5;
            }
            match accepted {
                Some((trial, c)) => {
                    converged = cost - c < o.tolerance * cost;
                    self.graph.nodes = trial;
                    cost = c;
                }
                None => converged = true,
            }
        }
        Report {
            initial_cost,
            init_cost: initial_cost,
            final_cost: cost,
            iterations,
            converged,
            lago: false,
        }
    }

    /// `sweeps` nonlinear relaxation sweeps: each node `k ≥ 1` in turn takes the Gauss-Newton
    /// step of the edges touching it, `δ_k = −H_kk⁻¹·g_k`, halved until their cost falls
    /// (else kept). Never raises `F`; returns it.
    pub fn relax(&mut self, sweeps: usize) -> f64 {
        for _ in 0..sweeps {
            for k in 1..self.graph.nodes.len() {
                self.relax_node(k);
            }
        }
        cost_at(&self.graph.nodes, &self.graph.edges)
    }

    fn relax_node(&mut self, k: usize) {
        let touching = &self.edges_of_node[k];
        let nodes = &mut self.graph.nodes;
        let mut h = Matrix3::zeros();
        let mut g = Vector3::zeros();
        for &p in touching {
            let e = &self.graph.edges[p as usize];
            let (r, ji, jj) = residual_jacobians(&nodes[e.i], &nodes[e.j], &e.z);
            let jk = if e.i == k { ji } else { jj };
            h += jk.transpose() * e.information * jk;
            g += jk.transpose() * (e.information * r);
        }
        let Some(step) = h.cholesky().map(|c| -c.solve(&g)) else {
            return;
        };
        let before = local_cost(nodes, &self.graph.edges, touching);
        let start = nodes[k];
        let mut alpha = 1.0;
        for _ in 0..6 {
            nodes[k] = start.plus(&(step * alpha));
            if local_cost(nodes, &self.graph.edges, touching) < before {
                return;
            }
            alpha *= 0.5;
        }
        nodes[k] = start;
    }
}

#[cfg(test)]
mod tests;
