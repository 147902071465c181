//! The 128-d keypoint descriptor (Lowe 2004 §6.1), laid out and quantised as OpenCV.
//!
//! Around a keypoint at octave position `p`, octave σ `σ` and orientation `θ`, a sample at
//! offset `δ = q − p` is rotated into the keypoint frame and measured in histogram cells of
//! width `w = 3σ`: `u = (δx·cosθ + δy·sinθ)/w`, `v = (−δx·sinθ + δy·cosθ)/w`; its cell
//! coordinates are `c = u + d/2 − ½`, `r = v + d/2 − ½` (`d = 4`), its orientation bin
//! `o = (φ − θ)·n/2π` (`n = 8`, `φ` the gradient direction). Samples with `c, r ∈ (−1, d)` add
//! `m·exp(−(u² + v²)/(2·(d/2)²))` (Gaussian of σ = half the descriptor width) to the
//! `d × d × n` histogram by trilinear interpolation in `(r, c, o)`. The vector (index
//! `(r·d + c)·n + o`) is normalised, clamped at 0.2, renormalised and stored as
//! `min(255, round(512·v))`.

use super::orientation::{gaussian_weights, GradientMap};
use std::f32::consts::TAU;

/// Spatial cells per side.
pub(crate) const DESC_WIDTH: usize = 4;
/// Orientation bins per cell.
pub(crate) const DESC_BINS: usize = 8;
/// Descriptor length `d·d·n`.
pub const DESCRIPTOR_LEN: usize = DESC_WIDTH * DESC_WIDTH * DESC_BINS;
/// Cell width in units of the keypoint σ.
const CELL_FACTOR: f32 = 3.0;
/// Clamp of the normalised vector (illumination non-linearity, §6.1).
const CLAMP: f32 = 0.2;
/// Scale of the normalised vector before rounding to `u8`.
const TO_U8: f32 = 512.0;

/// Per-row buffers of [`describe`], kept between calls.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    r: Vec<f32>,
    c: Vec<f32>,
    o: Vec<f32>,
    v: Vec<f32>,
    wx: Vec<f32>,
    wy: Vec<f32>,
}

impl Scratch {
    fn reserve(&mut self, n: usize) {
        for b in [&mut self.r, &mut self.c, &mut self.o, &mut self.v] {
            if b.len() < n {
                b.resize(n, 0.0);
            }
        }
    }
}

