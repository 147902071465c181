//! Epipolar geometry of the rig (thesis eq. 4.65-4.70) and the depth-limited right-image search
//! curve used to initialise landmarks (§4.9.2).
//!
//! With `X_R = R·X_L + T`: `x̄_Rᵀ·E·x̄_L = 0` for `E = [T]×·R` on normalised undistorted
//! coordinates `x̄ = (x_n, 1)`, and `ūᵀ_R·F·ū_L = 0` for `F = K_R⁻ᵀ·E·K_L⁻¹` on undistorted pixels
//! `ū = (u_S, v_S, 1)` (eq. 4.67). The thesis prints `E = [T_int]×·R_int` with its right→left
//! extrinsics (`h_R = R_int⁻¹·(h − T_int)`, eq. 4.42); derived from `X_R = R·X_L + T` the
//! constraint needs `[T]×·R = −R_intᵀ·[T_int]×`, which equals the printed form up to sign only
//! when `R_int = I` (the thesis rig). We follow the derivation; the tests check
//! `x̄_Rᵀ·E·x̄_L = 0` on rotated rigs.

use super::{CameraError, StereoRig};
use nalgebra::{Matrix3, Vector2, Vector3};

/// Hard cap on the samples of one search curve.
const MAX_SAMPLES: usize = 1 << 14;
/// Largest allowed gap between consecutive samples, pixels.
const MAX_SAMPLE_GAP_PX: f64 = 1.0;

/// `a·u + b·v + c = 0` in undistorted right-image pixels (eq. 4.65-4.66), scaled so that
/// `a² + b² = 1`: [`EpipolarLine::distance_px`] is then a distance in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpipolarLine {
    pub abc: Vector3<f64>,
}

impl EpipolarLine {
    /// Signed distance of an undistorted pixel from the line, pixels.
    pub fn distance_px(&self, px_undistorted: Vector2<f64>) -> f64 {
        self.abc.x * px_undistorted.x + self.abc.y * px_undistorted.y + self.abc.z
    }
}

/// Where to look in the right image for the match of one left pixel, for depths
/// `[z_min_m, z_max_m]` along the left ray.
///
/// With distortion the segment is a curve. Design choice: the primary output is the curve
/// itself, sampled in distorted right pixels (what the matcher correlates against) from the far
/// end to the near end, uniformly in inverse depth, with consecutive samples at most 1 px apart,
/// clipped to the right image. For matchers that prefer a straight band, `far_px`, `near_px` and
/// `band_px` (the largest distance of the curve from the chord between them) describe the
/// smallest chord-aligned band that holds it; the thesis used such a band of fixed width.
#[derive(Debug, Clone, PartialEq)]
pub struct EpipolarSegment {
    /// Distorted right pixels along the curve, far to near, inside the right image.
    pub samples_px: Vec<Vector2<f64>>,
    /// Depth (left-frame `Z`, metres) of each sample; `f64::INFINITY` for the point at infinity.
    pub depths_m: Vec<f64>,
    /// First (farthest) sample.
    pub far_px: Vector2<f64>,
    /// Last (nearest) sample.
    pub near_px: Vector2<f64>,
    /// Largest distance of any sample from the straight chord `far_px`–`near_px`, pixels.
    pub band_px: f64,
}

impl EpipolarSegment {
    /// Length of the chord `far_px`–`near_px`, pixels.
    pub fn chord_px(&self) -> f64 {
        (self.near_px - self.far_px).norm()
    }
}

