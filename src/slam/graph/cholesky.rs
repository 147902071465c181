//! Sparse block Cholesky `P·A·Pᵀ = L·Lᵀ` of a [`BlockSystem`] (3x3 blocks), with a
//! minimum-degree ordering `P` on the block graph, an elimination-tree symbolic phase and an
//! up-looking numeric phase (row `k`: `L_kjᵀ = L_jj⁻¹·(A_jk − Σ_{i<j} L_ji·L_kiᵀ)`,
//! `L_kk = chol(A_kk − Σ_j L_kj·L_kjᵀ)`).

use super::system::BlockSystem;
use nalgebra::{Matrix3, Vector3};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The ordering and the pattern of `L`; valid as long as the system's pattern is unchanged.
#[derive(Debug, Clone)]
pub(crate) struct Symbolic {
    n: usize,
    /// new → old.
    perm: Vec<u32>,
    /// Column `k` of the permuted upper triangle: `(row < k, pair, transposed)`.
    a_ptr: Vec<u32>,
    a_ent: Vec<(u32, u32, bool)>,
    /// Strict lower `L` by columns (rows increasing).
    col_ptr: Vec<u32>,
    rows: Vec<u32>,
    /// The same by rows (columns increasing), each with its position in the column storage.
    row_ptr: Vec<u32>,
    row_cols: Vec<(u32, u32)>,
}

/// The numeric factor: `L_kk⁻¹` and the strict lower blocks.
#[derive(Debug, Clone)]
pub(crate) struct Factor {
    l_diag_inv: Vec<Matrix3<f64>>,
    l: Vec<Matrix3<f64>>,
}

