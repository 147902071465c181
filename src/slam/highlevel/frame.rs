//! The high level's frame-side half (thesis §5.1-5.2): turns each hand-over into a fingerprint
//! node, asks for a SIFT fingerprint after each turn, and places the vehicle in the world
//! frame through its sub-map's node, `world_from_vehicle = world_from_node ∘ node_from_vehicle`
//! (planar). The graph itself ([`super::topo::Topo`]) runs on a worker; its corrections come
//! back as new node poses.

use super::fingerprint::{FingerprintConfig, FingerprintId, TurnDetector};
use super::handover::planar_pose;
use super::topo::Odometry;
use crate::slam::graph::Pose2;
use crate::slam::lowlevel::estimate::LocalEstimate;

/// What the frame loop must pass to the graph worker after a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GraphRequest {
    /// A new node (`node`) after a hand-over, `travelled_m` from the start.
    Node {
        node: FingerprintId,
        odometry: Odometry,
        travelled_m: f64,
    },
    /// Take node `node`'s SIFT fingerprint from this frame's stereo pair.
    Sift { node: FingerprintId },
    /// A GPS fix fused into node `node` (see [`crate::slam::fusion::frame`]): its world pose and
    /// covariance, an edge from the fixed node 0.
    Anchor {
        node: FingerprintId,
        world_from_node: Pose2,
        covariance: nalgebra::Matrix3<f64>,
    },
}

/// The frame loop's view of the graph.
#[derive(Debug, Clone)]
pub struct HighLevel {
    turns: TurnDetector,
    /// `world_from_node` as last known (corrected ones replaced, later ones re-chained).
    world_from_node: Vec<Pose2>,
    /// `odometry[k]`: node `k + 1` in node `k`.
    odometry: Vec<Pose2>,
    travelled_m: f64,
    last_world: Option<Pose2>,
    sift_due: bool,
    sift_every_m: f64,
    /// Path length at the last SIFT request.
    last_sift_m: f64,
    /// `landmarks_m[k]`: the landmarks of the sub-map that started at node `k`, in its frame.
    landmarks_m: Vec<Vec<nalgebra::Vector3<f64>>>,
    /// Nodes placed by a GPS fix: a correction that does not cover them yet keeps them.
    anchored: Vec<bool>,
    /// Metres of world per metre of vision odometry (1 until GPS measures it, see
    /// [`crate::slam::fusion::window`]).
    odometry_scale: f64,
}

/// One frame's high-level result.
#[derive(Debug, Clone, PartialEq)]
pub struct HighLevelFrame {
    pub world_from_vehicle: Pose2,
    /// The node the vehicle's sub-map starts at.
    pub node: FingerprintId,
    pub requests: Vec<GraphRequest>,
    /// Ask the low level for a hand-over now (a SIFT fingerprint is due at the next node).
    pub request_handover: bool,
}

impl HighLevel {
    pub fn new(cfg: FingerprintConfig) -> Self {
        Self {
            turns: TurnDetector::new(cfg),
            world_from_node: vec![Pose2::IDENTITY],
            odometry: Vec::new(),
            travelled_m: 0.0,
            last_world: None,
            sift_due: false,
            sift_every_m: cfg.sift_every_m,
            last_sift_m: 0.0,
            landmarks_m: vec![Vec::new()],
            anchored: vec![false],
            odometry_scale: 1.0,
        }
    }

    /// The current node.
    pub fn node(&self) -> FingerprintId {
        FingerprintId::from_index(self.world_from_node.len() - 1)
    }

    pub fn world_from_node(&self) -> &[Pose2] {
        &self.world_from_node
    }

    /// `landmarks_m()[k]`: the landmarks of the sub-map that started at node `k`, in its frame
    /// (empty until its hand-over).
    pub fn landmarks_m(&self) -> &[Vec<nalgebra::Vector3<f64>>] {
        &self.landmarks_m
    }

    /// Scales the vision odometry of the nodes and sub-map poses from now on:
    /// `t ← s·t`, `P ← J·P·Jᵀ`, `J = diag(s, s, 1)`.
    pub fn set_odometry_scale(&mut self, scale: f64) {
        self.odometry_scale = scale;
    }

    pub fn odometry_scale(&self) -> f64 {
        self.odometry_scale
    }

    /// Path length of the vehicle so far, metres (world frame, scaled odometry).
    pub fn travelled_m(&self) -> f64 {
        self.travelled_m
    }

