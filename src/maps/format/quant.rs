//! The map's compact numbers: 4-bit landmark patches, bfloat16 Cholesky factors of landmark
//! covariances, `f32` upper triangles of planar pose covariances.

use crate::vision::patch::{Patch, PatchError, MAX_PATCH_SIZE};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Levels of a quantised patch pixel (4 bits).
pub const PATCH_LEVELS: u8 = 15;

/// What cannot be quantised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantError {
    #[error("patch size {size} is not odd in [1, {MAX_PATCH_SIZE}]")]
    PatchSize { size: u32 },
    #[error("a {size}x{size} patch needs {expected} pixels, got {got}")]
    PixelCount {
        size: u32,
        expected: usize,
        got: usize,
    },
    #[error("patch pixel {index} is not finite")]
    NonFinitePixel { index: usize },
    #[error("covariance is not positive definite (no Cholesky factor)")]
    NotPositiveDefinite,
    #[error("covariance entry {index} is not finite")]
    NonFiniteCovariance { index: usize },
}

/// A landmark patch in 4 bits a pixel: grey level `g ∈ [0, 255]` →
/// `q = round((g − lo)·15 / (hi − lo))` with `lo = ⌊min g⌋`, `hi = ⌈max g⌉`, two pixels a byte
/// (the first in the low nibble), row-major; back: `g' = lo + q·(hi − lo)/15`, so
/// `|g − g'| ≤ (hi − lo)/30`. The matcher's NSSD is invariant to gain and offset (eq. 4.57), so
/// only the quantisation noise counts: `σ_q = (hi − lo)/(15·√12)`, under 8 % of a textured
/// patch's own σ (≈ range/4), which lowers a perfect match's correlation by < 0.004. A 11x11
/// patch takes 64 bytes instead of 121 (or 484 as `f32`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct QuantPatch {
    /// Side, pixels (odd).
    pub size: u8,
    pub lo: u8,
    pub hi: u8,
    /// `⌈size²/2⌉` bytes.
    pub nibbles: Vec<u8>,
}

fn check_size(size: u32) -> Result<usize, QuantError> {
    if size % 2 == 0 || size > MAX_PATCH_SIZE {
        return Err(QuantError::PatchSize { size });
    }
    Ok((size * size) as usize)
}

impl QuantPatch {
    /// Quantises `size²` row-major grey levels (clamped to `[0, 255]`).
    pub fn quantise(size: u32, pixels: &[f32]) -> Result<Self, QuantError> {
        let n = check_size(size)?;
        if pixels.len() != n {
            return Err(QuantError::PixelCount {
                size,
                expected: n,
                got: pixels.len(),
            });
        }
        if let Some(index) = pixels.iter().position(|p| !p.is_finite()) {
            return Err(QuantError::NonFinitePixel { index });
        }
        let clamp = |p: f32| p.clamp(0.0, 255.0);
        let min = pixels.iter().copied().map(clamp).fold(255.0, f32::min);
        let max = pixels.iter().copied().map(clamp).fold(0.0, f32::max);
        let (lo, hi) = (min.floor() as u8, max.ceil() as u8);
        let range = f32::from(hi - lo).max(f32::MIN_POSITIVE);
        let level = |p: f32| {
            let q = ((clamp(p) - f32::from(lo)) * f32::from(PATCH_LEVELS) / range).round();
            q.clamp(0.0, f32::from(PATCH_LEVELS)) as u8
        };
        let nibbles = pixels
            .chunks(2)
            .map(|pair| level(pair[0]) | pair.get(1).map_or(0, |&p| level(p) << 4))
            .collect();
        Ok(Self {
            size: size as u8,
            lo,
            hi,
            nibbles,
        })
    }

    /// From a low-level patch.
    pub fn from_patch(patch: &Patch) -> Result<Self, QuantError> {
        Self::quantise(patch.size(), patch.pixels())
    }

    /// Bytes [`Self::nibbles`] must hold for [`Self::size`].
    pub fn expected_bytes(size: u8) -> usize {
        (usize::from(size) * usize::from(size)).div_ceil(2)
    }

    /// The `size²` grey levels back (`g'` above); empty if the nibbles are too few.
    pub fn grey_levels(&self) -> Vec<f32> {
        let n = usize::from(self.size) * usize::from(self.size);
        if self.nibbles.len() < n.div_ceil(2) {
            return Vec::new();
        }
        let step = f32::from(self.hi.saturating_sub(self.lo)) / f32::from(PATCH_LEVELS);
        (0..n)
            .map(|k| {
                let q = (self.nibbles[k / 2] >> (4 * (k % 2))) & 0x0f;
                f32::from(self.lo) + f32::from(q) * step
            })
            .collect()
    }

    /// The low-level patch of the grey levels back.
    pub fn to_patch(&self) -> Result<Patch, PatchError> {
        Patch::from_pixels(u32::from(self.size), self.grey_levels())
    }
}

/// `x` as bfloat16 (the high half of its `f32`), rounded to nearest, ties to even (a NaN
/// stays a NaN; a value beyond bfloat16's range becomes ±∞).
/// The largest descriptor component the 4-bit code spans (our SIFT's components are
/// `min(255, round(512·d))` of a unit vector clipped at 0.2 and renormalised: ≤ ~150).
pub const DESCRIPTOR_CODE_MAX: f64 = 160.0;

