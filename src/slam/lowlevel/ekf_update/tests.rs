use super::*;
use crate::camera::testutil::thesis_rig;
use crate::rng::SplitMix64;
use crate::slam::lowlevel::measurement::stereo_pixels_of_landmark;
use crate::slam::lowlevel::motion::MotionNoise;
use crate::slam::lowlevel::state::{VehicleState, ANGULAR_VELOCITY};
use crate::slam::lowlevel::testutil::{
    block_diag, dense_update, max_abs_diff, numeric_dense_jacobian, random_filter, random_spd3,
    stacked_prediction,
};
use crate::slam::EkfError;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SMatrix, Vector3, Vector4};

#[test]
fn point_update_equals_the_dense_formula_and_h_matches_finite_differences() {
    let mut rng = SplitMix64::new(4, 0);
    let mut ekf = random_filter(&mut rng, 8);
    let ids = ekf.landmark_ids().to_vec();
    let measured = [ids[0], ids[3], ids[4], ids[7]];
    let offsets: Vec<usize> = measured
        .iter()
        .map(|&id| ekf.landmark_offset(id).expect("in"))
        .collect();
    let x0 = ekf.state_vector().clone();
    let h_pred = stacked_prediction(&x0, &offsets);
    let h = numeric_dense_jacobian(|x| stacked_prediction(x, &offsets), &x0);

    let mut measurements = Vec::new();
    let mut rs = Vec::new();
    for (k, &id) in measured.iter().enumerate() {
        let r = random_spd3(&mut rng, 0.1);
        let z = h_pred.fixed_rows::<3>(3 * k)
            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.2;
        let s_i = ekf.innovation_covariance(id, &r).expect("in");
        let dense = h.rows(3 * k, 3) * ekf.covariance() * h.rows(3 * k, 3).transpose();
        assert!(
            (s_i - r - dense).amax() < 1e-7 * s_i.amax(),
            "S_i (eq. 4.44)"
        );
        rs.push(DMatrix::from_column_slice(3, 3, r.as_slice()));
        measurements.push(PointMeasurement {
            id,
            z_vehicle_m: z,
            r,
        });
    }
    let z_all = DVector::from_iterator(
        12,
        measurements
            .iter()
            .flat_map(|m| m.z_vehicle_m.iter().copied()),
    );
    let (x_ref, p_ref) = dense_update(&ekf, &h, &(&z_all - &h_pred), &block_diag(&rs));

    let report = ekf.update(&measurements).expect("update");
    assert_eq!((report.measurements, report.dof), (4, 12));
    assert!(report.nis.is_finite() && report.nis > 0.0);
    assert!((ekf.state_vector() - &x_ref).amax() < 1e-7, "x");
    assert!(
        max_abs_diff(ekf.covariance(), &p_ref) < 1e-7 * p_ref.amax(),
        "P"
    );
    assert!(
        ekf.covariance() == &ekf.covariance().transpose(),
        "asymmetric"
    );
    let q = ekf.vehicle().q_wxyz();
    assert!((ekf.state_vector().fixed_rows::<4>(QUATERNION).norm() - 1.0).abs() < 1e-15);
    let p_qq = ekf
        .covariance()
        .fixed_view::<4, 4>(QUATERNION, QUATERNION)
        .into_owned();
    assert!(
        (p_qq * q).norm() < 1e-12 * p_qq.norm(),
        "P stays tangent to the unit sphere"
    );
}

#[test]
fn pixel_update_equals_the_dense_formula() {
    let rig = thesis_rig(320, 240);
    let mut rng = SplitMix64::new(5, 0);
    let mut ekf = random_filter(&mut rng, 6);
    let vehicle = ekf.vehicle();
    let n = ekf.state_vector().len();
    let mut measurements = Vec::new();
    let (mut h_rows, mut eta, mut rs) = (Vec::new(), Vec::new(), Vec::new());
    for &id in ekf.landmark_ids() {
        let y = ekf.landmark(id).expect("in");
        let Some((px, d_pose, d_landmark)) = stereo_pixels_of_landmark(&rig, &vehicle, &y) else {
            continue;
        };
        let o = ekf.landmark_offset(id).expect("in");
        let mut rows = DMatrix::zeros(4, n);
        rows.view_mut((0, 0), (4, 7)).copy_from(&d_pose);
        rows.view_mut((0, o), (4, 3)).copy_from(&d_landmark);
        let z = px + Vector4::from_fn(|_, _| rng.normal());
        eta.extend((z - px).iter().copied());
        let r = Matrix4::identity() * 1.3;
        let s_i = ekf
            .innovation_covariance_of(id, &d_pose, &d_landmark, &r)
            .expect("in");
        assert!((s_i - r - &rows * ekf.covariance() * rows.transpose()).amax() < 1e-9 * s_i.amax());
        rs.push(DMatrix::from_column_slice(4, 4, r.as_slice()));
        h_rows.push(rows);
        measurements.push(PixelMeasurement {
            id,
            z_px: z,
            predicted_px: px,
            d_pose,
            d_landmark,
            r,
        });
    }
    let mut h = DMatrix::zeros(4 * h_rows.len(), n);
    for (k, rows) in h_rows.iter().enumerate() {
        h.view_mut((4 * k, 0), (4, n)).copy_from(rows);
    }
    assert!(measurements.len() >= 2, "enough landmarks project");
    let (x_ref, p_ref) = dense_update(&ekf, &h, &DVector::from_vec(eta), &block_diag(&rs));
    ekf.update_pixels(&measurements).expect("update");
    assert!((ekf.state_vector() - &x_ref).amax() < 1e-8);
    assert!(max_abs_diff(ekf.covariance(), &p_ref) < 1e-8 * p_ref.amax());
}

