//! Auto-exposure and the camera response (gamma).

use crate::vision::GrayImage;

/// Display gamma of the response `grey = 255 · clamp(L·e, 0, 1)^(1/γ)`.
pub const GAMMA: f32 = 2.2;

/// Largest exposure gain per frame when brightening (shutter/gain ramps up slowly: a ×100 change
/// takes ~20 frames), and when darkening.
pub const MAX_BRIGHTEN_PER_FRAME: f32 = 1.25;
pub const MAX_DARKEN_PER_FRAME: f32 = 2.0;

/// Exposure range of the simulated sensor.
pub const EXPOSURE_RANGE: (f32, f32) = (1e-3, 1e3);

/// Next frame's exposure from the last frame's metered mean grey:
/// `e' = e · clamp((T_lin / M_lin)^rate, 1/MAX_DARKEN, MAX_BRIGHTEN)` with the grey levels
/// linearised, `X_lin = (max(X, 1)/255)^γ`, then clamped to [`EXPOSURE_RANGE`].
///
/// A dark tunnel brightens at most ×1.25 per frame; at a bright exit the mean saturates near
/// 255, so the measured error is bounded and the image stays blown out for a few frames, as
/// with a real camera's auto-exposure loop.
pub fn next_exposure(prev: f32, image_mean: f32, target: f32, rate: f32) -> f32 {
    let lin = |g: f32| (g.clamp(1.0, 255.0) / 255.0).powf(GAMMA);
    let step = (lin(target) / lin(image_mean)).powf(rate.clamp(0.0, 1.0));
    let step = step.clamp(1.0 / MAX_DARKEN_PER_FRAME, MAX_BRIGHTEN_PER_FRAME);
    let prev = if prev.is_finite() && prev > 0.0 {
        prev
    } else {
        1.0
    };
    (prev * step).clamp(EXPOSURE_RANGE.0, EXPOSURE_RANGE.1)
}

/// Mean grey of the rows above the dashboard (the metering area).
pub fn metered_mean(image: &GrayImage, dashboard_rows: u32) -> f32 {
    let rows = image
        .height
        .saturating_sub(dashboard_rows)
        .max(1)
        .min(image.height);
    let n = rows as usize * image.width as usize;
    if n == 0 {
        return 0.0;
    }
    let sum: u64 = image.data[..n].iter().map(|&v| u64::from(v)).sum();
    sum as f32 / n as f32
}

/// `grey(L) = 255 · clamp(L, 0, 1)^(1/γ)` by table: indexed by `√L` (4096 steps) and linearly
/// interpolated, where `grey` is nearly linear in `√L` (`(√L)^0.91`).
#[derive(Debug, Clone)]
pub(crate) struct ResponseLut {
    table: Vec<f32>,
}

const LUT_STEPS: usize = 4096;

impl ResponseLut {
    pub(crate) fn new() -> Self {
        let table = (0..=LUT_STEPS + 1)
            .map(|i| 255.0 * ((i.min(LUT_STEPS) as f32 / LUT_STEPS as f32).powf(2.0 / GAMMA)))
            .collect();
        Self { table }
    }

    /// Grey level (unquantised) of linear radiance × exposure `l`.
    #[inline]
    pub(crate) fn grey(&self, l: f32) -> f32 {
        let x = l.clamp(0.0, 1.0).sqrt() * LUT_STEPS as f32;
        let i = (x as i32).clamp(0, LUT_STEPS as i32);
        let f = x - i as f32;
        let (a, b) = (self.table[i as usize], self.table[i as usize + 1]);
        a + (b - a) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn response_matches_the_gamma_curve() {
        let lut = ResponseLut::new();
        for i in 0..=1000 {
            let l = i as f32 / 1000.0;
            let exact = 255.0 * l.powf(1.0 / GAMMA);
            assert!(
                (lut.grey(l) - exact).abs() < 0.05,
                "L {l}: {} vs {exact}",
                lut.grey(l)
            );
        }
        assert_eq!(lut.grey(7.0), 255.0);
        assert_eq!(lut.grey(-1.0), 0.0);
    }

    #[test]
    fn exposure_converges_to_the_target_and_is_bounded_per_frame() {
        // A linear sensor: mean grey of a uniform scene of radiance 0.01 at exposure e.
        let mean = |e: f32| 255.0 * (0.01 * e).clamp(0.0, 1.0).powf(1.0 / GAMMA);
        let mut e = 1.0;
        let mut frames = 0;
        while (mean(e) - 110.0).abs() > 2.0 && frames < 200 {
            let next = next_exposure(e, mean(e), 110.0, 0.5);
            assert!(
                next > e && next <= e * MAX_BRIGHTEN_PER_FRAME * 1.0001,
                "{e} → {next}"
            );
            e = next;
            frames += 1;
        }
        assert!(
            (mean(e) - 110.0).abs() <= 2.0,
            "did not converge: {}",
            mean(e)
        );
        assert!(frames > 10, "brightened too fast: {frames} frames");
        assert_eq!(next_exposure(3.0, 110.0, 110.0, 0.5), 3.0);
        assert!(next_exposure(3.0, 255.0, 110.0, 0.5) < 3.0);
        assert_eq!(next_exposure(3.0, 20.0, 110.0, 0.0), 3.0);
    }

    #[test]
    fn metering_skips_the_dashboard() {
        let mut img = GrayImage::new(4, 4, 100);
        (12..16).for_each(|i| img.data[i] = 0);
        assert_eq!(metered_mean(&img, 1), 100.0);
        assert_eq!(metered_mean(&img, 0), 75.0);
    }
}
