//! Patch searches (thesis §4.8.2-4.8.3): the best NSSD (eq. 4.57) of a stored patch over the
//! integer pixels of a 3σ search ellipse (eq. 4.45-4.49), or over an explicit candidate list
//! (the epipolar band at initialisation), refined to sub-pixel.

use super::patch::Patch;
use super::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// Search-region errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    #[error("search covariance is not symmetric positive definite: {cov:?}")]
    NotPositiveDefinite { cov: [f64; 4] },
    #[error("search region needs a finite centre and n_sigma > 0 (got {n_sigma})")]
    InvalidRegion { n_sigma: f64 },
}

/// Inclusive integer pixel box `[x0, x1] × [y0, y1]` of candidate patch centres.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelBox {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

/// The `n_sigma` search ellipse `dᵀ·P_U⁻¹·d < n²`, `d = u − û` (eq. 4.47-4.49), around the
/// predicted distorted pixel `û` with pixel covariance `P_U = ∂U/∂h·S·∂U/∂hᵀ` (eq. 4.45-4.46).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchRegion {
    centre_px: Vector2<f64>,
    cov_px: Matrix2<f64>,
    n_sigma: f64,
    info: Matrix2<f64>,
}

impl SearchRegion {
    /// Checks `P_U` is symmetric positive definite and inverts it.
    pub fn new(
        centre_px: Vector2<f64>,
        cov_px: Matrix2<f64>,
        n_sigma: f64,
    ) -> Result<Self, SearchError> {
        if !(n_sigma > 0.0 && n_sigma.is_finite() && centre_px.iter().all(|v| v.is_finite())) {
            return Err(SearchError::InvalidRegion { n_sigma });
        }
        let c = cov_px;
        let sym = (c[(0, 1)] - c[(1, 0)]).abs() <= 1e-9 * (c[(0, 0)].abs() + c[(1, 1)].abs());
        let det = c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(1, 0)];
        let info = c
            .try_inverse()
            .filter(|_| sym && c[(0, 0)] > 0.0 && det > 0.0);
        match info.filter(|i| i.iter().all(|v| v.is_finite())) {
            Some(info) => Ok(Self {
                centre_px,
                cov_px,
                n_sigma,
                info,
            }),
            None => Err(SearchError::NotPositiveDefinite {
                cov: [c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]],
            }),
        }
    }

    /// Predicted pixel `û` (distorted).
    pub fn centre_px(&self) -> Vector2<f64> {
        self.centre_px
    }

    /// Pixel covariance `P_U`, px².
    pub fn cov_px(&self) -> Matrix2<f64> {
        self.cov_px
    }

    /// Number of standard deviations `n` (3 in the thesis).
    pub fn n_sigma(&self) -> f64 {
        self.n_sigma
    }

    /// Eq. 4.49: `d₁²(P⁻¹)₁₁ + 2d₁d₂(P⁻¹)₁₂ + d₂²(P⁻¹)₂₂` at pixel `(x, y)`.
    pub fn mahalanobis2(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.centre_px.x, y - self.centre_px.y);
        let i = &self.info;
        dx * dx * i[(0, 0)] + dx * dy * (i[(0, 1)] + i[(1, 0)]) + dy * dy * i[(1, 1)]
    }

    /// Eq. 4.48: `dᵀP⁻¹d < n²`.
    pub fn contains(&self, x: i32, y: i32) -> bool {
        self.mahalanobis2(f64::from(x), f64::from(y)) < self.n_sigma * self.n_sigma
    }

    /// Half-width and half-height of the ellipse: `n·√P₁₁`, `n·√P₂₂` (eq. 4.55-4.56 without the
    /// extra margin: `1/√((P⁻¹)₁₁ − (P⁻¹)₁₂²/(P⁻¹)₂₂) = √P₁₁`).
    pub fn half_extent_px(&self) -> Vector2<f64> {
        Vector2::new(self.cov_px[(0, 0)].sqrt(), self.cov_px[(1, 1)].sqrt()) * self.n_sigma
    }

    /// Area `π·n²·√det P_U`, square pixels.
    pub fn area_px(&self) -> f64 {
        std::f64::consts::PI * self.n_sigma * self.n_sigma * self.cov_px.determinant().sqrt()
    }

    /// Integer box of the ellipse, clipped to the centres where a `patch_size` patch fits in a
    /// `width × height` image; `None` if that is empty.
    pub fn bounding_box(&self, width: u32, height: u32, patch_size: u32) -> Option<PixelBox> {
        let (e, h) = (self.half_extent_px(), f64::from(patch_size / 2));
        let lo = |c: f64, e: f64| (c - e).ceil().max(h);
        let hi = |c: f64, e: f64, size: u32| (c + e).floor().min(f64::from(size) - 1.0 - h);
        let (x0, x1) = (lo(self.centre_px.x, e.x), hi(self.centre_px.x, e.x, width));
        let (y0, y1) = (lo(self.centre_px.y, e.y), hi(self.centre_px.y, e.y, height));
        (x0 <= x1 && y0 <= y1).then_some(PixelBox {
            x0: x0 as i32,
            y0: y0 as i32,
            x1: x1 as i32,
            y1: y1 as i32,
        })
    }
}

