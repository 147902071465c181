//! The receiver's velocity as odometry (beyond the thesis): between two fused fixes the
//! Doppler velocity's integral measures the vehicle's displacement to a few decimetres,
//! where the vision's, on a sparse road, is 5 % short and its floor (10 % of the path)
//! makes the prediction as uncertain as the fix.

use super::GpsFusion;
use crate::slam::highlevel::handover::compound_planar;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

/// Relative σ of the trapezoid integral of 1 Hz velocities through turns, `(ωΔt)²/24` of the
/// path at 0.7 rad/s, rounded up.
const INTEGRAL_SIGMA_FRACTION: f64 = 0.02;

impl GpsFusion {
    /// The vision's displacement since the last fused node, `D = (Δx, Δy, ψ)` (world frame),
    /// compounded node by node with its covariance (eq. 5.1-5.3 from `D₀ = (0, 0, ψ_fused)`,
    /// `C₀ = diag(0, 0, σψ²)`): the heading's error at the fused node turns the displacement.
    pub(super) fn chain_since_fused(
        &mut self,
        heading_rad: f64,
        odometry: &Vector3<f64>,
        odometry_cov: &Matrix3<f64>,
    ) {
        let d = Vector3::new(
            self.moved_since_fused.x,
            self.moved_since_fused.y,
            heading_rad,
        );
        let (next, cov) = compound_planar(&d, &self.moved_cov, odometry, odometry_cov);
        self.moved_since_fused = next.xy();
        self.moved_cov = cov;
    }

    /// Restarts the chain at a fused node of covariance `node_cov`.
    pub(super) fn restart_chain(&mut self, node_cov: &Matrix3<f64>) {
        self.moved_since_fused = Vector2::zeros();
        self.moved_cov = Matrix3::zeros();
        self.moved_cov[(2, 2)] = node_cov[(2, 2)];
    }

    /// Kalman update of the predicted node `x` (covariance `self.node_cov`) by the receiver's
    /// displacement `m` since the last fused node: `ν = m − D_xy`, `S = H·C·Hᵀ + Q`,
    /// `K = C·Hᵀ·S⁻¹` (`C` the chain's covariance, so the heading is corrected through the
    /// displacement's direction), `x ← x + K·ν`, `P ← P − K·S·Kᵀ`, with
    /// `Q = ((σ_v·Δt)² + (f·‖m‖)²)·I` (`doppler_sigma_mps`, `f` the integral's error through
    /// turns). Refused when `νᵀS⁻¹ν > gate_chi2`: a vision that disagrees with the Doppler is
    /// left to the refusal rules, which judge it against the fix. Whether it was taken; the
    /// caller restores the predicted covariance when the fix is then refused (the chain goes
    /// on from the last fused node, and would count this displacement twice).
    pub(super) fn predict_by_doppler(
        &mut self,
        x: &mut Vector3<f64>,
        t_s: f64,
        doppler_now: Option<Vector2<f64>>,
    ) -> bool {
        let (Some(now), Some(then), Some(t_fused)) =
            (doppler_now, self.doppler_at_fused, self.last_fused_t_s)
        else {
            return false;
        };
        let m = now - then;
        let dt = t_s - t_fused;
        let sv = self.cfg.doppler_sigma_mps * dt;
        let sf = INTEGRAL_SIGMA_FRACTION * m.norm();
        let q = Matrix2::identity() * (sv * sv + sf * sf);
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let c = self.moved_cov;
        let s = h * c * h.transpose() + q;
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let nu = m - self.moved_since_fused;
        let gate = self.cfg.gate_chi2;
        if gate > 0.0 && nu.dot(&(s_inv * nu)) > gate {
            return false;
        }
        let k = c * h.transpose() * s_inv;
        let p = self.node_cov - k * s * k.transpose();
        let p = (p + p.transpose()) * 0.5;
        // `C` is part of the node's covariance only in exact arithmetic; a step that would
        // make it indefinite is not taken.
        if p.cholesky().is_none() {
            return false;
        }
        *x += k * nu;
        self.node_cov = p;
        self.stats.doppler_predicted += 1;
        true
    }
}
