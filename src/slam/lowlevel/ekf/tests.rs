use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error};
use crate::rng::SplitMix64;
use crate::slam::lowlevel::state::quaternion_from_wxyz;
use crate::slam::lowlevel::testutil::{
    dense_motion, max_abs_diff, random_filter, random_spd3, NOISE,
};
use nalgebra::{DMatrix, Matrix3, SVector, Vector3};

#[test]
fn predict_equals_the_dense_formula() {
    let mut rng = SplitMix64::new(1, 0);
    let mut ekf = random_filter(&mut rng, 6);
    let (f, q) = dense_motion(&ekf, 0.05);
    let expected_p = &f * ekf.covariance() * f.transpose() + q;
    let expected_v =
        crate::slam::lowlevel::motion::predict_vehicle(&ekf.vehicle(), 0.05).to_vector();
    let landmarks = ekf.state_vector().rows(VEHICLE_DIM, 18).into_owned();
    ekf.predict(0.05, &NOISE).expect("valid step");
    assert!(max_abs_diff(ekf.covariance(), &expected_p) < 1e-13);
    assert!((ekf.state_vector().rows(0, VEHICLE_DIM) - expected_v).amax() < 1e-15);
    assert_eq!(ekf.state_vector().rows(VEHICLE_DIM, 18), landmarks);
    assert!(ekf.predict(-1.0, &NOISE).is_err());
    assert!(ekf.predict(f64::NAN, &NOISE).is_err());
}

/// `Y(x, z) = X + R(q/|q|)·z` over the whole vehicle state.
fn landmark_from(x: &SVector<f64, VEHICLE_DIM>, z: &Vector3<f64>) -> Vector3<f64> {
    let s = VehicleState::from_vector(x);
    s.p_submap_m + s.q_submap_from_vehicle * z
}

#[test]
fn add_landmark_equals_the_dense_formula_with_a_numeric_jacobian() {
    let mut rng = SplitMix64::new(2, 0);
    for known in [false, true] {
        let mut ekf = random_filter(&mut rng, 4);
        let n = ekf.state_vector().len();
        let p_old = ekf.covariance().clone();
        let xv = ekf.vehicle().to_vector();
        let z = Vector3::new(1.5, -0.7, 12.0);
        let r = random_spd3(&mut rng, 0.3);
        let j_v = numeric_jacobian(
            |x: &SVector<f64, VEHICLE_DIM>| landmark_from(x, &z),
            &xv,
            1e-4,
        );
        let mut j_x = DMatrix::zeros(3, n);
        j_x.view_mut((0, 0), (3, VEHICLE_DIM)).copy_from(&j_v);
        let rot = ekf.vehicle().rotation();
        let mut p_yy = &j_x * &p_old * j_x.transpose();
        if !known {
            p_yy += DMatrix::from_column_slice(3, 3, (rot * r * rot.transpose()).as_slice());
        }
        let cross = &j_x * &p_old;

        let id = ekf.add_landmark(&z, &r, known).expect("finite");
        assert_eq!(ekf.landmark_ids().last(), Some(&id));
        assert_eq!(ekf.len(), 5);
        let y = ekf.landmark(id).expect("added");
        assert!((y - landmark_from(&xv, &z)).norm() < 1e-12);
        let p = ekf.covariance();
        assert_eq!(p.view((0, 0), (n, n)), p_old);
        let scale = p_yy.amax();
        assert!(
            (p.view((n, n), (3, 3)) - &p_yy).amax() < 1e-8 * scale,
            "P_YY"
        );
        assert!(
            (p.view((n, 0), (3, n)) - &cross).amax() < 1e-8 * scale,
            "P_Y·"
        );
        assert_eq!(p.view((0, n), (n, 3)), p.view((n, 0), (3, n)).transpose());
    }
    let mut ekf = random_filter(&mut rng, 0);
    let bad = Vector3::new(f64::NAN, 0.0, 1.0);
    assert_eq!(
        ekf.add_landmark(&bad, &Matrix3::identity(), false),
        Err(EkfError::NonFiniteLandmark)
    );
    assert!(ekf.is_empty());
}

