//! Slant-aware sub-pixel stereo refinement (beyond the thesis).
//!
//! A rigid patch matched between the left and right images of a slanted surface is biased:
//! on a plane the disparity is an affine function of the image position (a horizontal shear of
//! `b/h ≈ 0.29 px/row` on the road for the thesis rig), so the template fits no translation
//! exactly and the NSSD minimum follows the part of the patch with most contrast. On the
//! rendered `city-loop` this made the disparity of road and grazing-facade landmarks 0.3-0.7 px
//! too large on average (depth 5-15 % short), and the filter's motion ~3 % short.
//!
//! The refinement fits, by Gauss-Newton on the sum of squared differences, the right-image
//! position of every left patch pixel `(i, j)` (offsets from the patch centre) as
//! `w(i, j) = c + (dx + (1 + a)·i + b·j, dy + j)` with a gain and offset on the template,
//! `r(i, j) = R(w(i, j)) − g·T(i, j) − o`. `a = −∂d/∂u`, `b = −∂d/∂v` are the plane's
//! disparity gradients; `c + (dx, dy)` is the right-image point of the patch centre. The
//! Jacobian uses the template's gradient, scaled by `g`, in place of the warped right image's
//! (the same at the solution, where `R∘w ≈ g·T + o`), so image gradients are computed once and
//! each iteration samples the right image once per pixel.

use super::GrayImage;
use nalgebra::{SMatrix, SVector, Vector2};

/// Parameters of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// Half side of the fitted window, pixels.
    pub half_size: i32,
    /// Gauss-Newton iterations at most.
    pub max_iterations: usize,
    /// Largest accepted move of the centre from the initial match, pixels.
    pub max_shift_px: f64,
    /// Largest accepted `|a|` and `|b|`.
    pub max_gradient: f64,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            half_size: 5,
            max_iterations: 10,
            max_shift_px: 1.5,
            max_gradient: 0.6,
        }
    }
}

/// A refined stereo match.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefinedMatch {
    /// Right-image point of the left patch centre.
    pub px_right: Vector2<f64>,
    /// `(a, b)`: `∂u_R/∂u_L − 1` and `∂u_R/∂v_L` at the centre.
    pub gradient: Vector2<f64>,
    /// RMS of the final residual, grey levels.
    pub rms: f64,
}

impl RefinedMatch {
    /// The right-image point of the left-image point `centre + offset` (offset in pixels from
    /// the patch centre, within the patch).
    pub fn right_of(&self, offset: Vector2<f64>) -> Vector2<f64> {
        self.px_right
            + Vector2::new(
                (1.0 + self.gradient.x) * offset.x + self.gradient.y * offset.y,
                offset.y,
            )
    }
}

