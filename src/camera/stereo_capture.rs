//! The pure side of live stereo capture: pairing two cameras' frames by capture time, a
//! side-by-side frame split in two, and packed YUYV 4:2:2 to grey.
//!
//! Pairing: both streams arrive in time order; the oldest frame of each is compared and, if
//! `|t_left − t_right| ≤ max_skew_ns`, the two form a pair stamped with the later time (the
//! moment both exist); otherwise the older one can have no partner any more (every later frame
//! of the other stream is later still) and is dropped and counted.

use crate::time::Timestamp;
use crate::vision::GrayImage;
use std::collections::VecDeque;

/// Frames either side may hold waiting for a partner (a stalled side drops its oldest).
const MAX_WAITING: usize = 8;

/// Pairs two time-ordered streams (see the module doc).
#[derive(Debug)]
pub struct StereoPairer<T> {
    max_skew_ns: i64,
    left: VecDeque<(Timestamp, T)>,
    right: VecDeque<(Timestamp, T)>,
    /// Frames dropped without a partner, per side.
    pub dropped_left: u64,
    pub dropped_right: u64,
}

impl<T> StereoPairer<T> {
    pub fn new(max_skew_ns: i64) -> Self {
        Self {
            max_skew_ns: max_skew_ns.max(0),
            left: VecDeque::new(),
            right: VecDeque::new(),
            dropped_left: 0,
            dropped_right: 0,
        }
    }

    /// A left frame captured at `t`; the pairs it completes, in time order.
    pub fn push_left(&mut self, t: Timestamp, frame: T) -> Vec<(Timestamp, T, T)> {
        enqueue(&mut self.left, &mut self.dropped_left, t, frame);
        self.pair()
    }

    /// A right frame captured at `t`; the pairs it completes, in time order.
    pub fn push_right(&mut self, t: Timestamp, frame: T) -> Vec<(Timestamp, T, T)> {
        enqueue(&mut self.right, &mut self.dropped_right, t, frame);
        self.pair()
    }

    fn pair(&mut self) -> Vec<(Timestamp, T, T)> {
        let mut out = Vec::new();
        while let (Some(l), Some(r)) = (self.left.front(), self.right.front()) {
            let (tl, tr) = (l.0, r.0);
            if (tl.since_ns(tr)).abs() <= self.max_skew_ns {
                let (Some((_, a)), Some((_, b))) = (self.left.pop_front(), self.right.pop_front())
                else {
                    break;
                };
                out.push((tl.max(tr), a, b));
            } else if tl < tr {
                self.left.pop_front();
                self.dropped_left += 1;
            } else {
                self.right.pop_front();
                self.dropped_right += 1;
            }
        }
        out
    }
}

/// Appends a frame to one side's queue; past [`MAX_WAITING`] the oldest goes, counted.
fn enqueue<T>(queue: &mut VecDeque<(Timestamp, T)>, dropped: &mut u64, t: Timestamp, frame: T) {
    queue.push_back((t, frame));
    if queue.len() > MAX_WAITING {
        queue.pop_front();
        *dropped += 1;
    }
}

/// A side-by-side stereo frame (left image in the left half) as two images; `None` for an odd
/// width.
pub fn split_side_by_side(frame: &GrayImage) -> Option<(GrayImage, GrayImage)> {
    if frame.width % 2 != 0 {
        return None;
    }
    let half = (frame.width / 2) as usize;
    let (mut left, mut right) = (
        Vec::with_capacity(half * frame.height as usize),
        Vec::with_capacity(half * frame.height as usize),
    );
    for row in frame.data.chunks_exact(frame.width as usize) {
        left.extend_from_slice(&row[..half]);
        right.extend_from_slice(&row[half..]);
    }
    Some((
        GrayImage::from_vec(half as u32, frame.height, left)?,
        GrayImage::from_vec(half as u32, frame.height, right)?,
    ))
}

