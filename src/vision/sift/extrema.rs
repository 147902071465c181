//! Scale-space extrema of the DoG and their refinement (Lowe 2004 §3.1, §4, §4.1).
//!
//! A candidate is a sample of `D` at DoG level `1 … s` greater (or smaller) than or equal to
//! all 26 neighbours in `3 × 3 × 3`, with `|D| > ½·T/s` and at least [`BORDER`] octave pixels
//! from the image edge. It is refined by Newton steps on the quadratic Taylor expansion
//! (eq. 2-3): `x̂ = −(∂²D/∂x²)⁻¹ ∂D/∂x` with `x = (x, y, σ-level)` and central differences;
//! while a component of `x̂` exceeds ½ the sample moves by `round(x̂)` (at most
//! [`MAX_STEPS`] times). It is kept when `|D(x̂)| = |D + ½ ∂Dᵀ/∂x · x̂| ≥ T/s` (OpenCV's
//! scaling of Lowe's 0.03) and the spatial Hessian `H = [Dxx Dxy; Dxy Dyy]` passes the edge
//! test (eq. 4-5) `det H > 0`, `tr(H)²/det(H) < (r + 1)²/r`.

use super::pyramid::{Octave, Plane};

/// Octave pixels kept clear of the image edge (OpenCV's `SIFT_IMG_BORDER`).
pub(crate) const BORDER: usize = 5;
/// Newton steps before a candidate that keeps moving is dropped.
pub(crate) const MAX_STEPS: usize = 5;

/// A refined extremum, in the coordinates of its octave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Extremum {
    /// Index into the octave list.
    pub octave: usize,
    /// Gaussian level `1 … s` whose gradients describe it.
    pub layer: usize,
    /// Refined position in octave pixels.
    pub x: f32,
    pub y: f32,
    /// `σ₀·2^((layer + x̂_σ)/s)` in octave pixels.
    pub sigma_octave: f32,
    /// `|D(x̂)|` on the `[0, 1]` intensity scale.
    pub response: f32,
}

/// Thresholds for [`find`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct ExtremaSpec {
    pub scales_per_octave: usize,
    pub sigma: f32,
    pub contrast_threshold: f32,
    pub edge_threshold: f32,
}

