//! Sub-pixel refinement of a tracked landmark's match by fitting its patch as captured through a
//! plane (beyond the thesis).
//!
//! The patch transform (§4.8.4) predicts how the captured patch looks now from an assumed
//! plane; where the plane is wrong (a facade seen obliquely, the road, a corner between two
//! surfaces) the prediction is a distorted copy and the NSSD minimum slides with the part of the
//! patch with most contrast. On the rendered `city-loop` the left matches slid radially by
//! 0.2-0.3 px at ages of 10-20 frames, more on the nearer side of the street, which turned the
//! heading on the straights.
//!
//! The refinement is Lucas-Kanade against the template as captured (Shi and Tomasi 1994, "Good
//! features to track"), so the template is never refreshed and no error accumulates from one
//! frame to the next, with the patch transform's own model as the warp: capture pixel `k` with
//! normalised coordinates `x_n,k` lies on the plane `m·P = 1` at `P_k = (x_n,k, 1) / (m·(x_n,k, 1))`
//! and appears now at `x_k = c + μ(P_k) − μ(P₀)`, `μ(P) = π(R·P + t)` (`R, t` = now from
//! capture, `π` the distorted projection, `P₀` the landmark). The fit estimates the landmark's
//! current pixel `c` and the plane `m` (three parameters: its normal and, through its scale, the
//! forward motion's error), with a gain and offset, `r_k = I(x_k) − g·T_k − o`: Gauss-Newton on
//! `Σ r²` plus a prior `λ·z₀²·‖m − m₀‖²` towards the assumed plane for the directions the
//! texture leaves free. `∂μ(P_k)/∂m = −∂π/∂q · R · P_k·P_kᵀ`.
//! A plane, not an affine map: on a facade seen obliquely the magnification changes across the
//! patch, and with the contrast on one side of a corner an affine fit still leaves ~0.2 px.

use super::warp::PatchSource;
use super::GrayImage;
use crate::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Vector2, Vector3};

/// Parameters of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRefineParams {
    /// Half side of the fitted window, pixels.
    pub half_size: i32,
    /// Gauss-Newton iterations at most.
    pub max_iterations: usize,
    /// Largest accepted move from the search's match, pixels.
    pub max_shift_px: f64,
    /// Largest accepted `z₀·‖m − m₀‖` (1 ≈ a 45° turn of the plane or a doubled depth).
    pub max_plane_change: f64,
    /// Prior on the plane: `(σ_I / σ_m)²` in grey levels², `σ_I` the image noise and `σ_m` the
    /// prior σ of `z₀·(m − m₀)` (default 5 grey levels over 0.5).
    pub prior: f64,
}

impl Default for TrackRefineParams {
    fn default() -> Self {
        Self {
            half_size: 5,
            max_iterations: 8,
            max_shift_px: 0.5,
            max_plane_change: 2.0,
            prior: 100.0,
        }
    }
}

/// A refined match.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefinedTrack {
    /// The landmark's current pixel.
    pub px: Vector2<f64>,
    /// The fitted plane `m`, capture camera frame, 1/metres.
    pub plane_m: Vector3<f64>,
    /// RMS of the residual at the last evaluated state, grey levels.
    pub rms: f64,
}

/// One template pixel: its ray `(x_n, 1)` and grey level.
#[derive(Debug, Clone, Copy)]
struct Sample {
    ray: Vector3<f64>,
    t: f64,
}

/// The `(2·half + 1)²` window pixels around the capture centre; `None` if the source window is
/// too small.
fn samples(src: &PatchSource, half: i32) -> Option<Vec<Sample>> {
    let hw = src.window_size() as i32 / 2;
    if half > hw {
        return None;
    }
    let mut out = Vec::with_capacity(((2 * half + 1) * (2 * half + 1)) as usize);
    for j in -half..=half {
        for i in -half..=half {
            let (c, r) = ((hw + i) as u32, (hw + j) as u32);
            let xn = src.window_xn(c, r)?;
            out.push(Sample {
                ray: Vector3::new(xn.x, xn.y, 1.0),
                t: f64::from(src.window_value(c, r)?),
            });
        }
    }
    Some(out)
}

