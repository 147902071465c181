//! Mip-mapped textures: a pyramid of area-averaged levels, sampled trilinearly so distant and
//! grazing surfaces are pre-filtered instead of aliasing.
//!
//! Level `l + 1` has `max(1, ⌊w_l/2⌋) × max(1, ⌊h_l/2⌋)` texels, each the exact area average of
//! its footprint in level `l` (fractional weights when `w_l` is odd), so every level tiles over
//! the same physical period as level 0 and any texture size works.

use crate::sim::scene::Texture;

#[derive(Debug, Clone)]
struct Level {
    w: u32,
    h: u32,
    /// `w / w0`, `h / h0`.
    scale: [f32; 2],
    data: Vec<u8>,
}

/// A texture with its mip pyramid.
#[derive(Debug, Clone)]
pub(crate) struct MipTexture {
    levels: Vec<Level>,
    size: [f64; 2],
    inv_size: [f64; 2],
    pub(crate) inv_mpt: f64,
    max_lod: f32,
}

/// `n_src` samples averaged down to `n_dst` over equal footprints `r = n_src / n_dst`.
fn area_resample(src: &[f32], n_dst: usize) -> Vec<f32> {
    let n_src = src.len();
    let r = n_src as f64 / n_dst as f64;
    (0..n_dst)
        .map(|i| {
            let (a, b) = (i as f64 * r, (i as f64 + 1.0) * r);
            let mut acc = 0.0;
            let mut j = a.floor() as usize;
            while (j as f64) < b && j < n_src {
                let lo = (j as f64).max(a);
                let hi = (j as f64 + 1.0).min(b);
                acc += f64::from(src[j]) * (hi - lo);
                j += 1;
            }
            (acc / r) as f32
        })
        .collect()
}

fn downsample(src: &[f32], w: usize, h: usize, w2: usize, h2: usize) -> Vec<f32> {
    let rows: Vec<f32> = (0..h)
        .flat_map(|y| area_resample(&src[y * w..(y + 1) * w], w2))
        .collect();
    let mut out = vec![0.0; w2 * h2];
    let mut column = vec![0.0; h];
    for x in 0..w2 {
        for (y, c) in column.iter_mut().enumerate() {
            *c = rows[y * w2 + x];
        }
        for (y, v) in area_resample(&column, h2).into_iter().enumerate() {
            out[y * w2 + x] = v;
        }
    }
    out
}

impl MipTexture {
    /// The pyramid of `t`; an empty or malformed texture becomes a flat mid-grey texel.
    pub(crate) fn new(t: &Texture) -> Self {
        let ok =
            t.width > 0 && t.height > 0 && t.data.len() == t.width as usize * t.height as usize;
        let (w0, h0, base) = if ok {
            (t.width, t.height, t.data.clone())
        } else {
            (1, 1, vec![128])
        };
        let mpt = if t.metres_per_texel.is_finite() && t.metres_per_texel > 0.0 {
            t.metres_per_texel
        } else {
            1.0
        };
        let mut levels = vec![Level {
            w: w0,
            h: h0,
            scale: [1.0, 1.0],
            data: base,
        }];
        let mut current: Vec<f32> = levels[0].data.iter().map(|&v| f32::from(v)).collect();
        let (mut w, mut h) = (w0 as usize, h0 as usize);
        while w > 1 || h > 1 {
            let (w2, h2) = ((w / 2).max(1), (h / 2).max(1));
            current = downsample(&current, w, h, w2, h2);
            levels.push(Level {
                w: w2 as u32,
                h: h2 as u32,
                scale: [w2 as f32 / w0 as f32, h2 as f32 / h0 as f32],
                data: current
                    .iter()
                    .map(|&v| v.round().clamp(0.0, 255.0) as u8)
                    .collect(),
            });
            (w, h) = (w2, h2);
        }
        let max_lod = (levels.len() - 1) as f32;
        Self {
            levels,
            size: [f64::from(w0), f64::from(h0)],
            inv_size: [1.0 / f64::from(w0), 1.0 / f64::from(h0)],
            inv_mpt: 1.0 / mpt,
            max_lod,
        }
    }

    #[inline]
    fn bilinear(level: &Level, s: f32, t: f32) -> f32 {
        let x = s * level.scale[0] - 0.5;
        let y = t * level.scale[1] - 0.5;
        // `s, t` are wrapped into the texture, so `x, y ≥ −1/2`: truncating `x + 1` floors.
        let (xi, yi) = ((x + 1.0) as i32 - 1, (y + 1.0) as i32 - 1);
        let (fx, fy) = (x - xi as f32, y - yi as f32);
        let (w, h) = (level.w as i32, level.h as i32);
        let (x0, y0) = (
            if xi < 0 { w - 1 } else { xi },
            if yi < 0 { h - 1 } else { yi },
        );
        let (x1, y1) = (
            if xi + 1 >= w { 0 } else { xi + 1 },
            if yi + 1 >= h { 0 } else { yi + 1 },
        );
        let (r0, r1) = (
            y0 as usize * level.w as usize,
            y1 as usize * level.w as usize,
        );
        let d = &level.data;
        let p = |i: usize| f32::from(d[i]);
        let top = p(r0 + x0 as usize) + (p(r0 + x1 as usize) - p(r0 + x0 as usize)) * fx;
        let bottom = p(r1 + x0 as usize) + (p(r1 + x1 as usize) - p(r1 + x0 as usize)) * fx;
        top + (bottom - top) * fy
    }