/// `[v]× = [[0, −v_z, v_y], [v_z, 0, −v_x], [−v_y, v_x, 0]]`, so `[v]×·w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl StereoRig {
    /// Essential matrix `E = [T]×·R` (eq. 4.70).
    pub fn essential(&self) -> Matrix3<f64> {
        skew(&self.right_from_left_t) * self.right_from_left_r
    }

    /// Fundamental matrix `F = K_R⁻ᵀ·E·K_L⁻¹` on undistorted pixels (eq. 4.67-4.69).
    pub fn fundamental(&self) -> Matrix3<f64> {
        self.right.k_inverse().transpose() * self.essential() * self.left.k_inverse()
    }

    /// Epipolar line `F·ū_L` in the right image, in undistorted pixels, for a measured (distorted)
    /// left pixel (eq. 4.66); `None` if the pixel does not undistort or the line is degenerate.
    pub fn epipolar_line_right(&self, px_left: Vector2<f64>) -> Option<EpipolarLine> {
        let u = self.left.undistorted_pixel(px_left)?;
        let abc = self.fundamental() * Vector3::new(u.x, u.y, 1.0);
        let scale = abc.xy().norm();
        (scale > 0.0).then(|| EpipolarLine { abc: abc / scale })
    }

    /// Rectified-rig disparity for a depth, `d = f_L·|T| / z` (eq. 4.23), pixels.
    pub fn disparity_px_at_depth(&self, z_m: f64) -> f64 {
        self.left.fx * self.baseline_m() / z_m
    }

    /// Right-image search curve for `px_left` over left depths `[z_min_m, z_max_m]`
    /// (`z_max_m` may be `f64::INFINITY`). The left point at depth `Z` is `Z·x̄_L`; in the right
    /// frame it is `Z·(R·x̄_L + ρ·T)` with `ρ = 1/Z`, projected with the right camera's distortion.
    /// Samples are uniform in `ρ` (≈ uniform in disparity), refined until no gap exceeds 1 px.
    pub fn epipolar_search(
        &self,
        px_left: Vector2<f64>,
        z_min_m: f64,
        z_max_m: f64,
    ) -> Result<EpipolarSegment, CameraError> {
        if !(z_min_m > 0.0 && z_max_m > z_min_m && z_min_m.is_finite()) {
            return Err(CameraError::InvalidDepthRange { z_min_m, z_max_m });
        }
        let xn = self
            .left
            .undistort_pixel(px_left, 1e-6)
            .ok_or(CameraError::Undistort {
                side: super::Side::Left,
                u: px_left.x,
                v: px_left.y,
            })?;
        let ray_in_right = self.right_from_left_r * Vector3::new(xn.x, xn.y, 1.0);
        let (rho_far, rho_near) = (1.0 / z_max_m, 1.0 / z_min_m);
        let at = |rho: f64| {
            let p = ray_in_right + self.right_from_left_t * rho;
            // Scale-free projection: only the direction of `p` matters, so ρ = 0 is the
            // point at infinity.
            let scaled = p * (1.0 / p.z.abs().max(f64::MIN_POSITIVE));
            (p.z > 0.0)
                .then(|| self.right.project(&scaled))
                .flatten()
                .filter(|px| self.right.contains(*px, 0.0))
        };
        let mut n = 16usize;
        loop {
            let mut samples = Vec::with_capacity(n + 1);
            let mut depths = Vec::with_capacity(n + 1);
            for i in 0..=n {
                let rho = rho_far + (rho_near - rho_far) * (i as f64 / n as f64);
                if let Some(px) = at(rho) {
                    samples.push(px);
                    depths.push(1.0 / rho);
                }
            }
            let max_gap = samples
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .fold(0.0f64, f64::max);
            if max_gap <= MAX_SAMPLE_GAP_PX || n >= MAX_SAMPLES {
                return finish(samples, depths, z_min_m, z_max_m);
            }
            n = (n * 2).max((n as f64 * max_gap / MAX_SAMPLE_GAP_PX).ceil() as usize + 1);
            n = n.min(MAX_SAMPLES);
        }
    }
}

fn finish(
    samples_px: Vec<Vector2<f64>>,
    depths_m: Vec<f64>,
    z_min_m: f64,
    z_max_m: f64,
) -> Result<EpipolarSegment, CameraError> {
    let (Some(&far_px), Some(&near_px)) = (samples_px.first(), samples_px.last()) else {
        return Err(CameraError::EpipolarOutsideImage { z_min_m, z_max_m });
    };
    let chord = near_px - far_px;
    let length = chord.norm();
    let band_px = samples_px
        .iter()
        .map(|p| {
            let d = p - far_px;
            if length > 0.0 {
                (chord.x * d.y - chord.y * d.x).abs() / length
            } else {
                d.norm()
            }
        })
        .fold(0.0f64, f64::max);
    Ok(EpipolarSegment {
        samples_px,
        depths_m,
        far_px,
        near_px,
        band_px,
    })
}

#[cfg(test)]
mod tests;
