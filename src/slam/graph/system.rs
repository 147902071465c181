//! A symmetric sparse system `A·x = b` of 3x3 blocks (thesis §5.6: one block per pose), and
//! block Gauss-Seidel relaxation on it: `x_k ← A_kk⁻¹·(b_k − Σ_{l≠k} A_kl·x_l)`.

use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

/// The pattern (pairs `a < b`) and values (`diag[k] = A_kk`, `off[p] = A_ab`, `rhs[k] = b_k`).
#[derive(Debug, Clone, Default)]
pub(crate) struct BlockSystem {
    pub n: usize,
    pub pairs: Vec<(u32, u32)>,
    index: HashMap<(u32, u32), u32>,
    pub diag: Vec<Matrix3<f64>>,
    pub off: Vec<Matrix3<f64>>,
    pub rhs: Vec<Vector3<f64>>,
    adj_ptr: Vec<u32>,
    adj: Vec<(u32, u32)>,
    adj_stale: bool,
    diag_inv: Vec<Matrix3<f64>>,
}

impl BlockSystem {
    pub fn new(n: usize) -> Self {
        let mut s = Self::default();
        s.resize(n);
        s
    }

    /// Grows to `n` blocks (new ones zero).
    pub fn resize(&mut self, n: usize) {
        self.n = n;
        self.diag.resize(n, Matrix3::zeros());
        self.rhs.resize(n, Vector3::zeros());
        self.adj_stale = true;
    }

    /// The index of pair `{a, b}` (`a ≠ b`), added when new.
    pub fn pair(&mut self, a: usize, b: usize) -> u32 {
        let key = (a.min(b) as u32, a.max(b) as u32);
        if let Some(&p) = self.index.get(&key) {
            return p;
        }
        let p = self.pairs.len() as u32;
        self.pairs.push(key);
        self.off.push(Matrix3::zeros());
        self.index.insert(key, p);
        self.adj_stale = true;
        p
    }

    pub fn clear_values(&mut self) {
        self.diag.iter_mut().for_each(|d| *d = Matrix3::zeros());
        self.off.iter_mut().for_each(|d| *d = Matrix3::zeros());
        self.rhs.iter_mut().for_each(|d| *d = Vector3::zeros());
    }

    /// Node `k`'s neighbours as `(other, pair)`.
    pub fn neighbours(&self, k: usize) -> &[(u32, u32)] {
        &self.adj[self.adj_ptr[k] as usize..self.adj_ptr[k + 1] as usize]
    }

    /// Rebuilds the adjacency after pattern changes.
    pub fn refresh_adjacency(&mut self) {
        if !self.adj_stale && self.adj_ptr.len() == self.n + 1 {
            return;
        }
        let mut count = vec![0u32; self.n + 1];
        for &(a, b) in &self.pairs {
            count[a as usize + 1] += 1;
            count[b as usize + 1] += 1;
        }
        for k in 0..self.n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        self.adj = vec![(0, 0); 2 * self.pairs.len()];
        for (p, &(a, b)) in self.pairs.iter().enumerate() {
            self.adj[fill[a as usize] as usize] = (b, p as u32);
            fill[a as usize] += 1;
            self.adj[fill[b as usize] as usize] = (a, p as u32);
            fill[b as usize] += 1;
        }
        self.adj_ptr = count;
        self.adj_stale = false;
    }

    /// `A_kl·v` for a neighbour `l` through pair `p`.
    #[inline]
    pub fn block_mul(&self, k: usize, other: u32, p: u32, v: &Vector3<f64>) -> Vector3<f64> {
        if other as usize > k {
            self.off[p as usize] * v
        } else {
            self.off[p as usize].tr_mul(v)
        }
    }

    /// `y = A·x`.
    pub fn mul(&self, x: &[Vector3<f64>], y: &mut [Vector3<f64>]) {
        for k in 0..self.n {
            let mut s = self.diag[k] * x[k];
            for &(l, p) in self.neighbours(k) {
                s += self.block_mul(k, l, p, &x[l as usize]);
            }
            y[k] = s;
        }
    }

    /// `r = b − A·x`, returned with `‖r‖²`.
    pub fn residual(&self, x: &[Vector3<f64>], r: &mut [Vector3<f64>]) -> f64 {
        self.mul(x, r);
        let mut norm2 = 0.0;
        for (rk, bk) in r.iter_mut().zip(&self.rhs) {
            *rk = bk - *rk;
            norm2 += rk.norm_squared();
        }
        norm2
    }

    /// Caches `A_kk⁻¹` for relaxation (a singular block relaxes to no change).
    pub fn factor_diagonal(&mut self) {
        self.refresh_adjacency();
        self.diag_inv = self
            .diag
            .iter()
            .map(|d| d.try_inverse().unwrap_or_else(Matrix3::zeros))
            .collect();
    }

    /// One block Gauss-Seidel step at node `k`.
    #[inline]
    fn relax_node(&self, k: usize, x: &mut [Vector3<f64>]) {
        let mut s = self.rhs[k];
        for &(l, p) in self.neighbours(k) {
            s -= self.block_mul(k, l, p, &x[l as usize]);
        }
        x[k] = self.diag_inv[k] * s;
    }

    /// A Gauss-Seidel sweep, nodes in increasing (`forward`) or decreasing order; never raises
    /// the energy `½·xᵀ·A·x − bᵀ·x` when `A` is positive definite. Needs [`Self::factor_diagonal`].
    pub fn sweep(&self, x: &mut [Vector3<f64>], forward: bool) {
        if forward {
            (0..self.n).for_each(|k| self.relax_node(k, x));
        } else {
            (0..self.n).rev().for_each(|k| self.relax_node(k, x));
        }
    }

    /// `½·xᵀ·A·x − bᵀ·x`.
    #[cfg(test)]
    pub fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        let mut ax = vec![Vector3::zeros(); self.n];
        self.mul(x, &mut ax);
        (0..self.n)
            .map(|k| 0.5 * x[k].dot(&ax[k]) - self.rhs[k].dot(&x[k]))
            .sum()
    }
}