/// A successful match: sub-pixel position of the patch centre and its NSSD.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    pub px: Vector2<f64>,
    pub score: f32,
}

/// Outcome of a patch search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SearchResult {
    /// Best score `≤ max_score`.
    Found(Match),
    /// Candidates were scored but the best was above `max_score`.
    Rejected { best_score: f32 },
    /// No candidate window fits in the image.
    Empty,
}

/// The best NSSD over the integer pixels inside `region` (or, if none can be scored, the pixel
/// nearest its centre, so a sub-pixel ellipse still has a candidate), refined to sub-pixel as in
/// [`search_points`]. `Σb` and `Σb²` of every candidate come from integral images of the box.
pub fn search_ellipse(
    img: &GrayImage,
    template: &Patch,
    region: &SearchRegion,
    max_score: f32,
) -> SearchResult {
    let mut best = Best::default();
    let size = template.size();
    if let Some(b) = region.bounding_box(img.width, img.height, size) {
        let h = (size / 2) as i32;
        let sums = BoxSums::new(img, b, size);
        for y in b.y0..=b.y1 {
            for x in b.x0..=b.x1 {
                if region.contains(x, y) {
                    let (sum_b, sum_bb) = sums.at((x - b.x0) as usize, (y - b.y0) as usize);
                    let dot = template.dot_window(img, (x - h) as usize, (y - h) as usize);
                    best.offer(x, y, template.score_from_sums(sum_b, sum_bb, dot));
                }
            }
        }
    }
    let (rx, ry) = (region.centre_px.x.round(), region.centre_px.y.round());
    if best.0.is_none() && rx.abs() < 1e9 && ry.abs() < 1e9 {
        best.offer_at(template, img, rx as i32, ry as i32);
    }
    best.finish(template, img, max_score)
}

/// The best NSSD over the candidate centres (those whose window does not fit are skipped; ties go
/// to the first), refined by a parabola through the minimum and its 4-neighbours on each axis:
/// `δ = (C₋ − C₊) / (2(C₋ − 2C₀ + C₊))`, clamped to ±0.5 px (0 if the parabola is not convex or a
/// neighbour does not fit).
pub fn search_points(
    img: &GrayImage,
    template: &Patch,
    candidates: &[(i32, i32)],
    max_score: f32,
) -> SearchResult {
    let mut best = Best::default();
    for &(x, y) in candidates {
        best.offer_at(template, img, x, y);
    }
    best.finish(template, img, max_score)
}

#[derive(Default)]
struct Best(Option<(i32, i32, f32)>);

