//! Gaussian scale space and difference of Gaussians (Lowe 2004 §3, eq. 1-3).
//!
//! `L(x, y, σ) = G(x, y, σ) ∗ I(x, y)`, `D(x, y, σ) = L(x, y, kσ) − L(x, y, σ)`, `k = 2^(1/s)`.
//! Each octave holds `s + 3` Gaussian levels of total blur `σ₀·k^i` (in octave pixels) and
//! `s + 2` DoG levels. Level `i` is made from level `i − 1` by the incremental blur
//! `σ_i = σ₀·√(k^(2i) − k^(2(i−1)))` (Gaussians compose as `σ² = σ_a² + σ_b²`). The next
//! octave starts from level `s` (blur `2σ₀`) taking every second pixel, so octave pixel
//! `(x, y)` of octave `o` sits at input pixel `(x·2^o, y·2^o)` exactly.
//!
//! Intensities are on `[0, 1]` (grey / 255). Blurs are separable with the kernel truncated at
//! `round(4σ)` and the border reflected without repeating the edge (`…, 2, 1 | 0, 1, 2, …`), as
//! OpenCV's `BORDER_REFLECT_101`.

use crate::vision::GrayImage;

/// A single-channel `f32` image, row-major: `data[y · w + x]`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Plane {
    pub w: usize,
    pub h: usize,
    pub data: Vec<f32>,
}

impl Plane {
    pub fn zeros(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            data: vec![0.0; w * h],
        }
    }

    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.w + x]
    }

    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.w..(y + 1) * self.w]
    }
}

/// One octave: `gauss[i]` has total blur `σ₀·k^i`, `dog[i] = gauss[i + 1] − gauss[i]`.
#[derive(Debug, Clone)]
pub(crate) struct Octave {
    /// `o`: octave pixels are `2^o` input pixels (`−1` for the up-sampled first octave).
    pub index: i32,
    pub gauss: Vec<Plane>,
    pub dog: Vec<Plane>,
}

impl Octave {
    /// Input pixels per octave pixel, `2^o`.
    pub fn step(&self) -> f32 {
        2f32.powi(self.index)
    }
}

/// Pyramid construction parameters, taken from [`super::SiftParams`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct PyramidSpec {
    pub scales_per_octave: usize,
    pub sigma: f32,
    pub assumed_blur: f32,
    pub upsample: bool,
}

/// Half of a normalised Gaussian kernel: `k[0]` centre, `k[i]` at `±i`, radius `round(4σ)`
/// (OpenCV's `f32` kernel size `round(8σ + 1) | 1`),
/// `k[0] + 2·Σ_{i≥1} k[i] = 1`.
pub(crate) fn gaussian_half_kernel(sigma: f32) -> Vec<f32> {
    let radius = (4.0 * sigma).round().max(1.0) as usize;
    let inv = -0.5 / (sigma * sigma);
    let mut k: Vec<f32> = (0..=radius).map(|i| (inv * (i * i) as f32).exp()).collect();
    let sum = k[0] + 2.0 * k[1..].iter().sum::<f32>();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}

/// `BORDER_REFLECT_101` index of `i` for a line of `n` samples (period `2n − 2`).
#[inline]
fn reflect(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * n as isize - 2;
    let m = i.rem_euclid(period);
    (if m >= n as isize { period - m } else { m }) as usize
}

/// Separable Gaussian blur of `src` into `dst` (resized to match): rows into `tmp`, then
/// columns.
pub(crate) fn blur(src: &Plane, sigma: f32, dst: &mut Plane, tmp: &mut Vec<f32>) {
    blur_into(src, sigma, dst, None, tmp);
}

/// [`blur`], also writing `dog = dst − src` row by row while the rows are in cache.
pub(crate) fn blur_and_dog(
    src: &Plane,
    sigma: f32,
    dst: &mut Plane,
    dog: &mut Plane,
    tmp: &mut Vec<f32>,
) {
    blur_into(src, sigma, dst, Some(dog), tmp);
}

