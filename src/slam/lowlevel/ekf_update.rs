//! The stacked EKF update (thesis eq. 4.58-4.63) for 3D point and four-pixel measurements.
//!
//! With `η = z − h` stacked (eq. 4.58), `H` (eq. 4.59), `R = blockdiag(R_i)` (eq. 4.60):
//! `S = H·P·Hᵀ + R` (eq. 4.61), `W = P·Hᵀ·S⁻¹`, `x += W·η` (eq. 4.62),
//! `P −= W·S·Wᵀ` (eq. 4.63). Block `i` of `H` is non-zero only in the 7 pose columns and the 3
//! columns of its landmark, so `P·Hᵀ` is built from those 10 columns of `P`. With `S = L·Lᵀ`
//! (Cholesky) and `B = L⁻¹·(P·Hᵀ)ᵀ`, `c = L⁻¹·η`: `W·η = Bᵀ·c` and `W·S·Wᵀ = Bᵀ·B`.
//!
//! Covariance form: `P − Bᵀ·B` computed on the lower triangle and mirrored (so `P` stays
//! exactly symmetric), then the quaternion renormalisation Jacobian. Not Joseph's form: its
//! advantage, first-order insensitivity to an error in `W`, buys nothing when `W` comes from a
//! Cholesky solve exact to rounding, while it costs dense `n³` products instead of `n²·m/2`,
//! and `Bᵀ·B` is positive semi-definite by construction; `ekf_update/tests.rs` checks PSD over
//! 1000 random updates (worst `λ_min/λ_max` −4·10⁻¹⁶).

use super::ekf::{Ekf, EkfError};
use super::measurement::{d_h_d_landmark, d_h_d_pose, landmark_in_vehicle};
use super::state::{
    normalisation_jacobian, quaternion_from_wxyz, quaternion_to_wxyz, LandmarkId, POSE_DIM,
    QUATERNION,
};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};

/// A landmark measured as a 3D point in the vehicle frame (triangulated, eq. 4.96-4.108).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMeasurement {
    pub id: LandmarkId,
    pub z_vehicle_m: Vector3<f64>,
    /// `R_i`, m².
    pub r: Matrix3<f64>,
}

/// A landmark measured as its four pixels `(uL, vL, uR, vR)`, with the prediction and its
/// Jacobians at the current state (from [`super::measurement::stereo_pixels_of_landmark`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelMeasurement {
    pub id: LandmarkId,
    pub z_px: Vector4<f64>,
    pub predicted_px: Vector4<f64>,
    pub d_pose: SMatrix<f64, 4, POSE_DIM>,
    pub d_landmark: SMatrix<f64, 4, 3>,
    /// Pixel noise, px².
    pub r: Matrix4<f64>,
}

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// Measurements stacked.
    pub measurements: usize,
    /// Rows of `η`.
    pub dof: usize,
    /// Normalised innovation squared `ηᵀ·S⁻¹·η` (χ² with `dof` degrees if consistent).
    pub nis: f64,
}

/// One measurement block: innovation, Jacobians, noise, landmark offset in `x`.
struct Block<const D: usize> {
    offset: usize,
    eta: SVector<f64, D>,
    h_pose: SMatrix<f64, D, POSE_DIM>,
    h_landmark: SMatrix<f64, D, 3>,
    r: SMatrix<f64, D, D>,
}

/// Entries of `B` beyond this magnitude are rejected: with `|B_ij| ≤ 10¹⁵⁰` no sum of fewer
/// than 10⁸ products can overflow, so a finite `B` gives a finite result.
const MAX_GAIN_ENTRY: f64 = 1e150;

impl Ekf {
    /// Stacked update with 3D point measurements (eq. 4.58-4.63), `h_i = R(q)ᵀ·(Y_i − X)`.
    /// On error the filter is unchanged.
    pub fn update(&mut self, measurements: &[PointMeasurement]) -> Result<UpdateReport, EkfError> {
        let vehicle = self.vehicle();
        let h_landmark = d_h_d_landmark(&vehicle);
        let mut blocks = Vec::with_capacity(measurements.len());
        for m in measurements {
            let offset = self
                .landmark_offset(m.id)
                .ok_or(EkfError::UnknownLandmark(m.id))?;
            if !(finite(m.z_vehicle_m.as_slice()) && finite(m.r.as_slice())) {
                return Err(EkfError::NonFiniteInput(m.id));
            }
            let y = self.x.fixed_rows::<3>(offset).into_owned();
            let y_lin = self.linearisation_point(m.id).unwrap_or(y);
            blocks.push(Block {
                offset,
                eta: m.z_vehicle_m - landmark_in_vehicle(&vehicle, &y),
                h_pose: d_h_d_pose(&vehicle, &y_lin),
                h_landmark,
                r: m.r,
            });
        }
        self.stacked_update(&blocks)
    }