impl Best {
    fn offer(&mut self, x: i32, y: i32, score: f32) {
        if self.0.is_none_or(|(_, _, s)| score < s) {
            self.0 = Some((x, y, score));
        }
    }

    fn offer_at(&mut self, template: &Patch, img: &GrayImage, x: i32, y: i32) {
        if let Some(score) = template.score_at(img, x, y) {
            self.offer(x, y, score);
        }
    }

    fn finish(self, template: &Patch, img: &GrayImage, max_score: f32) -> SearchResult {
        let Some((x, y, score)) = self.0 else {
            return SearchResult::Empty;
        };
        if score > max_score {
            return SearchResult::Rejected { best_score: score };
        }
        let offset = |dx: i32, dy: i32| {
            let minus = template.score_at(img, x - dx, y - dy);
            let plus = template.score_at(img, x + dx, y + dy);
            match (minus, plus) {
                (Some(m), Some(p)) => parabola_offset(f64::from(m), f64::from(score), f64::from(p)),
                _ => 0.0,
            }
        };
        SearchResult::Found(Match {
            px: Vector2::new(f64::from(x) + offset(1, 0), f64::from(y) + offset(0, 1)),
            score,
        })
    }
}

/// Vertex of the parabola through `(−1, minus)`, `(0, centre)`, `(1, plus)`, clamped to ±0.5.
fn parabola_offset(minus: f64, centre: f64, plus: f64) -> f64 {
    let curvature = minus - 2.0 * centre + plus;
    if curvature > 0.0 {
        (0.5 * (minus - plus) / curvature).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// Integral images `I(x, y) = Σ_{x' < x, y' < y} b` and of `b²` over the pixels covered by the
/// windows centred in a [`PixelBox`], so `Σ_window = I(x+B, y+B) − I(x, y+B) − I(x+B, y) + I(x, y)`.
struct BoxSums {
    stride: usize,
    size: usize,
    sum: Vec<i64>,
    sum_sq: Vec<i64>,
}

impl BoxSums {
    /// `b` must be clipped so every window fits in `img` (as [`SearchRegion::bounding_box`]).
    fn new(img: &GrayImage, b: PixelBox, size: u32) -> Self {
        let (size, h) = (size as usize, (size / 2) as i32);
        let (x0, y0) = ((b.x0 - h) as usize, (b.y0 - h) as usize);
        let cols = (b.x1 - b.x0) as usize + size;
        let rows = (b.y1 - b.y0) as usize + size;
        let stride = cols + 1;
        let (mut sum, mut sum_sq) = (
            vec![0i64; stride * (rows + 1)],
            vec![0i64; stride * (rows + 1)],
        );
        let w = img.width as usize;
        for j in 0..rows {
            let (mut row_sum, mut row_sq) = (0i64, 0i64);
            let pixels = &img.data[(y0 + j) * w + x0..][..cols];
            for (i, &p) in pixels.iter().enumerate() {
                let p = i64::from(p);
                row_sum += p;
                row_sq += p * p;
                let (above, here) = (j * stride + i + 1, (j + 1) * stride + i + 1);
                sum[here] = sum[above] + row_sum;
                sum_sq[here] = sum_sq[above] + row_sq;
            }
        }
        Self {
            stride,
            size,
            sum,
            sum_sq,
        }
    }

    /// `(Σb, Σb²)` of the window whose top-left is `(x, y)` relative to the box's first window.
    fn at(&self, x: usize, y: usize) -> (i64, i64) {
        let (s, st) = (self.size, self.stride);
        let corners = [
            y * st + x,
            y * st + x + s,
            (y + s) * st + x,
            (y + s) * st + x + s,
        ];
        let sum = |t: &[i64]| t[corners[3]] - t[corners[1]] - t[corners[2]] + t[corners[0]];
        (sum(&self.sum), sum(&self.sum_sq))
    }
}

#[cfg(test)]
mod tests;
