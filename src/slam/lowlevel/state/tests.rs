use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error};
use nalgebra::{SVector, UnitQuaternion, Vector3, Vector4};

/// Rotation vectors around and away from the `|θ| → 0` limit and the series threshold 10⁻².
fn rotation_vectors() -> Vec<Vector3<f64>> {
    let axes = [
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.3, -0.8, 0.52).normalize(),
        Vector3::new(-1.0, 0.2, 0.1).normalize(),
    ];
    let mut out = vec![Vector3::zeros()];
    for axis in axes {
        for a in [
            1e-12, 1e-8, 1e-5, 1e-3, 9.99e-3, 1e-2, 1.01e-2, 0.1, 0.7, 2.0, 3.1,
        ] {
            out.push(axis * a);
        }
    }
    out
}

fn sample_quaternions() -> Vec<Vector4<f64>> {
    let mut out = vec![Vector4::new(1.0, 0.0, 0.0, 0.0)];
    for (r, p, y) in [
        (0.0, 0.4, 0.0),
        (0.1, -1.2, 0.05),
        (-0.3, 2.9, 0.2),
        (1.0, 0.5, -2.0),
    ] {
        out.push(quaternion_to_wxyz(&UnitQuaternion::from_euler_angles(
            r, p, y,
        )));
    }
    out
}

#[test]
fn vector_round_trip_and_renormalisation_on_read() {
    let s = VehicleState {
        p_submap_m: Vector3::new(1.0, -2.0, 3.0),
        q_submap_from_vehicle: UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        v_submap_mps: Vector3::new(0.5, 0.0, 9.0),
        w_vehicle_radps: Vector3::new(0.0, 0.2, 0.01),
    };
    let x = s.to_vector();
    assert_eq!(x[QUATERNION], s.q_submap_from_vehicle.w);
    assert_eq!(x[QUATERNION + 1], s.q_submap_from_vehicle.i);
    let back = VehicleState::from_vector(&x);
    assert!((back.to_vector() - x).norm() < 1e-15);

    let mut scaled = x;
    scaled.fixed_rows_mut::<4>(QUATERNION).scale_mut(3.7);
    let read = VehicleState::from_vector(&scaled);
    assert!((read.q_wxyz() - s.q_wxyz()).norm() < 1e-15);
    let iso = read.submap_from_vehicle();
    let p = Vector3::new(0.3, 0.2, 5.0);
    let expected = s.rotation() * p + s.p_submap_m;
    assert!((iso.transform_point(&p.into()).coords - expected).norm() < 1e-12);
}

#[test]
fn product_matrices_match_hamilton_products() {
    let qs = sample_quaternions();
    for a in &qs {
        for b in &qs {
            let expected = quaternion_to_wxyz(&(quaternion_from_wxyz(a) * quaternion_from_wxyz(b)));
            assert!((left_product_matrix(a) * b - expected).norm() < 1e-14);
            assert!((right_product_matrix(b) * a - expected).norm() < 1e-14);
        }
    }
}

#[test]
fn rotation_vector_quaternion_matches_nalgebra_and_its_jacobian_is_exact() {
    for theta in rotation_vectors() {
        let (q, analytic) = quaternion_from_rotation_vector(&theta);
        let expected = quaternion_to_wxyz(&UnitQuaternion::from_scaled_axis(theta));
        assert!((q - expected).norm() < 1e-15, "q at {theta:?}");
        let numeric = numeric_jacobian(
            |t: &Vector3<f64>| quaternion_from_rotation_vector(t).0,
            &theta,
            1e-3,
        );
        let err = relative_error(&analytic, &numeric);
        assert!(err < 1e-9, "∂q/∂θ at |θ| = {:e}: {err:e}", theta.norm());
    }
}

#[test]
fn rotation_jacobians_are_exact_through_the_normalisation() {
    let vectors = [
        Vector3::new(1.0, 2.0, 3.0),
        Vector3::new(-4.0, 0.5, 20.0),
        Vector3::z(),
    ];
    for q in sample_quaternions() {
        for v in vectors {
            let rotate = |raw: &Vector4<f64>| quaternion_from_wxyz(raw) * v;
            let numeric = numeric_jacobian(rotate, &q, 1e-4);
            let err = relative_error(&d_rotate_d_quaternion(&q, &v), &numeric);
            assert!(err < 1e-9, "∂(Rv)/∂q at {q:?}: {err:e}");

            let rotate_t = |raw: &Vector4<f64>| quaternion_from_wxyz(raw).inverse() * v;
            let numeric = numeric_jacobian(rotate_t, &q, 1e-4);
            let err = relative_error(&d_rotate_transpose_d_quaternion(&q, &v), &numeric);
            assert!(err < 1e-9, "∂(Rᵀv)/∂q at {q:?}: {err:e}");
            // The radial direction is not observed.
            assert!((d_rotate_d_quaternion(&q, &v) * q).norm() < 1e-12);
        }
    }
}

#[test]
fn yaw_is_positive_to_the_left_and_its_jacobian_is_exact() {
    let up = -Vector3::y();
    let q = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(up), 0.3);
    assert!((yaw_rad(&q) - 0.3).abs() < 1e-15);
    // Forward (+z) turned left points towards −x.
    assert!((q * Vector3::z()).x < 0.0);
    for q in sample_quaternions() {
        let numeric = numeric_jacobian(
            |raw: &Vector4<f64>| SVector::<f64, 1>::new(yaw_rad(&quaternion_from_wxyz(raw))),
            &q,
            1e-4,
        );
        let analytic = d_yaw_d_quaternion(&q);
        let err = relative_error(&analytic, &numeric);
        assert!(err < 1e-9, "∂ψ/∂q at {q:?}: {err:e}");
    }
}
