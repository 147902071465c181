//! Placing the vision frame in the tangent plane (`enu_from_world`) from the first fixes, and
//! the node of the fix that completes it.

use super::bias::Bias;
use super::GpsFusion;
use crate::slam::fusion::gps::GpsMeasurement;
use crate::slam::graph::pose2::rotation;
use crate::slam::graph::{wrap_angle, Pose2};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

impl GpsFusion {
    /// Collects `(vision, fix)` pairs (`world`: the vision position at the fix time) until the
    /// fixes span `align_min_m`, then fits `enu_from_world`: `θ = atan2(Σ w×g, Σ w·g)` over the
    /// centred pairs, `t = ḡ − R(θ)·w̄`, and places the node: its position the fit's (the
    /// vision's `x_pred`, covariance the fit's residuals `P_fit = Σ ρρᵀ/(n − 3)`: they carry
    /// the vision's scale error over the span, 10 % short on a sparse road's first tens of
    /// metres) fused with the newest fix `z`, `x = x_fit + K·(z − x_fit)`,
    /// `K = P_fit·(P_fit + R)⁻¹`, unless the gate refuses `z` against the fit (a multipath
    /// jump at the start: the fit's position stands, with the fix's covariance); its heading
    /// the vision's with `σψ² = 2σ²/span²`. The node's anchor once aligned.
    pub(super) fn align(
        &mut self,
        world: Vector2<f64>,
        x_pred: &Vector3<f64>,
        (t_fix, fix): (f64, GpsMeasurement),
        t_s: f64,
    ) -> Option<(Pose2, Matrix3<f64>)> {
        self.stats.aligning += 1;
        self.pairs.push((world, fix.en_m));
        let first = self.pairs[0].1;
        let span = (fix.en_m - first).norm();
        if span < self.cfg.align_min_m {
            return None;
        }
        let n = self.pairs.len() as f64;
        let w_mean = self.pairs.iter().map(|p| p.0).sum::<Vector2<f64>>() / n;
        let g_mean = self.pairs.iter().map(|p| p.1).sum::<Vector2<f64>>() / n;
        let (mut cross, mut dot) = (0.0, 0.0);
        for (w, g) in &self.pairs {
            let (a, b) = (w - w_mean, g - g_mean);
            cross += a.x * b.y - a.y * b.x;
            dot += a.dot(&b);
        }
        let theta = cross.atan2(dot);
        let t = g_mean - rotation(theta) * w_mean;
        let enu_from_world = Pose2::new(t.x, t.y, theta);
        self.enu_from_world = Some(enu_from_world);
        self.stats.aligned_at_s = Some(t_s);
        let world_from_enu = enu_from_world.inverse();
        let r = world_from_enu.rotation();
        let mut fit_cov = Matrix2::zeros();
        for (w, g) in &self.pairs {
            let rho = r * (g - (enu_from_world.rotation() * w + enu_from_world.translation()));
            fit_cov += rho * rho.transpose();
        }
        let fit_cov = fit_cov / (n - 3.0).max(1.0);
        let lag_s = t_s - t_fix;
        let z = r * fix.en_m + world_from_enu.translation() + self.velocity_world * lag_s;
        let cov_z = r * fix.cov_m2 * r.transpose();
        let s_inv = (fit_cov + cov_z).try_inverse()?;
        let nu = z - x_pred.xy();
        let gate = self.cfg.gate_chi2;
        let (xy, p) = if gate > 0.0 && nu.dot(&(s_inv * nu)) > gate {
            (x_pred.xy(), cov_z)
        } else {
            let k = fit_cov * s_inv;
            let i_k = Matrix2::identity() - k;
            let p = i_k * fit_cov * i_k.transpose() + k * cov_z * k.transpose();
            (x_pred.xy() + k * nu, (p + p.transpose()) * 0.5)
        };
        let mut cov = Matrix3::zeros();
        cov.fixed_view_mut::<2, 2>(0, 0).copy_from(&p);
        cov[(2, 2)] = 2.0 * fix.cov_m2.trace() / (span * span);
        self.bias = self
            .cfg
            .bias_state
            .then(|| Bias::at_fix(&cov_z, self.cfg.white_fraction, t_s));
        self.node_cov = cov;
        self.doppler_at_fused =
            self.integrate_doppler(t_fix, fix.velocity_en_mps.map(|v| r * v), lag_s);
        self.last_fix = Some((z, cov_z));
        self.last_fused = Some(xy);
        self.restart_chain(&cov);
        self.last_fused_t_s = Some(t_s);
        Some((Pose2::new(xy.x, xy.y, wrap_angle(x_pred.z)), cov))
    }
}
