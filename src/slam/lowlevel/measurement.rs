//! Measurement model: a landmark seen from the vehicle (thesis eq. 4.29, 4.88-4.93) and, for the
//! four-pixel option, its stereo projection (eq. 4.30-4.43 chained).
//!
//! Jacobians are with respect to the pose `Xp = (X_rob, q_rob)` with the raw quaternion, through
//! the normalisation `q/|q|` (see [`super::state`]).

use super::state::{d_rotate_transpose_d_quaternion, VehicleState, POSE_DIM};
use crate::camera::{triangulate, StereoRig};
use nalgebra::{Matrix3, Matrix4, SMatrix, Vector3, Vector4};

/// `h = R(q)ᵀ·(Y − X)`: the landmark in the vehicle (left camera) frame (eq. 4.29).
pub fn landmark_in_vehicle(state: &VehicleState, y_submap_m: &Vector3<f64>) -> Vector3<f64> {
    state
        .q_submap_from_vehicle
        .inverse_transform_vector(&(y_submap_m - state.p_submap_m))
}

/// `∂h/∂Xp = [−R(q)ᵀ | ∂(R(q)ᵀ·(Y − X))/∂q]` (3x7, eq. 4.90-4.93).
pub fn d_h_d_pose(state: &VehicleState, y_submap_m: &Vector3<f64>) -> SMatrix<f64, 3, POSE_DIM> {
    let mut j = SMatrix::<f64, 3, POSE_DIM>::zeros();
    j.fixed_columns_mut::<3>(0)
        .copy_from(&(-state.rotation().transpose()));
    j.fixed_columns_mut::<4>(3)
        .copy_from(&d_rotate_transpose_d_quaternion(
            &state.q_wxyz(),
            &(y_submap_m - state.p_submap_m),
        ));
    j
}

/// `∂h/∂Y = R(q)ᵀ` (eq. 4.88).
pub fn d_h_d_landmark(state: &VehicleState) -> Matrix3<f64> {
    state.rotation().transpose()
}

/// Predicted `(uL, vL, uR, vR)` of a landmark and its Jacobians `∂/∂Xp` (4x7) and `∂/∂Y`
/// (4x3): `∂u/∂h · ∂h/∂Xp`, `∂u/∂h · R(q)ᵀ` with `∂u/∂h` from
/// [`StereoRig::project_stereo_with_jacobian`]. `None` if behind either camera.
#[allow(clippy::type_complexity)]
pub fn stereo_pixels_of_landmark(
    rig: &StereoRig,
    state: &VehicleState,
    y_submap_m: &Vector3<f64>,
) -> Option<(Vector4<f64>, SMatrix<f64, 4, POSE_DIM>, SMatrix<f64, 4, 3>)> {
    let h = landmark_in_vehicle(state, y_submap_m);
    let (px, d_px_d_h) = rig.project_stereo_with_jacobian(&h)?;
    Some((
        px,
        d_px_d_h * d_h_d_pose(state, y_submap_m),
        d_px_d_h * d_h_d_landmark(state),
    ))
}

/// `R = J·Jᵀ·σ²` (eq. 4.96-4.108) of a triangulated measurement of a landmark predicted at
/// `h_vehicle_m`, with the triangulation Jacobian `J` taken at the exact projections of `h`
/// instead of at the measured pixels.
///
/// Why: at the measured pixels `R` depends on the very noise it describes (`R ∝ Z⁴`, so a
/// match that errs towards the camera gets a smaller `R` and more weight), which biases every
/// fusion of repeated measurements: fusing 100 triangulations of one static point with `R` at
/// the measured pixels gives an average NEES of 17 at 3 m and 133 at 10 m (expected 3), with `R`
/// at the estimate 3.4 and 3.6 (`slam::lowlevel::nees_tests`). `None` if `h` does not project into
/// both cameras or does not triangulate.
pub fn triangulation_covariance_at(
    rig: &StereoRig,
    h_vehicle_m: &Vector3<f64>,
    sigma_px: f64,
) -> Option<Matrix3<f64>> {
    let (left, right) = rig.project_stereo(h_vehicle_m)?;
    Some(triangulate(rig, left, right).ok()?.covariance(sigma_px))
}

/// As [`triangulation_covariance_at`] for a general covariance of `(uL, vL, uR, vR)`, pixels²:
/// `R = J·Σ·Jᵀ` at the prediction.
pub fn triangulation_covariance_from_at(
    rig: &StereoRig,
    h_vehicle_m: &Vector3<f64>,
    pixel_covariance: &Matrix4<f64>,
) -> Option<Matrix3<f64>> {
    let (left, right) = rig.project_stereo(h_vehicle_m)?;
    Some(
        triangulate(rig, left, right)
            .ok()?
            .covariance_from(pixel_covariance),
    )
}

#[cfg(test)]
mod tests;