/// The row pass goes into a ring of `m = 2r + 1` lines (`tmp`; source row `j` in slot
/// `j mod m`), filled just ahead of the column pass: output row `y` needs rows
/// `reflect(y − r … y + r)`, all within the `m` rows ending at `min(y + r, h − 1)`.
fn blur_into(
    src: &Plane,
    sigma: f32,
    dst: &mut Plane,
    mut dog: Option<&mut Plane>,
    tmp: &mut Vec<f32>,
) {
    let (w, h) = (src.w, src.h);
    let k = gaussian_half_kernel(sigma);
    let r = k.len() - 1;
    let m = 2 * r + 1;
    tmp.clear();
    tmp.resize(m * w, 0.0);
    let mut pad = vec![0.0f32; w + 2 * r];
    let mut out = vec![0.0f32; w];
    dst.w = w;
    dst.h = h;
    dst.data.clear();
    dst.data.reserve(w * h);
    if let Some(d) = dog.as_deref_mut() {
        (d.w, d.h) = (w, h);
        d.data.clear();
        d.data.reserve(w * h);
    }
    let mut filled = 0;
    for y in 0..h {
        while filled <= (y + r).min(h - 1) {
            let row = src.row(filled);
            pad[r..r + w].copy_from_slice(row);
            for p in (0..r).chain(r + w..w + 2 * r) {
                pad[p] = row[reflect(p as isize - r as isize, w)];
            }
            let slot = filled % m;
            taps(
                &k,
                &pad[r..r + w],
                |i| (&pad[r - i..r - i + w], &pad[r + i..r + i + w]),
                &mut tmp[slot * w..(slot + 1) * w],
            );
            filled += 1;
        }
        let ring = &tmp[..];
        let line = |j: usize| &ring[(j % m) * w..(j % m + 1) * w];
        let pair = |i: usize| {
            let (a, b) = (y as isize - i as isize, (y + i) as isize);
            (line(reflect(a, h)), line(reflect(b, h)))
        };
        taps(&k, line(y), pair, &mut out);
        dst.data.extend_from_slice(&out);
        if let Some(d) = dog.as_deref_mut() {
            d.data
                .extend(out.iter().zip(src.row(y)).map(|(&b, &a)| b - a));
        }
    }
}

/// `out = k₀·centre + Σᵢ kᵢ·(aᵢ + bᵢ)` with `(aᵢ, bᵢ) = pair(i)`, element-wise.
#[inline]
fn taps<'a>(
    k: &[f32],
    centre: &[f32],
    pair: impl Fn(usize) -> (&'a [f32], &'a [f32]),
    out: &mut [f32],
) {
    let w = out.len();
    for (o, &c) in out.iter_mut().zip(centre) {
        *o = k[0] * c;
    }
    // Taps four at a time: one load and store of `out` per four pairs of loads.
    let mut i = 1;
    while i + 3 < k.len() {
        let (k1, k2, k3, k4) = (k[i], k[i + 1], k[i + 2], k[i + 3]);
        let ((a1, b1), (a2, b2)) = (pair(i), pair(i + 1));
        let ((a3, b3), (a4, b4)) = (pair(i + 2), pair(i + 3));
        let (a1, b1, a2, b2) = (&a1[..w], &b1[..w], &a2[..w], &b2[..w]);
        let (a3, b3, a4, b4) = (&a3[..w], &b3[..w], &a4[..w], &b4[..w]);
        for x in 0..w {
            out[x] += k1 * (a1[x] + b1[x])
                + k2 * (a2[x] + b2[x])
                + k3 * (a3[x] + b3[x])
                + k4 * (a4[x] + b4[x]);
        }
        i += 4;
    }
    for (j, &kj) in k.iter().enumerate().skip(i) {
        let (a, b) = pair(j);
        for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
            *o += kj * (a + b);
        }
    }
}

/// The input on `[0, 1]`.
pub(crate) fn to_plane(img: &GrayImage) -> Plane {
    Plane {
        w: img.width as usize,
        h: img.height as usize,
        data: img
            .data
            .iter()
            .map(|&v| f32::from(v) * (1.0 / 255.0))
            .collect(),
    }
}

