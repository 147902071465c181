//! Street surfaces and props: asphalt, sidewalk, tunnel wall/ceiling/lamp, car sides and ends,
//! tree foliage, bark, posts, sign panels and sky.

use super::canvas::Canvas;
use super::facade::glyph_line;
use super::noise::{fractal_noise, Rng};
use crate::sim::scene::Texture;

fn grain_from(photo: &Texture, w: u32, h: u32, mpt: f64, photo_mpt: Option<f64>) -> Canvas {
    let mut src = Canvas::from_texture(photo);
    if let Some(m) = photo_mpt {
        src.metres_per_texel = m;
    }
    Canvas::resampled(&src, w, h, mpt)
}

/// Asphalt, 512² at 2 cm (10.24 m tile): the gravel photo as aggregate (mean 85, σ 9), 1-3 m
/// tar blotches, repair patches and dark cracks.
pub fn asphalt(gravel: &Texture, seed: u64) -> Texture {
    let (size, mpt) = (512u32, 0.02);
    let mut c = grain_from(gravel, size, size, mpt, Some(0.004));
    c.set_mean_std(85.0, 9.0);
    c.add_noise(&fractal_noise(size, size, 5, 4, 0.5, seed), 30.0);
    let mut rng = Rng::new(seed);
    for _ in 0..3 {
        let (x, y) = (rng.below(size) as i64, rng.below(size) as i64);
        let (w, h) = (40 + rng.below(120) as i64, 20 + rng.below(60) as i64);
        let d = rng.range(-22.0, 14.0);
        c.map_rect(x, y, x + w, y + h, |_, _, v| v + d);
    }
    for _ in 0..10 {
        let (mut x, mut y) = (rng.range(0.0, size as f32), rng.range(0.0, size as f32));
        let mut angle = rng.range(0.0, std::f32::consts::TAU);
        for _ in 0..(40 + rng.below(160)) {
            c.map_rect(x as i64, y as i64, x as i64 + 1, y as i64 + 1, |_, _, v| {
                v * 0.55
            });
            angle += rng.range(-0.5, 0.5);
            (x, y) = (x + angle.cos(), y + angle.sin());
        }
    }
    c.to_texture()
}

/// Sidewalk, 512² at 2 cm: 0.64 m paving slabs with dark joints, per-slab tone 135-175, the
/// gravel photo as fine grain and a few stains.
pub fn sidewalk(gravel: &Texture, seed: u64) -> Texture {
    let (size, mpt, slab) = (512u32, 0.02, 32i64);
    let mut c = grain_from(gravel, size, size, mpt, Some(0.003));
    c.set_mean_std(0.0, 6.0);
    let mut rng = Rng::new(seed);
    let slabs = i64::from(size) / slab;
    let tones: Vec<f32> = (0..slabs * slabs)
        .map(|_| rng.range(135.0, 175.0))
        .collect();
    c.map_rect(0, 0, i64::from(size), i64::from(size), |x, y, v| {
        let joint = x % slab == 0 || y % slab == 0;
        let tone = tones[((y / slab) * slabs + x / slab) as usize];
        if joint {
            tone * 0.55 + v
        } else {
            tone + v
        }
    });
    c.add_noise(&fractal_noise(size, size, 6, 3, 0.5, seed ^ 5), 25.0);
    c.to_texture()
}

