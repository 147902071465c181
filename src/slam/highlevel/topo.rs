//! The high level's graph (thesis §5.1-5.6), meant for a worker thread: fingerprint nodes
//! chained by the sub-maps' odometry edges, SIFT fingerprints with their keypoints' stereo 3D
//! points, loop detection against the SIFT fingerprints inside the global uncertainty region
//! (§5.5), the loop edge and MLR (§5.6).

use super::fingerprint::{keypoints_in_3d, FingerprintId};
use super::handover::compound_planar_with_jacobians;
use super::loop_closure::{fit_planar_pose, in_search_region, line_score, LoopConfig};
use crate::camera::StereoRig;
use crate::rng::SplitMix64;
use crate::slam::graph::{Edge2, Mlr, MlrOptions, Pose2, PoseGraph};
use crate::slam::lowlevel::init::InitParams;
use crate::slam::relocal::{Localiser, MapMatch, RelocQuery};
use crate::vision::sift::{detect_and_describe, match_descriptors, SiftFeature, SiftParams};
use crate::vision::GrayImage;
use nalgebra::{Matrix3, Vector2, Vector3};
use std::time::Instant;

/// A sub-map's edge: the new origin in the previous one, with its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Odometry {
    pub previous_from_new: Pose2,
    pub covariance: Matrix3<f64>,
}

/// One loop query against one candidate (all are logged, for the evaluation).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LoopAttempt {
    pub query: FingerprintId,
    pub candidate: FingerprintId,
    pub matches: usize,
    pub score: f64,
    pub pose_inliers: usize,
    pub accepted: bool,
}

/// What a SIFT fingerprint's processing gave.
#[derive(Debug, Clone, Default)]
pub struct SiftOutcome {
    pub node: FingerprintId,
    pub keypoints: usize,
    pub attempts: Vec<LoopAttempt>,
    /// `world_from_node` of every node after MLR, when a loop was closed.
    pub corrected: Option<Vec<Pose2>>,
    pub sift_ms: f64,
    pub query_ms: f64,
    pub mlr_ms: f64,
    /// With a route map: the query of the map, and its matches (most pose inliers first).
    pub map_query: Option<RelocQuery>,
    pub map_matches: Vec<MapMatch>,
}

struct SiftPrint {
    node: usize,
    features: Vec<SiftFeature>,
    points_m: Vec<Vector3<f64>>,
}

/// The fingerprint graph and its loop closing.
pub struct Topo {
    rig: StereoRig,
    stereo: InitParams,
    loops: LoopConfig,
    sift: SiftParams,
    mlr: Mlr,
    /// Covariance of each graph edge (Dijkstra weights, coupling summation).
    edge_covariance: Vec<Matrix3<f64>>,
    /// What made each graph edge.
    edge_kinds: Vec<EdgeKind>,
    travelled_m: Vec<f64>,
    /// Path lengths of the nodes with an anchor (a fused fix or a map constraint), ascending.
    anchored_m: Vec<f64>,
    prints: Vec<SiftPrint>,
    rng: SplitMix64,
    /// A loop's correction is still converging ([`Topo::refine`]).
    unconverged: bool,
    /// The stored route map's fingerprints, when one is active.
    localiser: Option<Localiser>,
    /// The live world frame on the map's plane, as the frame side last knew it.
    map_from_world: Option<Pose2>,
}

impl Topo {
    /// A graph with node 0 (the start frame's origin) only.
    pub fn new(rig: StereoRig, stereo: InitParams, loops: LoopConfig) -> Self {
        let graph = PoseGraph {
            nodes: vec![Pose2::IDENTITY],
            edges: Vec::new(),
        };
        Self {
            rig,
            stereo,
            loops,
            sift: SiftParams::default(),
            mlr: Mlr::new(graph).expect("a graph without edges is valid"),
            edge_covariance: Vec::new(),
            edge_kinds: Vec::new(),
            travelled_m: vec![0.0],
            anchored_m: Vec::new(),
            prints: Vec::new(),
            rng: SplitMix64::new(0x700, 1),
            unconverged: false,
            localiser: None,
            map_from_world: None,
        }
    }

