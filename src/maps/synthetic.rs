//! Seeded synthetic route maps of a given length: what the size per km is measured on
//! (docs/route-maps.md), what the store's tests and the crash test's child save.
//!
//! The route is a staircase of `turn_every_m` straights joined by 90° turns (left and right in
//! turn), a node every `node_spacing_m` with a GPS anchor on `anchored_fraction` of them, an
//! odometry edge between consecutive nodes and a loop edge from every fourth fingerprint to
//! the one before it. At each turn's node one SIFT fingerprint per experience; each sub-map
//! holds `landmarks_per_submap` landmarks with two patches.
//!
//! The content is made to compress like the real thing, not better: descriptors follow
//! SIFT's construction (16 cells x 8 orientation bins of log-normal gradient mass around a
//! dominant orientation, unit-normalised, clipped at 0.2, renormalised, `min(255, 512·d)`,
//! as [`crate::vision::sift`]); patches are two oriented sinusoids and a blob on a random
//! grey level and contrast with σ = 2 grey-level pixel noise (the right one sampled ½ px
//! apart with its own noise), as a textured facade patch; 3D points at 3-25 m depth,
//! projected by the rig.

use super::format::{
    pack_descriptor, Edge, EdgeKind, ExperienceId, GpsAnchor, InitPose, Landmark,
    LandmarkCovariance, LandmarkId, MapPose, Node, NodeId, Origin, PoseCovariance, QuantPatch,
    RouteId, RouteMap, SectionId, SectionStats, SiftFingerprint, SiftKeypoint, Submap, VersionId,
    DESCRIPTOR_BYTES, DESCRIPTOR_LEN, FORMAT_VERSION,
};
use crate::camera::StereoRig;
use crate::rng::SplitMix64;
use crate::slam::graph::Pose2;
use nalgebra::{Matrix3, Vector3};

/// What a synthetic map holds.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthParams {
    pub name: String,
    pub length_m: f64,
    pub node_spacing_m: f64,
    /// A 90° turn, and a SIFT fingerprint, every this many metres.
    pub turn_every_m: f64,
    pub keypoints: usize,
    /// Fingerprints per turn (one per experience).
    pub experiences: u16,
    pub landmarks_per_submap: usize,
    pub patch_size: u32,
    pub anchored_fraction: f64,
    pub section_length_m: f64,
    pub created_unix_ms: i64,
    pub seed: u64,
}

impl Default for SynthParams {
    /// 1 km; a node every 10 m (thesis); a turn every 200 m (a city grid's block and a half);
    /// 200 keypoints (our SIFT finds ~160 per 320x240 image, the 640x480 rigs more); 12
    /// landmarks per sub-map; 11x11 patches (the low level's default); 90 % of the nodes
    /// anchored (the GPS-less streets the rest); 100 m sections.
    fn default() -> Self {
        Self {
            name: "synthetic".into(),
            length_m: 1000.0,
            node_spacing_m: 10.0,
            turn_every_m: 200.0,
            keypoints: 200,
            experiences: 1,
            landmarks_per_submap: 12,
            patch_size: 11,
            anchored_fraction: 0.9,
            section_length_m: 100.0,
            created_unix_ms: 1_750_000_000_000,
            seed: 1,
        }
    }
}

fn random_bytes(rng: &mut SplitMix64) -> [u8; 10] {
    let a = rng.next_u64().to_le_bytes();
    let b = rng.next_u64().to_le_bytes();
    [a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], b[0], b[1]]
}

/// A SIFT-like descriptor (module doc).
fn descriptor(rng: &mut SplitMix64) -> [u8; DESCRIPTOR_LEN] {
    let dominant = (rng.uniform() * 8.0) as usize;
    let mut d = [0f64; DESCRIPTOR_LEN];
    for cell in 0..16 {
        let mass = (0.8 * rng.normal()).exp();
        for bin in 0..8 {
            let offset = (bin + 8 - dominant) % 8;
            let near = f64::from(offset.min(8 - offset) as u32);
            d[cell * 8 + bin] = mass * (-near * 0.7).exp() * (0.6 * rng.normal()).exp();
        }
    }
    let unit = |d: &mut [f64; DESCRIPTOR_LEN]| {
        let n = d.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
        d.iter_mut().for_each(|v| *v /= n);
    };
    unit(&mut d);
    d.iter_mut().for_each(|v| *v = v.min(0.2));
    unit(&mut d);
    d.map(|v| (512.0 * v).round().min(255.0) as u8)
}

