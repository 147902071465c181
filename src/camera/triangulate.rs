//! Stereo triangulation by linear least squares (thesis eq. 4.75-4.80) and its Jacobian with
//! respect to the four measured pixel coordinates (eq. 4.96-4.108).
//!
//! With the point in the left (vehicle) frame the projection matrices are `M_L = K_L·[I | 0]` and
//! `M_R = K_R·[R | T]` (eq. 4.81, 4.83 with the vehicle at the sub-map origin). For undistorted
//! pixels `t = (u_LS, v_LS, u_RS, v_RS)` each row `k` (image `c`, pixel axis `i`) gives
//! `(t_k·m_c3 − m_ci)·Y = m_ci4 − t_k·m_c34` (eq. 4.77), stacked as `A·Y = b` (eq. 4.78-4.79) and
//! solved by `Y = (AᵀA)⁻¹·Aᵀ·b` (eq. 4.80).

use super::{CameraError, Side, StereoRig, MIN_DEPTH_M};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Matrix4x3, RowVector3, Vector2, Vector3, Vector4};

/// Undistortion tolerance (pixels) before the final Newton step; the result is at machine
/// precision, so the analytic Jacobian matches finite differences.
const UNDISTORT_TOL_PX: f64 = 1e-6;

/// A triangulated landmark in the left camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangulated {
    /// Point in the left camera frame, metres.
    pub p_left: Vector3<f64>,
    /// `∂p_left/∂(uL, vL, uR, vR)` (3x4, metres per pixel) with respect to the measured,
    /// distorted pixels (eq. 4.108).
    pub d_point_d_pixels: Matrix3x4<f64>,
    /// Disparity `f_L·|T|/Z₂`, with `Z₂` the left depth from the two rays alone (equal to
    /// `u_LS − u_RS` for a rectified rig, eq. 4.23), pixels.
    pub disparity_px: f64,
    /// RMS of the four reprojection residuals of `p_left` in undistorted pixels.
    pub reprojection_rms_px: f64,
}

impl Triangulated {
    /// `R = J·diag(σ²)·Jᵀ` for independent pixel errors of `sigma_px` (eq. 4.97-4.98).
    pub fn covariance(&self, sigma_px: f64) -> Matrix3<f64> {
        self.d_point_d_pixels * self.d_point_d_pixels.transpose() * (sigma_px * sigma_px)
    }

    /// `R = J·Σ·Jᵀ` for a general covariance `Σ` of `(uL, vL, uR, vR)`, pixels².
    pub fn covariance_from(&self, pixel_covariance: &Matrix4<f64>) -> Matrix3<f64> {
        self.d_point_d_pixels * pixel_covariance * self.d_point_d_pixels.transpose()
    }
}