    /// Relocalise every later SIFT fingerprint in this stored route.
    pub fn set_localiser(&mut self, localiser: Localiser) {
        self.localiser = Some(localiser);
    }

    pub fn localiser(&self) -> Option<&Localiser> {
        self.localiser.as_ref()
    }

    pub fn nodes(&self) -> &[Pose2] {
        &self.mlr.graph().nodes
    }

    pub fn graph(&self) -> &PoseGraph {
        self.mlr.graph()
    }

    /// Appends the node a hand-over started, `travelled_m` from the start; its estimate is the
    /// previous node's composed with the odometry. Returns its index.
    pub fn add_node(&mut self, odometry: &Odometry, travelled_m: f64) -> usize {
        let prev = self.nodes().len() - 1;
        let world = self.nodes()[prev].compose(&odometry.previous_from_new);
        let k = self.mlr.add_node(world);
        let information = odometry
            .covariance
            .try_inverse()
            .filter(|o| o.iter().all(|v| v.is_finite()) && o.cholesky().is_some())
            .unwrap_or_else(|| Matrix3::from_diagonal(&Vector3::new(1e6, 1e6, 1e8)));
        let edge = Edge2 {
            i: prev,
            j: k,
            z: odometry.previous_from_new,
            information: (information + information.transpose()) * 0.5,
        };
        if self.mlr.add_edge(edge).is_ok() {
            self.edge_covariance.push(odometry.covariance);
            self.edge_kinds.push(EdgeKind::Odometry);
        }
        self.travelled_m.push(travelled_m);
        k
    }

    /// A GPS fix fused into `node` (thesis §5.7, the high level): an edge from the fixed node
    /// 0 (`world_from_node` is then `node0_from_node`) with the fused covariance, and MLR
    /// steps until it has converged. `false` if the covariance is not positive definite.
    pub fn add_anchor(
        &mut self,
        node: usize,
        world_from_node: Pose2,
        covariance: &Matrix3<f64>,
    ) -> bool {
        let Some(information) = covariance
            .try_inverse()
            .filter(|o| o.iter().all(|v| v.is_finite()) && o.cholesky().is_some())
        else {
            return false;
        };
        let edge = Edge2 {
            i: 0,
            j: node,
            z: world_from_node,
            information: (information + information.transpose()) * 0.5,
        };
        if self.mlr.add_edge(edge).is_err() {
            return false;
        }
        self.edge_covariance.push(*covariance);
        self.edge_kinds.push(EdgeKind::Anchor);
        self.unconverged = true;
        let at = self.travelled_m[node];
        let k = self.anchored_m.partition_point(|&m| m < at);
        if self.anchored_m.get(k) != Some(&at) {
            self.anchored_m.insert(k, at);
        }
        true
    }

    /// Path from the node `travelled_m` along to the nearest anchored node, metres (the whole
    /// path from the start when none is).
    fn unanchored_m(&self, travelled_m: f64) -> f64 {
        let k = self.anchored_m.partition_point(|&m| m < travelled_m);
        let after = self.anchored_m.get(k).map(|m| m - travelled_m);
        let before = k.checked_sub(1).map(|i| travelled_m - self.anchored_m[i]);
        match (before, after) {
            (Some(b), Some(a)) => b.min(a),
            (Some(x), None) | (None, Some(x)) => x,
            (None, None) => travelled_m,
        }
    }

