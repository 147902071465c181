//! A whole-route descriptor index for a query without a position (cold start, no receiver):
//! every stored keypoint's descriptor as a 128-bit sketch, `bitᵢ = dᵢ > d̄` (the descriptor's
//! own mean), compared by Hamming distance (two `popcount`s). Each query keypoint votes for
//! the fingerprint of its nearest sketch when that one is clearly nearer than the nearest of
//! any other fingerprint (a ratio test on bit distances); the fingerprints with most votes are
//! the candidates the full descriptors and the geometry then check.
//!
//! Why sketches: an exact nearest neighbour over a 10 km map (~40 000 keypoints) costs
//! ~0.5 G byte operations per query (~0.3 s here); the sketches cost ~7 M popcounts
//! (`benches/relocal.rs`).

use crate::vision::sift::DESCRIPTOR_LEN;

/// `bitᵢ = dᵢ > d̄` over the 128 components.
pub fn sketch(d: &[u8; DESCRIPTOR_LEN]) -> [u64; 2] {
    let mean = d.iter().map(|&v| u32::from(v)).sum::<u32>() / DESCRIPTOR_LEN as u32;
    let mut s = [0u64; 2];
    for (i, &v) in d.iter().enumerate() {
        if u32::from(v) > mean {
            s[i / 64] |= 1 << (i % 64);
        }
    }
    s
}

fn hamming(a: &[u64; 2], b: &[u64; 2]) -> u32 {
    (a[0] ^ b[0]).count_ones() + (a[1] ^ b[1]).count_ones()
}

/// The sketches of every stored keypoint and the fingerprint each belongs to.
#[derive(Debug, Clone, Default)]
pub struct SketchIndex {
    sketches: Vec<[u64; 2]>,
    print_of: Vec<u32>,
    prints: usize,
}

impl SketchIndex {
    /// The index of fingerprints given as their descriptors, in fingerprint order.
    pub fn new<'a>(prints: impl IntoIterator<Item = &'a [[u8; DESCRIPTOR_LEN]]>) -> Self {
        let mut index = Self::default();
        for (p, descriptors) in prints.into_iter().enumerate() {
            for d in descriptors {
                index.sketches.push(sketch(d));
                index.print_of.push(p as u32);
            }
            index.prints = p + 1;
        }
        index
    }

    pub fn len(&self) -> usize {
        self.sketches.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sketches.is_empty()
    }

    /// Up to `k` fingerprints with the most votes (at least `min_votes`), most first: a query
    /// keypoint votes when its nearest sketch is within `max_bits` and nearer than
    /// `ratio` × the nearest sketch of another fingerprint.
    pub fn candidates(
        &self,
        query: &[[u8; DESCRIPTOR_LEN]],
        k: usize,
        max_bits: u32,
        ratio: f64,
        min_votes: u32,
    ) -> Vec<(usize, u32)> {
        let mut votes = vec![0u32; self.prints];
        for q in query {
            let s = sketch(q);
            // Nearest overall, and nearest in another fingerprint than that one.
            let (mut best, mut best_print, mut other) = (u32::MAX, u32::MAX, u32::MAX);
            for (x, &p) in self.sketches.iter().zip(&self.print_of) {
                let d = hamming(&s, x);
                if d < best {
                    if p != best_print {
                        other = best;
                    }
                    best = d;
                    best_print = p;
                } else if d < other && p != best_print {
                    other = d;
                }
            }
            if best <= max_bits && f64::from(best) < ratio * f64::from(other) {
                votes[best_print as usize] += 1;
            }
        }
        let mut ranked: Vec<(usize, u32)> = votes
            .into_iter()
            .enumerate()
            .filter(|&(_, v)| v >= min_votes)
            .collect();
        ranked.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        ranked.truncate(k);
        ranked
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn random_descriptor(rng: &mut SplitMix64) -> [u8; DESCRIPTOR_LEN] {
        let mut d = [0u8; DESCRIPTOR_LEN];
        for v in &mut d {
            *v = (rng.uniform() * 120.0) as u8;
        }
        d
    }

    #[test]
    fn a_noisy_copy_of_a_fingerprint_votes_for_it() {
        let mut rng = SplitMix64::new(5, 1);
        let prints: Vec<Vec<[u8; DESCRIPTOR_LEN]>> = (0..50)
            .map(|_| (0..80).map(|_| random_descriptor(&mut rng)).collect())
            .collect();
        let index = SketchIndex::new(prints.iter().map(Vec::as_slice));
        assert_eq!(index.len(), 50 * 80);
        // Print 17 seen again: half its keypoints, each component moved by up to ±8.
        let query: Vec<[u8; DESCRIPTOR_LEN]> = prints[17]
            .iter()
            .step_by(2)
            .map(|d| {
                let mut q = *d;
                for v in &mut q {
                    let n = (rng.uniform() * 17.0) as i32 - 8;
                    *v = (i32::from(*v) + n).clamp(0, 255) as u8;
                }
                q
            })
            .collect();
        let c = index.candidates(&query, 3, 40, 0.8, 3);
        assert_eq!(c[0].0, 17, "{c:?}");
        assert!(c[0].1 >= 20, "{c:?}");
        // Descriptors of no stored place get few votes anywhere.
        let strangers: Vec<[u8; DESCRIPTOR_LEN]> =
            (0..40).map(|_| random_descriptor(&mut rng)).collect();
        let c = index.candidates(&strangers, 3, 40, 0.8, 3);
        assert!(c.iter().all(|&(_, v)| v < 6), "{c:?}");
    }
}
