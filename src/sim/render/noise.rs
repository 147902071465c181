//! Sensor noise and the dashboard strip.

use crate::sim::texture::noise::{fractal_noise, hash3, mix64};

/// Zero-mean, unit-variance noise for `(seed, camera, pixel)`: Irwin-Hall sum of four 16-bit
/// uniforms from one hash, `n = (Σ u_i − 2)·√3` (near-Gaussian, bounded at ±3.46σ).
#[inline]
pub fn sensor_noise(seed: u64, camera: u64, pixel: u64) -> f32 {
    noise_at(noise_key(seed, camera), pixel)
}

/// Per-image key of [`sensor_noise`]: `mix64(seed ⊕ mix64(camera))`.
#[inline]
pub fn noise_key(seed: u64, camera: u64) -> u64 {
    hash3(seed, camera, 0x006e_6f69_7365)
}

/// [`sensor_noise`] from the image's key: one `mix64(key ⊕ pixel)` per pixel.
#[inline(always)]
pub fn noise_at(key: u64, pixel: u64) -> f32 {
    let h = mix64(key ^ pixel);
    let sum = (h & 0xFFFF) + (h >> 16 & 0xFFFF) + (h >> 32 & 0xFFFF) + (h >> 48);
    (sum as f32 * (1.0 / 65_536.0) - 2.0) * 1.732_050_8
}

/// Grey levels of a dashboard strip `width × rows`, row-major: dark grey plastic (mean ~38) with
/// a moulded grain, a lighter rim along its top edge and a darker lower half; deterministic from
/// the camera index so it is identical in every frame.
pub fn dashboard_strip(width: u32, rows: u32, camera: u64) -> Vec<f32> {
    if rows == 0 || width == 0 {
        return Vec::new();
    }
    let grain = fractal_noise(
        width,
        rows.max(2),
        (width / 6).max(1),
        3,
        0.6,
        mix64(0xDA5B ^ camera),
    );
    let mut out = Vec::with_capacity(width as usize * rows as usize);
    for y in 0..rows {
        for x in 0..width {
            let g = grain[(y * width + x) as usize];
            let rim = if y < 2 { 25.0 } else { 0.0 };
            let lower = 8.0 * y as f32 / rows as f32;
            out.push(38.0 + rim - lower + 14.0 * (g - 0.5));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_unit_variance_and_is_deterministic() {
        let n = 200_000u64;
        let (mut s1, mut s2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let v = f64::from(sensor_noise(7, 0, i));
            s1 += v;
            s2 += v * v;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
        assert_eq!(sensor_noise(7, 1, 99), sensor_noise(7, 1, 99));
        assert_ne!(sensor_noise(7, 1, 99), sensor_noise(8, 1, 99));
        assert_ne!(sensor_noise(7, 0, 99), sensor_noise(7, 1, 99));
    }
}