    /// Stacked update with four-pixel measurements, `η = z_px − predicted_px`. On error the
    /// filter is unchanged.
    pub fn update_pixels(
        &mut self,
        measurements: &[PixelMeasurement],
    ) -> Result<UpdateReport, EkfError> {
        let mut blocks = Vec::with_capacity(measurements.len());
        for m in measurements {
            let offset = self
                .landmark_offset(m.id)
                .ok_or(EkfError::UnknownLandmark(m.id))?;
            let inputs = [
                m.z_px.as_slice(),
                m.predicted_px.as_slice(),
                m.d_pose.as_slice(),
                m.d_landmark.as_slice(),
                m.r.as_slice(),
            ];
            if !inputs.iter().all(|s| finite(s)) {
                return Err(EkfError::NonFiniteInput(m.id));
            }
            blocks.push(Block {
                offset,
                eta: m.z_px - m.predicted_px,
                h_pose: m.d_pose,
                h_landmark: m.d_landmark,
                r: m.r,
            });
        }
        self.stacked_update(&blocks)
    }

    fn stacked_update<const D: usize>(
        &mut self,
        blocks: &[Block<D>],
    ) -> Result<UpdateReport, EkfError> {
        let n = self.x.len();
        let rows = blocks.len() * D;
        if blocks.is_empty() {
            return Ok(UpdateReport {
                measurements: 0,
                dof: 0,
                nis: 0.0,
            });
        }
        // H_pose stacked (rows x 7) and η.
        let mut h_pose = DMatrix::<f64>::zeros(rows, POSE_DIM);
        let mut eta = DVector::<f64>::zeros(rows);
        for (k, b) in blocks.iter().enumerate() {
            h_pose
                .fixed_view_mut::<D, POSE_DIM>(k * D, 0)
                .copy_from(&b.h_pose);
            eta.fixed_rows_mut::<D>(k * D).copy_from(&b.eta);
        }

        // P·Hᵀ (n x rows) = P_·p·H_poseᵀ + P_·l·H_lᵀ per block.
        let mut pht = DMatrix::<f64>::zeros(n, rows);
        pht.gemm(1.0, &self.p.columns(0, POSE_DIM), &h_pose.transpose(), 0.0);
        for (k, b) in blocks.iter().enumerate() {
            pht.columns_mut(k * D, D).gemm(
                1.0,
                &self.p.fixed_columns::<3>(b.offset),
                &b.h_landmark.transpose(),
                1.0,
            );
        }

        // S = H·(P·Hᵀ) + R (eq. 4.61).
        let mut s = DMatrix::<f64>::zeros(rows, rows);
        s.gemm(1.0, &h_pose, &pht.rows(0, POSE_DIM), 0.0);
        for (k, b) in blocks.iter().enumerate() {
            s.rows_mut(k * D, D)
                .gemm(1.0, &b.h_landmark, &pht.fixed_rows::<3>(b.offset), 1.0);
            let mut diag = s.fixed_view_mut::<D, D>(k * D, k * D);
            diag += b.r;
        }
        if !finite(s.as_slice()) {
            return Err(EkfError::InnovationNotPositiveDefinite);
        }
        let chol = s
            .cholesky()
            .ok_or(EkfError::InnovationNotPositiveDefinite)?;
        let l = chol.l_dirty();

        // Bᵀ = (P·Hᵀ)·L⁻ᵀ (n x rows), c = L⁻¹·η.
        let mut bt = pht;
        let mut c = eta;
        if !(solve_right_lower_transpose(l, &mut bt) && l.solve_lower_triangular_mut(&mut c)) {
            return Err(EkfError::InnovationNotPositiveDefinite);
        }
        let bounded = |v: &[f64]| v.iter().all(|e| e.abs() <= MAX_GAIN_ENTRY);
        if !(bounded(bt.as_slice()) && bounded(c.as_slice())) {
            return Err(EkfError::NonFiniteResult);
        }

        // x += Bᵀ·c (eq. 4.62); P −= Bᵀ·B (eq. 4.63).
        self.x.gemv(1.0, &bt, &c, 1.0);
        subtract_gram(&mut self.p, &bt);
        self.renormalise_quaternion();
        Ok(UpdateReport {
            measurements: blocks.len(),
            dof: rows,
            nis: c.norm_squared(),
        })
    }