/// Descriptor of the keypoint at octave position `(x, y)`, octave σ `sigma`, orientation
/// `angle` (radians, image axes), from the gradients of its Gaussian level.
pub(crate) fn describe(
    g: &GradientMap,
    x: f32,
    y: f32,
    sigma: f32,
    angle: f32,
    scratch: &mut Scratch,
) -> [u8; 128] {
    const D: usize = DESC_WIDTH;
    const N: usize = DESC_BINS;
    const HALF: f32 = 0.5 * (D as f32 + 1.0);
    const SHIFT: f32 = 0.5 * D as f32 + 0.5;
    const TOP: f32 = (D + 1) as f32 - 1e-4;
    const ROW: usize = (D + 2) * (N + 2);
    const LAST: usize = (D + 2) * ROW - ROW - (N + 2) - 2;
    let cell = CELL_FACTOR * sigma;
    let diag = ((g.w * g.w + g.h * g.h) as f32).sqrt();
    let r = (cell * std::f32::consts::SQRT_2 * HALF).round().min(diag) as isize;
    let (cx, cy) = (x.round() as isize, y.round() as isize);
    let weight_sigma = 0.5 * D as f32 * cell;
    scratch.reserve(2 * r as usize + 1);
    let (mut wx, mut wy) = (
        std::mem::take(&mut scratch.wx),
        std::mem::take(&mut scratch.wy),
    );
    gaussian_weights(r, x - cx as f32, weight_sigma, &mut wx);
    gaussian_weights(r, y - cy as f32, weight_sigma, &mut wy);
    let (cos_t, sin_t) = (angle.cos() / cell, angle.sin() / cell);
    let to_bin = N as f32 / TAU;
    let (w, h) = (g.w as isize, g.h as isize);
    // Two histograms for alternate columns: consecutive samples often update the same bins,
    // and one copy would chain their read-modify-writes.
    let mut hists = [[0.0f32; (D + 2) * (D + 2) * (N + 2)]; 2];
    let half = HALF * cell;
    for yy in (cy - r).max(1)..=(cy + r).min(h - 2) {
        let dy = yy as f32 - y;
        // Columns whose rotated position can fall inside |u|, |v| < HALF cells.
        let (mut lo, mut hi) = ((cx - r).max(1) as f32 - x, (cx + r).min(w - 2) as f32 - x);
        let (ca, sa) = (cos_t * cell, sin_t * cell);
        if ca.abs() > 1e-6 {
            let (a, b) = ((-half - dy * sa) / ca, (half - dy * sa) / ca);
            lo = lo.max(a.min(b));
            hi = hi.min(a.max(b));
        }
        if sa.abs() > 1e-6 {
            let (a, b) = ((dy * ca - half) / sa, (dy * ca + half) / sa);
            lo = lo.max(a.min(b));
            hi = hi.min(a.max(b));
        }
        let (x_lo, x_hi) = ((x + lo).ceil() as isize, (x + hi).floor() as isize);
        if x_lo > x_hi {
            continue;
        }
        let wrow = wy[(yy - cy + r) as usize];
        let (i0, n) = (
            yy as usize * g.w + x_lo as usize,
            (x_hi - x_lo + 1) as usize,
        );
        let (ori, mag) = (&g.ori[i0..i0 + n], &g.mag[i0..i0 + n]);
        let wxs = &wx[(x_lo - cx + r) as usize..(x_lo - cx + r) as usize + n];
        // Pass 1, branch-free (vectorises): cell and orientation coordinates, weights. Rows and
        // columns are shifted by one (guard cells) and clamped into [0, D + 1): a sample that
        // rounding puts just outside lands, with its full weight, in a guard cell.
        let (rb, cb) = (&mut scratch.r[..n], &mut scratch.c[..n]);
        let (ob, vv) = (&mut scratch.o[..n], &mut scratch.v[..n]);
        let dx0 = x_lo as f32 - x;
        let (u0, v0) = (dx0 * cos_t + dy * sin_t, -dx0 * sin_t + dy * cos_t);
        for k in 0..n {
            let kf = k as f32;
            let (c_rot, r_rot) = (u0 + kf * cos_t, v0 - kf * sin_t);
            rb[k] = (r_rot + SHIFT).clamp(0.0, TOP);
            cb[k] = (c_rot + SHIFT).clamp(0.0, TOP);
            let o = (ori[k] - angle) * to_bin;
            let o = if o < 0.0 { o + N as f32 } else { o };
            ob[k] = if o >= N as f32 { o - N as f32 } else { o };
            vv[k] = wrow * wxs[k] * mag[k];
        }
        // Pass 2: trilinear scatter, alternating histograms.
        for k in 0..n {
            let (rbin, cbin, obin, v) = (rb[k], cb[k], ob[k], vv[k]);
            // ⌊·⌋ by truncation: all three are ≥ 0.
            let (r1, c1, o0) = (
                rbin as i32 as usize,
                cbin as i32 as usize,
                obin as i32 as usize,
            );
            let fr = rbin - r1 as f32;
            let fc = cbin - c1 as f32;
            let fo = obin - o0 as f32;
            // Never above its bound (the clamps above); the `min` lets the compiler drop
            // the bounds checks below.
            let idx = ((r1 * (D + 2) + c1) * (N + 2) + o0).min(LAST);
            let v1 = v * fr;
            let v0 = v - v1;
            let (v11, v01) = (v1 * fc, v0 * fc);
            let (v10, v00) = (v1 - v11, v0 - v01);
            let hist = &mut hists[k & 1];
            for (off, vv) in [(0, v00), (N + 2, v01), (ROW, v10), (ROW + N + 2, v11)] {
                let q = vv * fo;
                hist[idx + off] += vv - q;
                hist[idx + off + 1] += q;
            }
        }
    }
    (scratch.wx, scratch.wy) = (wx, wy);
    let [mut hist, odd] = hists;
    hist.iter_mut().zip(&odd).for_each(|(a, b)| *a += b);
    finish(&hist)
}

/// Folds the circular orientation bins, normalises, clamps at [`CLAMP`], renormalises and
/// quantises.
fn finish(hist: &[f32; (DESC_WIDTH + 2) * (DESC_WIDTH + 2) * (DESC_BINS + 2)]) -> [u8; 128] {
    const D: usize = DESC_WIDTH;
    const N: usize = DESC_BINS;
    let mut v = [0.0f32; DESCRIPTOR_LEN];
    for r in 0..D {
        for c in 0..D {
            let idx = ((r + 1) * (D + 2) + c + 1) * (N + 2);
            for k in 0..N {
                let wrap = if k < 2 { hist[idx + N + k] } else { 0.0 };
                v[(r * D + c) * N + k] = hist[idx + k] + wrap;
            }
        }
    }
    let norm = v.iter().map(|a| a * a).sum::<f32>().sqrt();
    let limit = CLAMP * norm;
    v.iter_mut().for_each(|a| *a = a.min(limit));
    let norm2 = v.iter().map(|a| a * a).sum::<f32>().sqrt();
    let scale = TO_U8 / norm2.max(f32::EPSILON);
    std::array::from_fn(|k| (v[k] * scale).round().min(255.0) as u8)
}

#[cfg(test)]
mod tests;
