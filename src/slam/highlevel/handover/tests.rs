use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error};
use crate::rng::SplitMix64;
use crate::slam::lowlevel::testutil::random_filter;
use nalgebra::{SVector, UnitQuaternion};

/// The hand-over's `x' = g(x)` written directly from the formulas, for landmark `slots`.
fn g_reference(x: &DVector<f64>, slots: &[usize]) -> DVector<f64> {
    let s = VehicleState::from_slice(x.as_slice());
    let rt = s.rotation().transpose();
    let mut out = DVector::zeros(VEHICLE_DIM + LANDMARK_DIM * slots.len());
    out[QUATERNION] = 1.0;
    out.fixed_rows_mut::<3>(VELOCITY)
        .copy_from(&(rt * s.v_submap_mps));
    out.fixed_rows_mut::<3>(ANGULAR_VELOCITY)
        .copy_from(&s.w_vehicle_radps);
    for (j, &k) in slots.iter().enumerate() {
        let y = x.fixed_rows::<3>(VEHICLE_DIM + LANDMARK_DIM * k);
        out.fixed_rows_mut::<3>(VEHICLE_DIM + LANDMARK_DIM * j)
            .copy_from(&(rt * (y - s.p_submap_m)));
    }
    out
}

fn central_difference(x: &DVector<f64>, slots: &[usize], h: f64) -> DMatrix<f64> {
    let m = VEHICLE_DIM + LANDMARK_DIM * slots.len();
    let mut j = DMatrix::zeros(m, x.len());
    for c in 0..x.len() {
        let (mut plus, mut minus) = (x.clone(), x.clone());
        plus[c] += h;
        minus[c] -= h;
        let d = (g_reference(&plus, slots) - g_reference(&minus, slots)) / (2.0 * h);
        j.set_column(c, &d);
    }
    j
}

#[test]
fn the_handover_jacobian_matches_finite_differences_and_p_is_g_p_gt() {
    let mut rng = SplitMix64::new(7, 0);
    let ekf = random_filter(&mut rng, 5);
    let slots = [0, 2, 4];
    let (x_new, g) = handover_map(&ekf.vehicle(), ekf.state_vector(), &slots);
    assert!((&x_new - g_reference(ekf.state_vector(), &slots)).amax() < 1e-12);
    let numeric = central_difference(ekf.state_vector(), &slots, 1e-6);
    let rel = (&g - &numeric).norm() / numeric.norm();
    assert!(rel < 1e-7, "relative error {rel}");

    let mut full = ekf.clone();
    let ids: Vec<LandmarkId> = slots.iter().map(|&k| ekf.landmark_ids()[k]).collect();
    full.hand_over(&ids, HandoverCoupling::Full);
    let expected = &g * ekf.covariance() * g.transpose();
    assert!((full.covariance() - &expected).amax() < 1e-12);
    assert_eq!(full.landmark_ids(), ids.as_slice());
    // The pose starts at the origin with zero covariance.
    let v = full.vehicle();
    assert!(v.p_submap_m.norm() < 1e-15 && v.q_submap_from_vehicle.angle() < 1e-15);
    assert_eq!(full.covariance().view((0, 0), (7, 7)).amax(), 0.0);
}

