//! The MLR hierarchy (Frese, Larsson, Duckett 2005; thesis §5.6): level `l+1` has half the
//! nodes of level `l`. Fine node `2c` follows coarse node `c`; fine node `2c+1` takes the mean of
//! coarse `c` and `c+1` (linear interpolation along the trajectory). A coarse correction moves a
//! fine node as a rigid motion about the coarse node's pose,
//! `δ_f = Σ_c w_fc·P_fc·δ_c`, `P_fc = [[1, 0, −(z_f − z_c)], [0, 1, x_f − x_c], [0, 0, 1]]`;
//! coarse systems are Galerkin products `A_c = Pᵀ·A·P`. A V-cycle: forward Gauss-Seidel
//! sweeps, restrict the residual `Pᵀ·r`, recurse, interpolate back, backward sweeps; the
//! coarsest level is solved by dense Cholesky.

use super::pose2::Pose2;
use super::system::BlockSystem;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Where a product `P_a,kᵀ·A_ab·P_b,l` lands one level up.
#[derive(Debug, Clone, Copy)]
enum Target {
    Diag(u32),
    Pair(u32),
    PairTransposed(u32),
}

/// The coarse parents of one fine node with their weights (0, 1 or 2 of them).
#[derive(Debug, Clone, Copy, Default)]
struct Parents {
    c: [u32; 2],
    w: [f64; 2],
    count: usize,
}

/// The coarse parents of fine node `f` of `n` (no parents for the gauge at level 0).
fn parents(f: usize, n: usize, gauge: bool) -> Parents {
    let c = (f / 2) as u32;
    if gauge {
        Parents::default()
    } else if f % 2 == 1 && f + 1 < n {
        Parents {
            c: [c, c + 1],
            w: [0.5, 0.5],
            count: 2,
        }
    } else {
        Parents {
            c: [c, 0],
            w: [1.0, 0.0],
            count: 1,
        }
    }
}

#[derive(Debug, Clone, Default)]
struct Link {
    parents: Vec<Parents>,
    /// `w_fc·P_fc` per fine node and parent.
    interp: Vec<[Rigid; 2]>,
    /// Per fine pair `p`: `(p, target, parent of a, parent of b)`, grouped by `p`.
    pair_terms: Vec<(u32, Target, u8, u8)>,
    pairs_done: usize,
    /// Per fine node with two parents: the coarse pair `(c, c+1)`.
    node_pair: Vec<Option<u32>>,
}

#[derive(Debug, Clone, Default)]
pub(crate) struct Hierarchy {
    /// `levels[0]` is the linearised pose graph.
    pub levels: Vec<BlockSystem>,
    links: Vec<Link>,
    x: Vec<Vec<Vector3<f64>>>,
    r: Vec<Vec<Vector3<f64>>>,
    coarsest: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
    coarsest_nodes: usize,
    fixed: usize,
}

/// `w·P_fc` with `P_fc = [[1, 0, a], [0, 1, b], [0, 0, 1]]`, `a = −(z_f − z_c)`, `b = x_f − x_c`.
#[derive(Debug, Clone, Copy, Default)]
struct Rigid {
    a: f64,
    b: f64,
    w: f64,
}

impl Rigid {
    /// The interpolation for fine pose `fine` under coarse pose `coarse`, weight `w`.
    fn new(fine: &Pose2, coarse: &Pose2, w: f64) -> Self {
        Rigid {
            a: -(fine.z - coarse.z),
            b: fine.x - coarse.x,
            w,
        }
    }

