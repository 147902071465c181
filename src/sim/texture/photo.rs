//! Photo textures made tileable, and procedural stand-ins for each photo when it is missing.

use super::canvas::Canvas;
use super::noise::{fractal_noise, hash3, unit_from_hash, Rng};
use crate::sim::scene::Texture;

/// Texel size of `brick.png` (512², bricks ~130 texels long ≈ 0.215 m): ≈ 1.7 mm.
pub const BRICK_PHOTO_METRES_PER_TEXEL: f64 = 0.0017;
/// Texel size of `grass.png` (blades ~5 texels ≈ 5 mm wide).
pub const GRASS_PHOTO_METRES_PER_TEXEL: f64 = 0.001;
/// Texel size of `gravel.png` (stones ~20 texels ≈ 2.5 cm).
pub const GRAVEL_PHOTO_METRES_PER_TEXEL: f64 = 0.0012;

/// Makes a photo periodic: separably per axis, `out = μ + (w·(a − μ) + (1 − w)·(b − μ)) / √(w² + (1 − w)²)`
/// with `b` the image shifted by half its size along that axis and `w = min(1, d_edge / (f·size))`
/// (`f = blend_frac`, at most 0.5), so the wrap seam of `a` is replaced by the seamless centre of
/// `b` and the contrast is kept.
pub fn make_tileable(photo: &Texture, blend_frac: f32) -> Texture {
    let c = Canvas::from_texture(photo);
    let (mean, _) = c.mean_std();
    let f = blend_frac.clamp(0.01, 0.5);
    let x_done = blend_axis(&c, mean, f, true);
    blend_axis(&x_done, mean, f, false).to_texture()
}

fn blend_axis(c: &Canvas, mean: f32, f: f32, along_x: bool) -> Canvas {
    let mut out = c.clone();
    let size = if along_x { c.width } else { c.height } as i64;
    let ramp = (f * size as f32).max(1.0);
    for y in 0..c.height as i64 {
        for x in 0..c.width as i64 {
            let d = if along_x { x } else { y };
            let edge = (d as f32 + 0.5).min(size as f32 - d as f32 - 0.5);
            let w = (edge / ramp).min(1.0);
            let b = if along_x {
                c.get(x + size / 2, y)
            } else {
                c.get(x, y + size / 2)
            };
            let a = c.get(x, y);
            let norm = (w * w + (1.0 - w) * (1.0 - w)).sqrt();
            out.set(
                x,
                y,
                mean + (w * (a - mean) + (1.0 - w) * (b - mean)) / norm,
            );
        }
    }
    out
}

/// Stand-in for `brick.png`: 512² stretcher bond with the photo's orientation (bricks long along
/// the vertical axis), 130 × 30 texel bricks with 5-texel mortar, per-brick tone and fine grain.
pub fn brick_fallback(seed: u64) -> Texture {
    let (w, h) = (512u32, 520u32);
    let mut c = Canvas::new(w, h, BRICK_PHOTO_METRES_PER_TEXEL, 0.0);
    let grain = fractal_noise(w, h, 64, 3, 0.5, seed ^ 1);
    let (brick_long, brick_short, mortar) = (130i64, 32i64, 5i64);
    for y in 0..i64::from(h) {
        for x in 0..i64::from(w) {
            let column = x.div_euclid(brick_short);
            let shift = if column % 2 == 0 { 0 } else { brick_long / 2 };
            let row = (y + shift).div_euclid(brick_long);
            let in_mortar =
                x.rem_euclid(brick_short) < mortar || (y + shift).rem_euclid(brick_long) < mortar;
            let tone = 95.0 + 60.0 * unit_from_hash(hash3(seed, column as u64, row as u64));
            let base = if in_mortar { 185.0 } else { tone };
            c.set(
                x,
                y,
                base + 40.0 * (grain[(y * i64::from(w) + x) as usize] - 0.5),
            );
        }
    }
    c.to_texture()
}

/// Stand-in for `grass.png`: 512², a dark fractal base under ~6000 random short bright blades.
pub fn grass_fallback(seed: u64) -> Texture {
    let size = 512u32;
    let mut c = Canvas::new(size, size, GRASS_PHOTO_METRES_PER_TEXEL, 0.0);
    let base = fractal_noise(size, size, 16, 4, 0.55, seed);
    c.data
        .iter_mut()
        .zip(&base)
        .for_each(|(v, n)| *v = 50.0 + 70.0 * n);
    let mut rng = Rng::new(seed ^ 0x0067_7261_7373);
    for _ in 0..6000 {
        let (x0, y0) = (rng.range(0.0, size as f32), rng.range(0.0, size as f32));
        let angle = rng.range(0.0, std::f32::consts::PI);
        let len = rng.range(8.0, 40.0);
        let tone = rng.range(110.0, 230.0);
        let (dx, dy) = (angle.cos(), angle.sin());
        for k in 0..len as i32 {
            let (x, y) = (x0 + dx * k as f32, y0 + dy * k as f32);
            for o in 0..2 {
                c.set(x as i64 + o, y as i64, tone);
            }
        }
    }
    c.to_texture()
}

/// Stand-in for `gravel.png`: 512² Worley stones (one feature point per 24-texel cell), each
/// stone its own tone with a lit top-left and dark gaps where `F2 − F1` is small.
pub fn gravel_fallback(seed: u64) -> Texture {
    let (size, cell) = (512i64, 24i64);
    let cells = size / cell + i64::from(size % cell != 0);
    let period = cells * cell;
    let point = |cx: i64, cy: i64| {
        let (wx, wy) = (cx.rem_euclid(cells) as u64, cy.rem_euclid(cells) as u64);
        let h = hash3(seed, wx, wy);
        let px = (cx as f32 + unit_from_hash(h)) * cell as f32;
        let py = (cy as f32 + unit_from_hash(h.rotate_left(24))) * cell as f32;
        (px, py, unit_from_hash(h.rotate_left(48)))
    };
    let mut c = Canvas::new(
        period as u32,
        period as u32,
        GRAVEL_PHOTO_METRES_PER_TEXEL,
        0.0,
    );
    for y in 0..period {
        for x in 0..period {
            let (cx, cy) = (x / cell, y / cell);
            let (mut f1, mut f2, mut tone, mut dir) = (f32::MAX, f32::MAX, 0.0, (0.0, 0.0));
            for j in -1..=1 {
                for i in -1..=1 {
                    let (px, py, t) = point(cx + i, cy + j);
                    let (dx, dy) = (x as f32 + 0.5 - px, y as f32 + 0.5 - py);
                    let d = (dx * dx + dy * dy).sqrt();
                    if d < f1 {
                        (f2, f1, tone, dir) = (f1, d, t, (dx, dy));
                    } else if d < f2 {
                        f2 = d;
                    }
                }
            }
            let shade = -(dir.0 + dir.1) / (cell as f32);
            let gap = ((f2 - f1) / 3.0).min(1.0);
            c.set(
                x,
                y,
                (70.0 + 120.0 * tone + 50.0 * shade) * (0.25 + 0.75 * gap),
            );
        }
    }
    c.to_texture()
}
