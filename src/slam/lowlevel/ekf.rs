//! The sub-map EKF (thesis §4.3, eq. 4.4-4.8): the state `x = [Xv(13), Y_1(3), …, Y_n(3)]`,
//! its full covariance `P`, and the landmark id ↔ slot map.
//!
//! Prediction (eq. 4.17-4.19) touches only the vehicle rows and columns; landmark
//! initialisation (eq. 4.85-4.109) appends three rows and columns; removal (§4.9.5) drops them
//! and compacts the slots. The stacked update (eq. 4.58-4.63) is in `ekf_update.rs`.

use super::measurement::{d_h_d_landmark, d_h_d_pose, landmark_in_vehicle};
use super::motion::{
    apply_motion_turning, motion_jacobians, motion_jacobians_turning, noise_from_jacobian,
    predict_vehicle, MotionNoise,
};
use super::state::{
    d_rotate_d_quaternion, d_yaw_d_quaternion, LandmarkId, VehicleState, LANDMARK_DIM, POSE_DIM,
    QUATERNION, VEHICLE_DIM,
};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

/// Failures of the filter; on every error the filter is left unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EkfError {
    #[error("landmark {0} is not in the filter")]
    UnknownLandmark(LandmarkId),
    #[error("time step {dt_s} s is not a finite non-negative number")]
    InvalidTimeStep { dt_s: f64 },
    #[error("measurement or covariance of landmark {0} is not finite")]
    NonFiniteInput(LandmarkId),
    #[error("a new landmark's measurement or covariance is not finite")]
    NonFiniteLandmark,
    #[error("innovation covariance S is not positive definite")]
    InnovationNotPositiveDefinite,
    #[error("the update would make the state or covariance non-finite")]
    NonFiniteResult,
}

/// The filter. Landmark `slot k` occupies `x[13 + 3k .. 16 + 3k]`.
#[derive(Debug, Clone)]
pub struct Ekf {
    // Open to the whole of `slam`: the hand-over (`highlevel::handover`) rewrites the state in
    // place.
    pub(in crate::slam) x: DVector<f64>,
    pub(in crate::slam) p: DMatrix<f64>,
    /// `ids[k]` is the landmark in slot `k` (≤ ~60 landmarks: a linear search beats hashing).
    pub(in crate::slam) ids: Vec<LandmarkId>,
    next_id: u32,
    /// `first_y[k]`: landmark `k`'s position when it was added (its first estimate).
    pub(in crate::slam) first_y: Vec<Vector3<f64>>,
    /// Linearise `∂h/∂pose` at the landmarks' first estimates (see [`Self::linearisation_point`]).
    first_estimate_jacobians: bool,
    /// Predict with [`super::motion::apply_motion_turning`] instead of the thesis's model.
    velocity_turns: bool,
}

impl Ekf {
    /// A filter with only the vehicle: state `vehicle`, covariance `p_vehicle` (the thesis
    /// starts at the sub-map origin with `P = 0`, §4.9).
    pub fn new(vehicle: VehicleState, p_vehicle: SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM>) -> Self {
        let x = DVector::from_column_slice(vehicle.to_vector().as_slice());
        let p = DMatrix::from_column_slice(VEHICLE_DIM, VEHICLE_DIM, p_vehicle.as_slice());
        Self {
            x,
            p,
            ids: Vec::new(),
            next_id: 0,
            first_y: Vec::new(),
            first_estimate_jacobians: false,
            velocity_turns: false,
        }
    }

    /// Chooses the turning motion model ([`super::motion::apply_motion_turning`]) or the
    /// thesis's (the default).
    pub fn set_velocity_turns_with_heading(&mut self, on: bool) {
        self.velocity_turns = on;
    }

