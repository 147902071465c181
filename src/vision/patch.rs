//! Landmark patches and the normalised sum of squared differences (thesis §4.8.3, eq. 4.57)
//! between a stored patch and a candidate image window. The searches over 3σ ellipses and
//! candidate lists are in [`super::search`] (re-exported here).
//!
//! With `ẑ = (g − ḡ)/σ` (population σ, so `Σẑ² = N`), eq. 4.57 is
//! `C = Σ(ẑ₁ − ẑ₀)²/N = 2(1 − ρ)`, `ρ` the correlation coefficient: 0 for patches equal up to
//! gain and offset, 2 for uncorrelated, 4 for anti-correlated. The matcher uses the `2(1 − ρ)`
//! form: the template's `ẑ₀` is quantised once to `i16` weights `w = round(s·ẑ₀)`, and a
//! candidate `b` needs only the exact integer sums `Σb`, `Σb²`, `Σw·b`:
//! `ρ = (Σw·b − Σw·Σb/N) / (s·√(N·Σb² − (Σb)²))`. The sums are taken in one vectorisable pass
//! (rows padded to a multiple of 8 with zero weights), or, in an ellipse search, `Σb` and `Σb²`
//! come from integral images of the search area and each candidate costs one dot product.
//! Candidate or template with `σ ≤` [`FLAT_SIGMA`] scores [`NSSD_WORST`].
//!
//! Pixel `(x, y)` of the image is at integer coordinates; a patch of odd size `B` centred on
//! `(x, y)` covers `[x − B/2, x + B/2] × [y − B/2, y + B/2]`.

pub use super::search::{
    search_ellipse, search_points, Match, PixelBox, SearchError, SearchRegion, SearchResult,
};
use super::GrayImage;

/// Largest supported patch side.
pub const MAX_PATCH_SIZE: u32 = 63;
/// The NSSD of anti-correlated patches, also given to flat patches (never a match).
pub const NSSD_WORST: f32 = 4.0;
/// Grey-level standard deviation at or below which a patch is flat.
pub const FLAT_SIGMA: f32 = 1e-3;

const LANES: usize = 8;

/// Patch construction errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatchError {
    #[error("patch size {size} is not odd in [1, {MAX_PATCH_SIZE}]")]
    InvalidSize { size: u32 },
    #[error("a {size}x{size} patch needs {expected} pixels, got {got}")]
    PixelCount {
        size: u32,
        expected: usize,
        got: usize,
    },
    #[error("patch pixel {index} is not finite")]
    NonFinite { index: usize },
}

/// A square grey-level patch, row-major, with its mean, standard deviation and the quantised
/// normalised weights used by the matcher (computed once, at construction).
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    size: u32,
    pixels: Vec<f32>,
    mean: f32,
    sigma: f32,
    /// Row stride of `weights`: `size` rounded up to [`LANES`].
    stride: usize,
    /// `round(s·ẑ)` row-major with `stride`, zero in the padding; all zero if flat.
    weights: Vec<i16>,
    /// One row: `−1` (all bits) for the `size` real columns, 0 in the padding.
    mask: Vec<i16>,
    /// `s`, and `Σw` (the rounded weights do not sum to exactly zero).
    weight_scale: f64,
    weight_sum: i64,
}

impl Patch {
    /// A patch from `size²` row-major grey levels.
    pub fn from_pixels(size: u32, pixels: Vec<f32>) -> Result<Self, PatchError> {
        if size % 2 == 0 || size > MAX_PATCH_SIZE {
            return Err(PatchError::InvalidSize { size });
        }
        let n = (size * size) as usize;
        if pixels.len() != n {
            return Err(PatchError::PixelCount {
                size,
                expected: n,
                got: pixels.len(),
            });
        }
        if let Some(index) = pixels.iter().position(|p| !p.is_finite()) {
            return Err(PatchError::NonFinite { index });
        }
        let (mean, sigma) = mean_sigma(&pixels);
        let s = size as usize;
        let stride = s.div_ceil(LANES) * LANES;
        let mut weights = vec![0i16; stride * s];
        let mut mask = vec![0i16; stride];
        mask[..s].fill(-1);
        let mut weight_scale = 1.0;
        if sigma > f64::from(FLAT_SIGMA) {
            let z = |p: f32| (f64::from(p) - mean) / sigma;
            let z_max = pixels.iter().map(|&p| z(p).abs()).fold(0.0, f64::max);
            let z_abs_sum: f64 = pixels.iter().map(|&p| z(p).abs()).sum();
            // `|w| ≤ i16::MAX`, and `255·Σ|w| < i32::MAX` so no partial sum of w·b overflows.
            let budget = f64::from(i32::MAX) / 255.0 - n as f64;
            weight_scale = (f64::from(i16::MAX) / z_max).min(budget / z_abs_sum);
            for (k, &p) in pixels.iter().enumerate() {
                weights[(k / s) * stride + k % s] = round_to_i32(z(p) * weight_scale) as i16;
            }
        }
        let weight_sum = weights.iter().map(|&w| i64::from(w)).sum();
        Ok(Self {
            size,
            pixels,
            mean: mean as f32,
            sigma: sigma as f32,
            stride,
            weights,
            mask,
            weight_scale,
            weight_sum,
        })
    }