/// Refines the right-image match `initial_right` of the left patch centred on the integer pixel
/// `centre_left`. `None` when a window pixel leaves either image, the normal equations are
/// singular or the fit leaves the accepted ranges (the caller keeps or drops the rigid match).
pub fn refine_stereo_match(
    left: &GrayImage,
    right: &GrayImage,
    centre_left: (i32, i32),
    initial_right: Vector2<f64>,
    p: &RefineParams,
) -> Option<RefinedMatch> {
    let h = p.half_size;
    let (cx, cy) = centre_left;
    if cx - h < 1
        || cy - h < 1
        || cx + h + 1 >= left.width as i32
        || cy + h + 1 >= left.height as i32
    {
        return None;
    }
    let at = |x: i32, y: i32| f64::from(left.data[y as usize * left.width as usize + x as usize]);
    // Template values and central-difference gradients.
    let n = ((2 * h + 1) * (2 * h + 1)) as usize;
    let mut pts = Vec::with_capacity(n);
    for j in -h..=h {
        for i in -h..=h {
            let (x, y) = (cx + i, cy + j);
            let t = at(x, y);
            let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
            let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
            pts.push((f64::from(i), f64::from(j), t, gx, gy));
        }
    }
    // State: dx, dy, a, b, g, o.
    let mut s = SVector::<f64, 6>::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut rms = f64::INFINITY;
    let mut converged = false;
    for _ in 0..=p.max_iterations {
        let mut hess = SMatrix::<f64, 6, 6>::zeros();
        let mut grad = SVector::<f64, 6>::zeros();
        let mut sse = 0.0;
        for &(i, j, t, gx, gy) in &pts {
            let u = initial_right.x + s[0] + (1.0 + s[2]) * i + s[3] * j;
            let v = initial_right.y + s[1] + j;
            let r = right.sample_bilinear(u, v)? - s[4] * t - s[5];
            sse += r * r;
            let (ex, ey) = (s[4] * gx, s[4] * gy);
            let jac = SVector::<f64, 6>::from([ex, ey, ex * i, ex * j, -t, -1.0]);
            hess += jac * jac.transpose();
            grad += jac * r;
        }
        rms = (sse / n as f64).sqrt();
        if converged {
            break;
        }
        // A weak prior on the gradients keeps them bounded on edge-like texture.
        let prior = 1e-3 * (hess[(0, 0)] + hess[(1, 1)]).max(1e-9) * f64::from(h * h);
        hess[(2, 2)] += prior;
        hess[(3, 3)] += prior;
        let step = hess.cholesky()?.solve(&(-grad));
        s += step;
        if s[0].abs() > p.max_shift_px
            || s[1].abs() > p.max_shift_px
            || s[2].abs() > p.max_gradient
            || s[3].abs() > p.max_gradient
            || !(0.33..=3.0).contains(&s[4])
            || !s.iter().all(|x| x.is_finite())
        {
            return None;
        }
        converged = step[0].abs() < 2e-3 && step[1].abs() < 2e-3 && step[3].abs() < 2e-4;
    }
    Some(RefinedMatch {
        px_right: initial_right + Vector2::new(s[0], s[1]),
        gradient: Vector2::new(s[2], s[3]),
        rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// A smooth random texture: a sum of 40 random sinusoids, 0-255.
    fn texture(seed: u64) -> impl Fn(f64, f64) -> f64 {
        let mut rng = SplitMix64::new(seed, 0);
        let waves: Vec<[f64; 4]> = (0..40)
            .map(|_| {
                let f = 0.05 + 0.5 * rng.uniform();
                let th = std::f64::consts::TAU * rng.uniform();
                [
                    f * th.cos(),
                    f * th.sin(),
                    std::f64::consts::TAU * rng.uniform(),
                    0.5 + rng.uniform(),
                ]
            })
            .collect();
        move |x, y| {
            let s: f64 = waves
                .iter()
                .map(|w| w[3] * (w[0] * x + w[1] * y + w[2]).sin())
                .sum();
            (128.0 + 12.0 * s).clamp(0.0, 255.0)
        }
    }

    fn render(w: u32, h: u32, f: impl Fn(f64, f64) -> f64) -> GrayImage {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(f64::from(x), f64::from(y)).round() as u8)
            .collect();
        GrayImage::from_vec(w, h, data).expect("size")
    }

    #[test]
    fn recovers_disparity_on_a_sheared_plane() {
        // Left point (u, v) appears in the right image at u − d(u, v), d = d0 + gu·(u − 40) +
        // gv·(v − 30): right(x, y) = tex(x + d(u, y)) solved for u by fixed point.
        let tex = texture(7);
        let (d0, gu, gv) = (6.3, 0.05, 0.29);
        let left = render(80, 60, &tex);
        let right = render(80, 60, |x, y| {
            let mut u = x + d0;
            for _ in 0..30 {
                u = x + d0 + gu * (u - 40.0) + gv * (y - 30.0);
            }
            tex(u, y)
        });
        let rigid = Vector2::new(40.0 - d0 + 0.4, 30.0);
        let r = refine_stereo_match(&left, &right, (40, 30), rigid, &RefineParams::default())
            .expect("converges");
        assert!((r.px_right.x - (40.0 - d0)).abs() < 0.05, "{r:?}");
        assert!((r.px_right.y - 30.0).abs() < 0.05, "{r:?}");
        assert!((r.gradient.y + gv).abs() < 0.02, "{r:?}");
    }
}