    /// Follows one low-level estimate (see the module doc).
    pub fn on_estimate(&mut self, e: &LocalEstimate) -> HighLevelFrame {
        let mut requests = Vec::new();
        let s = self.odometry_scale;
        if let Some(h) = &e.handover {
            let z = scaled(planar(&h.previous_from_new), s);
            let prev = self.node().index();
            let world = self.world_from_node[prev].compose(&z);
            self.world_from_node.push(world);
            self.odometry.push(z);
            self.landmarks_m[prev] = h.previous_landmarks_m.clone();
            self.landmarks_m.push(Vec::new());
            self.anchored.push(false);
            let node = self.node();
            requests.push(GraphRequest::Node {
                node,
                odometry: Odometry {
                    previous_from_new: z,
                    covariance: scaled_covariance(&h.pose_covariance_planar, s),
                },
                travelled_m: self.travelled_m,
            });
            if self.sift_due {
                self.sift_due = false;
                requests.push(GraphRequest::Sift { node });
            }
        }
        let node = self.node();
        let world_from_vehicle =
            self.world_from_node[node.index()].compose(&scaled(planar(&e.submap_from_vehicle), s));
        if let Some(last) = self.last_world {
            self.travelled_m += (world_from_vehicle.translation() - last.translation()).norm();
        }
        self.last_world = Some(world_from_vehicle);
        let mut turned = !e.lost && self.turns.update(e.t_s, world_from_vehicle.theta);
        let far =
            self.sift_every_m > 0.0 && self.travelled_m - self.last_sift_m >= self.sift_every_m;
        turned |= !e.lost && far && !self.sift_due;
        if turned {
            self.sift_due = true;
            self.last_sift_m = self.travelled_m;
        }
        HighLevelFrame {
            world_from_vehicle,
            node,
            requests,
            request_handover: turned,
        }
    }

    /// A SIFT fingerprint every `m` metres from now on besides the turns' (0: at turns only).
    pub fn set_sift_every_m(&mut self, m: f64) {
        self.sift_every_m = m;
    }

    pub fn sift_every_m(&self) -> f64 {
        self.sift_every_m
    }

    /// A SIFT fingerprint at the next node (a stored route's fingerprint is being passed);
    /// `false` when one is due already. The spacing rule counts from here.
    pub fn request_sift(&mut self) -> bool {
        if self.sift_due {
            return false;
        }
        self.sift_due = true;
        self.last_sift_m = self.travelled_m;
        true
    }

    /// The landmarks of every finished sub-map in the world frame through their node's current
    /// pose, on the ground plane's level (eq. 5.21: the 2D correction back to 3D with height
    /// 0): `p_w = (x, 0, z) + R_y(ψ)·p`, so MLR's corrections move them with their node.
    pub fn world_landmarks(&self) -> Vec<nalgebra::Vector3<f64>> {
        self.world_from_node
            .iter()
            .zip(&self.landmarks_m)
            .flat_map(|(node, points)| {
                let iso = nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::new(node.x, 0.0, node.z),
                    nalgebra::UnitQuaternion::from_axis_angle(
                        &nalgebra::Vector3::y_axis(),
                        -node.theta,
                    ),
                );
                points
                    .iter()
                    .map(move |p| iso * nalgebra::Point3::from(*p))
                    .map(|p| p.coords)
            })
            .collect()
    }

    /// Places node `node` at a fused GPS pose (the current node: later ones are re-chained
    /// from it) and returns the graph's anchor request.
    pub fn anchor(
        &mut self,
        node: FingerprintId,
        world_from_node: Pose2,
        covariance: nalgebra::Matrix3<f64>,
    ) -> GraphRequest {
        let k0 = node.index();
        self.world_from_node[k0] = world_from_node;
        self.anchored[k0] = true;
        for k in k0 + 1..self.world_from_node.len() {
            self.world_from_node[k] = self.world_from_node[k - 1].compose(&self.odometry[k - 1]);
        }
        self.last_world = None;
        GraphRequest::Anchor {
            node,
            world_from_node,
            covariance,
        }
    }

    /// Takes the graph worker's corrected `world_from_node` for nodes `0..corrected.len()`;
    /// the nodes added since are re-chained from their odometry, except those a GPS fix placed.
    pub fn apply_correction(&mut self, corrected: &[Pose2]) {
        let n = corrected.len().min(self.world_from_node.len());
        self.world_from_node[..n].copy_from_slice(&corrected[..n]);
        for k in n.max(1)..self.world_from_node.len() {
            if !self.anchored[k] {
                self.world_from_node[k] =
                    self.world_from_node[k - 1].compose(&self.odometry[k - 1]);
            }
        }
        self.last_world = None;
    }
}

fn planar(pose: &nalgebra::Isometry3<f64>) -> Pose2 {
    Pose2::from_vector(&planar_pose(pose))
}

/// `pose` with its translation times `s`.
pub fn scaled(pose: Pose2, s: f64) -> Pose2 {
    Pose2::new(pose.x * s, pose.z * s, pose.theta)
}

/// `J·P·Jᵀ` with `J = diag(s, s, 1)`.
pub fn scaled_covariance(p: &nalgebra::Matrix3<f64>, s: f64) -> nalgebra::Matrix3<f64> {
    let j = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(s, s, 1.0));
    j * p * j
}

#[cfg(test)]
mod tests;
