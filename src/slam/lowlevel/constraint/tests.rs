use super::*;
use crate::slam::lowlevel::state::VehicleState;
use nalgebra::{SMatrix, UnitQuaternion, Vector3};

fn filter(v: Vector3<f64>, yaw: f64) -> Ekf {
    let mut s = VehicleState::at_origin(v, Vector3::zeros());
    s.q_submap_from_vehicle = UnitQuaternion::from_euler_angles(0.0, yaw, 0.0);
    Ekf::new(s, SMatrix::identity() * 0.5)
}

#[test]
fn removes_a_sideways_velocity_and_keeps_the_forward_one() {
    // Vehicle yawed by 0.3 rad, moving 5 m/s forward plus 1 m/s sideways.
    let yaw = 0.3;
    let q = UnitQuaternion::from_euler_angles(0.0, yaw, 0.0);
    let v = q * Vector3::new(1.0, 0.0, 5.0);
    let mut ekf = filter(v, yaw);
    for _ in 0..20 {
        ekf.update_no_side_slip(0.01).expect("update");
    }
    let s = ekf.vehicle();
    let v_veh = s
        .q_submap_from_vehicle
        .inverse_transform_vector(&s.v_submap_mps);
    assert!(v_veh.x.abs() < 0.02, "lateral {}", v_veh.x);
    assert!(v_veh.norm() > 3.0, "forward speed kept: {v_veh:?}");
    let eig = ekf.covariance().clone().symmetric_eigen().eigenvalues;
    assert!(eig.iter().all(|e| *e > -1e-12), "PSD: {eig}");
}

#[test]
fn the_jacobian_matches_central_differences() {
    let yaw = -0.7;
    let q = UnitQuaternion::from_euler_angles(0.0, yaw, 0.0);
    let s = {
        let mut s = VehicleState::at_origin(q * Vector3::new(0.4, 0.1, 3.0), Vector3::zeros());
        s.q_submap_from_vehicle = q;
        s
    };
    let h = |x: &SMatrix<f64, 13, 1>| {
        let s = VehicleState::from_vector(x);
        s.q_submap_from_vehicle
            .inverse_transform_vector(&s.v_submap_mps)
            .x
    };
    let x0 = s.to_vector();
    let d_q = d_rotate_transpose_d_quaternion(&s.q_wxyz(), &s.v_submap_mps);
    let d_v = s.rotation().transpose();
    for k in 0..7 {
        let idx = if k < 4 {
            QUATERNION + k
        } else {
            VELOCITY + k - 4
        };
        let e = 1e-6;
        let (mut a, mut b) = (x0, x0);
        a[idx] += e;
        b[idx] -= e;
        let numeric = (h(&a) - h(&b)) / (2.0 * e);
        let analytic = if k < 4 { d_q[(0, k)] } else { d_v[(0, k - 4)] };
        assert!(
            (numeric - analytic).abs() <= 1e-6 * analytic.abs().max(1.0),
            "column {idx}: {numeric} vs {analytic}"
        );
    }
}
