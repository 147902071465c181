//! Refused fixes (beyond the thesis): whether a run of fixes the gate refuses means the fixes
//! are wrong (multipath: keep refusing) or the vision is (restart the position from the fix),
//! told apart by the receiver's Doppler velocity and by what consecutive fixes share.

use super::{FusionStep, GpsFusion, LOST_SIGMA_M};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// Why a refused fix restarted the position (each reset is reported with its cause).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResetCause {
    /// The vision's displacement since the last fused fix disagrees with the receiver's
    /// Doppler velocity: the vision is what moved wrong.
    VisionAgainstDoppler,
    /// The fix's displacement from the last fused fix agrees with the Doppler velocity: the
    /// fix is right and the fused estimate took in an error before the gate saw it.
    FixWithDoppler,
    /// No velocity to judge by: more than `max_refused_in_row` fixes refused while their
    /// disagreement with the vision changed (a multipath jump holds one offset).
    DisagreementChanging,
    /// Fixes refused for `max_refused_s` (without a velocity) or `max_refused_doppler_s`.
    RefusedTooLong,
}

impl ResetCause {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::VisionAgainstDoppler => "vision-against-doppler",
            Self::FixWithDoppler => "fix-with-doppler",
            Self::DisagreementChanging => "disagreement-changing",
            Self::RefusedTooLong => "refused-too-long",
        }
    }
}

/// One reset: when, why, how far the fix was from the vision and after how many refusals.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FusionReset {
    pub t_s: f64,
    pub cause: ResetCause,
    /// `‖z − x_pred‖`, metres.
    pub innovation_m: f64,
    /// Fixes refused in the run, this one included.
    pub refused: usize,
    /// Seconds since the run's first refused fix.
    pub refused_s: f64,
}

/// Fixes refused in a row: the first one's time, innovation and covariance, and the count.
#[derive(Debug, Clone, Copy)]
pub(super) struct RefusedRun {
    pub(super) t_s: f64,
    pub(super) nu: Vector2<f64>,
    pub(super) cov: Matrix2<f64>,
    pub(super) count: usize,
}

impl GpsFusion {
    /// Adds the fix's velocity `v` (world frame) to the integrated displacement by the
    /// trapezoid rule, `Σ (v_{k−1} + v_k)/2 · Δt`, and returns the displacement at the frame
    /// time `lag_s` later; `None` (and the track restarts) without a velocity or after a gap.
    pub(super) fn integrate_doppler(
        &mut self,
        t_fix: f64,
        v: Option<Vector2<f64>>,
        lag_s: f64,
    ) -> Option<Vector2<f64>> {
        let Some(v) = v else {
            self.doppler = None;
            self.doppler_at_fused = None;
            return None;
        };
        let d = match self.doppler {
            Some((t0, v0, d0)) if t_fix - t0 <= self.cfg.fused_within_s => {
                d0 + (v0 + v) * 0.5 * (t_fix - t0)
            }
            _ => {
                self.doppler_at_fused = None;
                Vector2::zeros()
            }
        };
        self.doppler = Some((t_fix, v, d));
        Some(d + v * lag_s)
    }

