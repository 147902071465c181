//! 8-bit grey images, row-major, `(0, 0)` top-left.

/// An 8-bit grey image: `data[y · width + x]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl GrayImage {
    /// A `width × height` image filled with `value`.
    pub fn new(width: u32, height: u32, value: u8) -> Self {
        Self {
            width,
            height,
            data: vec![value; width as usize * height as usize],
        }
    }

    /// Wraps row-major pixels; `None` if the length is not `width · height`.
    pub fn from_vec(width: u32, height: u32, data: Vec<u8>) -> Option<Self> {
        (data.len() == width as usize * height as usize).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// Pixel at `(x, y)`; `None` outside.
    pub fn get(&self, x: u32, y: u32) -> Option<u8> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// Sets the pixel at `(x, y)` (ignored outside).
    pub fn set(&mut self, x: u32, y: u32, value: u8) {
        if x < self.width && y < self.height {
            self.data[y as usize * self.width as usize + x as usize] = value;
        }
    }

    /// Row `y` as a slice.
    pub fn row(&self, y: u32) -> &[u8] {
        let w = self.width as usize;
        &self.data[y as usize * w..(y as usize + 1) * w]
    }

    /// Bilinear sample at sub-pixel `(x, y)` (pixel centres at integers); `None` outside.
    /// The grey levels stretched linearly so the `lo` and `hi` quantiles (e.g. 0.01 and
    /// 0.99) become 0 and 255, clamped; unchanged when they are within 8 levels of each other
    /// (a flat image has no contrast to restore).
    pub fn stretched(&self, lo: f64, hi: f64) -> GrayImage {
        let mut hist = [0usize; 256];
        for &v in &self.data {
            hist[usize::from(v)] += 1;
        }
        let n = self.data.len();
        let quantile = |q: f64| {
            let target = (q * n as f64) as usize;
            let mut acc = 0;
            for (v, &c) in hist.iter().enumerate() {
                acc += c;
                if acc > target {
                    return v as f64;
                }
            }
            255.0
        };
        let (a, b) = (quantile(lo), quantile(hi));
        if b - a < 8.0 {
            return self.clone();
        }
        let scale = 255.0 / (b - a);
        let data = self
            .data
            .iter()
            .map(|&v| ((f64::from(v) - a) * scale).round().clamp(0.0, 255.0) as u8)
            .collect();
        GrayImage {
            width: self.width,
            height: self.height,
            data,
        }
    }

    pub fn sample_bilinear(&self, x: f64, y: f64) -> Option<f64> {
        if !(x >= 0.0
            && y >= 0.0
            && x <= f64::from(self.width) - 1.0
            && y <= f64::from(self.height) - 1.0)
        {
            return None;
        }
        let (x0, y0) = (x.floor() as u32, y.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - f64::from(x0), y - f64::from(y0));
        let p = |x, y| f64::from(self.data[y as usize * self.width as usize + x as usize]);
        let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
        let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates_between_pixel_centres() {
        let img = GrayImage::from_vec(2, 2, vec![0, 100, 100, 200]).expect("2x2");
        assert_eq!(img.sample_bilinear(0.5, 0.5), Some(100.0));
        assert_eq!(img.sample_bilinear(1.0, 0.0), Some(100.0));
        assert_eq!(img.sample_bilinear(1.01, 0.0), None);
        assert_eq!(img.get(1, 1), Some(200));
        assert_eq!(img.get(2, 0), None);
    }
}