    /// First-estimates Jacobians (beyond the thesis; Huang, Mourikis & Roumeliotis 2008):
    /// `∂h_i/∂pose = ∂(R(q)ᵀ·(Y − X))/∂(X, q)` is evaluated at `Y = Y_i` as first estimated
    /// instead of its current estimate. The thesis's choice (current estimate) relinearises
    /// each landmark every frame, and the differing linearisation points give the filter
    /// yaw information the measurements do not hold (unobservable global yaw made
    /// "observable"): over-confidence that grows with the landmark's depth uncertainty.
    pub fn set_first_estimate_jacobians(&mut self, on: bool) {
        self.first_estimate_jacobians = on;
    }

    /// Where `∂h/∂pose` of landmark `id` is evaluated: its first estimate with
    /// first-estimates Jacobians on, its current estimate otherwise.
    pub fn linearisation_point(&self, id: LandmarkId) -> Option<Vector3<f64>> {
        let slot = self.ids.iter().position(|&k| k == id)?;
        if self.first_estimate_jacobians {
            Some(self.first_y[slot])
        } else {
            self.landmark(id)
        }
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the filter holds no landmark.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The whole state vector `x` (13 + 3n).
    pub fn state_vector(&self) -> &DVector<f64> {
        &self.x
    }

    /// The whole covariance `P` ((13 + 3n)²).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Landmark ids in slot order.
    pub fn landmark_ids(&self) -> &[LandmarkId] {
        &self.ids
    }

    /// Offset of landmark `id` in the state vector.
    pub fn landmark_offset(&self, id: LandmarkId) -> Option<usize> {
        let slot = self.ids.iter().position(|&k| k == id)?;
        Some(VEHICLE_DIM + LANDMARK_DIM * slot)
    }

    /// `Xv`, quaternion normalised.
    pub fn vehicle(&self) -> VehicleState {
        VehicleState::from_slice(&self.x.as_slice()[..VEHICLE_DIM])
    }

    /// `P_vv` (13x13).
    pub fn vehicle_covariance(&self) -> SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM> {
        self.p
            .fixed_view::<VEHICLE_DIM, VEHICLE_DIM>(0, 0)
            .into_owned()
    }

    /// `Y_i` in the sub-map frame, metres.
    pub fn landmark(&self, id: LandmarkId) -> Option<Vector3<f64>> {
        let o = self.landmark_offset(id)?;
        Some(self.x.fixed_rows::<3>(o).into_owned())
    }

    /// `P_{Y_i Y_i}` (3x3), m².
    pub fn landmark_covariance(&self, id: LandmarkId) -> Option<Matrix3<f64>> {
        let o = self.landmark_offset(id)?;
        Some(self.p.fixed_view::<3, 3>(o, o).into_owned())
    }

    /// Covariance of the planar pose `(X_x, X_z, ψ)`, ψ the yaw about the vertical axis
    /// (up = −y, [`super::state::yaw_rad`]): `J·P_pp·Jᵀ` with
    /// `J = [[e_x, 0], [e_z, 0], [0, ∂ψ/∂q]]` (3x7).
    pub fn vehicle_pose_covariance_planar(&self) -> Matrix3<f64> {
        let q = self.vehicle().q_wxyz();
        let mut j = SMatrix::<f64, 3, POSE_DIM>::zeros();
        j[(0, 0)] = 1.0;
        j[(1, 2)] = 1.0;
        j.fixed_view_mut::<1, 4>(2, QUATERNION)
            .copy_from(&d_yaw_d_quaternion(&q));
        let p_pose = self.p.fixed_view::<POSE_DIM, POSE_DIM>(0, 0);
        j * p_pose * j.transpose()
    }

    /// `h_i = R(q)ᵀ·(Y_i − X)` (eq. 4.29) of landmark `id`.
    pub fn predicted_measurement(&self, id: LandmarkId) -> Option<Vector3<f64>> {
        Some(landmark_in_vehicle(&self.vehicle(), &self.landmark(id)?))
    }

    /// `S_i = H_i·P·H_iᵀ + R_i` (eq. 4.44) for a `D`-dimensional measurement of landmark `id`
    /// with Jacobians `h_pose = ∂h/∂Xp` (Dx7) and `h_landmark = ∂h/∂Y_i` (Dx3): only the pose
    /// and landmark blocks of `P` (10x10) enter.
    pub fn innovation_covariance_of<const D: usize>(
        &self,
        id: LandmarkId,
        h_pose: &SMatrix<f64, D, POSE_DIM>,
        h_landmark: &SMatrix<f64, D, 3>,
        r: &SMatrix<f64, D, D>,
    ) -> Option<SMatrix<f64, D, D>> {
        let o = self.landmark_offset(id)?;
        let p_pp = self.p.fixed_view::<POSE_DIM, POSE_DIM>(0, 0);
        let p_pl = self.p.fixed_view::<POSE_DIM, 3>(0, o);
        let p_ll = self.p.fixed_view::<3, 3>(o, o);
        let cross = h_pose * p_pl * h_landmark.transpose();
        let s = h_pose * p_pp * h_pose.transpose()
            + cross
            + cross.transpose()
            + h_landmark * p_ll * h_landmark.transpose()
            + r;
        Some((s + s.transpose()) * 0.5)
    }

    /// `S_i` (eq. 4.44) of the 3D point measurement `h_i` of landmark `id` with noise `r`.
    pub fn innovation_covariance(&self, id: LandmarkId, r: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        let vehicle = self.vehicle();
        let y = self.linearisation_point(id)?;
        self.innovation_covariance_of(id, &d_h_d_pose(&vehicle, &y), &d_h_d_landmark(&vehicle), r)
    }

    /// Prediction (eq. 4.5, 4.17-4.19): `Xv ← f_v(Xv)`, `P_vv ← F·P_vv·Fᵀ + Q_v`,
    /// `P_vy ← F·P_vy` (landmarks are static, so `∂f/∂X` is the identity on them).
    ///
    /// No renormalisation Jacobian is needed: `q ⊗ q(ω·Δt)` of unit quaternions is unit, and
    /// every column of `∂q'/∂(q, ω)` and of `∂q'/∂n` is orthogonal to `q'` (`M_R(q(θ))` maps the
    /// tangent space at `q` onto the one at `q'`; `∂q(θ)/∂θ` is tangent at `q(θ)` and `M_L(q)`
    /// maps it to `q'`), so `(I − q'q'ᵀ)` would act as the identity on `F·P·Fᵀ + Q`. Writing
    /// the unit `q'` only removes rounding.
    pub fn predict(&mut self, dt_s: f64, noise: &MotionNoise) -> Result<(), EkfError> {
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(EkfError::InvalidTimeStep { dt_s });
        }
        let vehicle = self.vehicle();
        let ((f, f_n), next) = if self.velocity_turns {
            let zero = nalgebra::Vector2::zeros();
            (
                motion_jacobians_turning(&vehicle, dt_s),
                apply_motion_turning(&vehicle, dt_s, &zero),
            )
        } else {
            (
                motion_jacobians(&vehicle, dt_s),
                predict_vehicle(&vehicle, dt_s),
            )
        };
        let q = noise_from_jacobian(&f_n, dt_s, noise);
        self.x.rows_mut(0, VEHICLE_DIM).copy_from(&next.to_vector());

        let p_vv = self.vehicle_covariance();
        let p_vv = f * p_vv * f.transpose() + q;
        self.p
            .fixed_view_mut::<VEHICLE_DIM, VEHICLE_DIM>(0, 0)
            .copy_from(&((p_vv + p_vv.transpose()) * 0.5));
        for j in VEHICLE_DIM..self.p.ncols() {
            let column: SVector<f64, VEHICLE_DIM> = f * self.p.fixed_view::<VEHICLE_DIM, 1>(0, j);
            self.p
                .fixed_view_mut::<VEHICLE_DIM, 1>(0, j)
                .copy_from(&column);
            self.p
                .fixed_view_mut::<1, VEHICLE_DIM>(j, 0)
                .copy_from(&column.transpose());
        }
        Ok(())
    }