    /// `w·P·v`.
    #[inline]
    fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(v.x + self.a * v.z, v.y + self.b * v.z, v.z) * self.w
    }

    /// `w·Pᵀ·v`.
    #[inline]
    fn apply_transpose(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(v.x, v.y, self.a * v.x + self.b * v.y + v.z) * self.w
    }

    /// `(w₁·P₁)ᵀ·M·(w₂·P₂)`.
    #[inline]
    fn sandwich(p1: &Rigid, m: &Matrix3<f64>, p2: &Rigid) -> Matrix3<f64> {
        let mut r = *m;
        for i in 0..3 {
            r[(i, 2)] += p2.a * r[(i, 0)] + p2.b * r[(i, 1)];
        }
        for j in 0..3 {
            r[(2, j)] += p1.a * r[(0, j)] + p1.b * r[(1, j)];
        }
        r * (p1.w * p2.w)
    }
}

impl Hierarchy {
    /// Node `fixed` of level 0 is the gauge.
    pub fn new(fine: BlockSystem, coarsest_nodes: usize, fixed: usize) -> Self {
        let mut h = Hierarchy {
            levels: vec![fine],
            coarsest_nodes: coarsest_nodes.max(1),
            fixed,
            ..Default::default()
        };
        h.sync();
        h
    }

    pub fn coarsest_nodes(&self) -> usize {
        self.coarsest_nodes
    }

    /// Rebuilds the coarse levels for a new coarsest size.
    pub fn set_coarsest_nodes(&mut self, nodes: usize) {
        self.coarsest_nodes = nodes.max(1);
        self.levels.truncate(1);
        self.links.clear();
        self.sync();
    }

    /// Extends the coarse patterns after nodes or pairs were added to level 0.
    pub fn sync(&mut self) {
        let mut l = 0;
        while l < self.levels.len() {
            let n = self.levels[l].n;
            if n <= self.coarsest_nodes {
                self.levels.truncate(l + 1);
                self.links.truncate(l);
                break;
            }
            if l + 1 == self.levels.len() {
                self.levels.push(BlockSystem::new(0));
                self.links.push(Link::default());
            }
            let (fine, coarse) = self.levels.split_at_mut(l + 1);
            let (fine, coarse) = (&fine[l], &mut coarse[0]);
            coarse.resize(n.div_ceil(2));
            let link = &mut self.links[l];
            if link.parents.len() != n {
                link.parents = (0..n)
                    .map(|f| parents(f, n, l == 0 && f == self.fixed))
                    .collect();
                link.interp = vec![[Rigid::default(); 2]; n];
                link.node_pair = link
                    .parents
                    .iter()
                    .map(|p| (p.count == 2).then(|| coarse.pair(p.c[0] as usize, p.c[1] as usize)))
                    .collect();
                link.pair_terms.clear();
                link.pairs_done = 0;
            }
            for (p, &(a, b)) in fine.pairs.iter().enumerate().skip(link.pairs_done) {
                let (pa, pb) = (link.parents[a as usize], link.parents[b as usize]);
                for ka in 0..pa.count {
                    for kb in 0..pb.count {
                        let (ca, cb) = (pa.c[ka], pb.c[kb]);
                        let target = match ca.cmp(&cb) {
                            std::cmp::Ordering::Equal => Target::Diag(ca),
                            std::cmp::Ordering::Less => {
                                Target::Pair(coarse.pair(ca as usize, cb as usize))
                            }
                            std::cmp::Ordering::Greater => {
                                Target::PairTransposed(coarse.pair(ca as usize, cb as usize))
                            }
                        };
                        link.pair_terms.push((p as u32, target, ka as u8, kb as u8));
                    }
                }
            }
            link.pairs_done = fine.pairs.len();
            l += 1;
        }
        self.x = self
            .levels
            .iter()
            .map(|s| vec![Vector3::zeros(); s.n])
            .collect();
        self.r = self.x.clone();
        for s in &mut self.levels {
            s.refresh_adjacency();
        }
    }

