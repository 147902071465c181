use super::*;
use crate::camera::testutil::thesis_rig;
use crate::maps::codec::{decode, encode};
use crate::maps::format::unpack_descriptor;
use crate::slam::highlevel::fingerprint::FingerprintConfig;
use crate::slam::highlevel::handover::Handover;
use crate::slam::highlevel::loop_closure::LoopConfig;
use crate::slam::highlevel::topo::Odometry;
use crate::slam::lowlevel::estimate::LocalEstimate;
use crate::slam::lowlevel::init::tests::{blobs, params, plane_pair};
use nalgebra::Matrix3;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn odometry(x: f64, z: f64, theta: f64) -> Odometry {
    Odometry {
        previous_from_new: Pose2::new(x, z, theta),
        covariance: Matrix3::from_diagonal(&Vector3::new(0.01, 0.04, 1e-4)),
    }
}

fn iso(p: &Pose2) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.x, 0.0, p.z),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -p.theta),
    )
}

/// The topo test's square: SIFT at node 1, a 100 m square, SIFT again 0.5 m to the right (a
/// loop), an anchor on node 20; the frame side handed over at each node with one landmark.
fn live() -> (HighLevel, Topo) {
    let rig = thesis_rig(320, 240);
    let mut topo = Topo::new(rig, params(), LoopConfig::default());
    let mut front = HighLevel::new(FingerprintConfig::default());
    let (left, right) = plane_pair(&rig, 8.0, blobs);
    let (left2, right2) = plane_pair(&rig, 8.0, |x, y| blobs(x + 0.5, y));
    let mut steps = vec![odometry(0.0, 10.0, 0.0)];
    for k in 0..40 {
        let turn = if k % 10 == 9 {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        steps.push(odometry(0.0, 10.0, turn));
    }
    steps.push(odometry(0.8, 0.3, 0.0));
    let mut travelled = 0.0;
    for (k, o) in steps.iter().enumerate() {
        travelled += o.previous_from_new.translation().norm();
        let node = topo.add_node(o, travelled);
        let handover = Handover {
            submap: node as u32,
            previous_from_new: iso(&o.previous_from_new),
            pose_covariance_planar: o.covariance,
            moved: 0,
            previous_landmarks_m: vec![Vector3::new(1.0, -0.5, k as f64 + 3.0)],
        };
        let e = LocalEstimate::at_pose(k as f64, Isometry3::identity(), Some(handover), Vec::new());
        front.on_estimate(&e);
        if node == 1 {
            topo.add_sift(node, &left, &right);
        }
        if node == 20 {
            let c = Matrix3::from_diagonal(&Vector3::new(4.0, 1.0, 0.01));
            assert!(topo.add_anchor(node, topo.nodes()[node], &c));
        }
    }
    let last = topo.nodes().len() - 1;
    let out = topo.add_sift(last, &left2, &right2);
    assert!(
        out.corrected.is_some(),
        "the loop closes: {:?}",
        out.attempts
    );
    topo.finish();
    (front, topo)
}

fn meta(georef: Option<Georef>) -> MapMeta {
    MapMeta {
        name: "square".into(),
        route_id: RouteId::from_parts(1_750_000_000_000, [1; 10]),
        version_id: VersionId::from_parts(1_750_000_000_000, [2; 10]),
        parents: Vec::new(),
        created_unix_ms: 1_750_000_000_000,
        georef,
        section_length_m: 100.0,
        max_keypoints: 0,
    }
}

#[test]
fn the_live_high_level_becomes_a_valid_map() {
    let (front, topo) = live();
    let m = RouteMap::from_highlevel(&front, &topo, meta(None)).expect("converts");
    let n = topo.nodes().len();
    assert_eq!(m.nodes.len(), n);
    assert_eq!(
        m.edges
            .iter()
            .filter(|e| e.kind == EdgeKind::Odometry)
            .count(),
        n - 1
    );
    assert_eq!(
        m.edges.iter().filter(|e| e.kind == EdgeKind::Loop).count(),
        1
    );
    let anchored: Vec<u32> = m
        .nodes
        .iter()
        .filter(|n| n.anchor.is_some())
        .map(|n| n.id.0)
        .collect();
    assert_eq!(anchored, vec![20]);
    // Poses, and P^G of every node as the one-node search gives it.
    for (k, node) in m.nodes.iter().enumerate() {
        assert_eq!(Pose2::from(node.pose), topo.nodes()[k]);
        let want = topo.global_covariance(k);
        let got = node.covariance.to_matrix();
        assert!(
            (got - want).norm() <= 1e-5 * (1.0 + want.norm()),
            "node {k}: {got} vs {want}"
        );
    }
    // Fingerprints: the live descriptors and 3D points.
    assert_eq!(m.fingerprints.len(), 2);
    let live: Vec<_> = topo.sift_prints().collect();
    for (f, p) in m.fingerprints.iter().zip(&live) {
        assert_eq!(f.node.0, p.node.0);
        assert_eq!(f.keypoints.len(), p.features.len());
        assert!(!f.keypoints.is_empty());
        let coded = unpack_descriptor(&pack_descriptor(&p.features[0].descriptor));
        assert_eq!(f.descriptor(0), Some(coded));
        assert_eq!(f.keypoints[0].point_m[2], p.points_m[0].z as f32);
    }
    // Every finished sub-map with its landmark, ids unique.
    assert_eq!(m.submaps.len(), n - 1);
    assert_eq!(m.submaps[3].landmarks[0].position_m, [1.0, -0.5, 6.0]);
    assert_eq!(m.rig, *topo.rig());
    let (back, _) = decode(&encode(&m).expect("encodes").bytes).expect("decodes");
    assert_eq!(back, m);
}

#[test]
fn a_georeferenced_map_is_in_the_tangent_plane() {
    let (front, topo) = live();
    let t = Pose2::new(100.0, -50.0, std::f64::consts::FRAC_PI_2);
    let origin = Origin {
        lat_deg: 48.0,
        lon_deg: 11.0,
        h_m: 500.0,
    };
    let georef = Georef {
        origin,
        enu_from_world: t,
    };
    let m = RouteMap::from_highlevel(&front, &topo, meta(Some(georef))).expect("converts");
    assert_eq!(m.origin, Some(origin));
    let k = 15;
    let want = t.compose(&topo.nodes()[k]);
    let got = Pose2::from(m.nodes[k].pose);
    assert!(
        (got.translation() - want.translation()).norm() < 1e-9
            && (got.theta - want.theta).abs() < 1e-12
    );
    // A 90° turn swaps the x and y variances.
    let c = topo.global_covariance(k);
    let r = m.nodes[k].covariance.to_matrix();
    assert!(
        (r[(0, 0)] - c[(1, 1)]).abs() < 1e-5 * (1.0 + c[(1, 1)]),
        "{r} vs {c}"
    );
    assert!(
        (r[(1, 1)] - c[(0, 0)]).abs() < 1e-5 * (1.0 + c[(0, 0)]),
        "{r} vs {c}"
    );
    let a = m.nodes[20].anchor.expect("anchored");
    let want = t.compose(&topo.nodes()[20]);
    assert!((Pose2::from(a.pose).translation() - want.translation()).norm() < 50.0);
}

#[test]
fn a_frame_side_behind_the_graph_is_refused() {
    let (_, topo) = live();
    let front = HighLevel::new(FingerprintConfig::default());
    let e = RouteMap::from_highlevel(&front, &topo, meta(None)).expect_err("behind");
    assert!(matches!(e, ConvertError::Behind { front: 1, .. }), "{e}");
}
