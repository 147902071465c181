//! Constant-velocity motion model of a planar vehicle (thesis eq. 4.9-4.19).
//!
//! Between frames the vehicle receives a zero-mean Gaussian impulse
//! `n = (a_z·Δt, α_y·Δt)`: in the vehicle frame the velocity impulse is only forward,
//! `V0 = (0, 0, a_z·Δt)` (eq. 4.10), the angular one only about the vertical axis,
//! `Ω = (0, α_y·Δt, 0)` (eq. 4.11); `V = R(q)·V0` (eq. 4.12, whose `+ X_rob` is a typo of the
//! thesis: a velocity is not offset by a position).
//! `f_v = (X + (v + V)·Δt, q ⊗ q((ω + Ω)·Δt), v + V, ω + Ω)` (eq. 4.15).

use super::state::{
    left_product_matrix, normalisation_jacobian, quaternion_from_rotation_vector,
    right_product_matrix, VehicleState, ANGULAR_VELOCITY, POSITION, QUATERNION, VEHICLE_DIM,
    VELOCITY,
};
use nalgebra::{Matrix2, SMatrix, Vector2, Vector3};

/// Standard deviations of the impulses (eq. 4.14): `Pn = diag((σ_a·Δt)², (σ_α·Δt)²)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MotionNoise {
    /// Forward acceleration `σ_a`, m/s².
    pub sigma_accel_mps2: f64,
    /// Yaw acceleration `σ_α` about the vehicle's vertical axis, rad/s².
    pub sigma_yaw_accel_radps2: f64,
}

impl MotionNoise {
    /// `Pn = diag((σ_a·Δt)², (σ_α·Δt)²)` of `n = (a_z·Δt, α_y·Δt)` (eq. 4.14).
    pub fn impulse_covariance(&self, dt_s: f64) -> Matrix2<f64> {
        Matrix2::new(
            (self.sigma_accel_mps2 * dt_s).powi(2),
            0.0,
            0.0,
            (self.sigma_yaw_accel_radps2 * dt_s).powi(2),
        )
    }
}

/// `f_v(Xv, n)` (eq. 4.15) with the impulse `n = (a_z·Δt [m/s], α_y·Δt [rad/s])`.
pub fn apply_motion(state: &VehicleState, dt_s: f64, impulse: &Vector2<f64>) -> VehicleState {
    let v_impulse = state.q_submap_from_vehicle * Vector3::new(0.0, 0.0, impulse[0]);
    let w = state.w_vehicle_radps + Vector3::new(0.0, impulse[1], 0.0);
    let v = state.v_submap_mps + v_impulse;
    let (dq, _) = quaternion_from_rotation_vector(&(w * dt_s));
    let q = right_product_matrix(&dq) * state.q_wxyz();
    VehicleState {
        p_submap_m: state.p_submap_m + v * dt_s,
        q_submap_from_vehicle: super::state::quaternion_from_wxyz(&q),
        v_submap_mps: v,
        w_vehicle_radps: w,
    }
}

/// `f_v(Xv, 0) = (X + v·Δt, q ⊗ q(ω·Δt), v, ω)` (eq. 4.15 at zero noise).
pub fn predict_vehicle(state: &VehicleState, dt_s: f64) -> VehicleState {
    apply_motion(state, dt_s, &Vector2::zeros())
}

/// `(∂f_v/∂Xv, ∂f_v/∂n)` at `n = 0` (eq. 4.16-4.17), `Xv` with the raw quaternion:
/// - `∂X'/∂X = I`, `∂X'/∂v = I·Δt`;
/// - `∂q'/∂q = M_R(q(ω·Δt))·(I − q·qᵀ)`, `∂q'/∂ω = M_L(q)·∂q(θ)/∂θ·Δt` at `θ = ω·Δt`;
/// - `∂v'/∂v = I`, `∂ω'/∂ω = I`;
/// - `∂X'/∂n_a = R·e_z·Δt`, `∂v'/∂n_a = R·e_z`, `∂q'/∂n_α = M_L(q)·∂q(θ)/∂θ·e_y·Δt`,
///   `∂ω'/∂n_α = e_y`.
pub fn motion_jacobians(
    state: &VehicleState,
    dt_s: f64,
) -> (
    SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM>,
    SMatrix<f64, VEHICLE_DIM, 2>,
) {
    let q = state.q_wxyz();
    let (dq, d_dq_d_theta) = quaternion_from_rotation_vector(&(state.w_vehicle_radps * dt_s));
    let d_q_d_w = left_product_matrix(&q) * d_dq_d_theta * dt_s;

    let mut f_x = SMatrix::<f64, VEHICLE_DIM, VEHICLE_DIM>::identity();
    f_x.fixed_view_mut::<3, 3>(POSITION, VELOCITY)
        .fill_with_identity();
    f_x.fixed_view_mut::<3, 3>(POSITION, VELOCITY)
        .scale_mut(dt_s);
    f_x.fixed_view_mut::<4, 4>(QUATERNION, QUATERNION)
        .copy_from(&(right_product_matrix(&dq) * normalisation_jacobian(&q)));
    f_x.fixed_view_mut::<4, 3>(QUATERNION, ANGULAR_VELOCITY)
        .copy_from(&d_q_d_w);

    let forward = state.q_submap_from_vehicle * Vector3::z();
    let mut f_n = SMatrix::<f64, VEHICLE_DIM, 2>::zeros();
    f_n.fixed_view_mut::<3, 1>(POSITION, 0)
        .copy_from(&(forward * dt_s));
    f_n.fixed_view_mut::<3, 1>(VELOCITY, 0).copy_from(&forward);
    f_n.fixed_view_mut::<4, 1>(QUATERNION, 1)
        .copy_from(&d_q_d_w.column(1));
    f_n[(ANGULAR_VELOCITY + 1, 1)] = 1.0;
    (f_x, f_n)
}