/// The plane-induced map of a ray: `x = π(R·P + t)`, `P = ray/(m·ray)` on the plane `m·P = 1`,
/// and `∂x/∂m = −∂π/∂q · R · P·Pᵀ`; `None` behind either camera.
pub(crate) fn plane_map(
    cam: &CameraIntrinsics,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    m: &Vector3<f64>,
    ray: &Vector3<f64>,
) -> Option<(Vector2<f64>, SMatrix<f64, 2, 3>)> {
    let s = 1.0 / m.dot(ray);
    if !(s > 0.0 && s.is_finite()) {
        return None;
    }
    let p = ray * s;
    let (x, d_x_d_q) = cam.d_pixel_d_point(&(r * p + t))?;
    Some((x, -(d_x_d_q * r) * (p * p.transpose())))
}

/// Refines `initial_px` (the search's match of the warped template) by fitting `src`'s captured
/// patch to `img` through its plane, seen by `cam` at `camera_now_from_camera_capture`. `None`
/// when a window pixel leaves the image or either camera's view, the normal equations are
/// singular, or the fit leaves the accepted ranges (the caller keeps the search's match).
pub fn refine_track_match(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    camera_now_from_camera_capture: &Isometry3<f64>,
    img: &GrayImage,
    initial_px: Vector2<f64>,
    p: &TrackRefineParams,
) -> Option<RefinedTrack> {
    let pts = samples(src, p.half_size)?;
    let n = pts.len() as f64;
    let r = *camera_now_from_camera_capture
        .rotation
        .to_rotation_matrix()
        .matrix();
    let t = camera_now_from_camera_capture.translation.vector;
    let (m0, xn0) = src.plane();
    let z0 = src.depth_m();
    let ray0 = Vector3::new(xn0.x, xn0.y, 1.0);
    // State: c − c₀ (2), z₀·(m − m₀) (3), gain, offset.
    let mut s = SVector::<f64, 7>::zeros();
    s[5] = 1.0;
    let plane_of = |s: &SVector<f64, 7>| m0 + Vector3::new(s[2], s[3], s[4]) / z0;
    let sample = |x: f64, y: f64| img.sample_bilinear(x, y);
    let mut rms = f64::INFINITY;
    for iteration in 0..=p.max_iterations {
        let m = plane_of(&s);
        let (x0, d_x0_d_m) = plane_map(cam, &r, &t, &m, &ray0)?;
        let c = initial_px + Vector2::new(s[0], s[1]);
        let mut hess = SMatrix::<f64, 7, 7>::zeros();
        let mut grad = SVector::<f64, 7>::zeros();
        let mut sse = 0.0;
        for q in &pts {
            let (x, d_x_d_m) = plane_map(cam, &r, &t, &m, &q.ray)?;
            let x = c + x - x0;
            let res = sample(x.x, x.y)? - s[5] * q.t - s[6];
            sse += res * res;
            let gi = Vector2::new(
                0.5 * (sample(x.x + 1.0, x.y)? - sample(x.x - 1.0, x.y)?),
                0.5 * (sample(x.x, x.y + 1.0)? - sample(x.x, x.y - 1.0)?),
            );
            let d_m = gi.transpose() * (d_x_d_m - d_x0_d_m) / z0;
            let jac = SVector::<f64, 7>::from([gi.x, gi.y, d_m[0], d_m[1], d_m[2], -q.t, -1.0]);
            hess += jac * jac.transpose();
            grad += jac * res;
        }
        rms = (sse / n).sqrt();
        if iteration == p.max_iterations {
            break;
        }
        let lambda = p.prior;
        for k in 2..5 {
            hess[(k, k)] += lambda;
            grad[k] += lambda * s[k];
        }
        let step = hess.cholesky()?.solve(&(-grad));
        s += step;
        let change = Vector3::new(s[2], s[3], s[4]).norm();
        if change > p.max_plane_change
            || !(0.33..=3.0).contains(&s[5])
            || !s.iter().all(|x| x.is_finite())
        {
            return None;
        }
        if step[0].hypot(step[1]) < 1e-3 && step.fixed_rows::<3>(2).norm() < 1e-3 {
            break;
        }
    }
    let (m, px) = (plane_of(&s), initial_px + Vector2::new(s[0], s[1]));
    ((px - initial_px).norm() <= p.max_shift_px).then_some(RefinedTrack {
        px,
        plane_m: m,
        rms,
    })
}

#[cfg(test)]
mod tests;