/// Tunnel wall, 512 × 256 at 2 cm (10.24 × 5.12 m; bottom row at the floor with `offset_m[1] = 0`):
/// 2.56 × 1.28 m concrete panels, stains, a dirt band over the bottom 0.6 m, a cable tray and an
/// emergency sign panel of glyphs.
pub fn tunnel_wall(seed: u64) -> Texture {
    let (w, h, mpt) = (512u32, 256u32, 0.02);
    let mut c = Canvas::new(w, h, mpt, 0.0);
    c.data = fractal_noise(w, h, 128, 2, 0.6, seed);
    c.set_mean_std(125.0, 6.0);
    c.add_noise(&fractal_noise(w, h, 8, 4, 0.55, seed ^ 1), 40.0);
    let (pw, ph) = (128i64, 64i64);
    c.map_rect(0, 0, i64::from(w), i64::from(h), |x, y, v| {
        if x % pw == 0 || y % ph == 0 {
            v * 0.6
        } else {
            v
        }
    });
    c.map_rect(
        0,
        i64::from(h) - 30,
        i64::from(w),
        i64::from(h),
        |_, y, v| v * (0.55 + 0.35 * (i64::from(h) - y) as f32 / 30.0),
    );
    c.fill_rect(0, 60, i64::from(w), 66, 70.0);
    c.fill_rect(0, 66, i64::from(w), 67, 30.0);
    let mut rng = Rng::new(seed);
    let sx = 40 + i64::from(rng.below(300));
    c.fill_rect(sx, 120, sx + 90, 160, 220.0);
    c.frame_rect(sx, 120, sx + 90, 160, 2, 40.0);
    glyph_line(&mut c, &mut rng, [sx + 6, 126, sx + 84, 154], 35.0);
    c.to_texture()
}

/// Tunnel ceiling, 512² at 2 cm: darker sooty concrete with joints every 2.56 m.
pub fn tunnel_ceiling(seed: u64) -> Texture {
    let (size, mpt) = (512u32, 0.02);
    let mut c = Canvas::new(size, size, mpt, 0.0);
    c.data = fractal_noise(size, size, 128, 2, 0.6, seed);
    c.set_mean_std(80.0, 5.0);
    c.add_noise(&fractal_noise(size, size, 6, 4, 0.55, seed ^ 2), 35.0);
    c.map_rect(0, 0, i64::from(size), i64::from(size), |x, y, v| {
        if x % 128 == 0 || y % 128 == 0 {
            v * 0.6
        } else {
            v
        }
    });
    c.to_texture()
}

/// Tunnel lamp face, 64 × 24 at 2 cm (1.28 × 0.48 m): a bright diffuser in a dark housing with
/// cross ribs (give its face an emissive material).
pub fn tunnel_lamp(_seed: u64) -> Texture {
    let mut c = Canvas::new(64, 24, 0.02, 250.0);
    c.frame_rect(0, 0, 64, 24, 3, 45.0);
    for x in [16i64, 32, 48] {
        c.fill_rect(x, 3, x + 1, 21, 170.0);
    }
    c.to_texture()
}

/// Car side, 4.48 × 1.5 m at 2 cm (224 × 75; left column at the car's rear with `offset_m` = the
/// box corner): body of tone `body`, a dark window band, door seams, handles, two wheels and a
/// dark sill.
pub fn car_side(seed: u64, body: f32) -> Texture {
    let (w, h) = (224i64, 75i64);
    let mut c = Canvas::new(w as u32, h as u32, 0.02, body);
    c.add_noise(&fractal_noise(w as u32, h as u32, 4, 3, 0.5, seed), 18.0);
    let mut rng = Rng::new(seed);
    let glass = rng.range(20.0, 60.0);
    c.fill_rect(40, 6, 190, 30, glass);
    c.map_rect(40, 6, 190, 12, |_, _, v| v + 35.0);
    c.fill_rect(112, 6, 116, 30, body * 0.6);
    c.fill_rect(0, 30, w, 32, body * 0.7);
    for x in [70i64, 112, 160] {
        c.fill_rect(x, 30, x + 1, 62, body * 0.5);
    }
    for x in [92i64, 140] {
        c.fill_rect(x, 38, x + 8, 40, 225.0);
    }
    c.fill_rect(0, 62, w, h, 30.0);
    for cx in [40i64, 184] {
        c.map_rect(cx - 17, 43, cx + 17, h, |x, y, v| {
            let r2 = (x - cx).pow(2) + (y - 60).pow(2);
            if r2 < 64 {
                150.0
            } else if r2 < 289 {
                18.0
            } else {
                v
            }
        });
    }
    c.to_texture()
}

