//! Test helpers of the filter: random filters, dense reference formulas.

use crate::rng::SplitMix64;
use crate::slam::lowlevel::motion::MotionNoise;
use crate::slam::lowlevel::state::{normalisation_jacobian, VehicleState, QUATERNION, VEHICLE_DIM};
use crate::slam::Ekf;
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, UnitQuaternion, Vector3};

pub(crate) const NOISE: MotionNoise = MotionNoise {
    sigma_accel_mps2: 1.5,
    sigma_yaw_accel_radps2: 0.7,
};

pub(crate) fn random_spd3(rng: &mut SplitMix64, scale: f64) -> Matrix3<f64> {
    let a = Matrix3::from_fn(|_, _| rng.normal() * scale);
    a * a.transpose() + Matrix3::identity() * (0.01 * scale * scale)
}

/// A vehicle off the origin with a full, quaternion-tangent covariance and `n` landmarks in
/// front of it, then a few predictions.
pub(crate) fn random_filter(rng: &mut SplitMix64, n: usize) -> Ekf {
    let vehicle = VehicleState {
        p_submap_m: Vector3::new(
            rng.range(-3.0, 3.0),
            rng.range(-0.2, 0.2),
            rng.range(0.0, 30.0),
        ),
        q_submap_from_vehicle: UnitQuaternion::from_euler_angles(
            rng.range(-0.1, 0.1),
            rng.range(-3.0, 3.0),
            rng.range(-0.1, 0.1),
        ),
        v_submap_mps: Vector3::new(rng.normal(), 0.1 * rng.normal(), 8.0 + rng.normal()),
        w_vehicle_radps: Vector3::new(0.01 * rng.normal(), 0.3 * rng.normal(), 0.01 * rng.normal()),
    };
    let mut a = SMatrix::<f64, VEHICLE_DIM, VEHICLE_DIM>::from_fn(|_, _| 0.05 * rng.normal());
    let tangent = normalisation_jacobian(&vehicle.q_wxyz());
    let a_q = tangent * a.fixed_rows::<4>(QUATERNION);
    a.fixed_rows_mut::<4>(QUATERNION).copy_from(&a_q);
    let mut ekf = Ekf::new(vehicle, a * a.transpose());
    for _ in 0..n {
        let z = Vector3::new(
            rng.range(-8.0, 8.0),
            rng.range(-3.0, 1.0),
            rng.range(2.0, 40.0),
        );
        let r = random_spd3(rng, 0.02 * z.z);
        ekf.add_landmark(&z, &r, false).expect("finite");
    }
    for _ in 0..3 {
        ekf.predict(1.0 / 30.0, &NOISE).expect("valid step");
    }
    ekf
}

/// Dense `∂f/∂x` (identity on landmarks) and `Q` (zero on landmarks), eq. 4.17-4.18.
pub(crate) fn dense_motion(ekf: &Ekf, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = ekf.state_vector().len();
    let (f_v, _) = crate::slam::lowlevel::motion::motion_jacobians(&ekf.vehicle(), dt);
    let q_v = crate::slam::lowlevel::motion::process_noise(&ekf.vehicle(), dt, &NOISE);
    let mut f = DMatrix::identity(n, n);
    f.view_mut((0, 0), (VEHICLE_DIM, VEHICLE_DIM))
        .copy_from(&f_v);
    let mut q = DMatrix::zeros(n, n);
    q.view_mut((0, 0), (VEHICLE_DIM, VEHICLE_DIM))
        .copy_from(&q_v);
    (f, q)
}

pub(crate) fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax()
}

/// Stacked `h(x)` of the given landmarks over the whole state (quaternion normalised on read).
pub(crate) fn stacked_prediction(x: &DVector<f64>, offsets: &[usize]) -> DVector<f64> {
    let s = VehicleState::from_slice(x.as_slice());
    let mut h = DVector::zeros(3 * offsets.len());
    for (k, &o) in offsets.iter().enumerate() {
        let y = x.fixed_rows::<3>(o).into_owned();
        h.fixed_rows_mut::<3>(3 * k).copy_from(
            &s.q_submap_from_vehicle
                .inverse_transform_vector(&(y - s.p_submap_m)),
        );
    }
    h
}

pub(crate) fn numeric_dense_jacobian(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
) -> DMatrix<f64> {
    let m = f(x).len();
    let mut j = DMatrix::zeros(m, x.len());
    for k in 0..x.len() {
        let h = 1e-5 * x[k].abs().max(1.0);
        let (mut plus, mut minus) = (x.clone(), x.clone());
        plus[k] += h;
        minus[k] -= h;
        j.set_column(k, &((f(&plus) - f(&minus)) / (2.0 * h)));
    }
    j
}

/// Reference dense update: `W = P·Hᵀ·S⁻¹`, `x += W·η`, `P −= W·S·Wᵀ`, then the quaternion
/// renormalisation and its Jacobian.
pub(crate) fn dense_update(
    ekf: &Ekf,
    h: &DMatrix<f64>,
    eta: &DVector<f64>,
    r: &DMatrix<f64>,
) -> (DVector<f64>, DMatrix<f64>) {
    let p = ekf.covariance();
    let s = h * p * h.transpose() + r;
    let w = p * h.transpose() * s.clone().try_inverse().expect("invertible");
    let mut x = ekf.state_vector() + &w * eta;
    let p_new = p - &w * s * w.transpose();
    let q_raw = x.fixed_rows::<4>(QUATERNION).into_owned();
    let q = q_raw / q_raw.norm();
    x.fixed_rows_mut::<4>(QUATERNION).copy_from(&q);
    let mut g = DMatrix::identity(x.len(), x.len());
    g.view_mut((QUATERNION, QUATERNION), (4, 4))
        .copy_from(&(normalisation_jacobian(&q) / q_raw.norm()));
    (x, &g * p_new * g.transpose())
}

pub(crate) fn block_diag(blocks: &[DMatrix<f64>]) -> DMatrix<f64> {
    let n: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut out = DMatrix::zeros(n, n);
    let mut o = 0;
    for b in blocks {
        out.view_mut((o, o), b.shape()).copy_from(b);
        o += b.nrows();
    }
    out
}
