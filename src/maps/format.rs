//! The route map's plain structs (serde), separate from the live filter state.
//!
//! Frames: the map's world plane is the live graph's (`x`, `z` → the map's `x`, `y`, heading
//! `θ` as [`crate::slam::graph::Pose2`]); when the map is georeferenced ([`RouteMap::origin`]
//! set) it is the ENU tangent plane at that origin, `x` east, `y` north. A sub-map's landmarks
//! and a SIFT fingerprint's 3D points are in their node's frame (the camera frame at the node:
//! `x` right, `y` down, `z` forward, metres), so they move with the node when the graph is
//! corrected.
//!
//! Ids: [`RouteId`] and [`VersionId`] are UUIDv7; [`NodeId`], [`LandmarkId`], [`SectionId`]
//! are unique in the map and kept across its versions; a fingerprint is named by
//! `(node, experience)`, a sub-map by the node it starts at (thesis §5.1: each node is the
//! origin of one sub-map).

mod ids;
mod quant;

pub use ids::{ExperienceId, IdError, LandmarkId, NodeId, RouteId, SectionId, VersionId};
pub use quant::{
    bf16_from_f32, f32_from_bf16, pack_descriptor, unpack_descriptor, LandmarkCovariance,
    PoseCovariance, QuantError, QuantPatch, DESCRIPTOR_CODE_MAX, PATCH_LEVELS,
};

use crate::camera::StereoRig;
use crate::slam::graph::Pose2;
use serde::{Deserialize, Serialize};

/// The format this code writes and the only one it reads. A change of any struct below is a
/// new version (with its reader kept, or a migration in the store).
///
/// - 1: the first (Step 10's store).
/// - 2: [`SectionStats::failed_in_row`] (the refresh's rule for a section that failed on
///   two drives running); descriptors as 4-bit codes ([`pack_descriptor`], 64 bytes per
///   keypoint instead of 128: the map's largest part). Version 1 was never written by a released navgate: no reader is
///   kept.
pub const FORMAT_VERSION: u16 = 2;

/// Bytes of one SIFT descriptor (128 bins, quantised to `u8` as OpenCV:
/// `min(255, round(512·d))` of the clipped unit descriptor, see [`crate::vision::sift`]).
pub const DESCRIPTOR_LEN: usize = 128;

/// Stored bytes of one descriptor: two 4-bit codes per byte ([`pack_descriptor`]).
pub const DESCRIPTOR_BYTES: usize = 64;

/// A planar pose `(x, y, θ)`: metres, radians (see the module doc for the frame).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MapPose {
    pub x_m: f64,
    pub y_m: f64,
    pub theta_rad: f64,
}

impl From<Pose2> for MapPose {
    fn from(p: Pose2) -> Self {
        Self {
            x_m: p.x,
            y_m: p.z,
            theta_rad: p.theta,
        }
    }
}

impl From<MapPose> for Pose2 {
    fn from(p: MapPose) -> Self {
        Pose2::new(p.x_m, p.y_m, p.theta_rad)
    }
}

/// The WGS84 origin of the map's tangent plane (degrees, ellipsoidal height in metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Origin {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub h_m: f64,
}

/// A GPS fix fused into a node (thesis §5.7): its fused world pose and covariance, as the
/// anchor edge from the fixed node 0 carried it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GpsAnchor {
    pub pose: MapPose,
    pub covariance: PoseCovariance,
}

/// A high-level node: the origin of one sub-map, every ~10 m (thesis §5.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub id: NodeId,
    /// `world_from_node` as the graph last corrected it.
    pub pose: MapPose,
    /// Its global covariance `P^G` (coupling summation along the least-uncertain path from
    /// node 0, eq. 5.1-5.3).
    pub covariance: PoseCovariance,
    /// Path length from the route's start, metres.
    pub travelled_m: f64,
    pub section: SectionId,
    /// The last GPS fix fused into it, if any.
    pub anchor: Option<GpsAnchor>,
}

/// What made an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EdgeKind {
    /// A sub-map's odometry: `to` is the next sub-map's origin in `from`'s.
    Odometry,
    /// A SIFT loop closure (§5.5), or a constraint between drives against the map.
    Loop,
}

/// A relative-pose constraint between two nodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    pub from: NodeId,
    pub to: NodeId,
    pub kind: EdgeKind,
    /// `from_from_to`.
    pub relative: MapPose,
    pub covariance: PoseCovariance,
}

/// One SIFT keypoint of a fingerprint (eq. 5.7 without its descriptor, which
/// [`SiftFingerprint::descriptors`] holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiftKeypoint {
    /// Left-image pixel `(u, v)`.
    pub px: [f32; 2],
    pub scale_px: f32,
    pub orientation_rad: f32,
    pub octave: i8,
    /// Stereo 3D point in the node's frame, metres.
    pub point_m: [f32; 3],
}

