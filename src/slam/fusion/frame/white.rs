//! The receiver's white noise measured from its own fixes (beyond the thesis): consecutive
//! fixes less the Doppler displacement between them leave twice the white variance, where
//! the bias (correlated over tens of seconds) cancels. Receivers differ by a factor of ten in
//! how their error splits (a phone's is mostly bias, a 2008 receiver's has 1.5 m of white
//! noise), so the split is measured rather than taken from one drive.

use super::GpsFusion;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use std::collections::VecDeque;
use std::ops::AddAssign;

/// Fix differences kept for the median.
const WINDOW: usize = 31;
/// Differences needed before the estimate is used.
const MIN_SAMPLES: usize = 8;
/// Median of χ²(2): `2 ln 2`.
const CHI2_2_MEDIAN: f64 = std::f64::consts::LN_2 * 2.0;

/// The last fix and the white variance's evidence.
#[derive(Debug, Clone, Default)]
pub(super) struct WhiteNoise {
    /// (fix time, fix position, Doppler displacement at it), world frame.
    last: Option<(f64, Vector2<f64>, Vector2<f64>)>,
    /// `‖d‖²` of the recent differences.
    samples: VecDeque<f64>,
}

impl WhiteNoise {
    /// Takes a fix `z` at `t_s` with the integrated Doppler displacement `doppler` (both world
    /// frame); `d = (z_k − z_{k−1}) − (D_k − D_{k−1})` when the two are at most `gap_s` apart.
    pub(super) fn on_fix(
        &mut self,
        t_s: f64,
        z: Vector2<f64>,
        doppler: Option<Vector2<f64>>,
        gap_s: f64,
    ) {
        let Some(d_now) = doppler else {
            self.last = None;
            return;
        };
        if let Some((t0, z0, d0)) = self.last {
            if t_s > t0 && t_s - t0 <= gap_s {
                let d = (z - z0) - (d_now - d0);
                if self.samples.len() == WINDOW {
                    self.samples.pop_front();
                }
                self.samples.push_back(d.norm_squared());
            }
        }
        self.last = Some((t_s, z, d_now));
    }

    /// The white variance per axis, m²: each axis of `d` has variance `s² = 2σ_w² + σ_v²Δt²`
    /// (the bias's change over a second is left out: `2σ_b²(1 − e^{−1/τ})`, 1 % of its
    /// variance), and `‖d‖² ~ s²·χ²(2)`, so `s² = median ‖d‖² / (2 ln 2)` (the median: a
    /// multipath jump is two outliers, not a larger variance). `None` before
    /// [`MIN_SAMPLES`] differences.
    pub(super) fn variance_m2(&self, doppler_sigma_mps: f64) -> Option<f64> {
        if self.samples.len() < MIN_SAMPLES {
            return None;
        }
        let mut v: Vec<f64> = self.samples.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        let median = v[v.len() / 2];
        let s2 = median / CHI2_2_MEDIAN;
        Some(((s2 - doppler_sigma_mps * doppler_sigma_mps) * 0.5).max(0.0))
    }
}

/// The white share of a fix's variance is kept within this (a receiver whose reported σ is
/// below its measured white noise is not believed to be all white).
const MIN_WHITE_FRACTION: f64 = 0.02;

impl GpsFusion {
    /// The fix fused as the receiver's slow error allows (`follow_bias`): the state follows
    /// the bias, so the fix's noise is its white share `w·R` (`w` measured,
    /// [`WhiteNoise::variance_m2`] over `tr R / 2`, else `white_fraction`) and the node's
    /// covariance grows by the bias's change since the last fused fix,
    /// `2(1 − w)·R·(1 − e^{−Δt/τ})`. The gate still judges the fix by its whole covariance.
    pub(super) fn follow_bias(
        &mut self,
        x_pred: &Vector3<f64>,
        z: &Vector2<f64>,
        cov_z: &Matrix2<f64>,
        t_s: f64,
    ) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        let reported_m2 = cov_z.trace() * 0.5;
        let w = self
            .white
            .variance_m2(self.cfg.doppler_sigma_mps)
            .filter(|_| reported_m2 > 0.0)
            .map_or(self.cfg.white_fraction, |v| {
                (v / reported_m2).clamp(MIN_WHITE_FRACTION, 1.0)
            });
        let dt = self.last_fused_t_s.map_or(f64::INFINITY, |t| t_s - t);
        let change = 2.0 * (1.0 - w) * (1.0 - (-dt / self.cfg.bias_tau_s).exp());
        self.kalman(x_pred, z, cov_z, self.cfg.gate_chi2)?;
        self.node_cov
            .fixed_view_mut::<2, 2>(0, 0)
            .add_assign(&(cov_z * change));
        self.kalman(x_pred, z, &(cov_z * w), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn measures_the_white_part_under_a_slow_bias_and_multipath() {
        let mut rng = SplitMix64::new(3, 1);
        let mut w = WhiteNoise::default();
        let (sigma_w, sigma_v) = (1.2, 0.1);
        let mut bias = Vector2::new(3.0, -2.0);
        let mut pos = Vector2::zeros();
        let mut dop = Vector2::zeros();
        for k in 0..200 {
            let v = Vector2::new(10.0, 0.0);
            pos += v;
            dop += v + Vector2::new(rng.normal(), rng.normal()) * sigma_v;
            // A bias of σ 3 m and τ 100 s, and one multipath fix in ten.
            bias = bias * (-0.01f64).exp() + Vector2::new(rng.normal(), rng.normal()) * 0.42;
            let jump = if k % 10 == 5 { 25.0 } else { 0.0 };
            let white = Vector2::new(rng.normal(), rng.normal()) * sigma_w;
            w.on_fix(
                k as f64,
                pos + bias + white + Vector2::new(jump, 0.0),
                Some(dop),
                2.5,
            );
        }
        let est = w.variance_m2(sigma_v).expect("enough samples").sqrt();
        assert!(
            (est - sigma_w).abs() < 0.3 * sigma_w,
            "σ_w {est} m, true {sigma_w}"
        );
        // A gap restarts the pairs; no velocity, no evidence.
        w.on_fix(500.0, pos, None, 2.5);
        assert!(w.last.is_none());
    }
}