/// Car front or back, 1.8 × 1.5 m at 2 cm (90 × 75): window, two lamps, a plate of glyphs, bumper.
pub fn car_end(seed: u64, body: f32) -> Texture {
    let (w, h) = (90i64, 75i64);
    let mut c = Canvas::new(w as u32, h as u32, 0.02, body);
    let mut rng = Rng::new(seed);
    c.fill_rect(10, 4, 80, 28, rng.range(20.0, 70.0));
    c.fill_rect(4, 36, 20, 44, 235.0);
    c.fill_rect(70, 36, 86, 44, 235.0);
    c.fill_rect(30, 46, 60, 56, 230.0);
    glyph_line(&mut c, &mut rng, [32, 47, 58, 55], 20.0);
    c.fill_rect(0, 58, w, 66, 35.0);
    c.fill_rect(0, 66, w, h, 20.0);
    c.to_texture()
}

/// Tree foliage, 256² at 1.5 cm: the grass photo enlarged (as ~2 mm texels → leafy clumps),
/// darkened in the gaps between clumps by thresholded fractal noise.
pub fn foliage(grass: &Texture, seed: u64) -> Texture {
    let (size, mpt) = (256u32, 0.015);
    let mut c = grain_from(grass, size, size, mpt, Some(0.0075));
    c.set_mean_std(95.0, 35.0);
    let clumps = fractal_noise(size, size, 8, 3, 0.5, seed);
    c.data
        .iter_mut()
        .zip(&clumps)
        .for_each(|(v, n)| *v *= (0.35 + 1.3 * (n - 0.3)).clamp(0.25, 1.2));
    c.to_texture()
}

/// Bark, 128 × 256 at 1 cm: dark vertical furrows.
pub fn bark(seed: u64) -> Texture {
    let (w, h) = (128u32, 256u32);
    let mut c = Canvas::new(w, h, 0.01, 0.0);
    let streaks = fractal_noise(w, h, 32, 3, 0.5, seed);
    for y in 0..i64::from(h) {
        for x in 0..i64::from(w) {
            // Stretch vertically: sample the noise at y / 8.
            let n = streaks[((y / 8) * i64::from(w) + x) as usize];
            c.set(x, y, 40.0 + 70.0 * n);
        }
    }
    c.to_texture()
}

/// Metal post, 32 × 256 at 1 cm: grey with vertical brushing, a reflective band every 1.28 m.
pub fn post(seed: u64) -> Texture {
    let (w, h) = (32u32, 256u32);
    let mut c = Canvas::new(w, h, 0.01, 0.0);
    let n = fractal_noise(w, h, 16, 2, 0.5, seed);
    c.map_rect(0, 0, i64::from(w), i64::from(h), |x, y, _| {
        120.0 + 40.0 * n[(y * i64::from(w) + x) as usize]
    });
    c.fill_rect(0, 0, i64::from(w), 8, 230.0);
    c.fill_rect(0, 128, i64::from(w), 136, 30.0);
    c.to_texture()
}

/// Street sign or billboard, 128 × 64 at 2 cm (2.56 × 1.28 m): a framed plate of glyphs.
pub fn sign_panel(seed: u64) -> Texture {
    let mut rng = Rng::new(seed);
    let dark = rng.chance(0.5);
    let (bg, fg) = if dark { (30.0, 235.0) } else { (225.0, 25.0) };
    let mut c = Canvas::new(128, 64, 0.02, bg);
    c.frame_rect(0, 0, 128, 64, 3, 128.0);
    glyph_line(&mut c, &mut rng, [8, 8, 120, 30], fg);
    glyph_line(&mut c, &mut rng, [8, 36, 120, 58], fg);
    c.to_texture()
}

/// Sky, 256² at 0.5 m: soft clouds, 170-250.
pub fn sky(seed: u64) -> Texture {
    let mut c = Canvas::new(256, 256, 0.5, 0.0);
    c.data = fractal_noise(256, 256, 4, 5, 0.55, seed);
    c.data.iter_mut().for_each(|v| *v = 170.0 + 80.0 * *v);
    c.to_texture()
}
