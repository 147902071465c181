//! Stereo rig geometry (thesis §4.4-4.7): per-camera intrinsics with Brown-Conrady distortion,
//! right-from-left extrinsics. Pure.
//!
//! Frames: camera frame x right, y down, z forward (metres); pixel (u, v) with (0, 0) at the
//! centre of the top-left pixel. The thesis writes `u = −FC·x + CC` (its axes point the other
//! way); here `u = fx·x + cx` with `fx > 0`, the OpenCV/KITTI convention, so every formula below is
//! the thesis's with the sign of the focal lengths flipped.
//!
//! # Layout
//! - `mod.rs`: [`CameraIntrinsics`], [`StereoRig`], [`CameraError`].
//! - [`distortion`]: Brown-Conrady `k1 k2 p1 p2`, its Jacobian and inverse.
//! - [`projection`]: projection Jacobians (eq. 4.31, 4.36-4.43), undistorted pixels.
//! - [`triangulate`](mod@triangulate): linear least-squares triangulation and its Jacobian
//!   (eq. 4.75-4.108).
//! - [`epipolar`]: `E`, `F`, epipolar lines and depth-limited search curves (eq. 4.65-4.70).
//! - [`calib_formats`]: rig TOML, OpenCV stereo YAML, KITTI `calib.txt`, EuRoC `sensor.yaml`.

mod calib_euroc;
pub mod calib_formats;
mod calib_kitti;
mod calib_opencv;
mod calib_yaml;
pub mod distortion;
pub mod epipolar;
pub mod projection;
pub mod stereo_capture;
#[cfg(test)]
pub(crate) mod testutil;
pub mod triangulate;
pub mod undistort_map;

pub use calib_formats::{
    euroc_rig_from_sensor_yaml, kitti_rig_from_calib, opencv_rig_from_yaml, rig_from_toml,
    rig_to_toml, CalibError,
};
pub use distortion::Distortion;
pub use epipolar::{EpipolarLine, EpipolarSegment};
pub use triangulate::{triangulate, Triangulated};

use nalgebra::{Matrix3, Vector2, Vector3};

/// Points closer than this along a camera's optical axis (metres) do not project.
pub const MIN_DEPTH_M: f64 = 1e-3;

/// Which camera of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Side {
    Left,
    Right,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Left => "left",
            Side::Right => "right",
        })
    }
}

/// Geometry failures of the camera model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error(
        "{side} pixel ({u:.3}, {v:.3}) cannot be undistorted (outside the invertible lens range)"
    )]
    Undistort { side: Side, u: f64, v: f64 },
    #[error(
        "non-positive disparity {disparity_px:.4} px: the two rays do not meet in front of the rig"
    )]
    NonPositiveDisparity { disparity_px: f64 },
    #[error(
        "triangulated point is not in front of the {side} camera (depth {depth_m:.4} m ≤ 1 mm)"
    )]
    BehindCamera { side: Side, depth_m: f64 },
    #[error("triangulation is degenerate: singular normal matrix AᵀA or lens Jacobian")]
    Degenerate,
    #[error("invalid depth range [{z_min_m}, {z_max_m}] m: need 0 < z_min < z_max")]
    InvalidDepthRange { z_min_m: f64, z_max_m: f64 },
    #[error(
        "the epipolar search curve for depths [{z_min_m}, {z_max_m}] m leaves the right image"
    )]
    EpipolarOutsideImage { z_min_m: f64, z_max_m: f64 },
}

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

    /// Projects a point in this camera's frame; `None` behind the camera (`Z ≤ MIN_DEPTH_M`).
    pub fn project(&self, p_cam: &Vector3<f64>) -> Option<Vector2<f64>> {
        if p_cam.z <= MIN_DEPTH_M {
            return None;
        }
        let xn = Vector2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        Some(self.pixel_from_distorted(self.distortion.distort(xn)))
    }

    /// Pixel → undistorted normalised coordinates `(X/Z, Y/Z)` (eq. 4.72-4.73), to `tol_px`.
    pub fn undistort_pixel(&self, px: Vector2<f64>, tol_px: f64) -> Option<Vector2<f64>> {
        let tol = tol_px / self.fx.abs().max(self.fy.abs());
        self.distortion
            .undistort(self.distorted_from_pixel(px), tol)
    }

    /// Pixel → unit ray in the camera frame.
    pub fn ray(&self, px: Vector2<f64>) -> Option<Vector3<f64>> {
        let xn = self.undistort_pixel(px, 1e-4)?;
        Some(Vector3::new(xn.x, xn.y, 1.0).normalize())
    }

    /// `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` (eq. 4.68-4.69 with `fx, fy > 0`).
    pub fn k_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// `K⁻¹ = [[1/fx, 0, −cx/fx], [0, 1/fy, −cy/fy], [0, 0, 1]]`.
    pub fn k_inverse(&self) -> Matrix3<f64> {
        Matrix3::new(
            1.0 / self.fx,
            0.0,
            -self.cx / self.fx,
            0.0,
            1.0 / self.fy,
            -self.cy / self.fy,
            0.0,
            0.0,
            1.0,
        )
    }

    /// Horizontal field of view, radians: the angle between the rays of the edge pixel centres
    /// `(0, cy)` and `(width − 1, cy)`.
    pub fn horizontal_fov_rad(&self) -> Option<f64> {
        let left = self.ray(Vector2::new(0.0, self.cy))?;
        let right = self.ray(Vector2::new(f64::from(self.width) - 1.0, self.cy))?;
        Some(left.dot(&right).clamp(-1.0, 1.0).acos())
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

impl CameraIntrinsics {
    /// The thesis's camera at `width x height`: its distortion ([`Distortion::THESIS`]), the
    /// principal point at the image centre and `fx = fy` giving a 100° horizontal field of view
    /// (180.02 px at 320 wide; `config/rigs/thesis-320x240.toml` holds the same values).
    pub fn thesis(width: u32, height: u32) -> Self {
        let half_width_px = (f64::from(width) - 1.0) / 2.0;
        let fx =
            projection::focal_px_for_hfov(&Distortion::THESIS, half_width_px, 100f64.to_radians())
                .expect("the thesis lens covers 100°");
        Self {
            width,
            height,
            fx,
            fy: fx,
            cx: half_width_px,
            cy: (f64::from(height) - 1.0) / 2.0,
            distortion: Distortion::THESIS,
        }
    }
}

impl StereoRig {
    /// The thesis's rig: two [`CameraIntrinsics::thesis`] cameras 0.40 m apart, parallel.
    pub fn thesis(width: u32, height: u32) -> Self {
        Self::parallel(CameraIntrinsics::thesis(width, height), 0.40)
    }

    /// Two identical, parallel cameras, the right one `baseline_m` to the right of the left:
    /// `R = I`, `T = (−baseline_m, 0, 0)`.
    pub fn parallel(camera: CameraIntrinsics, baseline_m: f64) -> Self {
        Self {
            left: camera,
            right: camera,
            right_from_left_r: Matrix3::identity(),
            right_from_left_t: Vector3::new(-baseline_m, 0.0, 0.0),
        }
    }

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
        Some((
            self.left.project(p_left)?,
            self.right.project(&self.right_from_left(p_left))?,
        ))
    }
}