/// Packed YUYV 4:2:2 (`Y0 U Y1 V` per two pixels, `bytes_per_line ≥ 2·width`) to its luma;
/// `None` when the buffer is too short.
pub fn yuyv_to_gray(
    bytes: &[u8],
    width: u32,
    height: u32,
    bytes_per_line: usize,
) -> Option<GrayImage> {
    let (w, h) = (width as usize, height as usize);
    let stride = bytes_per_line.max(2 * w);
    if h > 0 && bytes.len() < stride * (h - 1) + 2 * w {
        return None;
    }
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &bytes[y * stride..y * stride + 2 * w];
        data.extend(row.iter().step_by(2));
    }
    GrayImage::from_vec(width, height, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ms(t: i64) -> Timestamp {
        Timestamp::from_ms(t)
    }

    #[test]
    fn frames_pair_within_the_skew_and_the_unmatched_are_counted() {
        let mut p = StereoPairer::new(5_000_000);
        assert!(p.push_left(ms(0), 'a').is_empty());
        // 3 ms apart: a pair, stamped with the later time.
        assert_eq!(p.push_right(ms(3), 'A'), vec![(ms(3), 'a', 'A')]);
        // A right frame with no left partner (the left camera skipped one).
        assert!(p.push_right(ms(33), 'B').is_empty());
        assert!(p.push_right(ms(66), 'C').is_empty());
        assert_eq!(p.push_left(ms(67), 'c'), vec![(ms(67), 'c', 'C')]);
        assert_eq!((p.dropped_left, p.dropped_right), (0, 1));
    }

    #[test]
    fn side_by_side_and_yuyv() {
        let sbs = GrayImage::from_vec(4, 2, vec![1, 2, 3, 4, 5, 6, 7, 8]).expect("image");
        let (l, r) = split_side_by_side(&sbs).expect("even width");
        assert_eq!((l.data, r.data), (vec![1, 2, 5, 6], vec![3, 4, 7, 8]));
        assert!(split_side_by_side(&GrayImage::new(3, 1, 0)).is_none());
        // 2×2 pixels with 2 bytes of padding per line.
        let yuyv = [10, 128, 20, 128, 0, 0, 30, 128, 40, 128];
        let g = yuyv_to_gray(&yuyv, 2, 2, 6).expect("grey");
        assert_eq!(g.data, vec![10, 20, 30, 40]);
        assert!(yuyv_to_gray(&yuyv[..8], 2, 2, 6).is_none());
    }

    proptest! {
        /// Two 30 Hz cameras with jitter, each skipping frames at random: every pair is within
        /// the skew, pairs come in time order, and nothing is both paired and counted.
        #[test]
        fn pairs_are_within_the_skew_and_in_order(
            jitter in proptest::collection::vec((-4i64..4, -4i64..4, 0u8..10, 0u8..10), 1..200)
        ) {
            let mut p = StereoPairer::new(5_000_000);
            let (mut pairs, mut pushed) = (Vec::new(), 0u64);
            for (k, (jl, jr, sl, sr)) in jitter.iter().enumerate() {
                let base = k as i64 * 33;
                if *sl > 0 {
                    pairs.extend(p.push_left(ms(base + jl), (k, base + jl)));
                    pushed += 1;
                }
                if *sr > 0 {
                    pairs.extend(p.push_right(ms(base + jr), (k, base + jr)));
                    pushed += 1;
                }
            }
            for (t, (_, a), (_, b)) in &pairs {
                prop_assert!((a - b).abs() <= 5);
                prop_assert_eq!(t.0, a.max(b) * 1_000_000);
            }
            for w in pairs.windows(2) {
                prop_assert!(w[0].0 < w[1].0);
            }
            let waiting = (p.left.len() + p.right.len()) as u64;
            prop_assert_eq!(2 * pairs.len() as u64 + p.dropped_left + p.dropped_right + waiting, pushed);
        }
    }
}
