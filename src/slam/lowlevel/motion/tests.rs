use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error};
use crate::slam::lowlevel::state::QUATERNION;
use nalgebra::{SVector, UnitQuaternion, Vector2, Vector3};

/// Vehicle states on a grid of orientations and angular velocities, `ω` down to exactly 0.
fn states() -> Vec<VehicleState> {
    let orientations = [
        UnitQuaternion::identity(),
        UnitQuaternion::from_euler_angles(0.0, 0.9, 0.0),
        UnitQuaternion::from_euler_angles(0.2, -2.5, 0.1),
    ];
    let rates = [
        Vector3::zeros(),
        Vector3::new(0.0, 1e-9, 0.0),
        Vector3::new(1e-7, -3e-8, 2e-7),
        Vector3::new(0.0, 0.2, 0.0),
        Vector3::new(0.01, -0.3, 0.02),
        Vector3::new(0.0, 9.0, 0.0),
        Vector3::new(2.0, -5.0, 1.0),
    ];
    let mut out = Vec::new();
    for q in orientations {
        for w in rates {
            out.push(VehicleState {
                p_submap_m: Vector3::new(1.0, -0.2, 30.0),
                q_submap_from_vehicle: q,
                v_submap_mps: Vector3::new(0.4, 0.0, 9.0),
                w_vehicle_radps: w,
            });
        }
    }
    out
}

const TIME_STEPS_S: [f64; 3] = [1.0 / 30.0, 0.1, 1.0];

#[test]
fn state_jacobian_matches_central_differences() {
    for s in states() {
        for dt in TIME_STEPS_S {
            let f = |x: &SVector<f64, VEHICLE_DIM>| {
                predict_vehicle(&VehicleState::from_vector(x), dt).to_vector()
            };
            let numeric = numeric_jacobian(f, &s.to_vector(), 1e-4);
            let (analytic, _) = motion_jacobians(&s, dt);
            let err = relative_error(&analytic, &numeric);
            assert!(
                err < 1e-9,
                "∂f/∂x at ω = {:?}, Δt = {dt}: {err:e}",
                s.w_vehicle_radps
            );
        }
    }
}

#[test]
fn noise_jacobian_matches_central_differences() {
    for s in states() {
        for dt in TIME_STEPS_S {
            let f = |n: &Vector2<f64>| apply_motion(&s, dt, n).to_vector();
            let numeric = numeric_jacobian(f, &Vector2::zeros(), 1e-4);
            let (_, analytic) = motion_jacobians(&s, dt);
            let err = relative_error(&analytic, &numeric);
            assert!(
                err < 1e-9,
                "∂f/∂n at ω = {:?}, Δt = {dt}: {err:e}",
                s.w_vehicle_radps
            );
        }
    }
}

#[test]
fn quaternion_rows_of_the_jacobians_are_tangent_to_the_predicted_quaternion() {
    // The argument in `Ekf::predict` for skipping the renormalisation Jacobian.
    for s in states() {
        let (f_x, f_n) = motion_jacobians(&s, 0.1);
        let q_next = predict_vehicle(&s, 0.1).q_wxyz();
        let along_f = q_next.transpose() * f_x.fixed_rows::<4>(QUATERNION);
        let along_n = q_next.transpose() * f_n.fixed_rows::<4>(QUATERNION);
        assert!(
            along_f.norm() < 1e-14 && along_n.norm() < 1e-14,
            "{along_f} {along_n}"
        );
    }
}

#[test]
fn constant_velocity_without_noise() {
    let w = Vector3::new(0.0, 0.3, 0.0);
    let mut s = VehicleState::at_origin(Vector3::new(0.0, 0.0, 10.0), w);
    for _ in 0..30 {
        s = predict_vehicle(&s, 1.0 / 30.0);
    }
    assert!((s.p_submap_m - Vector3::new(0.0, 0.0, 10.0)).norm() < 1e-12);
    let expected = UnitQuaternion::from_scaled_axis(w);
    assert!(s.q_submap_from_vehicle.angle_to(&expected) < 1e-12);
    assert_eq!(s.w_vehicle_radps, w);
}