/// One SIFT descriptor component as a 4-bit code, square-root spaced so that the small
/// components (most of a descriptor) keep their resolution: `q = round(15·√(min(v, m)/m))`,
/// `m` = [`DESCRIPTOR_CODE_MAX`]; two per byte, the first in the low nibble.
pub fn pack_descriptor(d: &[u8; 128]) -> [u8; 64] {
    let code = |v: u8| {
        (15.0 * (f64::from(v).min(DESCRIPTOR_CODE_MAX) / DESCRIPTOR_CODE_MAX).sqrt()).round() as u8
    };
    let mut out = [0u8; 64];
    for (k, o) in out.iter_mut().enumerate() {
        *o = code(d[2 * k]) | (code(d[2 * k + 1]) << 4);
    }
    out
}

/// The components back from their codes: `v = round(m·(q/15)²)`. `packed` must be 64 bytes.
pub fn unpack_descriptor(packed: &[u8]) -> [u8; 128] {
    let value = |q: u8| (DESCRIPTOR_CODE_MAX * (f64::from(q) / 15.0).powi(2)).round() as u8;
    let mut out = [0u8; 128];
    for (k, b) in packed.iter().take(64).enumerate() {
        out[2 * k] = value(b & 0x0f);
        out[2 * k + 1] = value(b >> 4);
    }
    out
}

pub fn bf16_from_f32(x: f32) -> u16 {
    if x.is_nan() {
        return 0x7fc0;
    }
    let b = x.to_bits();
    // Finite and infinite `b` are ≤ 0xff80_0000: the sum cannot overflow.
    ((b + 0x7fff + ((b >> 16) & 1)) >> 16) as u16
}

/// The `f32` of a bfloat16.
pub fn f32_from_bf16(h: u16) -> f32 {
    f32::from_bits(u32::from(h) << 16)
}

/// A landmark's 3x3 covariance (m²) as its lower Cholesky factor `L` (`Σ = L·Lᵀ`) in
/// bfloat16, `(l00, l10, l11, l20, l21, l22)`: 12 bytes instead of 72, `Σ` positive
/// semi-definite by construction whatever the rounding (a rounded covariance itself may not
/// be: a depth-elongated stereo ellipsoid has correlations near 1), each `L` entry within
/// 2⁻⁹ relative.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct LandmarkCovariance {
    pub cholesky_bf16: [u16; 6],
}

impl LandmarkCovariance {
    /// Of a positive-definite covariance.
    pub fn from_matrix(c: &Matrix3<f64>) -> Result<Self, QuantError> {
        if let Some(index) = c.iter().position(|v| !v.is_finite()) {
            return Err(QuantError::NonFiniteCovariance { index });
        }
        let sym = (c + c.transpose()) * 0.5;
        let l = sym.cholesky().ok_or(QuantError::NotPositiveDefinite)?.l();
        let pick = [
            l[(0, 0)],
            l[(1, 0)],
            l[(1, 1)],
            l[(2, 0)],
            l[(2, 1)],
            l[(2, 2)],
        ];
        Ok(Self {
            cholesky_bf16: pick.map(|v| bf16_from_f32(v as f32)),
        })
    }

    /// The factor `L`.
    pub fn cholesky(&self) -> Matrix3<f64> {
        let [a, b, c, d, e, f] = self.cholesky_bf16.map(|h| f64::from(f32_from_bf16(h)));
        Matrix3::new(a, 0.0, 0.0, b, c, 0.0, d, e, f)
    }

    /// `Σ = L·Lᵀ`.
    pub fn to_matrix(&self) -> Matrix3<f64> {
        let l = self.cholesky();
        l * l.transpose()
    }
}

/// A planar pose covariance over `(x, y, θ)` (m², m·rad, rad²) as its upper triangle in
/// `f32`, `(xx, xy, xθ, yy, yθ, θθ)`: poses are chained and fused through these, and `f32`'s
/// 2⁻²⁴ keeps a 1 mm² entry exact beside a 100 m² one to 10⁻⁵ relative.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseCovariance(pub [f32; 6]);

impl PoseCovariance {
    /// Of a (symmetrised) 3x3 covariance.
    pub fn from_matrix(c: &Matrix3<f64>) -> Self {
        let s = |i: usize, j: usize| (0.5 * (c[(i, j)] + c[(j, i)])) as f32;
        Self([s(0, 0), s(0, 1), s(0, 2), s(1, 1), s(1, 2), s(2, 2)])
    }

    pub fn to_matrix(&self) -> Matrix3<f64> {
        let [xx, xy, xt, yy, yt, tt] = self.0.map(f64::from);
        Matrix3::new(xx, xy, xt, xy, yy, yt, xt, yt, tt)
    }

    /// `diag(σx², σy², σθ²)`.
    pub fn diagonal(sx_m: f64, sy_m: f64, st_rad: f64) -> Self {
        Self::from_matrix(&Matrix3::from_diagonal(&nalgebra::Vector3::new(
            sx_m * sx_m,
            sy_m * sy_m,
            st_rad * st_rad,
        )))
    }
}
