use super::*;
use proptest::prelude::*;

fn pose() -> impl Strategy<Value = Pose2> {
    (-50.0..50.0f64, -50.0..50.0f64, -3.1..3.1f64).prop_map(|(x, z, t)| Pose2::new(x, z, t))
}

/// Central differences of `residual` in the parameters of `xi` (`first`) or `xj`.
fn numeric_jacobian(xi: &Pose2, xj: &Pose2, z: &Pose2, first: bool) -> Matrix3<f64> {
    let h = 1e-6;
    let mut jac = Matrix3::zeros();
    for c in 0..3 {
        let mut d = Vector3::zeros();
        d[c] = h;
        let (plus, minus) = if first {
            (
                residual(&xi.plus(&d), xj, z),
                residual(&xi.plus(&-d), xj, z),
            )
        } else {
            (
                residual(xi, &xj.plus(&d), z),
                residual(xi, &xj.plus(&-d), z),
            )
        };
        let mut diff = plus - minus;
        diff.z = wrap_angle(diff.z);
        jac.set_column(c, &(diff / (2.0 * h)));
    }
    jac
}

proptest! {
    #[test]
    fn jacobians_match_central_differences(xi in pose(), xj in pose(), z in pose()) {
        let (e, ji, jj) = residual_jacobians(&xi, &xj, &z);
        prop_assert!((e - residual(&xi, &xj, &z)).amax() < 1e-12);
        let (ni, nj) = (numeric_jacobian(&xi, &xj, &z, true), numeric_jacobian(&xi, &xj, &z, false));
        let scale = 1.0 + ji.amax();
        prop_assert!((ji - ni).amax() < 1e-6 * scale, "∂e/∂xi {ji} vs {ni}");
        prop_assert!((jj - nj).amax() < 1e-6 * scale, "∂e/∂xj {jj} vs {nj}");
    }

    #[test]
    fn residual_is_zero_for_the_true_measurement(xi in pose(), xj in pose()) {
        let e = residual(&xi, &xj, &xi.between(&xj));
        prop_assert!(e.amax() < 1e-9, "{e}");
    }

    #[test]
    fn compose_inverse_between_agree(a in pose(), b in pose()) {
        let ab = a.compose(&a.between(&b));
        prop_assert!((ab.x - b.x).abs() < 1e-9 && (ab.z - b.z).abs() < 1e-9);
        prop_assert!(wrap_angle(ab.theta - b.theta).abs() < 1e-12);
        let id = a.compose(&a.inverse());
        prop_assert!(id.x.abs() < 1e-9 && id.z.abs() < 1e-9 && id.theta.abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_is_in_half_open_interval(a in -100.0..100.0f64) {
        let w = wrap_angle(a);
        prop_assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
        prop_assert!(((a - w) / std::f64::consts::TAU - ((a - w) / std::f64::consts::TAU).round()).abs() < 1e-9);
    }
}

#[test]
fn wrap_angle_maps_minus_pi_to_pi() {
    assert_eq!(wrap_angle(-std::f64::consts::PI), std::f64::consts::PI);
    assert_eq!(wrap_angle(std::f64::consts::PI), std::f64::consts::PI);
}

#[test]
fn cost_is_g2o_chi2_with_wrapped_angle() {
    // e = (Z⁻¹·Xi⁻¹·Xj): xi at origin, xj rotated by 3.0 rad; Z says −3.0 rad → e_θ = 6 − 2π
    let xi = Pose2::IDENTITY;
    let xj = Pose2::new(1.0, 0.0, 3.0);
    let z = Pose2::new(1.0, 0.0, -3.0);
    let e = residual(&xi, &xj, &z);
    assert!((e.z - (6.0 - std::f64::consts::TAU)).abs() < 1e-12);
    let graph = PoseGraph {
        nodes: vec![xi, xj],
        edges: vec![Edge2 {
            i: 0,
            j: 1,
            z,
            information: Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 4.0)),
        }],
    };
    assert!((total_cost(&graph) - 4.0 * e.z * e.z).abs() < 1e-12);
}
