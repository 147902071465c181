use super::*;
use crate::slam::highlevel::handover::Handover;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// A level pose at `(x, z)` heading `psi` (yaw_rad convention).
fn iso(p: &Pose2) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.x, 0.0, p.z),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -p.theta),
    )
}

fn estimate(t_s: f64, submap_from_vehicle: &Pose2, handover: Option<Handover>) -> LocalEstimate {
    LocalEstimate::at_pose(t_s, iso(submap_from_vehicle), handover, Vec::new())
}

/// The one landmark each sub-map holds, in its frame.
const LANDMARK: Vector3<f64> = Vector3::new(2.0, -0.5, 6.0);

/// Drives a 40 m square (left turns) at 5 m/s, 30 Hz, handing over every 10 m of the low
/// level's sub-map and when asked; returns the frames and each finished sub-map's landmark
/// in the world.
fn drive(hl: &mut HighLevel) -> (Vec<HighLevelFrame>, Vec<nalgebra::Point3<f64>>) {
    let mut frames = Vec::new();
    let mut truth_landmarks = Vec::new();
    let mut submap_origin = Pose2::IDENTITY;
    let mut travelled_in_submap = 0.0;
    let mut requested = false;
    let dt = 1.0 / 30.0;
    let (mut pose, speed) = (Pose2::IDENTITY, 5.0);
    for k in 0..(40.0 * 4.0 / speed / dt) as usize + 60 {
        let t = k as f64 * dt;
        // Straight 8 m, then a 90° arc of radius 2 m per side (≈ 40 m square-ish).
        let s = (t * speed) % 11.14;
        let omega = if s > 8.0 { speed / 2.0 } else { 0.0 };
        let step = Pose2::new(0.0, speed * dt, omega * dt);
        pose = pose.compose(&step);
        travelled_in_submap += speed * dt;
        let mut handover = None;
        if travelled_in_submap >= 10.0 || requested {
            let previous_from_new = submap_origin.between(&pose);
            handover = Some(Handover {
                submap: 0,
                previous_from_new: iso(&previous_from_new),
                pose_covariance_planar: Matrix3::identity() * 0.01,
                moved: 20,
                previous_landmarks_m: vec![LANDMARK],
            });
            truth_landmarks.push(iso(&submap_origin) * nalgebra::Point3::from(LANDMARK));
            submap_origin = pose;
            travelled_in_submap = 0.0;
        }
        let local = submap_origin.between(&pose);
        let f = hl.on_estimate(&estimate(t, &local, handover));
        let err = (f.world_from_vehicle.translation() - pose.translation()).norm();
        assert!(err < 1e-9, "frame {k}: world pose off by {err} m");
        requested = f.request_handover;
        frames.push(f);
    }
    (frames, truth_landmarks)
}

#[test]
fn hand_overs_become_nodes_and_each_turn_a_sift_fingerprint_at_the_next_node() {
    let mut hl = HighLevel::new(FingerprintConfig::default());
    let (frames, truth) = drive(&mut hl);
    // Each finished sub-map's landmarks are placed through its node.
    let world = hl.world_landmarks();
    assert_eq!(world.len(), truth.len());
    for (w, t) in world.iter().zip(&truth) {
        assert!((w - t.coords).norm() < 1e-9, "{w:?} vs {t:?}");
    }
    let nodes: Vec<usize> = frames
        .iter()
        .flat_map(|f| &f.requests)
        .filter_map(|r| match r {
            GraphRequest::Node { node, .. } => Some(node.index()),
            GraphRequest::Sift { .. } | GraphRequest::Anchor { .. } => None,
        })
        .collect();
    assert_eq!(
        nodes,
        (1..=nodes.len()).collect::<Vec<_>>(),
        "consecutive nodes"
    );
    let turns = frames.iter().filter(|f| f.request_handover).count();
    let sifts: Vec<usize> = frames
        .iter()
        .flat_map(|f| &f.requests)
        .filter_map(|r| match r {
            GraphRequest::Sift { node } => Some(node.index()),
            GraphRequest::Node { .. } | GraphRequest::Anchor { .. } => None,
        })
        .collect();
    assert!(turns >= 4, "{turns} turns");
    assert_eq!(sifts.len(), turns, "one SIFT fingerprint per turn");
    // The SIFT request comes with the node created by the hand-over it asked for.
    for f in &frames {
        if let Some(GraphRequest::Sift { node }) = f.requests.get(1) {
            assert!(matches!(f.requests[0], GraphRequest::Node { node: n, .. } if n == *node));
        }
    }
}

#[test]
fn a_correction_moves_the_nodes_and_the_later_ones_follow() {
    let mut hl = HighLevel::new(FingerprintConfig::default());
    drive(&mut hl);
    let before = hl.world_from_node().to_vec();
    let landmarks_before = hl.world_landmarks();
    let n = before.len();
    assert!(n > 6);
    // The worker corrected the first n - 3 nodes by a shift of 1 m east.
    let corrected: Vec<Pose2> = before[..n - 3]
        .iter()
        .map(|p| Pose2::new(p.x + 1.0, p.z, p.theta))
        .collect();
    hl.apply_correction(&corrected);
    for (a, b) in hl.world_from_node().iter().zip(&before) {
        assert!((a.x - b.x - 1.0).abs() < 1e-9 && (a.z - b.z).abs() < 1e-9);
    }
    // The sub-maps' landmarks move with their nodes (eq. 5.21).
    for (a, b) in hl.world_landmarks().iter().zip(&landmarks_before) {
        assert!((a - b - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
    }
}
