//! Nearest-neighbour descriptor matching with Lowe's ratio test (Lowe 2004 §7.1).
//!
//! Distance `‖a − b‖₂` over the 128 `u8` components, computed exactly in integers as
//! `Σ (aᵢ − bᵢ)²`. A feature of `a` matches its nearest neighbour in `b` when
//! `d₁ < ratio · d₂` (`d₂` the second-nearest distance; `∞` when `b` has one feature).

use super::SiftFeature;

/// `Σ (aᵢ − bᵢ)²` over the 128 components.
#[inline]
pub fn squared_distance(a: &[u8; 128], b: &[u8; 128]) -> u32 {
    // Sixteen independent lanes of i16 differences: packed subtract and multiply-add.
    let mut acc = [0i32; 16];
    for (ca, cb) in a.chunks_exact(16).zip(b.chunks_exact(16)) {
        for i in 0..16 {
            let d = i32::from(i16::from(ca[i]) - i16::from(cb[i]));
            acc[i] += d * d;
        }
    }
    acc.iter().sum::<i32>() as u32
}

/// The two smallest squared distances from `q` to `b` and the index of the smallest.
fn two_nearest(q: &[u8; 128], b: &[SiftFeature]) -> Option<(usize, u32, u32)> {
    let mut best = (usize::MAX, u32::MAX, u32::MAX);
    for (j, f) in b.iter().enumerate() {
        let d = squared_distance(q, &f.descriptor);
        if d < best.1 {
            best = (j, d, best.1);
        } else if d < best.2 {
            best.2 = d;
        }
    }
    (best.0 != usize::MAX).then_some(best)
}

/// For each feature of `a`, its nearest neighbour in `b` if it passes the ratio test:
/// `(index in a, index in b, distance ‖a − b‖₂)`, in the order of `a`. `ratio ≥ 1` keeps
/// every nearest neighbour.
pub fn match_descriptors(
    a: &[SiftFeature],
    b: &[SiftFeature],
    ratio: f32,
) -> Vec<(usize, usize, f32)> {
    let r2 = f64::from(ratio) * f64::from(ratio);
    a.iter()
        .enumerate()
        .filter_map(|(i, fa)| {
            let (j, d1, d2) = two_nearest(&fa.descriptor, b)?;
            let pass = ratio >= 1.0 || d2 == u32::MAX || f64::from(d1) < r2 * f64::from(d2);
            pass.then(|| (i, j, (f64::from(d1)).sqrt() as f32))
        })
        .collect()
}

#[cfg(test)]
mod tests;
