//! A continuous test scene (blobs and rotated bars with soft edges) that can be rendered
//! under any exact mapping, so a transformed image needs no resampling of another image.

use crate::rng::SplitMix64;
use crate::vision::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// One shape of the scene, in scene coordinates (pixels of the untransformed image).
enum Shape {
    Blob {
        c: Vector2<f64>,
        sigma: f64,
        amp: f64,
    },
    Bar {
        c: Vector2<f64>,
        half: Vector2<f64>,
        rot: Matrix2<f64>,
        amp: f64,
    },
}

/// A random scene covering `[0, w] × [0, h]`.
pub struct Scene {
    shapes: Vec<Shape>,
}

impl Scene {
    pub fn new(seed: u64, w: f64, h: f64) -> Self {
        let mut rng = SplitMix64::new(seed, 41);
        let area = w * h;
        let n_blobs = (area / 400.0) as usize;
        let n_bars = (area / 1200.0) as usize;
        let mut shapes = Vec::with_capacity(n_blobs + n_bars);
        let sign = |rng: &mut SplitMix64| if rng.chance(0.5) { 1.0 } else { -1.0 };
        for _ in 0..n_blobs {
            shapes.push(Shape::Blob {
                c: Vector2::new(rng.range(0.0, w), rng.range(0.0, h)),
                sigma: rng.range(1.5, 7.0),
                amp: sign(&mut rng) * rng.range(30.0, 80.0),
            });
        }
        for _ in 0..n_bars {
            let a: f64 = rng.range(0.0, std::f64::consts::PI);
            shapes.push(Shape::Bar {
                c: Vector2::new(rng.range(0.0, w), rng.range(0.0, h)),
                half: Vector2::new(rng.range(3.0, 16.0), rng.range(2.0, 8.0)),
                rot: Matrix2::new(a.cos(), a.sin(), -a.sin(), a.cos()),
                amp: sign(&mut rng) * rng.range(20.0, 50.0),
            });
        }
        Self { shapes }
    }

    /// Grey level at scene point `p` (before clamping).
    pub fn value(&self, p: Vector2<f64>) -> f64 {
        let soft = |d: f64| 1.0 / (1.0 + (-d / 0.6).exp());
        let mut v = 128.0;
        for s in &self.shapes {
            match s {
                Shape::Blob { c, sigma, amp } => {
                    let d2 = (p - c).norm_squared();
                    if d2 < 25.0 * sigma * sigma {
                        v += amp * (-0.5 * d2 / (sigma * sigma)).exp();
                    }
                }
                Shape::Bar { c, half, rot, amp } => {
                    let q = rot * (p - c);
                    if q.x.abs() < half.x + 6.0 && q.y.abs() < half.y + 6.0 {
                        v += amp * soft(half.x - q.x.abs()) * soft(half.y - q.y.abs());
                    }
                }
            }
        }
        v
    }

    /// A `w × h` image whose pixel `q` shows scene point `scene_from_image(q)`, grey mapped
    /// by `tone`.
    pub fn render(
        &self,
        w: u32,
        h: u32,
        scene_from_image: impl Fn(Vector2<f64>) -> Vector2<f64>,
        tone: impl Fn(f64) -> f64,
    ) -> GrayImage {
        let mut img = GrayImage::new(w, h, 0);
        for y in 0..h {
            for x in 0..w {
                let p = scene_from_image(Vector2::new(f64::from(x), f64::from(y)));
                let v = tone(self.value(p));
                img.set(x, y, v.round().clamp(0.0, 255.0) as u8);
            }
        }
        img
    }
}

/// Rotation by `angle` (image axes, y down) and scaling by `scale` about `centre`: the map
/// from untransformed to transformed pixels.
pub fn similarity(
    angle: f64,
    scale: f64,
    centre: Vector2<f64>,
) -> impl Fn(Vector2<f64>) -> Vector2<f64> {
    let (c, s) = (angle.cos(), angle.sin());
    move |p: Vector2<f64>| {
        let d = p - centre;
        centre + scale * Vector2::new(c * d.x - s * d.y, s * d.x + c * d.y)
    }
}
