//! A float canvas for composing textures, with tiled (wrapping) sampling and drawing.

use super::noise::{floor_i64, wrap};
use crate::sim::scene::Texture;

/// Summed-area table of a canvas: `p[y][x] = Σ` over texels `[0, x) × [0, y)`.
struct Integral {
    w: usize,
    h: usize,
    p: Vec<f64>,
}

impl Integral {
    fn new(c: &Canvas) -> Self {
        let (w, h) = (c.width as usize, c.height as usize);
        let mut p = vec![0.0; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut row = 0.0;
            for x in 0..w {
                row += f64::from(c.data[y * w + x]);
                p[(y + 1) * (w + 1) + x + 1] = p[y * (w + 1) + x + 1] + row;
            }
        }
        Self { w, h, p }
    }

    /// The table bilinearly interpolated at `0 ≤ x ≤ w`, `0 ≤ y ≤ h` (exact for texels
    /// constant over their squares).
    fn inside(&self, x: f64, y: f64) -> f64 {
        let (xi, yi) = ((x as usize).min(self.w - 1), (y as usize).min(self.h - 1));
        let (fx, fy) = (x - xi as f64, y - yi as f64);
        let q = |i: usize, j: usize| self.p[j * (self.w + 1) + i];
        let top = q(xi, yi) * (1.0 - fx) + q(xi + 1, yi) * fx;
        let bottom = q(xi, yi + 1) * (1.0 - fx) + q(xi + 1, yi + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Integral of the tiled canvas over `[0, x) × [0, y)`, `x, y ≥ 0`: whole tiles, the two
    /// strips and the corner.
    fn at(&self, x: f64, y: f64) -> f64 {
        let (w, h) = (self.w as f64, self.h as f64);
        let (qx, qy) = ((x / w).floor(), (y / h).floor());
        let (rx, ry) = (x - qx * w, y - qy * h);
        qx * qy * self.inside(w, h)
            + qx * self.inside(w, ry)
            + qy * self.inside(rx, h)
            + self.inside(rx, ry)
    }
}

/// A `width × height` float texture under construction, values in grey levels (0-255), tiled.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
    pub metres_per_texel: f64,
}

impl Canvas {
    /// A canvas filled with `value`.
    pub fn new(width: u32, height: u32, metres_per_texel: f64, value: f32) -> Self {
        let (width, height) = (width.max(1), height.max(1));
        Self {
            width,
            height,
            data: vec![value; width as usize * height as usize],
            metres_per_texel,
        }
    }

    /// A texture's texels as floats.
    pub fn from_texture(t: &Texture) -> Self {
        if t.width == 0 || t.height == 0 || t.data.len() != t.width as usize * t.height as usize {
            return Self::new(1, 1, t.metres_per_texel, 128.0);
        }
        Self {
            width: t.width,
            height: t.height,
            data: t.data.iter().map(|&v| f32::from(v)).collect(),
            metres_per_texel: t.metres_per_texel,
        }
    }

    /// Rounds and clamps to 0-255.
    pub fn to_texture(&self) -> Texture {
        Texture {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .map(|&v| v.round().clamp(0.0, 255.0) as u8)
                .collect(),
            metres_per_texel: self.metres_per_texel,
        }
    }

    fn index(&self, x: i64, y: i64) -> usize {
        let xi = wrap(x, i64::from(self.width)) as usize;
        let yi = wrap(y, i64::from(self.height)) as usize;
        yi * self.width as usize + xi
    }

    /// Texel at `(x, y)`, wrapped.
    pub fn get(&self, x: i64, y: i64) -> f32 {
        self.data[self.index(x, y)]
    }

    /// Sets the texel at `(x, y)`, wrapped.
    pub fn set(&mut self, x: i64, y: i64, v: f32) {
        let i = self.index(x, y);
        self.data[i] = v;
    }