#[test]
fn a_moved_landmark_is_seen_as_before_and_the_thesis_coupling_drops_cross_terms() {
    let mut rng = SplitMix64::new(8, 0);
    let ekf = random_filter(&mut rng, 6);
    let ids: Vec<LandmarkId> = ekf.landmark_ids()[1..5].to_vec();
    let r = Matrix3::identity() * 0.01;
    for coupling in [HandoverCoupling::Thesis, HandoverCoupling::Full] {
        let mut after = ekf.clone();
        let (previous_from_new, cov) = after.hand_over(&ids, coupling);
        assert_eq!(previous_from_new, ekf.vehicle().submap_from_vehicle());
        assert_eq!(cov, ekf.vehicle_pose_covariance_planar());
        for id in &ids {
            // h and S (eq. 4.29, 4.44) do not depend on which frame the map is in.
            let (h0, h1) = (
                ekf.predicted_measurement(*id),
                after.predicted_measurement(*id),
            );
            assert!((h0.expect("moved") - h1.expect("moved")).norm() < 1e-10);
            let (s0, s1) = (
                ekf.innovation_covariance(*id, &r),
                after.innovation_covariance(*id, &r),
            );
            let (s0, s1) = (s0.expect("moved"), s1.expect("moved"));
            assert!((s0 - s1).amax() < 1e-10 * s0.amax(), "{coupling:?}");
        }
        let p = after.covariance();
        let o = [VEHICLE_DIM, VEHICLE_DIM + 3];
        let cross = p.fixed_view::<3, 3>(o[0], o[1]).amax();
        let velocity_cross = p.fixed_view::<3, 3>(VELOCITY, o[0]).amax();
        match coupling {
            HandoverCoupling::Thesis => assert!(cross == 0.0 && velocity_cross == 0.0),
            HandoverCoupling::Full => assert!(cross > 0.0 && velocity_cross > 0.0),
        }
        // Dropped landmarks are gone from the filter.
        assert!(after.landmark(ekf.landmark_ids()[0]).is_none());
        assert!(after.landmark(ekf.landmark_ids()[5]).is_none());
        assert_eq!(after.state_vector().len(), VEHICLE_DIM + 3 * ids.len());
        let min_eig = p.clone().symmetric_eigenvalues().min();
        assert!(min_eig > -1e-12, "{coupling:?}: P not PSD ({min_eig})");
    }
}

fn random_planar(rng: &mut SplitMix64) -> Vector3<f64> {
    Vector3::new(
        rng.range(-20.0, 20.0),
        rng.range(-20.0, 20.0),
        rng.range(-3.0, 3.0),
    )
}

#[test]
fn the_compounding_jacobians_match_finite_differences() {
    let mut rng = SplitMix64::new(9, 0);
    for _ in 0..20 {
        let (a, b) = (random_planar(&mut rng), random_planar(&mut rng));
        let (_, j_a, j_b) = compound_planar_with_jacobians(&a, &b);
        let n_a = numeric_jacobian(
            |x: &SVector<f64, 3>| compound_planar_with_jacobians(x, &b).0,
            &a,
            1e-6,
        );
        let n_b = numeric_jacobian(
            |x: &SVector<f64, 3>| compound_planar_with_jacobians(&a, x).0,
            &b,
            1e-6,
        );
        assert!(relative_error(&j_a, &n_a) < 1e-8);
        assert!(relative_error(&j_b, &n_b) < 1e-8);
    }
}

/// A level pose with yaw `psi` (turning left positive, `yaw_rad`) at `(x, z)`.
fn level_pose(x: f64, z: f64, psi: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        nalgebra::Translation3::new(x, 0.3, z),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -psi),
    )
}

#[test]
fn compounding_planar_poses_is_composing_the_isometries() {
    let mut rng = SplitMix64::new(10, 0);
    for _ in 0..20 {
        let (a, b) = (random_planar(&mut rng), random_planar(&mut rng));
        let (pa, pb) = (level_pose(a.x, a.y, a.z), level_pose(b.x, b.y, b.z));
        assert!((planar_pose(&pa) - a).norm() < 1e-12);
        let c = planar_pose(&(pa * pb));
        let (expected, _, _) = compound_planar_with_jacobians(&a, &b);
        let dpsi = (c.z - expected.z + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!((c.xy() - expected.xy()).norm() < 1e-9 && dpsi.abs() < 1e-12);
    }
    // Uncertainty only grows along a chain.
    let p = Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.001));
    let (_, p_c) = compound_planar(&random_planar(&mut rng), &p, &random_planar(&mut rng), &p);
    assert!((p_c - p).symmetric_eigenvalues().min() > 0.0);
}
