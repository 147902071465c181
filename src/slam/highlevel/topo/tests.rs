use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error, thesis_rig};
use crate::slam::lowlevel::init::tests::{blobs, params, plane_pair};

#[test]
fn the_inverse_covariance_jacobian_matches_finite_differences() {
    let mut rng = SplitMix64::new(11, 0);
    for _ in 0..20 {
        let z = Pose2::new(
            rng.range(-9.0, 9.0),
            rng.range(-9.0, 9.0),
            rng.range(-3.0, 3.0),
        );
        let c = Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0));
        let (inv, cov) = inverse_with_covariance(&z, &c);
        assert!((inv - z.inverse().to_vector()).norm() < 1e-12);
        let j = numeric_jacobian(
            |v: &Vector3<f64>| {
                let i = Pose2::from_vector(v).inverse();
                Vector3::new(i.x, i.z, -v.z)
            },
            &z.to_vector(),
            1e-6,
        );
        assert!(relative_error(&cov, &(j * c * j.transpose())) < 1e-7);
    }
}

fn odometry(x: f64, z: f64, theta: f64) -> Odometry {
    Odometry {
        previous_from_new: Pose2::new(x, z, theta),
        covariance: Matrix3::from_diagonal(&Vector3::new(0.01, 0.04, 1e-4)),
    }
}

#[test]
fn the_global_uncertainty_grows_along_the_chain_and_a_loop_takes_the_shorter_path() {
    let rig = thesis_rig(320, 240);
    let mut topo = Topo::new(rig, params(), LoopConfig::default());
    // A square of 4 x 10 nodes, 10 m apart, turning left at each corner.
    for k in 0..40 {
        let turn = if k % 10 == 9 {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        topo.add_node(&odometry(0.0, 10.0, turn), 10.0 * (k + 1) as f64);
    }
    let traces: Vec<f64> = (0..=40)
        .map(|k| topo.global_covariance(k).trace())
        .collect();
    assert_eq!(traces[0], 0.0);
    // The heading's variance grows along the chain, the position's along the first side (it
    // shrinks again as the square brings the path back towards the start).
    let heading: Vec<f64> = (0..=40)
        .map(|k| topo.global_covariance(k)[(2, 2)])
        .collect();
    assert!(heading.windows(2).all(|w| w[1] > w[0]), "{heading:?}");
    assert!(traces[..=10].windows(2).all(|w| w[1] > w[0]), "{traces:?}");
    // Close the square: node 40 is node 0 seen again.
    let edge = Edge2 {
        i: 0,
        j: 40,
        z: Pose2::IDENTITY,
        information: Matrix3::from_diagonal(&Vector3::new(100.0, 100.0, 1e4)),
    };
    topo.mlr.add_edge(edge).expect("valid edge");
    topo.edge_covariance
        .push(edge.information.try_inverse().expect("SPD"));
    topo.edge_kinds.push(super::export::EdgeKind::Loop);
    let after = topo.global_covariance(40).trace();
    assert!(after < 0.05 * traces[40], "{after} vs {}", traces[40]);
    // A node near the end is reached through the loop edge, near the start directly.
    assert!(topo.global_covariance(38).trace() < traces[38]);
    assert!((topo.global_covariance(2).trace() - traces[2]).abs() < 1e-12);
}

#[test]
fn the_same_place_seen_again_closes_a_loop_with_the_right_offset() {
    let rig = thesis_rig(320, 240);
    let mut topo = Topo::new(rig, params(), LoopConfig::default());
    let (left, right) = plane_pair(&rig, 8.0, blobs);
    // The second view: the camera 0.5 m to the right (the texture moves left).
    let (left2, right2) = plane_pair(&rig, 8.0, |x, y| blobs(x + 0.5, y));
    let first = topo.add_node(&odometry(0.0, 10.0, 0.0), 10.0);
    let out = topo.add_sift(first, &left, &right);
    assert!(out.keypoints >= 20, "{} keypoints with 3D", out.keypoints);
    assert!(out.attempts.is_empty() && out.corrected.is_none());
    // A 100 m square back to the first node, then 0.8 m right and 0.3 m ahead of it by
    // odometry (the truth: 0.5 m right).
    let mut travelled = 10.0;
    for k in 0..40 {
        let turn = if k % 10 == 9 {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        travelled += 10.0;
        topo.add_node(&odometry(0.0, 10.0, turn), travelled);
    }
    let back = topo.add_node(&odometry(0.8, 0.3, 0.0), travelled + 1.0);
    let out = topo.add_sift(back, &left2, &right2);
    let accepted: Vec<_> = out.attempts.iter().filter(|a| a.accepted).collect();
    assert_eq!(accepted.len(), 1, "{:?}", out.attempts);
    let corrected = out.corrected.expect("MLR ran");
    // The loop edge says: `back` is 0.5 m right of `first`, same heading.
    let rel = corrected[first].between(&corrected[back]);
    assert!((rel.x - 0.5).abs() < 0.15 && rel.z.abs() < 0.5, "{rel:?}");
    assert!(rel.theta.abs() < 0.02, "{rel:?}");
    println!(
        "loop: {} keypoints, query {:.2} ms, MLR {:.2} ms, SIFT {:.2} ms",
        out.keypoints, out.query_ms, out.mlr_ms, out.sift_ms
    );
}
