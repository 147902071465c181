//! Stereo match by a plane fitted between the left and right images of one instant (beyond the
//! thesis).
//!
//! A rigid window matched between the two images of a surface that is not fronto-parallel is
//! biased by the surface's slant and by the lens distortion's different magnification at the
//! two image positions, and differently on the two sides of the street (one facade is nearer):
//! on the rendered `city-loop` the left-right difference turned the heading. Here the left patch
//! around integer pixel `u₀` is mapped into the right image through a plane `m·P = 1` (left
//! camera frame) and the calibrated rig: pixel `k` with ray `r_k = (x_n,k, 1)` lies at
//! `P_k = r_k / (m·r_k)` and appears at `x_k = π_R(R·P_k + t)`. The fit estimates `m` (three
//! parameters: the depth and the normal) with a gain and offset,
//! `e_k = I_R(x_k) − g·T_k − o`, by Levenberg-Marquardt on `Σ e²` plus a prior
//! `λ·z₀²·‖m − m₀‖²`;
//! `∂x_k/∂m = −∂π_R/∂q · R · P_k·P_kᵀ`. The match lies on the epipolar curve by construction.
//! The right pixel of any left pixel near `u₀` (the sub-pixel landmark) follows from the plane.

use super::track_refine::plane_map;
use super::GrayImage;
use crate::camera::StereoRig;
use nalgebra::{SMatrix, SVector, Vector2, Vector3};

/// A patch whose grey levels vary less than this (standard deviation) has nothing to fit.
const MIN_TEXTURE_GREY: f64 = 2.0;

/// Parameters of the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoPlaneParams {
    /// Half side of the fitted window, pixels.
    pub half_size: i32,
    /// Levenberg-Marquardt iterations at most.
    pub max_iterations: usize,
    /// Largest accepted `z₀·‖m − m₀‖`.
    pub max_plane_change: f64,
    /// Prior `(σ_I / σ_m)²`, grey levels² (see `vision::track_refine`).
    pub prior: f64,
}

impl Default for StereoPlaneParams {
    fn default() -> Self {
        Self {
            half_size: 5,
            max_iterations: 10,
            max_plane_change: 6.0,
            prior: 100.0,
        }
    }
}

/// A fitted stereo plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoPlane {
    /// `m` of `m·P = 1`, left camera frame, 1/metres.
    pub plane_m: Vector3<f64>,
    /// RMS of the final residual, grey levels.
    pub rms: f64,
}

impl StereoPlane {
    /// The right pixel of the left ray `(x_n, 1)` on the plane; `None` behind either camera.
    pub fn right_of(&self, rig: &StereoRig, xn_left: Vector2<f64>) -> Option<Vector2<f64>> {
        let ray = Vector3::new(xn_left.x, xn_left.y, 1.0);
        let s = 1.0 / self.plane_m.dot(&ray);
        (s > 0.0 && s.is_finite())
            .then(|| {
                rig.right
                    .project(&(rig.right_from_left_r * (ray * s) + rig.right_from_left_t))
            })
            .flatten()
    }
}