    /// `q ← q̃/|q̃|` after an additive correction, with `P_q· ← N·P_q·`, `P_·q ← P_·q·Nᵀ`,
    /// `N = ∂(q̃/|q̃|)/∂q̃ = (I − u·uᵀ)/|q̃|`, `u = q̃/|q̃|`.
    fn renormalise_quaternion(&mut self) {
        let raw = self.x.fixed_rows::<4>(QUATERNION).into_owned();
        let norm = raw.norm();
        let u = quaternion_to_wxyz(&quaternion_from_wxyz(&raw));
        self.x.fixed_rows_mut::<4>(QUATERNION).copy_from(&u);
        if !(norm.is_finite() && norm > 0.0) {
            return;
        }
        let jac = normalisation_jacobian(&u) / norm;
        let rows = jac * self.p.fixed_rows::<4>(QUATERNION);
        let q_block = rows.fixed_columns::<4>(QUATERNION) * jac.transpose();
        self.p.fixed_rows_mut::<4>(QUATERNION).copy_from(&rows);
        self.p
            .fixed_columns_mut::<4>(QUATERNION)
            .copy_from(&rows.transpose());
        self.p
            .fixed_view_mut::<4, 4>(QUATERNION, QUATERNION)
            .copy_from(&((q_block + q_block.transpose()) * 0.5));
    }
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// Column-block width of [`subtract_gram`].
const GRAM_BLOCK: usize = 32;
/// Column-block width of [`solve_right_lower_transpose`].
const SOLVE_BLOCK: usize = 24;

/// `X ← X·L⁻ᵀ` for lower-triangular `L` (only its lower triangle is read), by column blocks
/// `J`: `X_J ← X_J − X_{<J}·L_{J,<J}ᵀ` (one matrix product), then within the block
/// `X_i ← (X_i − Σ_{k<i} L_ik·X_k) / L_ii` (axpys over contiguous columns of `X`).
/// `false` if a diagonal entry is not positive.
fn solve_right_lower_transpose(l: &DMatrix<f64>, x: &mut DMatrix<f64>) -> bool {
    let (n, m) = x.shape();
    let mut j0 = 0;
    while j0 < m {
        let j1 = (j0 + SOLVE_BLOCK).min(m);
        if j0 > 0 {
            let l_block_t = l.view((j0, 0), (j1 - j0, j0)).transpose();
            let (solved, mut block) = x.columns_range_pair_mut(0..j0, j0..j1);
            block.gemm(-1.0, &solved, &l_block_t, 1.0);
        }
        let data = x.as_mut_slice();
        for i in j0..j1 {
            let diag = l[(i, i)];
            if diag.is_nan() || diag <= 0.0 {
                return false;
            }
            let (done, rest) = data.split_at_mut(i * n);
            let column = &mut rest[..n];
            for k in j0..i {
                let factor = l[(i, k)];
                let solved = &done[k * n..(k + 1) * n];
                for (a, b) in column.iter_mut().zip(solved) {
                    *a -= factor * b;
                }
            }
            let inv = 1.0 / diag;
            column.iter_mut().for_each(|a| *a *= inv);
        }
        j0 = j1;
    }
    true
}

/// `P ← P − Bᵀ·B` with `Bᵀ` given (n x m): the lower triangle by column blocks of
/// [`GRAM_BLOCK`] (about half the `n²·m` products of a full product), then mirrored, so `P`
/// stays exactly symmetric.
fn subtract_gram(p: &mut DMatrix<f64>, bt: &DMatrix<f64>) {
    let n = p.nrows();
    let b = bt.transpose();
    let mut j0 = 0;
    while j0 < n {
        let width = GRAM_BLOCK.min(n - j0);
        let rows = n - j0;
        p.view_mut((j0, j0), (rows, width)).gemm(
            -1.0,
            &bt.rows(j0, rows),
            &b.columns(j0, width),
            1.0,
        );
        j0 += width;
    }
    for j in 0..n {
        for i in (j + 1)..n {
            p[(j, i)] = p[(i, j)];
        }
    }
}

#[cfg(test)]
mod tests;
