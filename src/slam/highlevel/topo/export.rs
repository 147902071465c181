//! What the graph holds, read out for a stored route map ([`crate::maps`]): the kind and
//! covariance of each edge, the nodes' path lengths, the SIFT fingerprints, and every node's
//! global covariance in one pass.

use super::{SiftPrint, Topo};
use crate::camera::StereoRig;
use crate::slam::highlevel::fingerprint::FingerprintId;
use crate::slam::highlevel::handover::compound_planar_with_jacobians;
use crate::vision::sift::SiftFeature;
use nalgebra::{Matrix3, Vector3};

/// What made a graph edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeKind {
    /// A sub-map's odometry, `(k − 1, k)`.
    Odometry,
    /// A fused GPS fix, from the fixed node 0 (`z` = the fused `world_from_node`).
    Anchor,
    /// A SIFT loop closure.
    Loop,
}

/// One SIFT fingerprint of the graph: its node, features and their stereo 3D points in the
/// node's frame (same order).
#[derive(Debug, Clone, Copy)]
pub struct SiftPrintView<'a> {
    pub node: FingerprintId,
    pub features: &'a [SiftFeature],
    pub points_m: &'a [Vector3<f64>],
}

impl<'a> From<&'a SiftPrint> for SiftPrintView<'a> {
    fn from(p: &'a SiftPrint) -> Self {
        Self {
            node: FingerprintId::from_index(p.node),
            features: &p.features,
            points_m: &p.points_m,
        }
    }
}

impl Topo {
    /// The rig the fingerprints' 3D points were triangulated with.
    pub fn rig(&self) -> &StereoRig {
        &self.rig
    }

    /// The kind of each edge of [`Topo::graph`], same order.
    pub fn edge_kinds(&self) -> &[EdgeKind] {
        &self.edge_kinds
    }

    /// The covariance of each edge of [`Topo::graph`], same order.
    pub fn edge_covariances(&self) -> &[Matrix3<f64>] {
        &self.edge_covariance
    }

    /// Each node's path length from the start, metres.
    pub fn travelled_m(&self) -> &[f64] {
        &self.travelled_m
    }

    /// The SIFT fingerprints in the order they were taken.
    pub fn sift_prints(&self) -> impl Iterator<Item = SiftPrintView<'_>> {
        self.prints.iter().map(SiftPrintView::from)
    }

    /// [`Topo::global_covariance`] of every node from one shortest-path tree: Dijkstra from
    /// node 0 run to the end (the early stop of the one-node search settles the same path),
    /// then each node's coupling summation is its parent's compounded with the tree edge,
    /// `P_v = J_a·P_u·J_aᵀ + J_b·C_uv·J_bᵀ` (eq. 5.1-5.3), `O(n²)` instead of `O(n³)`. A node
    /// no path reaches gets zero, as there.
    pub fn global_covariances(&self) -> Vec<Matrix3<f64>> {
        let n = self.graph().nodes.len();
        let (via, order) = self.shortest_path_tree(None);
        let mut pose = vec![Vector3::zeros(); n];
        let mut cov = vec![Matrix3::zeros(); n];
        // Settled order: a node's parent is settled (and computed) before it.
        for &v in &order {
            let Some((u, k, forward)) = via[v] else {
                continue;
            };
            let (z, c) = self.oriented_edge(k, forward);
            let (next, j_a, j_b) = compound_planar_with_jacobians(&pose[u], &z);
            cov[v] = j_a * cov[u] * j_a.transpose() + j_b * c * j_b.transpose();
            pose[v] = next;
        }
        cov
    }
}