/// Minimum-degree elimination order (new → old) on the graph of `pairs`.
pub(crate) fn minimum_degree(n: usize, pairs: &[(u32, u32)]) -> Vec<u32> {
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for &(a, b) in pairs {
        adj[a as usize].push(b);
        adj[b as usize].push(a);
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    let mut heap: BinaryHeap<Reverse<(u32, u32)>> = (0..n)
        .map(|v| Reverse((adj[v].len() as u32, v as u32)))
        .collect();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut merged = Vec::new();
    while let Some(Reverse((d, v))) = heap.pop() {
        let v = v as usize;
        if done[v] || d as usize != adj[v].len() {
            continue;
        }
        done[v] = true;
        order.push(v as u32);
        let nb = std::mem::take(&mut adj[v]);
        for &u in &nb {
            let au = &adj[u as usize];
            merged.clear();
            let (mut p, mut q) = (0, 0);
            while p < au.len() || q < nb.len() {
                let next = match (au.get(p), nb.get(q)) {
                    (Some(&x), Some(&y)) if x == y => {
                        p += 1;
                        q += 1;
                        x
                    }
                    (Some(&x), Some(&y)) if x < y => {
                        p += 1;
                        x
                    }
                    (Some(&x), None) => {
                        p += 1;
                        x
                    }
                    (_, Some(&y)) => {
                        q += 1;
                        y
                    }
                    (None, None) => break,
                };
                if next != u && next as usize != v {
                    merged.push(next);
                }
            }
            std::mem::swap(&mut adj[u as usize], &mut merged);
            heap.push(Reverse((adj[u as usize].len() as u32, u)));
        }
    }
    order
}

impl Symbolic {
    /// Orders and analyses the pattern of `sys`.
    pub fn analyse(sys: &BlockSystem) -> Self {
        let n = sys.n;
        let perm = minimum_degree(n, &sys.pairs);
        let mut iperm = vec![0u32; n];
        for (new, &old) in perm.iter().enumerate() {
            iperm[old as usize] = new as u32;
        }
        let mut cols: Vec<Vec<(u32, u32, bool)>> = vec![Vec::new(); n];
        for (p, &(a, b)) in sys.pairs.iter().enumerate() {
            let (ra, rb) = (iperm[a as usize], iperm[b as usize]);
            if ra < rb {
                cols[rb as usize].push((ra, p as u32, false));
            } else {
                cols[ra as usize].push((rb, p as u32, true));
            }
        }
        let mut a_ptr = vec![0u32];
        let mut a_ent = Vec::with_capacity(sys.pairs.len());
        for c in &cols {
            a_ent.extend_from_slice(c);
            a_ptr.push(a_ent.len() as u32);
        }
        // elimination tree (Liu), with path compression
        const NONE: u32 = u32::MAX;
        let mut parent = vec![NONE; n];
        let mut ancestor = vec![NONE; n];
        for (k, col) in cols.iter().enumerate() {
            for &(r, _, _) in col {
                let mut i = r;
                while i != NONE && (i as usize) < k {
                    let next = ancestor[i as usize];
                    ancestor[i as usize] = k as u32;
                    if next == NONE {
                        parent[i as usize] = k as u32;
                    }
                    i = next;
                }
            }
        }
        // row patterns: the union of the tree paths from A's rows up to k
        let mut mark = vec![NONE; n];
        let mut row_ptr = vec![0u32];
        let mut row_cols_only: Vec<u32> = Vec::new();
        let mut col_count = vec![0u32; n];
        for k in 0..n {
            mark[k] = k as u32;
            let start = row_cols_only.len();
            for &(r, _, _) in &cols[k] {
                let mut i = r;
                while mark[i as usize] != k as u32 {
                    mark[i as usize] = k as u32;
                    row_cols_only.push(i);
                    col_count[i as usize] += 1;
                    i = parent[i as usize];
                }
            }
            row_cols_only[start..].sort_unstable();
            row_ptr.push(row_cols_only.len() as u32);
        }
        let mut col_ptr = vec![0u32; n + 1];
        for j in 0..n {
            col_ptr[j + 1] = col_ptr[j] + col_count[j];
        }
        let mut fill = col_ptr.clone();
        let mut rows = vec![0u32; row_cols_only.len()];
        let mut row_cols = Vec::with_capacity(row_cols_only.len());
        for k in 0..n {
            for &j in &row_cols_only[row_ptr[k] as usize..row_ptr[k + 1] as usize] {
                let pos = fill[j as usize];
                rows[pos as usize] = k as u32;
                fill[j as usize] += 1;
                row_cols.push((j, pos));
            }
        }
        Self {
            n,
            perm,
            a_ptr,
            a_ent,
            col_ptr,
            rows,
            row_ptr,
            row_cols,
        }
    }

    /// Strict lower blocks of `L`.
    #[cfg(test)]
    pub fn fill(&self) -> usize {
        self.rows.len()
    }

    /// `L` for `sys`'s values; `Err(node)` (old index) when `A` is not positive definite there.
    pub fn factor(&self, sys: &BlockSystem) -> Result<Factor, usize> {
        let n = self.n;
        let mut x: Vec<Matrix3<f64>> = vec![Matrix3::zeros(); n];
        let mut l: Vec<Matrix3<f64>> = vec![Matrix3::zeros(); self.rows.len()];
        let mut l_diag_inv: Vec<Matrix3<f64>> = vec![Matrix3::zeros(); n];
        for k in 0..n {
            for &(r, p, tr) in &self.a_ent[self.a_ptr[k] as usize..self.a_ptr[k + 1] as usize] {
                let block = sys.off[p as usize];
                x[r as usize] = if tr { block.transpose() } else { block };
            }
            let mut d = sys.diag[self.perm[k] as usize];
            for &(j, pos) in &self.row_cols[self.row_ptr[k] as usize..self.row_ptr[k + 1] as usize]
            {
                let j = j as usize;
                let w: Matrix3<f64> = l_diag_inv[j] * x[j];
                x[j] = Matrix3::zeros();
                for q in self.col_ptr[j]..pos {
                    let i = self.rows[q as usize] as usize;
                    x[i] -= l[q as usize] * w;
                }
                l[pos as usize] = w.transpose();
                d -= w.transpose() * w;
            }
            let chol = d
                .cholesky()
                .ok_or(self.perm[k] as usize)?
                .l()
                .solve_lower_triangular(&Matrix3::identity())
                .ok_or(self.perm[k] as usize)?;
            l_diag_inv[k] = chol;
        }
        Ok(Factor { l_diag_inv, l })
    }

    /// `x = A⁻¹·b` from the factor.
    pub fn solve(&self, f: &Factor, b: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let n = self.n;
        let mut y: Vec<Vector3<f64>> = self.perm.iter().map(|&o| b[o as usize]).collect();
        for j in 0..n {
            y[j] = f.l_diag_inv[j] * y[j];
            let yj = y[j];
            for q in self.col_ptr[j]..self.col_ptr[j + 1] {
                y[self.rows[q as usize] as usize] -= f.l[q as usize] * yj;
            }
        }
        for j in (0..n).rev() {
            let mut s = y[j];
            for q in self.col_ptr[j]..self.col_ptr[j + 1] {
                s -= f.l[q as usize].transpose() * y[self.rows[q as usize] as usize];
            }
            y[j] = f.l_diag_inv[j].transpose() * s;
        }
        let mut x = vec![Vector3::zeros(); n];
        for (k, &o) in self.perm.iter().enumerate() {
            x[o as usize] = y[k];
        }
        x
    }
}

#[cfg(test)]
mod tests;