/// `Q_v = ∂f_v/∂n · Pn · ∂f_v/∂nᵀ` (eq. 4.16), symmetrised.
pub fn process_noise(
    state: &VehicleState,
    dt_s: f64,
    noise: &MotionNoise,
) -> SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM> {
    let (_, f_n) = motion_jacobians(state, dt_s);
    noise_from_jacobian(&f_n, dt_s, noise)
}

/// `F_n·Pn·F_nᵀ`, symmetrised.
pub(crate) fn noise_from_jacobian(
    f_n: &SMatrix<f64, VEHICLE_DIM, 2>,
    dt_s: f64,
    noise: &MotionNoise,
) -> SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM> {
    let q = f_n * noise.impulse_covariance(dt_s) * f_n.transpose();
    (q + q.transpose()) * 0.5
}

/// The turning variant of `f_v` (beyond the thesis): the velocity keeps its direction in the
/// vehicle frame, `v' = R(q')·R(q)ᵀ·(v + V)`, so through a turn it follows the heading instead
/// of keeping its sub-map direction until updates rotate it (with the no-side-slip constraint
/// the thesis's model would shrink the speed in every turn). Position and orientation as in
/// [`apply_motion`].
pub fn apply_motion_turning(
    state: &VehicleState,
    dt_s: f64,
    impulse: &Vector2<f64>,
) -> VehicleState {
    let s = apply_motion(state, dt_s, impulse);
    let body = state
        .q_submap_from_vehicle
        .inverse_transform_vector(&s.v_submap_mps);
    VehicleState {
        v_submap_mps: s.q_submap_from_vehicle * body,
        ..s
    }
}

/// `(∂f_v/∂Xv, ∂f_v/∂n)` of [`apply_motion_turning`] at `n = 0`: as [`motion_jacobians`] except
/// the velocity rows. With `b = R(q)ᵀ·u`, `u = v + R(q)·e_z·n_a`, `v' = R(q')·b`:
/// `∂v'/∂q = D(q', b)·∂q'/∂q + R(q')·∂(R(q)ᵀ·v)/∂q`, `∂v'/∂v = R(q')·R(q)ᵀ`,
/// `∂v'/∂ω = D(q', b)·∂q'/∂ω`, `∂v'/∂n_a = R(q')·e_z`, `∂v'/∂n_α = D(q', b)·∂q'/∂n_α`, where
/// `D(q, b) = ∂(R(q)·b)/∂q`.
pub fn motion_jacobians_turning(
    state: &VehicleState,
    dt_s: f64,
) -> (
    SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM>,
    SMatrix<f64, VEHICLE_DIM, 2>,
) {
    let (mut f_x, mut f_n) = motion_jacobians(state, dt_s);
    let next = apply_motion(state, dt_s, &Vector2::zeros());
    let q = state.q_wxyz();
    let q_next = next.q_wxyz();
    let body = state
        .q_submap_from_vehicle
        .inverse_transform_vector(&state.v_submap_mps);
    let d_next = super::state::d_rotate_d_quaternion(&q_next, &body);
    let r_next = next.rotation();
    let dq_next_dq = f_x.fixed_view::<4, 4>(QUATERNION, QUATERNION).into_owned();
    let dq_next_dw = f_x
        .fixed_view::<4, 3>(QUATERNION, ANGULAR_VELOCITY)
        .into_owned();
    let d_body_dq = super::state::d_rotate_transpose_d_quaternion(&q, &state.v_submap_mps);
    f_x.fixed_view_mut::<3, 4>(VELOCITY, QUATERNION)
        .copy_from(&(d_next * dq_next_dq + r_next * d_body_dq));
    f_x.fixed_view_mut::<3, 3>(VELOCITY, VELOCITY)
        .copy_from(&(r_next * state.rotation().transpose()));
    f_x.fixed_view_mut::<3, 3>(VELOCITY, ANGULAR_VELOCITY)
        .copy_from(&(d_next * dq_next_dw));
    f_n.fixed_view_mut::<3, 1>(VELOCITY, 0)
        .copy_from(&(r_next * Vector3::z()));
    let dq_next_dn = f_n.fixed_view::<4, 1>(QUATERNION, 1).into_owned();
    f_n.fixed_view_mut::<3, 1>(VELOCITY, 1)
        .copy_from(&(d_next * dq_next_dn));
    (f_x, f_n)
}

#[cfg(test)]
mod tests;
