//! Test helpers: numeric Jacobians and the thesis rig.

use super::{CameraIntrinsics, Distortion, StereoRig};
use nalgebra::{SMatrix, SVector, Vector3};

/// Thesis distortion (eq. 4.33-4.34 example values).
pub const THESIS_DISTORTION: Distortion = Distortion::THESIS;

/// One thesis camera at `width x height` ([`CameraIntrinsics::thesis`]).
pub fn thesis_camera(width: u32, height: u32) -> CameraIntrinsics {
    CameraIntrinsics::thesis(width, height)
}

/// Thesis rig: identical cameras, `R = I`, right camera 0.40 m to the right (`T = (−0.4, 0, 0)`).
pub fn thesis_rig(width: u32, height: u32) -> StereoRig {
    StereoRig::thesis(width, height)
}

/// A rig with a slightly rotated, offset right camera and different intrinsics, to exercise the
/// general formulas.
pub fn skewed_rig() -> StereoRig {
    let mut right = thesis_camera(320, 240);
    right.fx = 176.0;
    right.fy = 181.0;
    right.cx = 161.2;
    right.cy = 117.9;
    right.distortion = Distortion {
        k1: -0.29,
        k2: 0.08,
        p1: 0.0004,
        p2: -0.0003,
    };
    let r = nalgebra::Rotation3::from_euler_angles(0.01, -0.03, 0.005);
    StereoRig {
        left: thesis_camera(320, 240),
        right,
        right_from_left_r: *r.matrix(),
        right_from_left_t: Vector3::new(-0.39, 0.01, -0.02),
    }
}

/// Central difference with one Richardson step: `(4·D(h/2) − D(h)) / 3`, error `O(h⁴)`.
pub fn numeric_jacobian<const M: usize, const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
    x: &SVector<f64, N>,
    h: f64,
) -> SMatrix<f64, M, N> {
    let central = |step: f64| {
        let mut j = SMatrix::<f64, M, N>::zeros();
        for k in 0..N {
            let mut plus = *x;
            let mut minus = *x;
            plus[k] += step;
            minus[k] -= step;
            j.set_column(k, &((f(&plus) - f(&minus)) / (2.0 * step)));
        }
        j
    };
    (central(h / 2.0) * 4.0 - central(h)) / 3.0
}

/// `‖a − b‖_F / ‖b‖_F`.
pub fn relative_error<const M: usize, const N: usize>(
    analytic: &SMatrix<f64, M, N>,
    numeric: &SMatrix<f64, M, N>,
) -> f64 {
    (analytic - numeric).norm() / numeric.norm().max(f64::MIN_POSITIVE)
}
