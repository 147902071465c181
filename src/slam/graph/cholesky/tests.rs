use super::*;
use crate::rng::SplitMix64;
use nalgebra::{DMatrix, DVector};

/// A random SPD block system on a random sparse pattern, and its dense copy.
fn random_system(seed: u64, n: usize, extra: usize) -> (BlockSystem, DMatrix<f64>) {
    let mut rng = SplitMix64::new(seed, 3);
    let mut sys = BlockSystem::new(n);
    let mut dense = DMatrix::zeros(3 * n, 3 * n);
    let add = |sys: &mut BlockSystem, a: usize, b: usize, rng: &mut SplitMix64| {
        // a residual x_b − M·x_a: A += [Mᵀ M, −Mᵀ; −M, I]
        let m = Matrix3::from_fn(|_, _| rng.range(-1.0, 1.0));
        let p = sys.pair(a, b);
        let (lo, _) = sys.pairs[p as usize];
        sys.diag[a] += m.transpose() * m;
        sys.diag[b] += Matrix3::identity();
        let ab = -m.transpose();
        sys.off[p as usize] += if lo as usize == a { ab } else { ab.transpose() };
        let mut blk = DMatrix::zeros(3 * n, 3 * n);
        blk.view_mut((3 * a, 3 * a), (3, 3))
            .copy_from(&(m.transpose() * m));
        blk.view_mut((3 * b, 3 * b), (3, 3))
            .copy_from(&Matrix3::identity());
        blk.view_mut((3 * a, 3 * b), (3, 3)).copy_from(&ab);
        blk.view_mut((3 * b, 3 * a), (3, 3))
            .copy_from(&ab.transpose());
        blk
    };
    for k in 1..n {
        dense += add(&mut sys, k - 1, k, &mut rng);
    }
    for _ in 0..extra {
        let a = (rng.next_u64() % n as u64) as usize;
        let b = (rng.next_u64() % n as u64) as usize;
        if a != b {
            dense += add(&mut sys, a, b, &mut rng);
        }
    }
    for k in 0..n {
        sys.diag[k] += Matrix3::identity() * 0.1;
        sys.rhs[k] = Vector3::new(rng.normal(), rng.normal(), rng.normal());
    }
    dense += DMatrix::identity(3 * n, 3 * n) * 0.1;
    (sys, dense)
}

#[test]
fn sparse_solve_matches_dense_lu() {
    for (seed, n, extra) in [(1, 2, 0), (2, 10, 5), (3, 60, 80), (4, 200, 50)] {
        let (sys, dense) = random_system(seed, n, extra);
        let symbolic = Symbolic::analyse(&sys);
        let factor = symbolic.factor(&sys).expect("SPD");
        let x = symbolic.solve(&factor, &sys.rhs);
        let b = DVector::from_iterator(3 * n, sys.rhs.iter().flat_map(|v| v.iter().copied()));
        let reference = dense.lu().solve(&b).expect("regular");
        let err = (0..3 * n)
            .map(|k| (x[k / 3][k % 3] - reference[k]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-8 * (1.0 + reference.amax()), "n {n}: {err}");
        assert!(symbolic.fill() >= sys.pairs.len());
    }
}

#[test]
fn indefinite_system_is_reported_not_solved() {
    let (mut sys, _) = random_system(5, 20, 10);
    sys.diag[7] = -Matrix3::identity() * 100.0;
    assert!(Symbolic::analyse(&sys).factor(&sys).is_err());
}

#[test]
fn minimum_degree_is_a_permutation_and_keeps_a_chain_fill_free() {
    let pairs: Vec<(u32, u32)> = (1..50u32).map(|k| (k - 1, k)).collect();
    let mut order = minimum_degree(50, &pairs);
    let mut sys = BlockSystem::new(50);
    for &(a, b) in &pairs {
        sys.pair(a as usize, b as usize);
    }
    assert_eq!(
        Symbolic::analyse(&sys).fill(),
        49,
        "a chain eliminated from its ends has no fill"
    );
    order.sort_unstable();
    assert_eq!(order, (0..50).collect::<Vec<u32>>());
}