#[test]
fn failed_updates_leave_the_filter_unchanged() {
    let mut rng = SplitMix64::new(6, 0);
    let mut ekf = random_filter(&mut rng, 3);
    let id = ekf.landmark_ids()[0];
    let before = ekf.clone();
    let good = PointMeasurement {
        id,
        z_vehicle_m: Vector3::new(0.0, 0.0, 10.0),
        r: Matrix3::identity(),
    };
    let cases = [
        (
            vec![
                good,
                PointMeasurement {
                    id: LandmarkId(999),
                    ..good
                },
            ],
            EkfError::UnknownLandmark(LandmarkId(999)),
        ),
        (
            vec![PointMeasurement {
                r: Matrix3::identity() * -1e6,
                ..good
            }],
            EkfError::InnovationNotPositiveDefinite,
        ),
        (
            vec![PointMeasurement {
                z_vehicle_m: Vector3::new(f64::NAN, 0.0, 1.0),
                ..good
            }],
            EkfError::NonFiniteInput(id),
        ),
        (
            vec![PointMeasurement {
                r: Matrix3::identity() * f64::INFINITY,
                ..good
            }],
            EkfError::NonFiniteInput(id),
        ),
        (
            vec![PointMeasurement {
                z_vehicle_m: Vector3::new(1e300, 0.0, 1.0),
                r: Matrix3::identity() * 1e-300,
                ..good
            }],
            EkfError::NonFiniteResult,
        ),
    ];
    for (measurements, expected) in cases {
        assert_eq!(ekf.update(&measurements), Err(expected));
        assert_eq!(ekf.state_vector(), before.state_vector());
        assert_eq!(ekf.covariance(), before.covariance());
    }
    let empty = ekf.update(&[]).expect("nothing to do");
    assert_eq!(empty.measurements, 0);
    assert_eq!(ekf.covariance(), before.covariance());
}

#[test]
fn covariance_stays_symmetric_positive_semidefinite_over_1000_random_updates() {
    let mut rng = SplitMix64::new(7, 0);
    let vehicle =
        VehicleState::at_origin(Vector3::new(0.0, 0.0, 8.0), Vector3::new(0.0, 0.05, 0.0));
    let mut ekf = Ekf::new(vehicle, SMatrix::zeros());
    ekf.add_landmark(&Vector3::new(1.0, -1.0, 6.0), &Matrix3::identity(), true)
        .expect("finite");
    let noise = MotionNoise {
        sigma_accel_mps2: 2.0,
        sigma_yaw_accel_radps2: 1.0,
    };
    let mut worst = 0.0f64;
    for step in 0..1000 {
        ekf.predict(1.0 / 30.0, &noise).expect("valid");
        while ekf.len() < 25 {
            let z = Vector3::new(
                rng.range(-10.0, 10.0),
                rng.range(-4.0, 1.0),
                rng.range(2.0, 40.0),
            );
            // From 1 mm² to tens of m²: strongly and weakly informative landmarks mixed.
            let scale = 10f64.powf(rng.range(-3.0, 0.5));
            let r = random_spd3(&mut rng, scale);
            ekf.add_landmark(&z, &r, false).expect("finite");
        }
        let vehicle = ekf.vehicle();
        let mut measurements = Vec::new();
        for &id in ekf.landmark_ids() {
            if rng.chance(0.5) {
                let y = ekf.landmark(id).expect("in");
                let h = crate::slam::lowlevel::measurement::landmark_in_vehicle(&vehicle, &y);
                let scale = 10f64.powf(rng.range(-3.0, 0.0));
                let r = random_spd3(&mut rng, scale);
                let z = h + Vector3::from_fn(|_, _| rng.normal()) * 0.05;
                measurements.push(PointMeasurement {
                    id,
                    z_vehicle_m: z,
                    r,
                });
            }
        }
        ekf.update(&measurements).expect("update");
        if rng.chance(0.1) {
            let id = ekf.landmark_ids()[rng.range(0.0, ekf.len() as f64) as usize];
            ekf.remove_landmark(id);
        }
        let p = ekf.covariance();
        assert!(p == &p.transpose(), "asymmetric at step {step}");
        if step % 50 == 49 {
            let eig = p.clone().symmetric_eigen().eigenvalues;
            let (min, max) = (eig.min(), eig.max());
            worst = worst.min(min / max);
            assert!(
                min >= -1e-12 * max,
                "step {step}: λ_min {min:e}, λ_max {max:e}"
            );
        }
        assert!(ekf.state_vector().iter().all(|v| v.is_finite()));
    }
    assert!(ekf.vehicle_covariance()[(ANGULAR_VELOCITY + 1, ANGULAR_VELOCITY + 1)] > 0.0);
    eprintln!("worst λ_min/λ_max over 1000 updates: {worst:e}");
}
