//! Test scenes for the vision module: a textured plane rendered through a camera.

use super::GrayImage;
use crate::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Vector2, Vector3};

/// A window-corner-like texture on the plane, in plane coordinates `(s, t)` metres: a bright
/// quadrant (the contrast sits on one side of the corner) over fine sinusoids.
pub fn texture(s: f64, t: f64) -> f64 {
    use std::f64::consts::TAU;
    // Smooth edges (logistic, 3 cm ≈ 0.6 px at 9 m): a rendered step would put each image's
    // edge within ±1/6 px of where its 3 × 3 samples happen to fall.
    let step = |x: f64| 1.0 / (1.0 + (-x / 0.03).exp());
    let corner = 70.0 * step(s) * step(t);
    90.0 + corner
        + 18.0 * (TAU * (0.9 * s + 0.4 * t) / 0.23).sin()
        + 14.0 * (TAU * (-0.3 * s + 1.0 * t) / 0.19 + 1.3).sin()
}

/// A plane through `p0` with unit normal `n` (capture camera frame) and in-plane axes.
pub struct Plane {
    pub p0: Vector3<f64>,
    pub n: Vector3<f64>,
    s_axis: Vector3<f64>,
    t_axis: Vector3<f64>,
    /// Metres per texture unit (1 by default; larger for coarser texture).
    pub scale: f64,
}

impl Plane {
    pub fn new(p0: Vector3<f64>, n: Vector3<f64>) -> Self {
        let n = n.normalize();
        let helper = if n.y.abs() > 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let s_axis = helper.cross(&n).normalize();
        let t_axis = n.cross(&s_axis);
        Self {
            p0,
            n,
            s_axis,
            t_axis,
            scale: 1.0,
        }
    }
}

/// The plane seen by a camera at `camera_from_capture`, 3 × 3 samples per pixel.
pub fn render_plane(
    cam: &CameraIntrinsics,
    camera_from_capture: &Isometry3<f64>,
    plane: &Plane,
) -> GrayImage {
    let mut img = GrayImage::new(cam.width, cam.height, 128);
    let capture_from_camera = camera_from_capture.inverse();
    let origin = capture_from_camera.translation.vector;
    for y in 0..cam.height {
        for x in 0..cam.width {
            let mut sum = 0.0;
            for k in 0..9 {
                let px = Vector2::new(
                    f64::from(x) + f64::from(k % 3 - 1) / 3.0,
                    f64::from(y) + f64::from(k / 3 - 1) / 3.0,
                );
                let dir = capture_from_camera.rotation * cam.ray(px).expect("undistorts");
                let t = plane.n.dot(&(plane.p0 - origin)) / plane.n.dot(&dir);
                let p = origin + dir * t - plane.p0;
                sum += texture(
                    p.dot(&plane.s_axis) / plane.scale,
                    p.dot(&plane.t_axis) / plane.scale,
                );
            }
            img.set(x, y, (sum / 9.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    img
}
