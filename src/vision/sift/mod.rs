//! SIFT keypoints and descriptors (Lowe 2004), for the high level's SIFT fingerprints
//! (thesis §5.2, eq. 5.7: `(uL, vL, x_rob, y_rob, z_rob, δ[128])`).
//!
//! Pipeline: Gaussian scale space and DoG (`pyramid`, §3), 3 × 3 × 3 extrema refined by
//! the quadratic fit with contrast and edge rejection (`extrema`, §4), 36-bin orientation
//! histograms (`orientation`, §5), the 4 × 4 × 8 descriptor (`descriptor`, §6) and
//! nearest-neighbour matching with the ratio test (`matching`, §7.1).
//!
//! Conventions: input pixel centres at integers, x right, y down; angles in radians in those
//! axes (`atan2(dy, dx)`, so counter-clockwise on the screen is negative), `[0, 2π)`;
//! `scale_px` is the keypoint σ in input pixels (OpenCV's `KeyPoint::size` is `2·σ`).
//! Defaults follow OpenCV's `SIFT_create()` except that the first octave is the input
//! itself, not the input up-sampled ×2 ([`SiftParams::upsample`]). At 320 × 240 (KITTI 06,
//! Middlebury; `tools/sift-compare`) the default takes ~5 ms on one core, a fifth of
//! OpenCV's ~25 ms, with ~160 features instead of ~670; its repeatability and matching
//! score are within 10 % of OpenCV's except on KITTI under down-scaling (scale 0.5: 0.86 and
//! 0.83 of OpenCV's; 0.7: 0.91, 0.88) and blur σ = 2 (0.89), where the features below
//! σ ≈ 1.8 px that OpenCV finds are missing. `upsample = true` is within 6 % of OpenCV
//! everywhere, near OpenCV's speed (23 ms against 25 ms); adding `coarse_descriptors = true`
//! keeps that (worst row 0.94 / 0.95 of OpenCV) at 13 ms, about half of OpenCV's time.

mod descriptor;
mod extrema;
mod matching;
mod orientation;
mod pyramid;

pub use descriptor::DESCRIPTOR_LEN;
pub use matching::{match_descriptors, squared_distance};

use super::GrayImage;
use nalgebra::Vector2;
use orientation::GradientMap;

/// Detector and descriptor parameters (OpenCV names in brackets).
#[derive(Debug, Clone, PartialEq)]
pub struct SiftParams {
    /// Scales per octave `s` (`nOctaveLayers`, 3); values below 1 are taken as 1.
    pub scales_per_octave: u32,
    /// Base blur `σ₀` of each octave in octave pixels (`sigma`, 1.6).
    pub sigma: f32,
    /// Blur already in the input, in input pixels (0.5, §3.3).
    pub assumed_blur: f32,
    /// `T`: an extremum is kept when `|D(x̂)| ≥ T/s` on `[0, 1]` intensities
    /// (`contrastThreshold`, 0.04).
    pub contrast_threshold: f32,
    /// `r`: principal curvature ratio limit (`edgeThreshold`, 10).
    pub edge_threshold: f32,
    /// Keep only this many features, strongest `response` first (`nfeatures`, none).
    pub max_features: Option<usize>,
    /// First octave from the input up-sampled ×2, features down to σ ≈ 0.9 px (OpenCV's
    /// default, `true`); here `false`, features from σ ≈ 1.8 px, ~4× faster.
    pub upsample: bool,
    /// Orientations and descriptors from every second pixel of the keypoint's level,
    /// `L'(x, y) = L(2x, 2y)` (the same blur in input pixels; keypoint levels have
    /// `σ₀·2^(l/s) ≥ 2.0` octave pixels, so ≥ 1.0 of the decimated ones), at
    /// `(x/2, y/2, σ/2)`: a quarter of the samples and of the gradient maps, detection
    /// unchanged. Trades descriptor sampling density for time: with `upsample`, 13.2 ms
    /// instead of 23.3 (OpenCV 25.1) at 320 × 240, matching score within 0.04 of the full
    /// descriptors' on every row of `tools/sift-compare` (README "## SIFT"). `false` by
    /// default.
    pub coarse_descriptors: bool,
}

