use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error, skewed_rig, thesis_rig};
use crate::slam::lowlevel::state::{quaternion_from_wxyz, QUATERNION};
use nalgebra::{SVector, UnitQuaternion, Vector3};

fn poses() -> Vec<VehicleState> {
    [
        (Vector3::zeros(), UnitQuaternion::identity()),
        (
            Vector3::new(2.0, 0.1, 15.0),
            UnitQuaternion::from_euler_angles(0.0, 0.6, 0.0),
        ),
        (
            Vector3::new(-5.0, -0.3, 40.0),
            UnitQuaternion::from_euler_angles(0.05, -2.2, -0.03),
        ),
    ]
    .into_iter()
    .map(|(p, q)| VehicleState {
        p_submap_m: p,
        q_submap_from_vehicle: q,
        v_submap_mps: Vector3::new(0.0, 0.0, 8.0),
        w_vehicle_radps: Vector3::new(0.0, 0.1, 0.0),
    })
    .collect()
}

/// Landmarks 2-40 m in front of `s`, spread over the field of view.
fn landmarks_in_view(s: &VehicleState) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for depth in [2.0, 7.0, 40.0] {
        for (x, y) in [(0.0, 0.0), (-0.9, 0.4), (0.8, -0.5), (0.3, 0.6)] {
            let h = Vector3::new(x * depth, y * depth, depth);
            out.push(s.p_submap_m + s.rotation() * h);
        }
    }
    out
}

/// `Xp` (7) with the raw quaternion → the state it stands for.
fn with_pose(s: &VehicleState, pose: &SVector<f64, 7>) -> VehicleState {
    VehicleState {
        p_submap_m: pose.fixed_rows::<3>(0).into_owned(),
        q_submap_from_vehicle: quaternion_from_wxyz(&pose.fixed_rows::<4>(QUATERNION).into_owned()),
        ..*s
    }
}

fn pose_vector(s: &VehicleState) -> SVector<f64, 7> {
    s.to_vector().fixed_rows::<7>(0).into_owned()
}

#[test]
fn prediction_is_the_landmark_in_the_vehicle_frame() {
    for s in poses() {
        for y in landmarks_in_view(&s) {
            let h = landmark_in_vehicle(&s, &y);
            let expected = s
                .submap_from_vehicle()
                .inverse_transform_point(&y.into())
                .coords;
            assert!((h - expected).norm() < 1e-12);
            assert!(h.z > 1.9);
        }
    }
}

#[test]
fn point_jacobians_match_central_differences() {
    for s in poses() {
        for y in landmarks_in_view(&s) {
            let numeric = numeric_jacobian(
                |pose: &SVector<f64, 7>| landmark_in_vehicle(&with_pose(&s, pose), &y),
                &pose_vector(&s),
                1e-4,
            );
            let err = relative_error(&d_h_d_pose(&s, &y), &numeric);
            assert!(err < 1e-9, "∂h/∂Xp: {err:e}");
            let numeric = numeric_jacobian(|l: &Vector3<f64>| landmark_in_vehicle(&s, l), &y, 1e-3);
            let err = relative_error(&d_h_d_landmark(&s), &numeric);
            assert!(err < 1e-9, "∂h/∂Y: {err:e}");
        }
    }
}

#[test]
fn stereo_pixel_jacobians_match_central_differences() {
    for rig in [thesis_rig(320, 240), skewed_rig()] {
        for s in poses() {
            for y in landmarks_in_view(&s) {
                let (px, d_pose, d_landmark) =
                    stereo_pixels_of_landmark(&rig, &s, &y).expect("in front of both cameras");
                let (l, r) = rig
                    .project_stereo(&landmark_in_vehicle(&s, &y))
                    .expect("in front");
                assert!((px - Vector4::new(l.x, l.y, r.x, r.y)).norm() < 1e-12);
                let pixels = |s: &VehicleState, y: &Vector3<f64>| {
                    stereo_pixels_of_landmark(&rig, s, y).expect("in front").0
                };
                let numeric = numeric_jacobian(
                    |pose: &SVector<f64, 7>| pixels(&with_pose(&s, pose), &y),
                    &pose_vector(&s),
                    1e-4,
                );
                let err = relative_error(&d_pose, &numeric);
                assert!(err < 1e-8, "∂u/∂Xp: {err:e}");
                let numeric = numeric_jacobian(|l: &Vector3<f64>| pixels(&s, l), &y, 1e-3);
                let err = relative_error(&d_landmark, &numeric);
                assert!(err < 1e-8, "∂u/∂Y: {err:e}");
            }
        }
    }
}

#[test]
fn behind_the_camera_has_no_pixels() {
    let s = poses()[1];
    let behind = s.p_submap_m + s.rotation() * Vector3::new(0.0, 0.0, -3.0);
    assert!(stereo_pixels_of_landmark(&thesis_rig(320, 240), &s, &behind).is_none());
}

#[test]
fn covariance_at_the_prediction_is_the_triangulation_covariance_of_its_exact_pixels() {
    let rig = thesis_rig(320, 240);
    let h = Vector3::new(2.0, -1.0, 9.0);
    let (l, r) = rig.project_stereo(&h).expect("in view");
    let t = crate::camera::triangulate(&rig, l, r).expect("triangulates");
    assert!((t.p_left - h).norm() < 1e-9);
    let cov = triangulation_covariance_at(&rig, &h, 1.5).expect("in view");
    assert!((cov - t.covariance(1.5)).norm() < 1e-15);
    assert!(triangulation_covariance_at(&rig, &Vector3::new(0.0, 0.0, -4.0), 1.0).is_none());
}

#[test]
fn a_general_pixel_covariance_reduces_to_the_isotropic_one() {
    let rig = crate::camera::testutil::thesis_rig(320, 240);
    let h = Vector3::new(1.3, -0.4, 9.0);
    let iso = triangulation_covariance_at(&rig, &h, 0.5).expect("projects");
    let general =
        triangulation_covariance_from_at(&rig, &h, &(nalgebra::Matrix4::identity() * 0.25))
            .expect("projects");
    assert!(
        (iso - general).norm() < 1e-12 * iso.norm(),
        "{iso:?} against {general:?}"
    );
    // More noise along the left image's rows: more depth uncertainty, the same point.
    let mut rows = nalgebra::Matrix4::identity() * 0.25;
    rows[(0, 0)] = 4.0;
    let long = triangulation_covariance_from_at(&rig, &h, &rows).expect("projects");
    assert!(long[(2, 2)] > 2.0 * iso[(2, 2)], "{long:?}");
}