/// Left and right grey levels of a textured patch (module doc).
fn patch_pair(rng: &mut SplitMix64, size: u32) -> (Vec<f32>, Vec<f32>) {
    let base = rng.range(40.0, 200.0);
    let contrast = rng.range(15.0, 60.0);
    let waves: Vec<(f64, f64, f64)> = (0..2)
        .map(|_| {
            let a = rng.range(0.0, std::f64::consts::PI);
            (
                a,
                rng.range(0.3, 1.2),
                rng.range(0.0, std::f64::consts::TAU),
            )
        })
        .collect();
    let blob = (
        rng.range(-3.0, 3.0),
        rng.range(-3.0, 3.0),
        rng.range(1.5, 4.0),
    );
    let half = f64::from(size / 2);
    let texture = |x: f64, y: f64| {
        let w: f64 = waves
            .iter()
            .map(|&(a, f, ph)| (f * (x * a.cos() + y * a.sin()) + ph).sin())
            .sum();
        let b = (-((x - blob.0).powi(2) + (y - blob.1).powi(2)) / (2.0 * blob.2 * blob.2)).exp();
        base + contrast * (0.4 * w + 0.8 * b)
    };
    let mut sample = |dx: f64| -> Vec<f32> {
        (0..size * size)
            .map(|k| {
                let (x, y) = (f64::from(k % size) - half, f64::from(k / size) - half);
                (texture(x + dx, y) + 2.0 * rng.normal()).clamp(0.0, 255.0) as f32
            })
            .collect()
    };
    let left = sample(0.0);
    let right = sample(0.5);
    (left, right)
}

fn point_in_view(rng: &mut SplitMix64) -> Vector3<f64> {
    let z = rng.range(3.0, 25.0);
    Vector3::new(rng.range(-0.8, 0.8) * z, rng.range(-0.4, 0.15) * z, z)
}

fn fingerprint(
    p: &SynthParams,
    rig: &StereoRig,
    rng: &mut SplitMix64,
    node: NodeId,
    experience: u16,
) -> SiftFingerprint {
    let mut keypoints = Vec::with_capacity(p.keypoints);
    let mut descriptors = Vec::with_capacity(p.keypoints * DESCRIPTOR_BYTES);
    for _ in 0..p.keypoints {
        let point = point_in_view(rng);
        let px = rig
            .left
            .project(&point)
            .unwrap_or_else(|| nalgebra::Vector2::new(rig.left.cx, rig.left.cy));
        let octave = (rng.uniform() * 4.0) as i8 - 1;
        keypoints.push(SiftKeypoint {
            px: [px.x as f32, px.y as f32],
            scale_px: (1.6 * 2f64.powf(f64::from(octave) + rng.uniform())) as f32,
            orientation_rad: rng.range(0.0, std::f64::consts::TAU) as f32,
            octave,
            point_m: [point.x as f32, point.y as f32, point.z as f32],
        });
        descriptors.extend_from_slice(&pack_descriptor(&descriptor(rng)));
    }
    SiftFingerprint {
        node,
        experience: ExperienceId(experience),
        captured_unix_ms: p.created_unix_ms,
        keypoints,
        descriptors,
    }
}

fn landmark(p: &SynthParams, rng: &mut SplitMix64, id: u32) -> Landmark {
    let y = point_in_view(rng);
    let z = y.z / 10.0;
    // A stereo ellipsoid: lateral σ ∝ depth, depth σ ∝ depth², correlated along the ray.
    let (s_lat, s_depth) = (0.02 * z, 0.05 * z * z);
    let ray = y.normalize();
    let cov = Matrix3::identity() * (s_lat * s_lat) + ray * ray.transpose() * (s_depth * s_depth);
    let (left, right) = patch_pair(rng, p.patch_size);
    let quant = |px: &[f32]| QuantPatch::quantise(p.patch_size, px).ok();
    let capture = nalgebra::Isometry3::new(
        Vector3::new(rng.range(-0.5, 0.5), 0.0, rng.range(0.0, p.node_spacing_m)),
        Vector3::new(0.0, rng.range(-0.3, 0.3), 0.0),
    );
    Landmark {
        id: LandmarkId(id),
        position_m: [y.x as f32, y.y as f32, y.z as f32],
        covariance: LandmarkCovariance::from_matrix(&cov).ok(),
        patches: [quant(&left), quant(&right)]
            .into_iter()
            .flatten()
            .collect(),
        init_pose: Some(InitPose::from_isometry(&capture)),
    }
}