    /// Interpolations at the poses `nodes`, coarse Galerkin systems, diagonal factors and the
    /// coarsest Cholesky; level 0 must hold `A` and `b`.
    pub fn prepare(&mut self, nodes: &[Pose2]) {
        // the pose of node k at level l is that of node k·2^l of level 0
        for l in 0..self.levels.len() - 1 {
            let step = 1usize << l;
            let link = &mut self.links[l];
            for (f, (par, ip)) in link.parents.iter().zip(link.interp.iter_mut()).enumerate() {
                for k in 0..par.count {
                    let coarse = &nodes[par.c[k] as usize * 2 * step];
                    ip[k] = Rigid::new(&nodes[f * step], coarse, par.w[k]);
                }
            }
            let (fine, coarse) = self.levels.split_at_mut(l + 1);
            let (fine, coarse) = (&fine[l], &mut coarse[0]);
            coarse.clear_values();
            for (f, d) in fine.diag.iter().enumerate() {
                let (par, ip) = (&link.parents[f], &link.interp[f]);
                for (c, p) in par.c.iter().zip(ip).take(par.count) {
                    coarse.diag[*c as usize] += Rigid::sandwich(p, d, p);
                }
                if let Some(q) = link.node_pair[f] {
                    coarse.off[q as usize] += Rigid::sandwich(&ip[0], d, &ip[1]);
                }
            }
            for &(p, target, ka, kb) in &link.pair_terms {
                let (a, b) = fine.pairs[p as usize];
                let c = Rigid::sandwich(
                    &link.interp[a as usize][ka as usize],
                    &fine.off[p as usize],
                    &link.interp[b as usize][kb as usize],
                );
                match target {
                    Target::Diag(k) => coarse.diag[k as usize] += c + c.transpose(),
                    Target::Pair(q) => coarse.off[q as usize] += c,
                    Target::PairTransposed(q) => coarse.off[q as usize] += c.transpose(),
                }
            }
        }
        for s in &mut self.levels {
            s.factor_diagonal();
        }
        let top = &self.levels[self.levels.len() - 1];
        let mut dense = DMatrix::zeros(3 * top.n, 3 * top.n);
        for k in 0..top.n {
            dense
                .fixed_view_mut::<3, 3>(3 * k, 3 * k)
                .copy_from(&top.diag[k]);
        }
        for (&(a, b), block) in top.pairs.iter().zip(&top.off) {
            let (a, b) = (a as usize, b as usize);
            dense.fixed_view_mut::<3, 3>(3 * a, 3 * b).copy_from(block);
            dense
                .fixed_view_mut::<3, 3>(3 * b, 3 * a)
                .copy_from(&block.transpose());
        }
        self.coarsest = dense.cholesky();
    }

    /// One V-cycle on level `l` from `x[l] = 0` for its `rhs`.
    fn cycle(&mut self, l: usize, pre: usize, post: usize) {
        let last = self.levels.len() - 1;
        let sys = &self.levels[l];
        if l == last {
            match &self.coarsest {
                Some(chol) => {
                    let b = DVector::from_iterator(
                        3 * sys.n,
                        sys.rhs.iter().flat_map(|v| v.iter().copied()),
                    );
                    let y = chol.solve(&b);
                    for (k, x) in self.x[l].iter_mut().enumerate() {
                        *x = Vector3::new(y[3 * k], y[3 * k + 1], y[3 * k + 2]);
                    }
                }
                None => (0..pre + post).for_each(|s| sys.sweep(&mut self.x[l], s % 2 == 0)),
            }
            return;
        }
        for _ in 0..pre {
            sys.sweep(&mut self.x[l], true);
        }
        sys.residual(&self.x[l], &mut self.r[l]);
        let link = &self.links[l];
        {
            let coarse = &mut self.levels[l + 1];
            coarse.rhs.iter_mut().for_each(|v| *v = Vector3::zeros());
            for (f, r) in self.r[l].iter().enumerate() {
                let (par, ip) = (&link.parents[f], &link.interp[f]);
                for (c, p) in par.c.iter().zip(ip).take(par.count) {
                    coarse.rhs[*c as usize] += p.apply_transpose(r);
                }
            }
        }
        self.x[l + 1].iter_mut().for_each(|v| *v = Vector3::zeros());
        self.cycle(l + 1, pre, post);
        let link = &self.links[l];
        let (fine_x, coarse_x) = self.x.split_at_mut(l + 1);
        for (f, x) in fine_x[l].iter_mut().enumerate() {
            let (par, ip) = (&link.parents[f], &link.interp[f]);
            for k in 0..par.count {
                *x += ip[k].apply(&coarse_x[0][par.c[k] as usize]);
            }
        }
        for _ in 0..post {
            self.levels[l].sweep(&mut self.x[l], false);
        }
    }

