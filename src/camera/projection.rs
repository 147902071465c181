//! Projection Jacobians (thesis eq. 4.31, 4.36-4.43) and undistorted pixels (eq. 4.71-4.74).
//!
//! Chain for one camera, `p = (X, Y, Z)` in its frame:
//! `x_n = (X/Z, Y/Z)`, `x_d = distort(x_n)`, `u = K₂·x_d + c` with `K₂ = diag(fx, fy)`, so
//! `∂u/∂p = K₂ · ∂x_d/∂x_n · ∂x_n/∂p`.

use super::{CameraIntrinsics, Distortion, StereoRig};
use nalgebra::{Matrix2, Matrix2x3, Matrix4x3, Vector2, Vector3, Vector4};

/// `∂x_n/∂p = [[1/Z, 0, −X/Z²], [0, 1/Z, −Y/Z²]]` (eq. 4.31 with `fx > 0`, before intrinsics).
pub fn d_normalised_d_point(p_cam: &Vector3<f64>) -> Matrix2x3<f64> {
    let inv_z = 1.0 / p_cam.z;
    Matrix2x3::new(
        inv_z,
        0.0,
        -p_cam.x * inv_z * inv_z,
        0.0,
        inv_z,
        -p_cam.y * inv_z * inv_z,
    )
}

/// Focal length (pixels) that puts the ray at `hfov_rad / 2` from the axis on the pixel
/// `half_width_px` from the principal point: `f = half_width / x_d(tan(hfov/2), 0)`.
/// `None` if the distortion folds back before that angle.
pub fn focal_px_for_hfov(
    distortion: &Distortion,
    half_width_px: f64,
    hfov_rad: f64,
) -> Option<f64> {
    let x = (hfov_rad / 2.0).tan();
    let xd = distortion.distort(Vector2::new(x, 0.0)).x;
    let slope = distortion.d_distorted_d_normalised(Vector2::new(x, 0.0))[(0, 0)];
    (x.is_finite() && xd > 0.0 && slope > 0.0).then(|| half_width_px / xd)
}

impl CameraIntrinsics {
    /// `∂u/∂x_n = K₂ · ∂x_d/∂x_n` (eq. 4.36-4.40).
    pub fn d_pixel_d_normalised(&self, xn: Vector2<f64>) -> Matrix2<f64> {
        Matrix2::from_diagonal(&Vector2::new(self.fx, self.fy))
            * self.distortion.d_distorted_d_normalised(xn)
    }

    /// Pixel and `∂u/∂p = K₂ · ∂x_d/∂x_n · ∂x_n/∂p` (2x3, eq. 4.41) of a point in this camera's
    /// frame; `None` behind the camera (`Z ≤ 1 mm`, as [`CameraIntrinsics::project`]).
    pub fn d_pixel_d_point(&self, p_cam: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let px = self.project(p_cam)?;
        let xn = Vector2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        Some((
            px,
            self.d_pixel_d_normalised(xn) * d_normalised_d_point(p_cam),
        ))
    }

    /// Undistorted pixel `u_S = K₂·x_n + c` (the thesis's `(u_LS, v_LS)`, eq. 4.74) of a measured
    /// pixel, with `x_n` undistorted to machine precision.
    pub fn undistorted_pixel(&self, px: Vector2<f64>) -> Option<Vector2<f64>> {
        Some(self.pixel_from_distorted(self.undistort_pixel(px, 1e-6)?))
    }

    /// `∂u_S/∂u = K₂ · (∂x_d/∂x_n)⁻¹ · K₂⁻¹` at the undistorted point `xn` (the inverse of the
    /// eq. 4.36 Jacobian used in eq. 4.108); `None` where the distortion is singular.
    pub fn d_undistorted_d_pixel(&self, xn: Vector2<f64>) -> Option<Matrix2<f64>> {
        let k = Matrix2::from_diagonal(&Vector2::new(self.fx, self.fy));
        let k_inv = Matrix2::from_diagonal(&Vector2::new(1.0 / self.fx, 1.0 / self.fy));
        Some(k * self.distortion.d_distorted_d_normalised(xn).try_inverse()? * k_inv)
    }
}

impl StereoRig {
    /// `(uL, vL, uR, vR)` of a left-frame point and `∂(uL, vL, uR, vR)/∂p_left` (4x3): the left
    /// rows are [`CameraIntrinsics::d_pixel_d_point`], the right rows the same at
    /// `p_R = R·p_left + T` times `∂p_R/∂p_left = R` (eq. 4.42-4.43 in this crate's convention).
    pub fn project_stereo_with_jacobian(
        &self,
        p_left: &Vector3<f64>,
    ) -> Option<(Vector4<f64>, Matrix4x3<f64>)> {
        let (px_left, j_left) = self.left.d_pixel_d_point(p_left)?;
        let (px_right, j_right) = self.right.d_pixel_d_point(&self.right_from_left(p_left))?;
        let j_right_left = j_right * self.right_from_left_r;
        let mut jacobian = Matrix4x3::zeros();
        jacobian.fixed_view_mut::<2, 3>(0, 0).copy_from(&j_left);
        jacobian
            .fixed_view_mut::<2, 3>(2, 0)
            .copy_from(&j_right_left);
        Some((
            Vector4::new(px_left.x, px_left.y, px_right.x, px_right.y),
            jacobian,
        ))
    }
}

#[cfg(test)]
mod tests;