/// The synthetic map of `p` (module doc); valid by construction.
pub fn route_map(p: &SynthParams) -> RouteMap {
    let mut rng = SplitMix64::new(p.seed, 0x6d61_7073);
    let rig = StereoRig::thesis(320, 240);
    let n_nodes = (p.length_m / p.node_spacing_m).floor() as usize + 1;
    let per_turn = (p.turn_every_m / p.node_spacing_m).round().max(1.0) as usize;
    let mut nodes = Vec::with_capacity(n_nodes);
    let mut edges = Vec::new();
    let mut fingerprints = Vec::new();
    let mut submaps = Vec::with_capacity(n_nodes);
    let mut pose = Pose2::IDENTITY;
    let mut next_landmark = 0u32;
    let mut left_turn = true;
    let step = Pose2::new(0.0, p.node_spacing_m, 0.0);
    for k in 0..n_nodes {
        let id = NodeId(k as u32);
        let travelled_m = k as f64 * p.node_spacing_m;
        let sigma = 0.5 + 0.002 * travelled_m;
        let anchor = rng.chance(p.anchored_fraction).then(|| GpsAnchor {
            pose: MapPose::from(pose.compose(&Pose2::new(rng.normal(), rng.normal(), 0.0))),
            covariance: PoseCovariance::diagonal(2.5, 2.5, 0.05),
        });
        nodes.push(Node {
            id,
            pose: MapPose::from(pose),
            covariance: PoseCovariance::diagonal(sigma, sigma, 0.01 + 1e-5 * travelled_m),
            travelled_m,
            section: SectionId((travelled_m / p.section_length_m) as u32),
            anchor,
        });
        let landmarks = (0..p.landmarks_per_submap)
            .map(|_| {
                next_landmark += 1;
                landmark(p, &mut rng, next_landmark)
            })
            .collect();
        submaps.push(Submap {
            node: id,
            landmarks,
        });
        if k > 0 && k % per_turn == 0 {
            for e in 0..p.experiences {
                fingerprints.push(fingerprint(p, &rig, &mut rng, id, e));
            }
            let turns = fingerprints.len() / usize::from(p.experiences.max(1));
            if turns % 4 == 0 && turns >= 2 {
                let before = NodeId((k - per_turn) as u32);
                edges.push(Edge {
                    from: before,
                    to: id,
                    kind: EdgeKind::Loop,
                    relative: MapPose::from(Pose2::from(nodes[k - per_turn].pose).between(&pose)),
                    covariance: PoseCovariance::diagonal(0.3, 0.3, 0.02),
                });
            }
            let turn = if left_turn { 1.0 } else { -1.0 } * std::f64::consts::FRAC_PI_2;
            left_turn = !left_turn;
            pose = pose.compose(&Pose2::new(0.0, 0.0, turn));
        }
        if k + 1 < n_nodes {
            let next = pose.compose(&step);
            edges.push(Edge {
                from: id,
                to: NodeId(k as u32 + 1),
                kind: EdgeKind::Odometry,
                relative: MapPose::from(pose.between(&next)),
                covariance: PoseCovariance::diagonal(0.1, 0.1, 0.005),
            });
            pose = next;
        }
    }
    let n_sections = (p.length_m / p.section_length_m) as u32 + 1;
    let sections = (0..n_sections)
        .map(|s| SectionStats {
            id: SectionId(s),
            last_seen_unix_ms: p.created_unix_ms,
            match_rate: rng.range(0.6, 1.0) as f32,
            drives_seen: 1,
            failed_in_row: 0,
        })
        .collect();
    let ms = p.created_unix_ms.max(0) as u64;
    RouteMap {
        format_version: FORMAT_VERSION,
        route_id: RouteId::from_parts(ms, random_bytes(&mut rng)),
        name: p.name.clone(),
        version_id: VersionId::from_parts(ms, random_bytes(&mut rng)),
        parents: Vec::new(),
        created_unix_ms: p.created_unix_ms,
        origin: Some(Origin {
            lat_deg: 48.8566,
            lon_deg: 2.3522,
            h_m: 35.0,
        }),
        rig,
        nodes,
        edges,
        fingerprints,
        submaps,
        sections,
    }
}

#[cfg(test)]
mod tests;
