//! Stereo rig geometry (thesis §4.4-4.7): per-camera intrinsics with Brown-Conrady distortion,
//! right-from-left extrinsics. Pure.
//!
//! Frames: camera frame x right, y down, z forward (metres); pixel (u, v) with (0, 0) at the
//! centre of the top-left pixel.

pub mod distortion;

pub use distortion::Distortion;

use nalgebra::{Matrix3, Vector2, Vector3};

/// One camera: `u = fx·x_d + cx`, `v = fy·y_d + cy` with `(x_d, y_d)` the distorted normalised
/// coordinates of `(X/Z, Y/Z)` (eq. 4.31-4.34).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraIntrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub distortion: Distortion,
}

impl CameraIntrinsics {
    /// Normalised distorted coordinates → pixel.
    pub fn pixel_from_distorted(&self, xd: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.fx * xd.x + self.cx, self.fy * xd.y + self.cy)
    }

    /// Pixel → normalised distorted coordinates.
    pub fn distorted_from_pixel(&self, px: Vector2<f64>) -> Vector2<f64> {
        Vector2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }

    /// Projects a point in this camera's frame; `None` behind the camera (`Z ≤ 1 mm`).
    pub fn project(&self, p_cam: &Vector3<f64>) -> Option<Vector2<f64>> {
        if p_cam.z <= 1e-3 {
            return None;
        }
        let xn = Vector2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        Some(self.pixel_from_distorted(self.distortion.distort(xn)))
    }

    /// Pixel → undistorted normalised coordinates `(X/Z, Y/Z)` (eq. 4.72-4.73), to `tol_px`.
    pub fn undistort_pixel(&self, px: Vector2<f64>, tol_px: f64) -> Option<Vector2<f64>> {
        let tol = tol_px / self.fx.abs().max(self.fy.abs());
        self.distortion.undistort(self.distorted_from_pixel(px), tol)
    }

    /// Pixel → unit ray in the camera frame.
    pub fn ray(&self, px: Vector2<f64>) -> Option<Vector3<f64>> {
        let xn = self.undistort_pixel(px, 1e-4)?;
        Some(Vector3::new(xn.x, xn.y, 1.0).normalize())
    }

    /// Whether a pixel lies inside the image with `margin` pixels to spare.
    pub fn contains(&self, px: Vector2<f64>, margin: f64) -> bool {
        px.x >= margin
            && px.y >= margin
            && px.x <= f64::from(self.width) - 1.0 - margin
            && px.y <= f64::from(self.height) - 1.0 - margin
    }
}

/// Two cameras and `X_right = R·X_left + T` (right-from-left, metres).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StereoRig {
    pub left: CameraIntrinsics,
    pub right: CameraIntrinsics,
    pub right_from_left_r: Matrix3<f64>,
    pub right_from_left_t: Vector3<f64>,
}

impl StereoRig {
    /// Baseline `|T|`, metres.
    pub fn baseline_m(&self) -> f64 {
        self.right_from_left_t.norm()
    }

    /// A point in the left camera frame, in the right camera frame.
    pub fn right_from_left(&self, p_left: &Vector3<f64>) -> Vector3<f64> {
        self.right_from_left_r * p_left + self.right_from_left_t
    }

    /// Projects a left-frame point into both images.
    pub fn project_stereo(&self, p_left: &Vector3<f64>) -> Option<(Vector2<f64>, Vector2<f64>)> {
        Some((self.left.project(p_left)?, self.right.project(&self.right_from_left(p_left))?))
    }
}
