//! Gradient maps and keypoint orientation (Lowe 2004 §5).
//!
//! On the Gaussian level `L` of a keypoint, `m = √(Lx² + Ly²)`, `θ = atan2(Ly, Lx)` with
//! central differences `Lx = L(x+1, y) − L(x−1, y)`, `Ly = L(x, y+1) − L(x, y−1)` (image axes:
//! x right, y down; `θ ∈ [0, 2π)`). The orientation histogram has 36 bins of 10°; each sample
//! within `round(4.5·σ)` of the keypoint adds `m·exp(−(dx² + dy²)/(2·(1.5σ)²))` to bin
//! `round(36·θ/2π) mod 36`. The histogram is smoothed by `[1 4 6 4 1]/16` (circular); every
//! local peak `≥ 0.8·max` gives an orientation, its bin refined by the parabola through the
//! peak and its neighbours, `b + ½(h₋ − h₊)/(h₋ − 2h₀ + h₊)`.

use super::pyramid::Plane;
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// Orientation bins (Lowe 2004 §5).
pub(crate) const ORI_BINS: usize = 36;
/// Peaks at or above this fraction of the maximum give orientations.
pub(crate) const ORI_PEAK_RATIO: f32 = 0.8;
/// Window σ in units of the keypoint σ.
const ORI_SIGMA_FACTOR: f32 = 1.5;
/// Window radius in units of the window σ.
const ORI_RADIUS_FACTOR: f32 = 3.0;

/// Magnitude and direction of the gradient of one Gaussian level (zero on the 1-px border).
#[derive(Debug, Clone)]
pub(crate) struct GradientMap {
    pub w: usize,
    pub h: usize,
    pub mag: Vec<f32>,
    pub ori: Vec<f32>,
}

/// `atan2(y, x)` mapped to `[0, 2π)`; the odd polynomial of
/// Abramowitz & Stegun 4.4.49 on `[0, 1]` (|error| ≤ 1e-5 rad) and octant symmetry.
#[inline]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = if ax < ay { (ax, ay) } else { (ay, ax) };
    let a = mn / (mx + f32::MIN_POSITIVE);
    let s = a * a;
    let mut r =
        a * (0.999_866 + s * (-0.330_299_5 + s * (0.180_141 + s * (-0.085_133 + s * 0.020_835_1))));
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        r = TAU - r;
    }
    if r >= TAU {
        0.0
    } else {
        r
    }
}

/// Gradient map of a Gaussian level.
pub(crate) fn gradient_map(p: &Plane) -> GradientMap {
    let (w, h) = (p.w, p.h);
    let mut mag = vec![0.0f32; w * h];
    let mut ori = vec![0.0f32; w * h];
    if w < 3 || h < 3 {
        return GradientMap { w, h, mag, ori };
    }
    for y in 1..h - 1 {
        let (up, row, down) = (p.row(y - 1), p.row(y), p.row(y + 1));
        let m = &mut mag[y * w + 1..(y + 1) * w - 1];
        let o = &mut ori[y * w + 1..(y + 1) * w - 1];
        for x in 0..w - 2 {
            let gx = row[x + 2] - row[x];
            let gy = down[x + 1] - up[x + 1];
            m[x] = (gx * gx + gy * gy).sqrt();
            o[x] = fast_atan2(gy, gx);
        }
    }
    GradientMap { w, h, mag, ori }
}

/// `exp(−(i − f)²/(2σ²))` for `i = −r … r`.
pub(crate) fn gaussian_weights(r: isize, frac: f32, sigma: f32, out: &mut Vec<f32>) {
    let inv = -0.5 / (sigma * sigma);
    out.clear();
    out.extend((-r..=r).map(|i| {
        let d = i as f32 - frac;
        (inv * d * d).exp()
    }));
}

/// Dominant orientations (radians, `[0, 2π)`) of a keypoint at octave position `(x, y)` with
/// octave σ `sigma`, appended to `out`.
pub(crate) fn orientations(g: &GradientMap, x: f32, y: f32, sigma: f32, out: &mut Vec<f32>) {
    let win_sigma = ORI_SIGMA_FACTOR * sigma;
    let r = (ORI_RADIUS_FACTOR * win_sigma).round() as isize;
    let (cx, cy) = (x.round() as isize, y.round() as isize);
    let (mut wx, mut wy) = (Vec::new(), Vec::new());
    gaussian_weights(r, x - cx as f32, win_sigma, &mut wx);
    gaussian_weights(r, y - cy as f32, win_sigma, &mut wy);
    let (w, h) = (g.w as isize, g.h as isize);
    let (x0, x1) = ((cx - r).max(1), (cx + r).min(w - 2));
    let (y0, y1) = ((cy - r).max(1), (cy + r).min(h - 2));
    let mut hist = [0.0f32; ORI_BINS];
    let to_bin = ORI_BINS as f32 / TAU;
    for yy in y0..=y1 {
        let wrow = wy[(yy - cy + r) as usize];
        let base = yy as usize * g.w;
        for xx in x0..=x1 {
            let i = base + xx as usize;
            let b = (g.ori[i] * to_bin + 0.5) as usize;
            let b = if b >= ORI_BINS { b - ORI_BINS } else { b };
            hist[b] += wrow * wx[(xx - cx + r) as usize] * g.mag[i];
        }
    }
    let n = ORI_BINS;
    let smooth: [f32; ORI_BINS] = std::array::from_fn(|i| {
        let at = |d: usize| hist[(i + n - 2 + d) % n];
        (at(0) + at(4)) * (1.0 / 16.0) + (at(1) + at(3)) * (4.0 / 16.0) + at(2) * (6.0 / 16.0)
    });
    let max = smooth.iter().fold(0.0f32, |a, &v| a.max(v));
    if max <= 0.0 {
        return;
    }
    let threshold = ORI_PEAK_RATIO * max;
    for i in 0..n {
        let (l, c, rr) = (smooth[(i + n - 1) % n], smooth[i], smooth[(i + 1) % n]);
        if c > l && c > rr && c >= threshold {
            let denom = l - 2.0 * c + rr;
            let offset = if denom != 0.0 {
                0.5 * (l - rr) / denom
            } else {
                0.0
            };
            let bin = (i as f32 + offset).rem_euclid(n as f32);
            let angle = bin * (TAU / n as f32);
            out.push(if angle >= TAU { 0.0 } else { angle });
        }
    }
}

#[cfg(test)]
mod tests;
