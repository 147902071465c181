//! The non-holonomic constraint (beyond the thesis): a car does not slide sideways. With the
//! camera above the rear axle (the thesis's assumption, §4.3) the vehicle-frame velocity
//! `v_veh = R(q)ᵀ·v` has no lateral component, so each frame the filter is updated with the
//! pseudo-measurement `z = 0` of `h = (R(q)ᵀ·v)ₓ` with variance `σ²`.
//!
//! Why: for landmarks at similar depths a lateral translation and a yaw rotation move the image
//! almost alike, and the planar model's forward-only impulses never remove a lateral velocity
//! that an update put there; without this the estimate slides sideways (and yaws) even while
//! the car waits at a red light.

use super::ekf::{Ekf, EkfError};
use super::state::{d_rotate_transpose_d_quaternion, QUATERNION, VELOCITY};
use nalgebra::{DVector, Vector3};

impl Ekf {
    /// Scalar update `z = 0` on `h = (R(q)ᵀ·v)ₓ` with noise `sigma_mps²`:
    /// `H = [∂h/∂q | ∂h/∂v] = [(∂(Rᵀv)/∂q)₀ | (Rᵀ)₀]`, `s = H·P·Hᵀ + σ²`, `W = P·Hᵀ/s`,
    /// `x −= W·h`, `P −= W·s·Wᵀ` (then symmetrised). The filter is unchanged on error.
    pub fn update_no_side_slip(&mut self, sigma_mps: f64) -> Result<f64, EkfError> {
        let vehicle = self.vehicle();
        let q = vehicle.q_wxyz();
        let v = vehicle.v_submap_mps;
        let h = vehicle.q_submap_from_vehicle.inverse_transform_vector(&v).x;
        let d_q = d_rotate_transpose_d_quaternion(&q, &v).row(0).into_owned();
        let d_v: Vector3<f64> = vehicle.rotation().transpose().row(0).transpose();
        let n = self.x.len();
        // P·Hᵀ from the 7 non-zero columns of H.
        let mut ph = DVector::<f64>::zeros(n);
        for k in 0..4 {
            ph.axpy(d_q[k], &self.p.column(QUATERNION + k), 1.0);
        }
        for k in 0..3 {
            ph.axpy(d_v[k], &self.p.column(VELOCITY + k), 1.0);
        }
        let hph: f64 = (0..4).map(|k| d_q[k] * ph[QUATERNION + k]).sum::<f64>()
            + (0..3).map(|k| d_v[k] * ph[VELOCITY + k]).sum::<f64>();
        let s = hph + sigma_mps * sigma_mps;
        if !(s > 0.0 && s.is_finite() && h.is_finite()) {
            return Err(EkfError::NonFiniteResult);
        }
        let w = &ph / s;
        let x_new = &self.x - &w * h;
        let mut p_new = &self.p - &w * ph.transpose();
        p_new = (&p_new + p_new.transpose()) * 0.5;
        if !(x_new.iter().all(|v| v.is_finite()) && p_new.iter().all(|v| v.is_finite())) {
            return Err(EkfError::NonFiniteResult);
        }
        self.x = x_new;
        self.p = p_new;
        Ok(h * h / s)
    }
}

#[cfg(test)]
mod tests;
