//! A heading measurement fused into the planar pose (the receiver's course, the vector
//! between fused positions).

use crate::slam::graph::wrap_angle;
use nalgebra::{Matrix3, Vector3};

/// Kalman update of the planar pose by a heading measurement `ψ_m` of variance `r`:
/// `h = [0 0 1]`, `S = P₂₂ + r`, `K = P·hᵀ/S`, `x ← x + K·ν`, `P ← P − K·S·Kᵀ`,
/// `ν = wrap(ψ_m − ψ)`; refused (`false`) when `ν²/S > gate_chi2` (> 0): a course the vision
/// contradicts (stale, or taken through a turn the vision saw) leaves the vision's heading.
pub(super) fn heading_update(
    x: &mut Vector3<f64>,
    p: &mut Matrix3<f64>,
    psi_m: f64,
    r: f64,
    gate_chi2: f64,
) -> bool {
    let s = p[(2, 2)] + r;
    if s.is_nan() || s <= 0.0 {
        return false;
    }
    let nu = wrap_angle(psi_m - x.z);
    if gate_chi2 > 0.0 && nu * nu / s > gate_chi2 {
        return false;
    }
    let k = p.column(2) / s;
    *x += k * nu;
    *p -= k * s * k.transpose();
    *p = (*p + p.transpose()) * 0.5;
    true
}