    /// Adds the landmark measured at `z_vehicle_m` with noise `r_z` (eq. 4.85-4.110):
    /// `Y = X + R(q)·z`, `J_p = ∂Y/∂Xp = [I | ∂(R(q)·z)/∂q]`, `∂Y/∂z = R(q)`;
    /// `P_YY = J_p·P_pp·J_pᵀ + R·r_z·Rᵀ` (eq. 4.87) and the cross-covariances
    /// `P_Y· = J_p·P_p·` with the vehicle and every landmark (eq. 4.109).
    ///
    /// `known = true` is the thesis's first landmark (§4.9): `z` is taken as exact, so the
    /// `R·r_z·Rᵀ` term is dropped and the landmark inherits only the pose uncertainty (zero when
    /// `P_vv = 0`, as at the start of a sub-map). Use it only for a landmark whose vehicle-frame
    /// position really is known; a noisy triangulation declared known biases the filter.
    pub fn add_landmark(
        &mut self,
        z_vehicle_m: &Vector3<f64>,
        r_z: &Matrix3<f64>,
        known: bool,
    ) -> Result<LandmarkId, EkfError> {
        if !(z_vehicle_m.iter().all(|v| v.is_finite()) && r_z.iter().all(|v| v.is_finite())) {
            return Err(EkfError::NonFiniteLandmark);
        }
        let vehicle = self.vehicle();
        let rot = vehicle.rotation();
        let y = vehicle.p_submap_m + rot * z_vehicle_m;
        let mut j_pose = SMatrix::<f64, 3, POSE_DIM>::zeros();
        j_pose.fixed_columns_mut::<3>(0).fill_with_identity();
        j_pose
            .fixed_columns_mut::<4>(3)
            .copy_from(&d_rotate_d_quaternion(&vehicle.q_wxyz(), z_vehicle_m));

        let n = self.x.len();
        // P_Y· = J_p·P_p· (3 x n).
        let cross = j_pose * self.p.rows(0, POSE_DIM);
        let mut p_yy = cross.fixed_columns::<POSE_DIM>(0) * j_pose.transpose();
        if !known {
            p_yy += rot * r_z * rot.transpose();
        }
        let p_yy = (p_yy + p_yy.transpose()) * 0.5;

        let x = std::mem::replace(&mut self.x, DVector::zeros(0));
        self.x = x.resize_vertically(n + LANDMARK_DIM, 0.0);
        self.x.fixed_rows_mut::<3>(n).copy_from(&y);
        let p = std::mem::replace(&mut self.p, DMatrix::zeros(0, 0));
        self.p = p.resize(n + LANDMARK_DIM, n + LANDMARK_DIM, 0.0);
        self.p.view_mut((n, 0), (LANDMARK_DIM, n)).copy_from(&cross);
        self.p
            .view_mut((0, n), (n, LANDMARK_DIM))
            .copy_from(&cross.transpose());
        self.p.fixed_view_mut::<3, 3>(n, n).copy_from(&p_yy);

        let id = LandmarkId(self.next_id);
        self.next_id = self.next_id.wrapping_add(1);
        self.ids.push(id);
        self.first_y.push(y);
        Ok(id)
    }

    /// Removes landmark `id` and its rows and columns (§4.9.5); later slots move down.
    pub fn remove_landmark(&mut self, id: LandmarkId) -> bool {
        let Some(o) = self.landmark_offset(id) else {
            return false;
        };
        let slot = (o - VEHICLE_DIM) / LANDMARK_DIM;
        self.ids.remove(slot);
        self.first_y.remove(slot);
        let x = std::mem::replace(&mut self.x, DVector::zeros(0));
        self.x = x.remove_rows(o, LANDMARK_DIM);
        let p = std::mem::replace(&mut self.p, DMatrix::zeros(0, 0));
        self.p = p
            .remove_rows(o, LANDMARK_DIM)
            .remove_columns(o, LANDMARK_DIM);
        true
    }
}

#[cfg(test)]
mod tests;