    /// Albedo 0-255 at level-0 texel coordinates `(s, t)` (any value; tiled) with level of
    /// detail `lod = log2(footprint in level-0 texels)`: "brilinear" filtering, bilinear in
    /// level `⌊lod⌋` blended towards the next level with weight
    /// `clamp((frac(lod) − 1/4) / (1/2), 0, 1)`, so only half the samples read two levels while
    /// the result stays continuous in `lod`.
    #[inline]
    pub(crate) fn sample(&self, s: f64, t: f64, lod: f32) -> f32 {
        let s = (s - floor_f64(s * self.inv_size[0]) * self.size[0]) as f32;
        let t = (t - floor_f64(t * self.inv_size[1]) * self.size[1]) as f32;
        let lod = lod.clamp(0.0, self.max_lod);
        let l0 = lod as usize;
        let f = ((lod - l0 as f32 - 0.25) * 2.0).clamp(0.0, 1.0);
        let l1 = (l0 + 1).min(self.levels.len() - 1);
        if f <= 0.0 {
            return Self::bilinear(&self.levels[l0], s, t);
        }
        if f >= 1.0 {
            return Self::bilinear(&self.levels[l1], s, t);
        }
        let a = Self::bilinear(&self.levels[l0], s, t);
        let b = Self::bilinear(&self.levels[l1], s, t);
        a + (b - a) * f
    }
}

/// `⌊x⌋` for `|x| < 2³¹` without a libm call (baseline x86-64 has no `roundss`).
#[inline(always)]
pub(crate) fn floor_i32(x: f32) -> i32 {
    let i = x as i32;
    i - i32::from((i as f32) > x)
}

/// `⌊x⌋` as a float for `|x| < 2⁶³`.
#[inline(always)]
pub(crate) fn floor_f64(x: f64) -> f64 {
    let i = x as i64;
    (i - i64::from((i as f64) > x)) as f64
}

/// `log2(x)` for `x > 0` from the float's exponent and a quadratic in the mantissa
/// (`log2 m ≈ −m²/3 + 2m − 5/3` on `[1, 2)`, error < 0.01).
#[inline]
pub(crate) fn fast_log2(x: f32) -> f32 {
    let bits = x.max(1e-30).to_bits();
    let e = ((bits >> 23) & 0xFF) as i32 - 127;
    let m = f32::from_bits((bits & 0x007F_FFFF) | 0x3F80_0000);
    e as f32 + (-m / 3.0 + 2.0) * m - 5.0 / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker(w: u32, h: u32) -> Texture {
        let data = (0..w * h)
            .map(|i| if (i % w + i / w) % 2 == 0 { 0 } else { 200 })
            .collect();
        Texture {
            width: w,
            height: h,
            data,
            metres_per_texel: 0.1,
        }
    }

    #[test]
    fn levels_average_to_the_mean_and_sizes_halve() {
        let m = MipTexture::new(&checker(12, 7));
        let sizes: Vec<(u32, u32)> = m.levels.iter().map(|l| (l.w, l.h)).collect();
        assert_eq!(sizes, vec![(12, 7), (6, 3), (3, 1), (1, 1)]);
        let mean = m.levels.last().expect("levels").data[0];
        assert!((i32::from(mean) - 100).abs() <= 8, "coarsest {mean}");
        // A fine checker seen from afar samples as its mean, not as aliased 0 / 200.
        for k in 0..20 {
            let v = m.sample(k as f64 * 1.37, k as f64 * 0.71, 3.0);
            assert!((v - 100.0).abs() < 10.0, "lod 3 sample {v}");
        }
    }

    #[test]
    fn sampling_tiles_and_interpolates() {
        let m = MipTexture::new(&checker(4, 4));
        assert_eq!(m.sample(0.5, 0.5, 0.0), 0.0);
        assert_eq!(m.sample(1.5, 0.5, 0.0), 200.0);
        assert_eq!(m.sample(4.5, -3.5, 0.0), 0.0);
        assert!((m.sample(1.0, 0.5, 0.0) - 100.0).abs() < 1e-3);
        // Across the wrap seam: between texel 3 (200) and texel 0 (0).
        assert!((m.sample(4.0, 0.5, 0.0) - 100.0).abs() < 1e-3);
    }

    #[test]
    fn fast_log2_is_close() {
        for i in 1..2000 {
            let x = i as f32 * 0.37;
            assert!((fast_log2(x) - x.log2()).abs() < 0.01, "{x}");
        }
    }
}