impl Default for SiftParams {
    fn default() -> Self {
        Self {
            scales_per_octave: 3,
            sigma: 1.6,
            assumed_blur: 0.5,
            contrast_threshold: 0.04,
            edge_threshold: 10.0,
            max_features: None,
            upsample: false,
            coarse_descriptors: false,
        }
    }
}

/// A keypoint with its descriptor. A location with several dominant orientations gives one
/// feature per orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct SiftFeature {
    /// Position in input pixels `(x, y)`.
    pub px: Vector2<f64>,
    /// σ of the keypoint in input pixels, `σ₀·2^(o + (layer + x̂_σ)/s)`.
    pub scale_px: f32,
    /// Dominant gradient direction, radians in `[0, 2π)` (image axes, y down).
    pub orientation_rad: f32,
    /// `|D(x̂)|` on `[0, 1]` intensities (eq. 3).
    pub response: f32,
    /// Octave `o`: its pixels are `2^o` input pixels (`−1` when up-sampled).
    pub octave: i32,
    /// The 128-d descriptor, index `(row·4 + col)·8 + orientation bin`.
    pub descriptor: [u8; DESCRIPTOR_LEN],
}

/// SIFT features of `img`, strongest `response` first.
pub fn detect_and_describe(img: &GrayImage, params: &SiftParams) -> Vec<SiftFeature> {
    let s = params.scales_per_octave.max(1) as usize;
    if img.width < 8 || img.height < 8 {
        return Vec::new();
    }
    let octaves = pyramid::build(
        img,
        &pyramid::PyramidSpec {
            scales_per_octave: s,
            sigma: params.sigma,
            assumed_blur: params.assumed_blur,
            upsample: params.upsample,
        },
    );
    let extrema = extrema::find(
        &octaves,
        &extrema::ExtremaSpec {
            scales_per_octave: s,
            sigma: params.sigma,
            contrast_threshold: params.contrast_threshold,
            edge_threshold: params.edge_threshold,
        },
    );
    // Gradient maps of the Gaussian levels that hold keypoints, built once each.
    let levels = s + 3;
    let mut grads: Vec<Option<GradientMap>> = vec![None; octaves.len() * levels];
    // Per extremum: its gradient map, position and σ in that map's pixels, input px per pixel.
    let half = params.coarse_descriptors;
    let f = if half { 0.5 } else { 1.0 };
    let mut at: Vec<(usize, f32, f32, f32, f32)> = Vec::with_capacity(extrema.len());
    let mut oriented: Vec<(usize, f32)> = Vec::with_capacity(extrema.len() * 5 / 4);
    let mut angles = Vec::with_capacity(4);
    for (ei, e) in extrema.iter().enumerate() {
        let k = e.octave * levels + e.layer;
        let oct = &octaves[e.octave];
        let g = grads[k].get_or_insert_with(|| {
            let level = &oct.gauss[e.layer];
            if half {
                orientation::gradient_map(&pyramid::downsample2(level))
            } else {
                orientation::gradient_map(level)
            }
        });
        let a = (k, f * e.x, f * e.y, f * e.sigma_octave, oct.step() / f);
        angles.clear();
        orientation::orientations(g, a.1, a.2, a.3, &mut angles);
        at.push(a);
        oriented.extend(angles.iter().map(|&a| (ei, a)));
    }
    oriented.sort_by(|a, b| extrema[b.0].response.total_cmp(&extrema[a.0].response));
    if let Some(n) = params.max_features {
        oriented.truncate(n);
    }
    let mut scratch = descriptor::Scratch::default();
    oriented
        .iter()
        .filter_map(|&(ei, angle)| {
            let e = &extrema[ei];
            let (k, x, y, sigma, step) = at[ei];
            let g = grads[k].as_ref()?;
            Some(SiftFeature {
                px: Vector2::new(f64::from(x * step), f64::from(y * step)),
                scale_px: sigma * step,
                orientation_rad: angle,
                response: e.response,
                octave: octaves[e.octave].index,
                descriptor: descriptor::describe(g, x, y, sigma, angle, &mut scratch),
            })
        })
        .collect()
}

#[cfg(test)]
mod testscene;

#[cfg(test)]
mod tests;
