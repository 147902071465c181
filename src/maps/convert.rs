//! [`RouteMap::from_highlevel`]: the live high level (the frame side's [`HighLevel`] and the
//! graph worker's [`Topo`]) as a route map.
//!
//! - nodes: the graph's corrected `world_from_node` (the worker's, which the frame side
//!   follows), placed in the tangent plane by `enu_from_world` when georeferenced:
//!   `p' = T∘p`, `C' = J·C·Jᵀ` with `J = diag(R(θ_T), 1)`; covariance `P^G` from
//!   [`Topo::global_covariances`]; the node's last anchor edge (a fused fix) as its
//!   [`GpsAnchor`], the latest fusion having seen the most;
//! - edges: odometry and loop edges with their covariances (anchor edges become the nodes'
//!   anchors);
//! - fingerprints: every SIFT fingerprint as experience 0, its descriptors as they are (our SIFT
//!   quantises them to `u8` already), its 3D points in the node frame;
//! - sub-maps: each finished sub-map's landmark positions in its node's frame.
//!
//! What the live types do not carry (docs/route-maps.md): a landmark's covariance, patches and
//! pose at initialisation, and a stable id (the hand-over keeps positions only, so a landmark
//! that moved into the next sub-map is stored in both, under two ids); when each
//! fingerprint's images were taken (all get `created_unix_ms`).

use super::format::{
    pack_descriptor, Edge, EdgeKind, ExperienceId, GpsAnchor, Landmark, LandmarkId, MapPose, Node,
    NodeId, Origin, PoseCovariance, RouteId, RouteMap, SectionId, SectionStats, SiftFingerprint,
    SiftKeypoint, Submap, VersionId, FORMAT_VERSION,
};
use super::validate::ValidateError;
use crate::slam::graph::Pose2;
use crate::slam::highlevel::topo::{self, Topo};
use crate::slam::highlevel::HighLevel;

/// Why a live state gives no map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    #[error("the high level's graph has {graph} nodes but its frame side only {front}")]
    Behind { graph: usize, front: usize },
    #[error("the live state gives an invalid map: {0}")]
    Invalid(ValidateError),
}

impl From<ValidateError> for ConvertError {
    fn from(e: ValidateError) -> Self {
        ConvertError::Invalid(e)
    }
}

/// Where the live world frame lies on the Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Georef {
    pub origin: Origin,
    /// The GPS fusion's alignment (`slam::fusion::frame`: `x` east, `z` north).
    pub enu_from_world: Pose2,
}

/// What the live state does not know about the map it becomes.
#[derive(Debug, Clone, PartialEq)]
pub struct MapMeta {
    pub name: String,
    pub route_id: RouteId,
    pub version_id: VersionId,
    pub parents: Vec<VersionId>,
    pub created_unix_ms: i64,
    pub georef: Option<Georef>,
    /// Sections are this long along the path, metres.
    pub section_length_m: f64,
    /// Each fingerprint keeps at most this many keypoints, the strongest (largest `|D(x̂)|`)
    /// first (0: all): the descriptors are most of a map's size.
    pub max_keypoints: usize,
}

use crate::slam::graph::pose2::rotated_covariance as rotated;