    /// The `size × size` patch of `img` centred on `(centre_x, centre_y)`; `None` if `size` is
    /// invalid or the patch does not fit in the image.
    pub fn extract(img: &GrayImage, centre_x: i32, centre_y: i32, size: u32) -> Option<Self> {
        let (x0, y0) = window_origin(img, centre_x, centre_y, size)?;
        let w = img.width as usize;
        let s = size as usize;
        let mut pixels = Vec::with_capacity(s * s);
        for y in y0..y0 + s {
            pixels.extend(
                img.data[y * w + x0..y * w + x0 + s]
                    .iter()
                    .map(|&p| f32::from(p)),
            );
        }
        Self::from_pixels(size, pixels).ok()
    }

    /// Side, pixels.
    pub fn size(&self) -> u32 {
        self.size
    }

    /// Row-major grey levels.
    pub fn pixels(&self) -> &[f32] {
        &self.pixels
    }

    /// Grey level at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> Option<f32> {
        (x < self.size && y < self.size).then(|| self.pixels[(y * self.size + x) as usize])
    }

    /// Mean grey level `ḡ`.
    pub fn mean(&self) -> f32 {
        self.mean
    }

    /// Population standard deviation `σ = √(Σ(g − ḡ)²/N)`.
    pub fn std_dev(&self) -> f32 {
        self.sigma
    }

    /// `σ ≥ min_std` (and not flat): enough texture to be matched.
    pub fn is_textured(&self, min_std: f32) -> bool {
        self.sigma > FLAT_SIGMA && self.sigma >= min_std
    }

    /// NSSD (eq. 4.57) of this template against the image window centred on
    /// `(centre_x, centre_y)`; `None` if the window does not fit in the image.
    pub fn score_at(&self, img: &GrayImage, centre_x: i32, centre_y: i32) -> Option<f32> {
        let (x0, y0) = window_origin(img, centre_x, centre_y, self.size)?;
        Some(self.score_window(img, x0, y0))
    }

    /// `2(1 − ρ)` from one pass of `Σb`, `Σb²`, `Σw·b` over the window with top-left `(x0, y0)`.
    fn score_window(&self, img: &GrayImage, x0: usize, y0: usize) -> f32 {
        if self.sigma <= FLAT_SIGMA {
            return NSSD_WORST;
        }
        let (w, s) = (img.width as usize, self.size as usize);
        let (mut sum_b, mut sum_bb, mut sum_wb) = (0i64, 0i64, 0i64);
        // The fast path reads `stride` pixels per row (the padding has zero weight and mask).
        if (y0 + s - 1) * w + x0 + self.stride <= img.data.len() {
            let mut lanes = [[0i32; LANES]; 3];
            for r in 0..s {
                let row = &img.data[(y0 + r) * w + x0..][..self.stride];
                let weights = &self.weights[r * self.stride..][..self.stride];
                let chunks = row.chunks_exact(LANES).zip(weights.chunks_exact(LANES));
                for ((b8, w8), m8) in chunks.zip(self.mask.chunks_exact(LANES)) {
                    for k in 0..LANES {
                        let b = i16::from(b8[k]);
                        let mb = i32::from(b & m8[k]);
                        lanes[0][k] += mb;
                        lanes[1][k] += mb * mb;
                        lanes[2][k] += i32::from(w8[k]) * i32::from(b);
                    }
                }
            }
            let total = |l: &[i32; LANES]| l.iter().map(|&v| i64::from(v)).sum::<i64>();
            (sum_b, sum_bb, sum_wb) = (total(&lanes[0]), total(&lanes[1]), total(&lanes[2]));
        } else {
            for r in 0..s {
                let row = &img.data[(y0 + r) * w + x0..][..s];
                for (&b, &wt) in row.iter().zip(&self.weights[r * self.stride..]) {
                    let b = i64::from(b);
                    sum_b += b;
                    sum_bb += b * b;
                    sum_wb += i64::from(wt) * b;
                }
            }
        }
        self.score_from_sums(sum_b, sum_bb, sum_wb)
    }

    /// `2(1 − ρ)`, `ρ = (Σw·b − Σw·Σb/N) / (s·√(N·Σb² − (Σb)²))`, clamped to `[0, 4]`;
    /// [`NSSD_WORST`] if the template or the candidate is flat.
    pub(super) fn score_from_sums(&self, sum_b: i64, sum_bb: i64, sum_wb: i64) -> f32 {
        let n = i64::from(self.size * self.size);
        let var_num = n * sum_bb - sum_b * sum_b; // N²·σ_b², exact
        if self.sigma <= FLAT_SIGMA || (var_num as f64).sqrt() <= f64::from(FLAT_SIGMA) * n as f64 {
            return NSSD_WORST;
        }
        let cov = sum_wb as f64 - self.weight_sum as f64 * sum_b as f64 / n as f64;
        let rho = cov / (self.weight_scale * (var_num as f64).sqrt());
        (2.0 * (1.0 - rho)).clamp(0.0, f64::from(NSSD_WORST)) as f32
    }

    /// `Σw·b` over the window with top-left `(x0, y0)` (which must fit in `img`): rows of a
    /// fixed padded width for strides up to 32 (unrolled and vectorised), else chunks of 8; the
    /// exact width where a padded read would pass the end of the image.
    pub(super) fn dot_window(&self, img: &GrayImage, x0: usize, y0: usize) -> i64 {
        let (w, s) = (img.width as usize, self.size as usize);
        let data = &img.data[y0 * w + x0..];
        if (s - 1) * w + self.stride > data.len() {
            let rows = self.weights.chunks_exact(self.stride);
            return rows
                .enumerate()
                .map(|(r, wr)| {
                    let row = &data[r * w..r * w + s];
                    row.iter()
                        .zip(wr)
                        .map(|(&b, &wt)| i64::from(wt) * i64::from(b))
                        .sum::<i64>()
                })
                .sum();
        }
        match self.stride {
            8 => self.dot_fixed::<8>(data, w),
            16 => self.dot_fixed::<16>(data, w),
            24 => self.dot_fixed::<24>(data, w),
            32 => self.dot_fixed::<32>(data, w),
            _ => {
                let mut lanes = [0i32; LANES];
                for (r, wr) in self.weights.chunks_exact(self.stride).enumerate() {
                    let row = &data[r * w..r * w + self.stride];
                    for (b8, w8) in row.chunks_exact(LANES).zip(wr.chunks_exact(LANES)) {
                        for k in 0..LANES {
                            lanes[k] += i32::from(w8[k]) * i32::from(b8[k]);
                        }
                    }
                }
                lanes.iter().map(|&v| i64::from(v)).sum()
            }
        }
    }

    /// `Σw·b` with rows of exactly `N = stride` pixels, `data` starting at the window.
    fn dot_fixed<const N: usize>(&self, data: &[u8], w: usize) -> i64 {
        let mut acc = 0i32;
        for (r, wr) in self.weights.chunks_exact(N).enumerate() {
            let row = &data[r * w..r * w + N];
            acc += wr
                .iter()
                .zip(row)
                .map(|(&a, &b)| i32::from(a) * i32::from(b))
                .sum::<i32>();
        }
        i64::from(acc)
    }
}

