//! The receiver's slowly varying bias as part of the fusion's state (beyond the thesis, which
//! treats fixes as independent; `bias_state = true`).
//!
//! A fix is `z = p + b + v`: `b` a first-order Gauss-Markov bias per axis,
//! `b_k = φ·b_{k−1} + n`, `φ = e^{−Δt/τ}`, `Var n = (1 − φ²)·(1 − w)·R`, and `v` white with
//! `(w·R)` (`R` the fix's covariance, `w` its white share). The joint state is the node's planar
//! pose `x` and `b`, `X = [x; b]` with `P = [[P_xx, P_xb], [P_xbᵀ, P_bb]]`; a node step
//! `x ← x ⊕ o` moves `P_xb ← J_a·P_xb` (eq. 5.1-5.3's `J_a`); a fix updates both with
//! `H = [I₂ 0 I₂]`. `b` is not observable from the fixes alone: the vision's motion between
//! fixes is what separates the slow bias from the white noise.

use crate::slam::highlevel::handover::compound_planar_with_jacobians;
use nalgebra::{Matrix2, Matrix3, Matrix3x2, SMatrix, Vector2, Vector3};

type Matrix5 = SMatrix<f64, 5, 5>;

/// The bias and its covariances with the node's pose (world frame, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Bias {
    pub b: Vector2<f64>,
    pub p_bb: Matrix2<f64>,
    pub p_xb: Matrix3x2<f64>,
    /// Time of the last decay, seconds.
    pub t_s: f64,
}

impl Bias {
    /// After the position was set from a fix of covariance `r` at `t_s` with `b̂ = 0`: the
    /// errors are `x̂ − p = b + v` and `b̂ − b = −b`, so `P_bb = (1 − w)·R` and the cross
    /// covariance of the errors is `−(1 − w)·R`.
    pub fn at_fix(r: &Matrix2<f64>, white_fraction: f64, t_s: f64) -> Self {
        let p_bb = r * (1.0 - white_fraction);
        let mut p_xb = Matrix3x2::zeros();
        p_xb.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-p_bb));
        Self {
            b: Vector2::zeros(),
            p_bb,
            p_xb,
            t_s,
        }
    }

    /// A node step from pose `a` by odometry `o` (`x`, `z`, `θ`): `P_xb ← J_a·P_xb`.
    pub fn through_step(&mut self, a: &Vector3<f64>, o: &Vector3<f64>) {
        let (_, j_a, _) = compound_planar_with_jacobians(a, o);
        self.p_xb = j_a * self.p_xb;
    }

    /// Decays to `t_s`: `b ← φ·b`, `P_bb ← φ²·P_bb + (1 − φ²)(1 − w)·R`, `P_xb ← φ·P_xb`.
    pub fn decay(&mut self, t_s: f64, tau_s: f64, white_fraction: f64, r: &Matrix2<f64>) {
        let phi = (-(t_s - self.t_s).max(0.0) / tau_s).exp();
        self.b *= phi;
        self.p_bb = self.p_bb * (phi * phi) + r * ((1.0 - phi * phi) * (1.0 - white_fraction));
        self.p_xb *= phi;
        self.t_s = t_s;
    }

    /// The heading was replaced by a rule outside this state: its correlation with `b` is gone.
    pub fn forget_heading(&mut self) {
        self.p_xb.fixed_view_mut::<1, 2>(2, 0).fill(0.0);
    }

    /// The joint Kalman update by a fix `z` (covariance `r`): `S = H·P·Hᵀ + w·R`,
    /// `K = P·Hᵀ·S⁻¹`, `X ← X + K·(z − x_xy − b)`, Joseph-form `P`. `None` when the NIS fails
    /// `gate_chi2` (> 0) or `S` is singular.
    pub fn update(
        &self,
        x: &Vector3<f64>,
        p_xx: &Matrix3<f64>,
        z: &Vector2<f64>,
        r: &Matrix2<f64>,
        white_fraction: f64,
        gate_chi2: f64,
    ) -> Option<(Vector3<f64>, Matrix3<f64>, Bias)> {
        let mut p = Matrix5::zeros();
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(p_xx);
        p.fixed_view_mut::<3, 2>(0, 3).copy_from(&self.p_xb);
        p.fixed_view_mut::<2, 3>(3, 0)
            .copy_from(&self.p_xb.transpose());
        p.fixed_view_mut::<2, 2>(3, 3).copy_from(&self.p_bb);
        let mut h = SMatrix::<f64, 2, 5>::zeros();
        h[(0, 0)] = 1.0;
        h[(1, 1)] = 1.0;
        h[(0, 3)] = 1.0;
        h[(1, 4)] = 1.0;
        let rw = r * white_fraction.max(1e-3);
        let s = h * p * h.transpose() + rw;
        let s_inv = s.try_inverse()?;
        let nu = z - x.xy() - self.b;
        let nis = nu.dot(&(s_inv * nu));
        if gate_chi2 > 0.0 && nis > gate_chi2 {
            return None;
        }
        let k = p * h.transpose() * s_inv;
        let i_kh = Matrix5::identity() - k * h;
        let p = i_kh * p * i_kh.transpose() + k * rw * k.transpose();
        let p = (p + p.transpose()) * 0.5;
        let dx = k * nu;
        let x = x + dx.fixed_rows::<3>(0);
        let bias = Bias {
            b: self.b + dx.fixed_rows::<2>(3),
            p_bb: p.fixed_view::<2, 2>(3, 3).into_owned(),
            p_xb: p.fixed_view::<3, 2>(0, 3).into_owned(),
            t_s: self.t_s,
        };
        Some((x, p.fixed_view::<3, 3>(0, 0).into_owned(), bias))
    }
}

#[cfg(test)]
mod tests;