impl RouteMap {
    /// The map of the live high level (module doc); validated.
    pub fn from_highlevel(
        front: &HighLevel,
        topo: &Topo,
        meta: MapMeta,
    ) -> Result<RouteMap, ConvertError> {
        let world = topo.nodes();
        let landmarks_m = front.landmarks_m();
        if landmarks_m.len() < world.len() {
            return Err(ConvertError::Behind {
                graph: world.len(),
                front: landmarks_m.len(),
            });
        }
        let t = meta.georef.map_or(Pose2::IDENTITY, |g| g.enu_from_world);
        let covariances = topo.global_covariances();
        let travelled = topo.travelled_m();
        let section_of = |m: f64| SectionId((m.max(0.0) / meta.section_length_m.max(1.0)) as u32);
        let mut nodes: Vec<Node> = world
            .iter()
            .enumerate()
            .map(|(k, p)| Node {
                id: NodeId(k as u32),
                pose: MapPose::from(t.compose(p)),
                covariance: PoseCovariance::from_matrix(&rotated(&covariances[k], t.theta)),
                travelled_m: travelled.get(k).copied().unwrap_or(0.0),
                section: section_of(travelled.get(k).copied().unwrap_or(0.0)),
                anchor: None,
            })
            .collect();
        let mut edges = Vec::new();
        let graph = topo.graph();
        let kinds = topo.edge_kinds();
        for ((e, kind), c) in graph.edges.iter().zip(kinds).zip(topo.edge_covariances()) {
            let kind = match kind {
                topo::EdgeKind::Anchor => {
                    nodes[e.j].anchor = Some(GpsAnchor {
                        pose: MapPose::from(t.compose(&e.z)),
                        covariance: PoseCovariance::from_matrix(&rotated(c, t.theta)),
                    });
                    continue;
                }
                topo::EdgeKind::Odometry => EdgeKind::Odometry,
                topo::EdgeKind::Loop => EdgeKind::Loop,
            };
            edges.push(Edge {
                from: NodeId(e.i as u32),
                to: NodeId(e.j as u32),
                kind,
                relative: MapPose::from(e.z),
                covariance: PoseCovariance::from_matrix(c),
            });
        }
        let fingerprints = topo
            .sift_prints()
            .map(|p| {
                let mut keep: Vec<usize> = (0..p.features.len()).collect();
                if meta.max_keypoints > 0 && keep.len() > meta.max_keypoints {
                    keep.sort_by(|&a, &b| {
                        p.features[b].response.total_cmp(&p.features[a].response)
                    });
                    keep.truncate(meta.max_keypoints);
                    keep.sort_unstable();
                }
                (p, keep)
            })
            .map(|(p, keep)| SiftFingerprint {
                node: NodeId(p.node.0),
                experience: ExperienceId(0),
                captured_unix_ms: meta.created_unix_ms,
                keypoints: keep
                    .iter()
                    .map(|&k| (&p.features[k], &p.points_m[k]))
                    .map(|(f, x)| SiftKeypoint {
                        px: [f.px.x as f32, f.px.y as f32],
                        scale_px: f.scale_px,
                        orientation_rad: f.orientation_rad,
                        octave: f.octave.clamp(i32::from(i8::MIN), i32::from(i8::MAX)) as i8,
                        point_m: [x.x as f32, x.y as f32, x.z as f32],
                    })
                    .collect(),
                descriptors: keep
                    .iter()
                    .flat_map(|&k| pack_descriptor(&p.features[k].descriptor))
                    .collect(),
            })
            .collect();
        let mut next_id = 0u32;
        let submaps = landmarks_m[..world.len()]
            .iter()
            .enumerate()
            .filter(|(_, points)| !points.is_empty())
            .map(|(k, points)| Submap {
                node: NodeId(k as u32),
                landmarks: points
                    .iter()
                    .map(|y| {
                        next_id += 1;
                        Landmark {
                            id: LandmarkId(next_id),
                            position_m: [y.x as f32, y.y as f32, y.z as f32],
                            covariance: None,
                            patches: Vec::new(),
                            init_pose: None,
                        }
                    })
                    .collect(),
            })
            .collect();
        let mut section_ids: Vec<SectionId> = nodes.iter().map(|n| n.section).collect();
        section_ids.sort_unstable();
        section_ids.dedup();
        let sections = section_ids
            .into_iter()
            .map(|id| SectionStats {
                id,
                last_seen_unix_ms: meta.created_unix_ms,
                match_rate: 1.0,
                drives_seen: 1,
                failed_in_row: 0,
            })
            .collect();
        let map = RouteMap {
            format_version: FORMAT_VERSION,
            route_id: meta.route_id,
            name: meta.name,
            version_id: meta.version_id,
            parents: meta.parents,
            created_unix_ms: meta.created_unix_ms,
            origin: meta.georef.map(|g| g.origin),
            rig: *topo.rig(),
            nodes,
            edges,
            fingerprints,
            submaps,
            sections,
        };
        map.validate()?;
        Ok(map)
    }
}

#[cfg(test)]
mod tests;