/// Fits the plane of the left patch around `centre` (integer pixel) starting from `m0`, with
/// `xn_of(x, y)` the undistorted normalised coordinates of left pixel `(x, y)`. `None` when the
/// window leaves either image, the patch is flat, the normal equations are singular or no step
/// inside the accepted ranges lowers the cost.
pub fn fit_stereo_plane(
    rig: &StereoRig,
    left: &GrayImage,
    right: &GrayImage,
    centre: (i32, i32),
    xn_of: impl Fn(i32, i32) -> Option<Vector2<f64>>,
    m0: Vector3<f64>,
    p: &StereoPlaneParams,
) -> Option<StereoPlane> {
    let h = p.half_size;
    let (cx, cy) = centre;
    let mut pts = Vec::with_capacity(((2 * h + 1) * (2 * h + 1)) as usize);
    for j in -h..=h {
        for i in -h..=h {
            let (x, y) = (cx + i, cy + j);
            let t = f64::from(left.get(u32::try_from(x).ok()?, u32::try_from(y).ok()?)?);
            let xn = xn_of(x, y)?;
            pts.push((Vector3::new(xn.x, xn.y, 1.0), t));
        }
    }
    let n = pts.len() as f64;
    let mean = pts.iter().map(|q| q.1).sum::<f64>() / n;
    let var = pts.iter().map(|q| (q.1 - mean).powi(2)).sum::<f64>() / n;
    if var < MIN_TEXTURE_GREY * MIN_TEXTURE_GREY {
        return None;
    }
    let r = rig.right_from_left_r;
    let ray0 = pts[pts.len() / 2].0;
    let z0 = 1.0 / m0.dot(&ray0);
    if !(z0 > 0.0 && z0.is_finite()) {
        return None;
    }
    // State: z₀·(m − m₀) (3), gain, offset.
    let mut s = SVector::<f64, 5>::zeros();
    s[3] = 1.0;
    let plane_of = |s: &SVector<f64, 5>| m0 + Vector3::new(s[0], s[1], s[2]) / z0;
    let sample = |x: f64, y: f64| right.sample_bilinear(x, y);
    // Levenberg-Marquardt: a rigid start can be far from a steep plane's solution.
    let evaluate = |s: &SVector<f64, 5>| -> Option<(SMatrix<f64, 5, 5>, SVector<f64, 5>, f64)> {
        let m = plane_of(s);
        let mut hess = SMatrix::<f64, 5, 5>::zeros();
        let mut grad = SVector::<f64, 5>::zeros();
        let mut cost = 0.0;
        for (ray, t) in &pts {
            let (x, d_x_d_m) = plane_map(&rig.right, &r, &rig.right_from_left_t, &m, ray)?;
            let e = sample(x.x, x.y)? - s[3] * t - s[4];
            cost += e * e;
            let gi = Vector2::new(
                0.5 * (sample(x.x + 1.0, x.y)? - sample(x.x - 1.0, x.y)?),
                0.5 * (sample(x.x, x.y + 1.0)? - sample(x.x, x.y - 1.0)?),
            );
            let d_m = gi.transpose() * d_x_d_m / z0;
            let jac = SVector::<f64, 5>::from([d_m[0], d_m[1], d_m[2], -t, -1.0]);
            hess += jac * jac.transpose();
            grad += jac * e;
        }
        for k in 0..3 {
            hess[(k, k)] += p.prior;
            grad[k] += p.prior * s[k];
            cost += p.prior * s[k] * s[k];
        }
        Some((hess, grad, cost))
    };
    let (mut hess, mut grad, mut cost) = evaluate(&s)?;
    let mut mu = 1e-3;
    for _ in 0..p.max_iterations {
        let mut damped = hess;
        for k in 0..5 {
            damped[(k, k)] *= 1.0 + mu;
        }
        let step = damped.cholesky()?.solve(&(-grad));
        let trial = s + step;
        let plane_ok = Vector3::new(trial[0], trial[1], trial[2]).norm() <= p.max_plane_change
            && (0.33..=3.0).contains(&trial[3])
            && trial.iter().all(|x| x.is_finite());
        match evaluate(&trial).filter(|e| plane_ok && e.2 < cost) {
            Some((h, g, c)) => {
                (s, hess, grad, cost) = (trial, h, g, c);
                mu = (mu * 0.1).max(1e-6);
                if step.fixed_rows::<3>(0).norm() < 1e-4 {
                    break;
                }
            }
            None => {
                mu *= 10.0;
                if mu > 1e4 {
                    break;
                }
            }
        }
    }
    let prior_cost: f64 = (0..3).map(|k| p.prior * s[k] * s[k]).sum();
    let rms = ((cost - prior_cost).max(0.0) / n).sqrt();
    Some(StereoPlane {
        plane_m: plane_of(&s),
        rms,
    })
}

#[cfg(test)]
mod tests;