    /// Bilinear sample at texel coordinates `(s, t)` (texel centres at `i + 0.5`), wrapped.
    pub fn sample(&self, s: f64, t: f64) -> f32 {
        let (x, y) = (s - 0.5, t - 0.5);
        let (xi, yi) = (floor_i64(x), floor_i64(y));
        let (fx, fy) = ((x - xi as f64) as f32, (y - yi as f64) as f32);
        let top = self.get(xi, yi) * (1.0 - fx) + self.get(xi + 1, yi) * fx;
        let bottom = self.get(xi, yi + 1) * (1.0 - fx) + self.get(xi + 1, yi + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Applies `f(old) → new` over the texel rectangle `[x0, x1) × [y0, y1)`, wrapped.
    pub fn map_rect(
        &mut self,
        x0: i64,
        y0: i64,
        x1: i64,
        y1: i64,
        mut f: impl FnMut(i64, i64, f32) -> f32,
    ) {
        for y in y0..y1 {
            for x in x0..x1 {
                let i = self.index(x, y);
                self.data[i] = f(x, y, self.data[i]);
            }
        }
    }

    /// Fills `[x0, x1) × [y0, y1)` with `value`.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, value: f32) {
        self.map_rect(x0, y0, x1, y1, |_, _, _| value);
    }

    /// Draws a rectangle outline `thickness` texels wide.
    pub fn frame_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, thickness: i64, value: f32) {
        let t = thickness.max(1);
        self.fill_rect(x0, y0, x1, y0 + t, value);
        self.fill_rect(x0, y1 - t, x1, y1, value);
        self.fill_rect(x0, y0, x0 + t, y1, value);
        self.fill_rect(x1 - t, y0, x1, y1, value);
    }

    /// Adds `amplitude · (n − 0.5)` texel by texel (`noise` of the same size, values in `[0, 1]`).
    pub fn add_noise(&mut self, noise: &[f32], amplitude: f32) {
        self.data
            .iter_mut()
            .zip(noise)
            .for_each(|(v, n)| *v += amplitude * (n - 0.5));
    }

    /// Mean and standard deviation of the texels.
    pub fn mean_std(&self) -> (f32, f32) {
        let n = self.data.len().max(1) as f64;
        let mean = self.data.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = self
            .data
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        (mean as f32, var.sqrt() as f32)
    }

    /// Affine rescale to the given mean and standard deviation, `v' = mean + (v − μ)·std/σ`.
    pub fn set_mean_std(&mut self, mean: f32, std: f32) {
        let (m, s) = self.mean_std();
        let k = if s > 1e-6 { std / s } else { 0.0 };
        self.data.iter_mut().for_each(|v| *v = mean + (*v - m) * k);
    }

    /// `src` tiled over a `width × height` grid at `metres_per_texel`: when shrinking, each
    /// texel is the exact mean of `src` over its footprint (box filter, from the integral image
    /// of the tiled source); when enlarging, a bilinear sample.
    pub fn resampled(src: &Canvas, width: u32, height: u32, metres_per_texel: f64) -> Canvas {
        let mut out = Canvas::new(width, height, metres_per_texel, 0.0);
        let ratio = metres_per_texel / src.metres_per_texel.max(1e-9);
        if ratio <= 1.0 {
            for y in 0..out.height as i64 {
                for x in 0..out.width as i64 {
                    let (s, t) = ((x as f64 + 0.5) * ratio, (y as f64 + 0.5) * ratio);
                    out.set(x, y, src.sample(s, t));
                }
            }
            return out;
        }
        let integral = Integral::new(src);
        let area = ratio * ratio;
        for y in 0..out.height as i64 {
            let (t0, t1) = (y as f64 * ratio, (y + 1) as f64 * ratio);
            for x in 0..out.width as i64 {
                let (s0, s1) = (x as f64 * ratio, (x + 1) as f64 * ratio);
                let sum = integral.at(s1, t1) - integral.at(s0, t1) - integral.at(s1, t0)
                    + integral.at(s0, t0);
                out.set(x, y, (sum / area) as f32);
            }
        }
        out
    }

    /// Swaps rows and columns.
    pub fn transposed(&self) -> Canvas {
        let mut out = Canvas::new(self.height, self.width, self.metres_per_texel, 0.0);
        for y in 0..self.height as i64 {
            for x in 0..self.width as i64 {
                out.set(y, x, self.get(x, y));
            }
        }
        out
    }
}