    /// `A·δ = b` on level 0 by conjugate gradients preconditioned with one V-cycle (symmetric
    /// for `pre = post`), from `δ = 0` until `‖b − A·δ‖ ≤ rtol·‖b‖` or `max_cycles` cycles.
    /// Returns `(δ, cycles)`.
    pub fn solve(
        &mut self,
        pre: usize,
        post: usize,
        rtol: f64,
        max_cycles: usize,
    ) -> (Vec<Vector3<f64>>, usize) {
        let n = self.levels[0].n;
        let b = self.levels[0].rhs.clone();
        let dot = |a: &[Vector3<f64>], c: &[Vector3<f64>]| -> f64 {
            a.iter().zip(c).map(|(u, v)| u.dot(v)).sum()
        };
        let b2 = dot(&b, &b);
        let mut x = vec![Vector3::zeros(); n];
        let mut r = b.clone();
        let mut ap = vec![Vector3::zeros(); n];
        let mut p: Vec<Vector3<f64>> = Vec::new();
        let mut rz_old = 0.0;
        let mut cycles = 0;
        while cycles < max_cycles && dot(&r, &r) > rtol * rtol * b2 {
            self.levels[0].rhs.copy_from_slice(&r);
            self.x[0].iter_mut().for_each(|v| *v = Vector3::zeros());
            self.cycle(0, pre, post);
            cycles += 1;
            let z = &self.x[0];
            let rz = dot(&r, z);
            if p.is_empty() {
                p = z.clone();
            } else {
                let beta = rz / rz_old;
                for (pk, zk) in p.iter_mut().zip(z) {
                    *pk = zk + *pk * beta;
                }
            }
            rz_old = rz;
            self.levels[0].mul(&p, &mut ap);
            let pap = dot(&p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = rz / pap;
            for k in 0..n {
                x[k] += p[k] * alpha;
                r[k] -= ap[k] * alpha;
            }
        }
        self.levels[0].rhs.copy_from_slice(&b);
        (x, cycles)
    }

    /// The same by plain V-cycles (`δ ← δ + V(b − A·δ)`), as in Frese et al.
    #[cfg(test)]
    pub fn solve_vcycles(
        &mut self,
        pre: usize,
        post: usize,
        rtol: f64,
        max_cycles: usize,
    ) -> (Vec<Vector3<f64>>, usize) {
        let n = self.levels[0].n;
        let b = self.levels[0].rhs.clone();
        let b2: f64 = b.iter().map(|v| v.norm_squared()).sum();
        let mut x = vec![Vector3::zeros(); n];
        let mut r = b.clone();
        let mut cycles = 0;
        while cycles < max_cycles {
            self.levels[0].rhs.copy_from_slice(&r);
            self.x[0].iter_mut().for_each(|v| *v = Vector3::zeros());
            self.cycle(0, pre, post);
            cycles += 1;
            for (xk, dk) in x.iter_mut().zip(&self.x[0]) {
                *xk += dk;
            }
            self.levels[0].rhs.copy_from_slice(&b);
            if self.levels[0].residual(&x, &mut r) <= rtol * rtol * b2 {
                break;
            }
        }
        self.levels[0].rhs.copy_from_slice(&b);
        (x, cycles)
    }
}