/// `if` forms (not `f32::max`, which handles NaN) so that loops become packed max/min.
#[inline(always)]
fn mx(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
fn mn(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// All refined extrema of all octaves, in octave order then level then raster order.
///
/// Per row, a packed pass keeps the samples that pass `|D| > ½·T/s` and are the maximum (or
/// minimum) of their own `3 × 3`; only those are compared with the 18 samples of the levels
/// above and below.
pub(crate) fn find(octaves: &[Octave], spec: &ExtremaSpec) -> Vec<Extremum> {
    let s = spec.scales_per_octave.max(1);
    let pre = 0.5 * spec.contrast_threshold / s as f32;
    let mut out = Vec::new();
    let (mut vmax, mut vmin, mut flags) = (Vec::new(), Vec::new(), Vec::new());
    for (oi, oct) in octaves.iter().enumerate() {
        let (w, h) = (oct.dog[0].w, oct.dog[0].h);
        if w < 2 * BORDER + 1 || h < 2 * BORDER + 1 {
            continue;
        }
        let n = w - 2 * BORDER;
        for layer in 1..=s {
            let (below, cur, above) = (&oct.dog[layer - 1], &oct.dog[layer], &oct.dog[layer + 1]);
            for y in BORDER..h - BORDER {
                // Columns BORDER − 1 … w − BORDER: the vertical max/min of rows y − 1 … y + 1.
                let (up, row, down) = (cur.row(y - 1), cur.row(y), cur.row(y + 1));
                let span = BORDER - 1..w - BORDER + 1;
                let (up, mid, down) = (&up[span.clone()], &row[span.clone()], &down[span]);
                vmax.clear();
                vmin.clear();
                vmax.extend(
                    up.iter()
                        .zip(mid)
                        .zip(down)
                        .map(|((&a, &b), &c)| mx(mx(a, b), c)),
                );
                vmin.extend(
                    up.iter()
                        .zip(mid)
                        .zip(down)
                        .map(|((&a, &b), &c)| mn(mn(a, b), c)),
                );
                let v = &row[BORDER..w - BORDER];
                let (a0, a1, a2) = (&vmax[..n], &vmax[1..n + 1], &vmax[2..n + 2]);
                let (b0, b1, b2) = (&vmin[..n], &vmin[1..n + 1], &vmin[2..n + 2]);
                flags.resize(n, 0);
                for i in 0..n {
                    let hi = mx(mx(a0[i], a1[i]), a2[i]);
                    let lo = mn(mn(b0[i], b1[i]), b2[i]);
                    let v = v[i];
                    flags[i] = u8::from(((v > pre) & (v >= hi)) | ((v < -pre) & (v <= lo)));
                }
                // Sixteen flags at a time (a packed OR): candidates are a few per cent.
                let hits = flags
                    .chunks(16)
                    .enumerate()
                    .filter(|(_, c)| c.iter().fold(0u8, |a, &f| a | f) != 0);
                let hits = hits.flat_map(|(c, chunk)| {
                    let at = chunk.iter().enumerate().filter(|(_, &f)| f != 0);
                    at.map(move |(i, _)| 16 * c + i)
                });
                for k in hits {
                    let x = BORDER + k;
                    if !beats_neighbours(below, above, x, y, v[k]) {
                        continue;
                    }
                    if let Some(e) = refine(oct, oi, layer, x, y, spec) {
                        out.push(e);
                    }
                }
            }
        }
    }
    out
}

/// `v` is ≥ (for `v > 0`; ≤ for `v < 0`) the 3 × 3 samples around `(x, y)` of both planes.
fn beats_neighbours(below: &Plane, above: &Plane, x: usize, y: usize, v: f32) -> bool {
    let w = below.w;
    let rows = [(y - 1) * w + x - 1, y * w + x - 1, (y + 1) * w + x - 1];
    let planes = [&below.data, &above.data];
    if v > 0.0 {
        planes
            .iter()
            .all(|p| rows.iter().all(|&i| p[i..i + 3].iter().all(|&q| v >= q)))
    } else {
        planes
            .iter()
            .all(|p| rows.iter().all(|&i| p[i..i + 3].iter().all(|&q| v <= q)))
    }
}

/// Gradient `∂D/∂(x, y, σ)` and Hessian at an integer sample (central differences).
fn derivatives(oct: &Octave, layer: usize, x: usize, y: usize) -> ([f64; 3], [[f64; 3]; 3]) {
    let d = |l: usize, dx: isize, dy: isize| {
        f64::from(oct.dog[l].at((x as isize + dx) as usize, (y as isize + dy) as usize))
    };
    let v2 = 2.0 * d(layer, 0, 0);
    let g = [
        0.5 * (d(layer, 1, 0) - d(layer, -1, 0)),
        0.5 * (d(layer, 0, 1) - d(layer, 0, -1)),
        0.5 * (d(layer + 1, 0, 0) - d(layer - 1, 0, 0)),
    ];
    let dxx = d(layer, 1, 0) + d(layer, -1, 0) - v2;
    let dyy = d(layer, 0, 1) + d(layer, 0, -1) - v2;
    let dss = d(layer + 1, 0, 0) + d(layer - 1, 0, 0) - v2;
    let dxy = 0.25 * (d(layer, 1, 1) - d(layer, -1, 1) - d(layer, 1, -1) + d(layer, -1, -1));
    let dxs = 0.25
        * (d(layer + 1, 1, 0) - d(layer + 1, -1, 0) - d(layer - 1, 1, 0) + d(layer - 1, -1, 0));
    let dys = 0.25
        * (d(layer + 1, 0, 1) - d(layer + 1, 0, -1) - d(layer - 1, 0, 1) + d(layer - 1, 0, -1));
    (g, [[dxx, dxy, dxs], [dxy, dyy, dys], [dxs, dys, dss]])
}

/// Solves `H·x = g` by Cramer's rule; `None` when `H` is (numerically) singular.
fn solve3(hm: &[[f64; 3]; 3], g: &[f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let det = det3(hm);
    let scale = hm.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    // Also refuses NaN: only a finite, non-negligible determinant passes.
    if det.is_nan() || det.abs() <= 1e-12 * scale * scale * scale {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = *hm;
        for r in 0..3 {
            m[r][c] = g[r];
        }
        *xc = det3(&m) / det;
    }
    Some(x)
}

/// Newton refinement, contrast and edge tests for the candidate at `(x, y, layer)`.
fn refine(
    oct: &Octave,
    oi: usize,
    mut layer: usize,
    x: usize,
    y: usize,
    spec: &ExtremaSpec,
) -> Option<Extremum> {
    let s = spec.scales_per_octave.max(1);
    let (w, h) = (oct.dog[0].w, oct.dog[0].h);
    let (mut xi, mut yi) = (x as isize, y as isize);
    let mut step = 0;
    let offset = loop {
        let (g, hm) = derivatives(oct, layer, xi as usize, yi as usize);
        let sol = solve3(&hm, &g)?;
        let off = [-sol[0], -sol[1], -sol[2]];
        if off.iter().all(|v| v.abs() < 0.5) {
            break off;
        }
        if off.iter().any(|v| !v.is_finite() || v.abs() > 1e6) {
            return None;
        }
        step += 1;
        if step >= MAX_STEPS {
            return None;
        }
        xi += off[0].round() as isize;
        yi += off[1].round() as isize;
        let li = layer as isize + off[2].round() as isize;
        if li < 1
            || li > s as isize
            || xi < BORDER as isize
            || xi >= (w - BORDER) as isize
            || yi < BORDER as isize
            || yi >= (h - BORDER) as isize
        {
            return None;
        }
        layer = li as usize;
    };
    let (xu, yu) = (xi as usize, yi as usize);
    let (g, hm) = derivatives(oct, layer, xu, yu);
    let value = f64::from(oct.dog[layer].at(xu, yu));
    let contrast = value + 0.5 * (g[0] * offset[0] + g[1] * offset[1] + g[2] * offset[2]);
    if contrast.abs() * (s as f64) < f64::from(spec.contrast_threshold) {
        return None;
    }
    let (dxx, dyy, dxy) = (hm[0][0], hm[1][1], hm[0][1]);
    let (tr, det) = (dxx + dyy, dxx * dyy - dxy * dxy);
    let r = f64::from(spec.edge_threshold);
    if det <= 0.0 || tr * tr * r >= (r + 1.0) * (r + 1.0) * det {
        return None;
    }
    Some(Extremum {
        octave: oi,
        layer,
        x: (xi as f64 + offset[0]) as f32,
        y: (yi as f64 + offset[1]) as f32,
        sigma_octave: spec.sigma * 2f32.powf((layer as f64 + offset[2]) as f32 / s as f32),
        response: contrast.abs() as f32,
    })
}

#[cfg(test)]
mod tests;