/// Triangulates the left-frame point seen at distorted pixels `px_left` and `px_right`.
///
/// Steps: undistort both pixels (eq. 4.71-4.74), reject non-positive disparity, solve
/// eq. 4.80, reject points within [`MIN_DEPTH_M`] of either image plane or behind it, then the
/// Jacobian
/// `∂Y/∂t_k = −(AᵀA)⁻¹·(a_k·w_k + m_c3·r_k)` from implicit differentiation of the normal
/// equations `Aᵀ(A·Y − b) = 0`, where `a_k` is row `k` of `A`, `w_k = m_c3·Y + m_c34` the
/// point's depth in camera `c` and `r_k = a_k·Y − b_k` the residual. The thesis's eq. 4.105,
/// `(AᵀA)⁻¹·Aᵀ·C` with `C = diag(−w_k)`, is this with the residual term dropped; it is kept here
/// so the Jacobian is exact for noisy (inconsistent) matches too. Finally
/// `∂Y/∂u = ∂Y/∂t · blockdiag(∂t_L/∂u_L, ∂t_R/∂u_R)` with `∂t/∂u = K₂·(∂x_d/∂x_n)⁻¹·K₂⁻¹`
/// (eq. 4.106-4.108).
pub fn triangulate(
    rig: &StereoRig,
    px_left: Vector2<f64>,
    px_right: Vector2<f64>,
) -> Result<Triangulated, CameraError> {
    let undistort = |side: Side, px: Vector2<f64>| {
        let cam = match side {
            Side::Left => &rig.left,
            Side::Right => &rig.right,
        };
        cam.undistort_pixel(px, UNDISTORT_TOL_PX)
            .ok_or(CameraError::Undistort {
                side,
                u: px.x,
                v: px.y,
            })
    };
    let xn_left = undistort(Side::Left, px_left)?;
    let xn_right = undistort(Side::Right, px_right)?;

    let disparity_px = two_ray_disparity_px(rig, xn_left, xn_right);
    if !(disparity_px > 0.0 && disparity_px.is_finite()) {
        return Err(CameraError::NonPositiveDisparity { disparity_px });
    }

    let m_left = rig.left.k_matrix();
    let mut m_right_rt = Matrix3x4::zeros();
    m_right_rt
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&rig.right_from_left_r);
    m_right_rt.set_column(3, &rig.right_from_left_t);
    let m_right = rig.right.k_matrix() * m_right_rt;
    let mut m_left_34 = Matrix3x4::zeros();
    m_left_34.fixed_view_mut::<3, 3>(0, 0).copy_from(&m_left);
    let cameras = [&m_left_34, &m_right];

    let t_left = rig.left.pixel_from_distorted(xn_left);
    let t_right = rig.right.pixel_from_distorted(xn_right);
    let t = Vector4::new(t_left.x, t_left.y, t_right.x, t_right.y);

    // Row k: image c = k / 2, pixel axis i = k % 2.
    let mut a = Matrix4x3::zeros();
    let mut b = Vector4::zeros();
    for k in 0..4 {
        let m = cameras[k / 2];
        let (row_i, row_3) = (m.row(k % 2), m.row(2));
        let lhs = row_3.fixed_columns::<3>(0) * t[k] - row_i.fixed_columns::<3>(0);
        a.set_row(k, &lhs);
        b[k] = row_i[3] - t[k] * row_3[3];
    }
    let normal = a.transpose() * a;
    let normal_inv = normal
        .cholesky()
        .map(|c| c.inverse())
        .ok_or(CameraError::Degenerate)?;
    let p_left = normal_inv * (a.transpose() * b);

    let p_right = rig.right_from_left(&p_left);
    for (side, depth_m) in [(Side::Left, p_left.z), (Side::Right, p_right.z)] {
        if depth_m.is_nan() || depth_m <= MIN_DEPTH_M {
            return Err(CameraError::BehindCamera { side, depth_m });
        }
    }

    let residual = a * p_left - b;
    let mut d_point_d_undistorted = Matrix3x4::zeros();
    for k in 0..4 {
        let m = cameras[k / 2];
        let row_3: RowVector3<f64> = m.row(2).fixed_columns::<3>(0).into_owned();
        let depth = (row_3 * p_left)[0] + m[(2, 3)];
        let g = a.row(k).transpose() * depth + row_3.transpose() * residual[k];
        d_point_d_undistorted.set_column(k, &(-(normal_inv * g)));
    }
    let s_left = rig
        .left
        .d_undistorted_d_pixel(xn_left)
        .ok_or(CameraError::Degenerate)?;
    let s_right = rig
        .right
        .d_undistorted_d_pixel(xn_right)
        .ok_or(CameraError::Degenerate)?;
    let mut d_undistorted_d_pixels = Matrix4::zeros();
    d_undistorted_d_pixels
        .fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&s_left);
    d_undistorted_d_pixels
        .fixed_view_mut::<2, 2>(2, 2)
        .copy_from(&s_right);

    let reprojection_rms_px = reprojection_rms_px(rig, &p_left, &p_right, &t);
    Ok(Triangulated {
        p_left,
        d_point_d_pixels: d_point_d_undistorted * d_undistorted_d_pixels,
        disparity_px,
        reprojection_rms_px,
    })
}

/// `f_L·|T|·ρ` with `ρ` the inverse left depth from the two rays: the left ray `Z·R·x̄_L + T` (in
/// the right frame) meets the right ray `λ·x̄_R` where `Z·(x̄_R × R·x̄_L) = −x̄_R × T`, solved in
/// least squares: `ρ = |x̄_R × R·x̄_L|² / (−(x̄_R × T)·(x̄_R × R·x̄_L))`, `x̄ = (x_n, 1)`.
/// For a rectified rig this is `u_LS − u_RS` (eq. 4.23); `≤ 0` when the rays diverge.
fn two_ray_disparity_px(rig: &StereoRig, xn_left: Vector2<f64>, xn_right: Vector2<f64>) -> f64 {
    let ray_left = rig.right_from_left_r * Vector3::new(xn_left.x, xn_left.y, 1.0);
    let ray_right = Vector3::new(xn_right.x, xn_right.y, 1.0);
    let cross_rays = ray_right.cross(&ray_left);
    let cross_baseline = ray_right.cross(&rig.right_from_left_t);
    let denominator = -cross_baseline.dot(&cross_rays);
    if denominator == 0.0 {
        return 0.0;
    }
    rig.left.fx * rig.baseline_m() * cross_rays.norm_squared() / denominator
}

/// RMS over `(uL, vL, uR, vR)` of `K·π(p) − t` in undistorted pixels.
fn reprojection_rms_px(
    rig: &StereoRig,
    p_left: &Vector3<f64>,
    p_right: &Vector3<f64>,
    t: &Vector4<f64>,
) -> f64 {
    let pinhole = |cam: &super::CameraIntrinsics, p: &Vector3<f64>| {
        cam.pixel_from_distorted(Vector2::new(p.x / p.z, p.y / p.z))
    };
    let l = pinhole(&rig.left, p_left);
    let r = pinhole(&rig.right, p_right);
    let residual = Vector4::new(l.x, l.y, r.x, r.y) - t;
    (residual.norm_squared() / 4.0).sqrt()
}

#[cfg(test)]
mod tests;