/// Bilinear ×2 up-sampling, `2w × 2h`, with `dst(2x, 2y) = src(x, y)` exactly (odd pixels are
/// midpoints; the last row and column repeat the edge).
pub(crate) fn upsample2(src: &Plane) -> Plane {
    let (w, h) = (src.w, src.h);
    let mut dst = Plane::zeros(2 * w, 2 * h);
    let mut even = vec![0.0f32; 2 * w];
    let mut odd = vec![0.0f32; 2 * w];
    let fill = |row: &[f32], out: &mut [f32]| {
        for x in 0..w {
            let next = row[(x + 1).min(w - 1)];
            out[2 * x] = row[x];
            out[2 * x + 1] = 0.5 * (row[x] + next);
        }
    };
    for y in 0..h {
        fill(src.row(y), &mut even);
        fill(src.row((y + 1).min(h - 1)), &mut odd);
        dst.data[2 * y * 2 * w..(2 * y + 1) * 2 * w].copy_from_slice(&even);
        let mid = &mut dst.data[(2 * y + 1) * 2 * w..(2 * y + 2) * 2 * w];
        for ((m, &a), &b) in mid.iter_mut().zip(&even).zip(&odd) {
            *m = 0.5 * (a + b);
        }
    }
    dst
}

/// Every second pixel: `dst(x, y) = src(2x, 2y)`, `⌊w/2⌋ × ⌊h/2⌋`.
pub(crate) fn downsample2(src: &Plane) -> Plane {
    let (w, h) = (src.w / 2, src.h / 2);
    let mut dst = Plane::zeros(w, h);
    for y in 0..h {
        let row = src.row(2 * y);
        for (x, d) in dst.data[y * w..(y + 1) * w].iter_mut().enumerate() {
            *d = row[2 * x];
        }
    }
    dst
}

/// Number of octaves as OpenCV: `round(log₂ min(w, h)) − 2`, plus one when up-sampling.
pub(crate) fn octave_count(w: usize, h: usize, upsample: bool) -> usize {
    let m = w.min(h).max(1) as f32;
    let n = m.log2().round() as i32 - 2 + i32::from(upsample);
    n.max(1) as usize
}

/// The incremental blurs `σ_i`, `i = 1 … s + 2` (index 0 unused, 0).
pub(crate) fn incremental_sigmas(s: usize, sigma: f32) -> Vec<f32> {
    let k = 2f32.powf(1.0 / s as f32);
    let mut out = vec![0.0f32; s + 3];
    for (i, v) in out.iter_mut().enumerate().skip(1) {
        let prev = sigma * k.powi(i as i32 - 1);
        let total = prev * k;
        *v = (total * total - prev * prev).sqrt();
    }
    out
}

/// Builds all octaves. The input is assumed to carry blur `assumed_blur` (doubled when
/// up-sampled); the first level is blurred by `√max(σ₀² − σ_in², 0.01)` to reach `σ₀`.
pub(crate) fn build(img: &GrayImage, spec: &PyramidSpec) -> Vec<Octave> {
    let s = spec.scales_per_octave.max(1);
    let mut base = to_plane(img);
    let mut in_blur = spec.assumed_blur;
    if spec.upsample {
        base = upsample2(&base);
        in_blur *= 2.0;
    }
    let first = (spec.sigma * spec.sigma - in_blur * in_blur)
        .max(0.01)
        .sqrt();
    let mut tmp = Vec::with_capacity(base.w * base.h);
    let mut level0 = Plane::zeros(0, 0);
    blur(&base, first, &mut level0, &mut tmp);
    let sig = incremental_sigmas(s, spec.sigma);
    let n_oct = octave_count(img.width as usize, img.height as usize, spec.upsample);
    let mut octaves: Vec<Octave> = Vec::with_capacity(n_oct);
    for o in 0..n_oct {
        if o > 0 {
            let prev = &octaves[o - 1].gauss[s];
            if prev.w < 2 || prev.h < 2 {
                break;
            }
            level0 = downsample2(prev);
        }
        let mut gauss = Vec::with_capacity(s + 3);
        gauss.push(std::mem::replace(&mut level0, Plane::zeros(0, 0)));
        let mut dog = Vec::with_capacity(s + 2);
        for &si in &sig[1..] {
            let (mut next, mut d) = (Plane::zeros(0, 0), Plane::zeros(0, 0));
            blur_and_dog(&gauss[gauss.len() - 1], si, &mut next, &mut d, &mut tmp);
            gauss.push(next);
            dog.push(d);
        }
        octaves.push(Octave {
            index: o as i32 - i32::from(spec.upsample),
            gauss,
            dog,
        });
    }
    octaves
}

#[cfg(test)]
mod tests;