    /// Takes the SIFT fingerprint of `node` from its stereo pair (eq. 5.7), looks for a loop
    /// among the earlier ones inside the region (§5.5), and on an accepted one adds the loop
    /// edge and runs MLR.
    pub fn add_sift(&mut self, node: usize, left: &GrayImage, right: &GrayImage) -> SiftOutcome {
        let t = Instant::now();
        // Contrast stretched first: a fingerprint in a tunnel or at dusk is as distinctive as
        // one by day (SIFT's contrast threshold is absolute); the stereo match (NSSD) is
        // gain-invariant and uses the images as they are.
        let detected = detect_and_describe(&left.stretched(0.01, 0.99), &self.sift);
        let pairs = detected.iter().map(|f| (f.px, f.descriptor));
        let with_3d = keypoints_in_3d(&self.rig, left, right, pairs, &self.stereo);
        // keypoints_in_3d keeps the order and drops some: pair them back by pixel.
        let mut features = Vec::with_capacity(with_3d.len());
        let mut points_m = Vec::with_capacity(with_3d.len());
        let mut it = detected.into_iter();
        for k in &with_3d {
            for f in it.by_ref() {
                if f.px == k.px_left && f.descriptor == k.descriptor {
                    features.push(f);
                    points_m.push(k.p_vehicle_m);
                    break;
                }
            }
        }
        let mut out = SiftOutcome {
            node: FingerprintId::from_index(node),
            keypoints: features.len(),
            sift_ms: t.elapsed().as_secs_f64() * 1e3,
            ..SiftOutcome::default()
        };
        let query = SiftPrint {
            node,
            features,
            points_m,
        };
        let t = Instant::now();
        // `P^G` of the node, for the loop region and the map query (again after a loop edge).
        let cov_q = self.global_covariance(node);
        let best = self.best_loop(&query, &cov_q, &mut out.attempts);
        out.query_ms = t.elapsed().as_secs_f64() * 1e3;
        if let Some((candidate, c_from_q, covariance)) = best {
            let t = Instant::now();
            if let Some(information) = covariance.try_inverse() {
                let edge = Edge2 {
                    i: candidate,
                    j: node,
                    z: c_from_q,
                    information: (information + information.transpose()) * 0.5,
                };
                if self.mlr.add_edge(edge).is_ok() {
                    self.edge_covariance.push(covariance);
                    self.edge_kinds.push(EdgeKind::Loop);
                    self.mlr.update(&MlrOptions::incremental());
                    self.unconverged = true;
                    out.corrected = Some(self.nodes().to_vec());
                }
            }
            out.mlr_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        let cov_q = if out.corrected.is_some() {
            self.global_covariance(node)
        } else {
            cov_q
        };
        self.query_map(&query, &cov_q, &mut out);
        self.prints.push(query);
        out
    }

    /// The stored route's query (module [`crate::slam::relocal`]): near the node's map-plane
    /// position with its global covariance rotated into the map's plane,
    /// `C' = R·C_xy·Rᵀ`, when the live frame is placed; over the whole route otherwise.
    fn query_map(&mut self, q: &SiftPrint, cov_q: &Matrix3<f64>, out: &mut SiftOutcome) {
        if self.localiser.is_none() {
            return;
        }
        let prior = self.map_from_world.map(|t| {
            let at = t.compose(&self.nodes()[q.node]).translation();
            let c = cov_q.fixed_view::<2, 2>(0, 0).into_owned();
            let r = t.rotation();
            (at, r * c * r.transpose())
        });
        let (f, b) = (self.rig.left.fx, self.rig.baseline_m());
        let width = f64::from(self.rig.left.width);
        let Some(localiser) = self.localiser.as_mut() else {
            return;
        };
        let (m, report) =
            localiser.query(&q.features, &q.points_m, prior, &self.loops, width, f, b);
        out.map_query = Some(report);
        out.map_matches = m;
    }

    /// One more incremental MLR step while the last loop's correction has not converged (the
    /// worker calls it when idle): the corrected nodes if it moved them. A loop edge gets one
    /// relinearisation at once (≤ a few ms) and the rest in these steps.
    pub fn refine(&mut self) -> Option<Vec<Pose2>> {
        if !self.unconverged {
            return None;
        }
        let r = self.mlr.update(&MlrOptions::incremental());
        let default_tolerance = MlrOptions::default().tolerance;
        if r.initial_cost - r.final_cost <= default_tolerance * r.initial_cost {
            self.unconverged = false;
        }
        (r.final_cost < r.initial_cost).then(|| self.nodes().to_vec())
    }

    /// MLR to convergence: the final map.
    pub fn finish(&mut self) {
        self.mlr.update(&MlrOptions::default());
        self.unconverged = false;
    }

    /// The candidate with the most pose inliers among those that pass the line score and
    /// the geometric check.
    fn best_loop(
        &mut self,
        q: &SiftPrint,
        cov_q: &Matrix3<f64>,
        attempts: &mut Vec<LoopAttempt>,
    ) -> Option<(usize, Pose2, Matrix3<f64>)> {
        let cfg = self.loops;
        let world_q = self.nodes()[q.node];
        let cov_xy = cov_q.fixed_view::<2, 2>(0, 0).into_owned();
        let here = world_q.translation();
        let mut best: Option<(usize, Pose2, Matrix3<f64>, usize)> = None;
        for c in &self.prints {
            let between = self.travelled_m[q.node] - self.travelled_m[c.node];
            let there = self.nodes()[c.node].translation();
            // The drift since the nearest anchors, when they are closer than the path between.
            let drifting = between.min(
                self.unanchored_m(self.travelled_m[q.node])
                    + self.unanchored_m(self.travelled_m[c.node]),
            );
            let region = if between < cfg.chain_trust_m {
                (there - here).norm()
                    <= cfg
                        .min_search_radius_m
                        .max(cfg.drift_radius_fraction * drifting)
            } else {
                in_search_region(&here, &cov_xy, &there, drifting, &cfg)
            };
            if between < cfg.exclude_recent_m || !region {
                continue;
            }
            let matches = match_descriptors(&q.features, &c.features, cfg.match_ratio);
            let px: Vec<(Vector2<f64>, Vector2<f64>)> = matches
                .iter()
                .map(|&(i, j, _)| (q.features[i].px, c.features[j].px))
                .collect();
            let line = line_score(&px, f64::from(self.rig.left.width), &cfg, &mut self.rng);
            let mut attempt = LoopAttempt {
                query: FingerprintId::from_index(q.node),
                candidate: FingerprintId::from_index(c.node),
                matches: matches.len(),
                score: line.score,
                pose_inliers: 0,
                accepted: false,
            };
            if line.score >= cfg.min_score {
                let pairs: Vec<(Vector3<f64>, Vector3<f64>)> = line
                    .inliers
                    .iter()
                    .map(|&k| (c.points_m[matches[k].1], q.points_m[matches[k].0]))
                    .collect();
                let (f, b) = (self.rig.left.fx, self.rig.baseline_m());
                if let Some(fit) = fit_planar_pose(&pairs, f, b, &cfg, &mut self.rng) {
                    attempt.pose_inliers = fit.inliers.len();
                    // The loop must agree with the graph's own `c_from_q` within what the
                    // region allowed, with a 3 m floor instead of its 15 m: near anchors (a
                    // route map's constraints in a tunnel) a view aliased by one lamp spacing
                    // lies inside the region but far from the graph.
                    let estimate = self.nodes()[c.node].between(&self.nodes()[q.node]);
                    let off = (Vector2::new(fit.c_from_q.x, fit.c_from_q.y)
                        - estimate.translation())
                    .norm();
                    let mut tolerance =
                        cfg.consistency_floor_m + cfg.drift_radius_fraction * drifting;
                    if between >= cfg.chain_trust_m {
                        tolerance =
                            tolerance.max(cfg.search_sigma * cov_xy.trace().max(0.0).sqrt());
                    }
                    attempt.accepted = off <= tolerance;
                    if attempt.accepted && best.as_ref().is_none_or(|b| fit.inliers.len() > b.3) {
                        let z = Pose2::from_vector(&fit.c_from_q);
                        best = Some((c.node, z, fit.covariance, fit.inliers.len()));
                    }
                }
            }
            attempts.push(attempt);
        }
        best.map(|(c, z, cov, _)| (c, z, cov))
    }

    /// Dijkstra from node 0 over the edges weighted by their covariance's trace, to the end
    /// or until `stop_at` is settled: each node's tree edge `(parent, edge, forward)` and the
    /// nodes in settled order (a parent before its children).
    fn shortest_path_tree(&self, stop_at: Option<usize>) -> (Vec<Option<TreeEdge>>, Vec<usize>) {
        let graph = self.graph();
        let n = graph.nodes.len();
        let mut adjacency: Vec<Vec<(usize, usize, bool)>> = vec![Vec::new(); n];
        for (k, e) in graph.edges.iter().enumerate() {
            adjacency[e.i].push((e.j, k, true));
            adjacency[e.j].push((e.i, k, false));
        }
        let mut dist = vec![f64::INFINITY; n];
        let mut via: Vec<Option<TreeEdge>> = vec![None; n];
        let mut done = vec![false; n];
        let mut order = Vec::with_capacity(n);
        dist[0] = 0.0;
        for _ in 0..n {
            let Some(u) = (0..n)
                .filter(|&u| !done[u] && dist[u].is_finite())
                .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
            else {
                break;
            };
            done[u] = true;
            order.push(u);
            if stop_at == Some(u) {
                break;
            }
            for &(v, k, forward) in &adjacency[u] {
                let d = dist[u] + self.edge_covariance[k].trace();
                if d < dist[v] {
                    dist[v] = d;
                    via[v] = Some((u, k, forward));
                }
            }
        }
        (via, order)
    }

    /// Edge `k` as walked from its parent: `(z, C)`, or its inverse's when walked backwards.
    fn oriented_edge(&self, k: usize, forward: bool) -> (Vector3<f64>, Matrix3<f64>) {
        let e = &self.graph().edges[k];
        if forward {
            (e.z.to_vector(), self.edge_covariance[k])
        } else {
            inverse_with_covariance(&e.z, &self.edge_covariance[k])
        }
    }

    /// `P^G` of `node` (eq. 5.1-5.3): coupling summation of the edges' covariances along the
    /// path from node 0 with the least summed trace (Dijkstra), an edge walked backwards
    /// contributing its inverse's covariance.
    pub fn global_covariance(&self, node: usize) -> Matrix3<f64> {
        let (via, _) = self.shortest_path_tree(Some(node));
        let mut path = Vec::new();
        let mut v = node;
        while let Some((u, k, forward)) = via[v] {
            path.push((k, forward));
            v = u;
        }
        let mut pose = Vector3::zeros();
        let mut cov = Matrix3::zeros();
        for &(k, forward) in path.iter().rev() {
            let (z, c) = self.oriented_edge(k, forward);
            let (next, j_a, j_b) = compound_planar_with_jacobians(&pose, &z);
            cov = j_a * cov * j_a.transpose() + j_b * c * j_b.transpose();
            pose = next;
        }
        cov
    }
}

/// `z⁻¹ = (−R(θ)ᵀ·t, −θ)` and its covariance `J·C·Jᵀ`.
/// A node's edge in the shortest-path tree: (parent, edge index, walked forward).
type TreeEdge = (usize, usize, bool);

fn inverse_with_covariance(z: &Pose2, c: &Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let (s, co) = z.theta.sin_cos();
    let (x, y) = (z.x, z.z);
    let inv = z.inverse().to_vector();
    // ∂(−Rᵀt)/∂θ with Rᵀ = [[c, s], [−s, c]].
    let j = Matrix3::new(
        -co,
        -s,
        s * x - co * y,
        s,
        -co,
        co * x + s * y,
        0.0,
        0.0,
        -1.0,
    );
    (inv, j * c * j.transpose())
}

mod export;
mod jobs;
pub use export::{EdgeKind, SiftPrintView};
pub use jobs::{GraphJob, GraphNews};

#[cfg(test)]
mod tests;