/// `x` rounded half away from zero, by truncating casts (`f64::round` is a libm call on baseline
/// x86-64); `|x|` must be well inside the `i32` range.
pub(crate) fn round_to_i32(x: f64) -> i32 {
    if x >= 0.0 {
        (x + 0.5) as i32
    } else {
        (x - 0.5) as i32
    }
}

/// `(ḡ, σ)` in f64, population standard deviation.
fn mean_sigma(pixels: &[f32]) -> (f64, f64) {
    let n = pixels.len().max(1) as f64;
    let mean = pixels.iter().map(|&p| f64::from(p)).sum::<f64>() / n;
    let var = pixels
        .iter()
        .map(|&p| (f64::from(p) - mean).powi(2))
        .sum::<f64>()
        / n;
    (mean, var.sqrt())
}

/// Top-left corner of the `size`-square window centred on `(cx, cy)`, if it fits in `img`.
fn window_origin(img: &GrayImage, cx: i32, cy: i32, size: u32) -> Option<(usize, usize)> {
    if size % 2 == 0 || size > MAX_PATCH_SIZE {
        return None;
    }
    let h = (size / 2) as i64;
    let (x0, y0) = (i64::from(cx) - h, i64::from(cy) - h);
    let fits = x0 >= 0
        && y0 >= 0
        && x0 + i64::from(size) <= i64::from(img.width)
        && y0 + i64::from(size) <= i64::from(img.height);
    fits.then_some((x0 as usize, y0 as usize))
}

/// Eq. 4.57: `C = Σ((a − ā)/σ_a − (b − b̄)/σ_b)² / N`, computed directly in f64 (the reference
/// for the matcher). [`NSSD_WORST`] if either patch is flat or the sizes differ.
pub fn nssd(a: &Patch, b: &Patch) -> f32 {
    if a.size != b.size || a.sigma <= FLAT_SIGMA || b.sigma <= FLAT_SIGMA {
        return NSSD_WORST;
    }
    let ((ma, sa), (mb, sb)) = (mean_sigma(&a.pixels), mean_sigma(&b.pixels));
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(&pa, &pb)| ((f64::from(pa) - ma) / sa - (f64::from(pb) - mb) / sb).powi(2))
        .sum();
    (sum / a.pixels.len() as f64) as f32
}

#[cfg(test)]
pub(super) mod tests;