#[test]
fn impulses_are_planar_and_process_noise_is_rank_two() {
    let s = VehicleState {
        q_submap_from_vehicle: UnitQuaternion::from_euler_angles(0.0, 0.7, 0.0),
        ..VehicleState::at_origin(Vector3::new(1.0, 0.0, 8.0), Vector3::new(0.0, 0.1, 0.0))
    };
    let next = apply_motion(&s, 0.1, &Vector2::new(0.5, -0.2));
    // Velocity impulse along the heading, angular impulse about the vertical, no pitch or roll.
    let dv = next.v_submap_mps - s.v_submap_mps;
    assert!((dv - s.q_submap_from_vehicle * Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
    assert!((next.w_vehicle_radps - Vector3::new(0.0, -0.1, 0.0)).norm() < 1e-15);
    assert!(
        next.q_submap_from_vehicle.i.abs() < 1e-15 && next.q_submap_from_vehicle.k.abs() < 1e-15
    );

    let noise = MotionNoise {
        sigma_accel_mps2: 1.5,
        sigma_yaw_accel_radps2: 0.7,
    };
    let q = process_noise(&s, 0.1, &noise);
    assert_eq!(q, q.transpose());
    let eig = q.symmetric_eigen().eigenvalues;
    let big = eig.iter().filter(|&&e| e > 1e-12).count();
    assert_eq!(big, 2, "eigenvalues {eig}");
    assert!(eig.iter().all(|&e| e > -1e-15));
    // The velocity block is σ_a²Δt²·R·e_z·e_zᵀ·Rᵀ.
    let f = s.q_submap_from_vehicle * Vector3::z();
    let q_vv = q.fixed_view::<3, 3>(VELOCITY, VELOCITY);
    assert!((q_vv - f * f.transpose() * (1.5f64 * 0.1).powi(2)).norm() < 1e-15);
    assert!((q[(ANGULAR_VELOCITY + 1, ANGULAR_VELOCITY + 1)] - (0.07f64).powi(2)).abs() < 1e-15);
}

#[test]
fn turning_model_jacobians_match_central_differences() {
    use nalgebra::UnitQuaternion;
    let dt = 1.0 / 30.0;
    for (yaw, w, v) in [
        (0.0, 0.5, [0.0, 0.0, 4.0]),
        (1.2, -0.8, [0.3, 0.0, 6.0]),
        (-2.0, 1e-9, [1.0, 0.0, 0.5]),
    ] {
        let mut s = VehicleState::at_origin(Vector3::from(v), Vector3::new(0.0, w, 0.0));
        s.q_submap_from_vehicle = UnitQuaternion::from_euler_angles(0.0, yaw, 0.0);
        s.p_submap_m = Vector3::new(1.0, 0.0, -2.0);
        let (f_x, f_n) = motion_jacobians_turning(&s, dt);
        let x0 = s.to_vector();
        let e = 1e-6;
        for k in 0..VEHICLE_DIM {
            let (mut a, mut b) = (x0, x0);
            a[k] += e;
            b[k] -= e;
            let fa = apply_motion_turning(&VehicleState::from_vector(&a), dt, &Vector2::zeros())
                .to_vector();
            let fb = apply_motion_turning(&VehicleState::from_vector(&b), dt, &Vector2::zeros())
                .to_vector();
            let col = (fa - fb) / (2.0 * e);
            let err = (col - f_x.column(k)).norm();
            assert!(err < 1e-6 * col.norm().max(1.0), "state column {k}: {err}");
        }
        for k in 0..2 {
            let mut n = Vector2::zeros();
            n[k] = e;
            let col = (apply_motion_turning(&s, dt, &n).to_vector()
                - apply_motion_turning(&s, dt, &-n).to_vector())
                / (2.0 * e);
            let err = (col - f_n.column(k)).norm();
            assert!(err < 1e-6 * col.norm().max(1.0), "noise column {k}: {err}");
        }
    }
}

#[test]
fn turning_model_keeps_the_velocity_along_the_heading() {
    let mut s = VehicleState::at_origin(Vector3::new(0.0, 0.0, 5.0), Vector3::new(0.0, 0.5, 0.0));
    for _ in 0..90 {
        s = apply_motion_turning(&s, 1.0 / 30.0, &Vector2::zeros());
    }
    let body = s
        .q_submap_from_vehicle
        .inverse_transform_vector(&s.v_submap_mps);
    assert!(
        (body - Vector3::new(0.0, 0.0, 5.0)).norm() < 1e-9,
        "{body:?}"
    );
}