/// A node's SIFT fingerprint for one experience (thesis §5.2, eq. 5.7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiftFingerprint {
    pub node: NodeId,
    pub experience: ExperienceId,
    /// When its images were taken, Unix ms (0 when unknown).
    pub captured_unix_ms: i64,
    pub keypoints: Vec<SiftKeypoint>,
    /// [`DESCRIPTOR_BYTES`] bytes per keypoint ([`pack_descriptor`]), in the keypoints' order (one block, not one
    /// array per keypoint: deflate then sees the bins' statistics across keypoints).
    pub descriptors: Vec<u8>,
}

impl SiftFingerprint {
    /// Keypoint `k`'s descriptor (`None` past the end).
    pub fn descriptor(&self, k: usize) -> Option<[u8; DESCRIPTOR_LEN]> {
        self.descriptors
            .get(k * DESCRIPTOR_BYTES..(k + 1) * DESCRIPTOR_BYTES)
            .map(unpack_descriptor)
    }
}

/// The vehicle's (left camera's) pose in the sub-map when a landmark was initialised
/// (eq. 4.27's viewing-angle test needs it): position and rotation vector `r = θ·axis`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InitPose {
    pub position_m: [f32; 3],
    pub rotation: [f32; 3],
}

impl InitPose {
    pub fn from_isometry(iso: &nalgebra::Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let r = iso.rotation.scaled_axis();
        Self {
            position_m: [t.x as f32, t.y as f32, t.z as f32],
            rotation: [r.x as f32, r.y as f32, r.z as f32],
        }
    }

    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let v =
            |a: [f32; 3]| nalgebra::Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
        nalgebra::Isometry3::new(v(self.position_m), v(self.rotation))
    }
}

/// One landmark of a sub-map, in the frame of the sub-map's node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Landmark {
    pub id: LandmarkId,
    pub position_m: [f32; 3],
    /// Its covariance in the sub-map (none when the source did not carry it).
    pub covariance: Option<LandmarkCovariance>,
    /// The patches as captured: left, then right (none when the source did not carry them).
    pub patches: Vec<QuantPatch>,
    pub init_pose: Option<InitPose>,
}

/// A sub-map's landmarks (the sub-map that starts at `node`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submap {
    pub node: NodeId,
    pub landmarks: Vec<Landmark>,
}

/// How a stretch of the route fared on the drives that saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionStats {
    pub id: SectionId,
    /// Unix ms of the last drive through it (0: never driven since the map was made).
    pub last_seen_unix_ms: i64,
    /// Fraction of its fingerprints and landmarks that matched on that drive, `[0, 1]`.
    pub match_rate: f32,
    pub drives_seen: u32,
    /// Drives in a row on which it failed (a run of fingerprints that no longer matched, or
    /// a match rate below the refresh's `fail_rate`), 0 after a drive it passed.
    pub failed_in_row: u32,
}

/// A route's map, one version of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteMap {
    /// [`FORMAT_VERSION`] when written by this code.
    pub format_version: u16,
    pub route_id: RouteId,
    /// The route's name in a store (see [`crate::maps::validate::check_route_name`]).
    pub name: String,
    pub version_id: VersionId,
    /// The versions this one was made from (none for the first; two or more for a merge of
    /// drives or appliances).
    pub parents: Vec<VersionId>,
    pub created_unix_ms: i64,
    /// The tangent plane's origin; `None` for a map made without GPS (its own frame).
    pub origin: Option<Origin>,
    /// The stereo rig the map was made with (its fingerprints' 3D points and patches depend
    /// on it).
    pub rig: StereoRig,
    pub nodes: Vec<Node>,
    pub edges: Vec<Edge>,
    pub fingerprints: Vec<SiftFingerprint>,
    pub submaps: Vec<Submap>,
    pub sections: Vec<SectionStats>,
}

/// A map's counts, as `navgate maps` prints them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MapSummary {
    pub nodes: usize,
    pub edges: usize,
    pub loop_edges: usize,
    pub anchored_nodes: usize,
    pub fingerprints: usize,
    pub experiences: usize,
    pub keypoints: usize,
    pub submaps: usize,
    pub landmarks: usize,
    pub sections: usize,
    pub length_m: f64,
}

impl RouteMap {
    /// Its counts; the length is the largest node's path length.
    pub fn summary(&self) -> MapSummary {
        let mut experiences: Vec<ExperienceId> =
            self.fingerprints.iter().map(|f| f.experience).collect();
        experiences.sort_unstable();
        experiences.dedup();
        MapSummary {
            nodes: self.nodes.len(),
            edges: self.edges.len(),
            loop_edges: self
                .edges
                .iter()
                .filter(|e| e.kind == EdgeKind::Loop)
                .count(),
            anchored_nodes: self.nodes.iter().filter(|n| n.anchor.is_some()).count(),
            fingerprints: self.fingerprints.len(),
            experiences: experiences.len(),
            keypoints: self.fingerprints.iter().map(|f| f.keypoints.len()).sum(),
            submaps: self.submaps.len(),
            landmarks: self.submaps.iter().map(|s| s.landmarks.len()).sum(),
            sections: self.sections.len(),
            length_m: self.nodes.iter().map(|n| n.travelled_m).fold(0.0, f64::max),
        }
    }
}

#[cfg(test)]
mod tests;