#[test]
fn a_known_landmark_at_the_start_has_zero_covariance() {
    let vehicle = VehicleState::at_origin(Vector3::new(0.0, 0.0, 1.0), Vector3::zeros());
    let mut ekf = Ekf::new(vehicle, SMatrix::zeros());
    let id = ekf
        .add_landmark(&Vector3::new(1.0, 0.5, 8.0), &Matrix3::identity(), true)
        .expect("finite");
    assert_eq!(ekf.covariance().amax(), 0.0);
    assert_eq!(ekf.landmark(id), Some(Vector3::new(1.0, 0.5, 8.0)));
}

#[test]
fn remove_landmark_drops_its_rows_and_columns_and_compacts_the_slots() {
    let mut rng = SplitMix64::new(3, 0);
    let mut ekf = random_filter(&mut rng, 4);
    let ids = ekf.landmark_ids().to_vec();
    let before = ekf.clone();
    assert!(ekf.remove_landmark(ids[1]));
    assert!(!ekf.remove_landmark(ids[1]));
    assert_eq!(ekf.landmark_ids(), &[ids[0], ids[2], ids[3]]);
    assert_eq!(ekf.state_vector().len(), VEHICLE_DIM + 9);
    let keep: Vec<usize> = (0..VEHICLE_DIM + 12)
        .filter(|&i| !(16..19).contains(&i))
        .collect();
    for (a, &i) in keep.iter().enumerate() {
        assert_eq!(ekf.state_vector()[a], before.state_vector()[i]);
        for (b, &j) in keep.iter().enumerate() {
            assert_eq!(ekf.covariance()[(a, b)], before.covariance()[(i, j)]);
        }
    }
    for &id in &[ids[0], ids[2], ids[3]] {
        assert_eq!(ekf.landmark(id), before.landmark(id));
        assert_eq!(ekf.landmark_covariance(id), before.landmark_covariance(id));
    }
    assert_eq!(ekf.landmark(ids[1]), None);
    // New ids are never reused.
    let new = ekf.add_landmark(&Vector3::new(0.0, 0.0, 5.0), &Matrix3::identity(), false);
    assert!(new.is_ok_and(|id| !ids.contains(&id)));
}

#[test]
fn planar_pose_covariance_matches_finite_differences() {
    let mut rng = SplitMix64::new(8, 0);
    let ekf = random_filter(&mut rng, 2);
    let planar = |x: &SVector<f64, 7>| {
        let q = quaternion_from_wxyz(&x.fixed_rows::<4>(QUATERNION).into_owned());
        Vector3::new(x[0], x[2], crate::slam::lowlevel::state::yaw_rad(&q))
    };
    let pose = ekf.state_vector().fixed_rows::<7>(0).into_owned();
    let j = numeric_jacobian(planar, &pose, 1e-5);
    let expected = j * ekf.covariance().fixed_view::<7, 7>(0, 0) * j.transpose();
    let err = relative_error(&ekf.vehicle_pose_covariance_planar(), &expected);
    assert!(err < 1e-8, "{err:e}");
}

#[test]
fn first_estimate_jacobians_linearise_at_the_position_each_landmark_was_added_at() {
    use crate::slam::lowlevel::ekf_update::PointMeasurement;
    let mut rng = SplitMix64::new(5, 0);
    let mut ekf = random_filter(&mut rng, 3);
    let ids = ekf.landmark_ids().to_vec();
    let first: Vec<Vector3<f64>> = ids
        .iter()
        .map(|&id| ekf.landmark(id).expect("in the map"))
        .collect();
    ekf.set_first_estimate_jacobians(true);
    let measurements: Vec<PointMeasurement> = ids
        .iter()
        .map(|&id| PointMeasurement {
            id,
            z_vehicle_m: ekf.predicted_measurement(id).expect("in the map")
                + Vector3::new(0.3, -0.1, 0.5),
            r: Matrix3::identity() * 0.01,
        })
        .collect();
    ekf.update(&measurements).expect("update");
    assert!(ekf.remove_landmark(ids[0]));
    for (k, &id) in ids.iter().enumerate().skip(1) {
        assert!(
            (ekf.landmark(id).expect("in the map") - first[k]).norm() > 1e-3,
            "the update moved it"
        );
        assert_eq!(
            ekf.linearisation_point(id),
            Some(first[k]),
            "slots stay aligned"
        );
    }
    ekf.set_first_estimate_jacobians(false);
    assert_eq!(ekf.linearisation_point(ids[2]), ekf.landmark(ids[2]));
    assert_eq!(ekf.linearisation_point(ids[0]), None);
}