    /// Whether a refused fix at `z` means the vision prediction `x_pred` is wrong (reset)
    /// rather than the fix (refuse it).
    ///
    /// With the receiver's velocity since the last fused node (its displacement `m`; a
    /// multipath jump moves the position, not the Doppler velocity), the vision is wrong when
    /// - its displacement by the odometry since then (not the node poses, which the graph's
    ///   corrections move) disagrees with `m`: `Δᵀ(P + Q)⁻¹Δ > gate_chi2`, `P` the node's
    ///   position covariance, `Q = (σ_v·Δt)²I`; or
    /// - the fix's displacement from the last fused fix agrees with `m`:
    ///   `Δᵀ((R + R_last)·(w + (1 − w)(1 − e^{−Δt/τ})) + Q)⁻¹Δ ≤ gate_chi2`, the covariance of a
    ///   difference of fixes that share a bias of time constant `τ` and have a white share `w`
    ///   (the fused estimate took in a vision error before the gate saw it).
    ///
    /// A fix that jumped while the vision kept to the velocity is refused: in a long canyon
    /// street for as long as the evidence says so, since `Q` grows with the time since the
    /// last fused fix and lets a right fix in; refusals for `max_refused_doppler_s` reset.
    /// Without a velocity: more than `max_refused_in_row` refused and their disagreement
    /// changing, `Δνᵀ(R₁ + R_k + (f·v·Δt)²I)⁻¹Δν > gate_chi2` from the run's first innovation
    /// (a multipath jump holds one offset for its few seconds), or refusals for
    /// `max_refused_s`. The reset, when one comes, says why.
    pub(super) fn vision_is_wrong(
        &mut self,
        t_s: f64,
        x_pred: &Vector3<f64>,
        z: &Vector2<f64>,
        r: &Matrix2<f64>,
        doppler_now: Option<Vector2<f64>>,
    ) -> Option<FusionReset> {
        let nu = z - x_pred.xy();
        let run = self.refused.get_or_insert(RefusedRun {
            t_s,
            nu,
            cov: *r,
            count: 0,
        });
        run.count += 1;
        let dt = t_s - run.t_s;
        let nis = |d: Vector2<f64>, c: Matrix2<f64>| {
            c.try_inverse()
                .map_or(f64::INFINITY, |c_inv| d.dot(&(c_inv * d)))
        };
        let (cause, limit_s) = match (
            doppler_now,
            self.doppler_at_fused,
            self.last_fused,
            self.last_fix,
        ) {
            (Some(now), Some(then), Some(_), Some((z_last, r_last))) => {
                let dt_fused = self.last_fused_t_s.map_or(0.0, |t| t_s - t);
                let sv = self.cfg.doppler_sigma_mps * dt_fused;
                let q = Matrix2::identity() * sv * sv;
                let moved = now - then;
                let p = self.node_cov.fixed_view::<2, 2>(0, 0).into_owned();
                let vision_ok = nis(self.moved_since_fused - moved, p + q) <= self.cfg.gate_chi2;
                // Consecutive fixes share their bias: their difference has only the white part
                // and the bias's change, `2σ_b²(1 − e^{−Δt/τ})`.
                let w = self.cfg.white_fraction;
                let common = (1.0 - w) * (1.0 - (-dt_fused / self.cfg.bias_tau_s).exp());
                let r_diff = (r + r_last) * (w + common);
                let fix_ok = nis((z - z_last) - moved, r_diff + q) <= self.cfg.gate_chi2;
                let cause = if !vision_ok {
                    Some(ResetCause::VisionAgainstDoppler)
                } else {
                    fix_ok.then_some(ResetCause::FixWithDoppler)
                };
                (cause, self.cfg.max_refused_doppler_s)
            }
            _ => {
                let f = self.cfg.odometry_sigma_fraction * self.velocity_world.norm() * dt;
                let c = run.cov + r + Matrix2::identity() * (f * f + 1e-6);
                let changing = run.count > self.cfg.max_refused_in_row
                    && nis(nu - run.nu, c) > self.cfg.gate_chi2;
                (
                    changing.then_some(ResetCause::DisagreementChanging),
                    self.cfg.max_refused_s,
                )
            }
        };
        let cause = cause.or((dt >= limit_s).then_some(ResetCause::RefusedTooLong))?;
        let reset = FusionReset {
            t_s,
            cause,
            innovation_m: nu.norm(),
            refused: run.count,
            refused_s: dt,
        };
        self.refused = None;
        Some(reset)
    }

    /// The reset: the vision estimate is what is wrong, so the node restarts at the fix `z`
    /// (covariance `r`), keeping the heading and its variance. The odometry into this node is
    /// what failed: its graph edge gets the innovation as position σ (at least
    /// [`LOST_SIGMA_M`]), or MLR would pull the node back along the chain to where the vision
    /// put it (a correction that lands a few frames later and undoes the reset).
    pub(super) fn restart_from_fix(
        &mut self,
        reset: FusionReset,
        x_pred: &Vector3<f64>,
        z: &Vector2<f64>,
        r: &Matrix2<f64>,
        step: &mut FusionStep,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        self.stats.resets += 1;
        step.reset = Some(reset);
        self.window.break_chain();
        if let Some(floor) = &mut step.odometry_floor {
            let sigma = reset.innovation_m.max(LOST_SIGMA_M);
            floor[(0, 0)] += sigma * sigma;
            floor[(1, 1)] += sigma * sigma;
        }
        let mut cov = self.node_cov;
        cov.fixed_view_mut::<2, 2>(0, 0).copy_from(r);
        cov.fixed_view_mut::<1, 2>(2, 0).fill(0.0);
        cov.fixed_view_mut::<2, 1>(0, 2).fill(0.0);
        (Vector3::new(z.x, z.y, x_pred.z), cov)
    }
}
