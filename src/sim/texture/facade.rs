//! Building facades: a wall (the brick photo or plaster) under a grid of windows per floor, with
//! frames, sills, varying glass reflectance, some lit windows, a door and shop signs of random
//! blocky glyphs, so that small image patches are distinctive.
//!
//! Layout: the texture's bottom row is street level when the face's `offset_m[1] = 0` (the
//! renderer maps `t = (−z + offset_v) / mpt`); it covers `floors` floors and `bays` window bays
//! and repeats beyond them.

use super::canvas::Canvas;
use super::noise::{fractal_noise, Rng};
use super::window::window;
use crate::sim::scene::Texture;

/// What a facade's wall is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WallKind {
    /// The brick photo (or its stand-in), bricks laid horizontally.
    Brick,
    /// Smooth plaster: fractal noise only.
    Plaster,
}

/// Parameters of one facade texture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FacadeStyle {
    pub floors: u32,
    pub bays: u32,
    pub floor_height_m: f64,
    pub bay_width_m: f64,
    pub window_width_m: f64,
    pub window_height_m: f64,
    /// Window bottom above its floor level.
    pub sill_height_m: f64,
    pub wall: WallKind,
    /// Mean wall grey level and its texel standard deviation.
    pub wall_tone: f32,
    pub wall_contrast: f32,
    pub frame_tone: f32,
    /// A cross of glazing bars in each window.
    pub mullions: bool,
    /// Fraction of windows lit from inside: bright glass with a room's lamps, shelves and
    /// pictures (albedo only; `Texture` has no emissive channel, so at night give such faces
    /// an emissive material).
    pub lit_fraction: f32,
    /// Ground floor with a door, shop windows and a sign band of glyphs.
    pub shopfront: bool,
    pub metres_per_texel: f64,
}

impl FacadeStyle {
    /// A random plausible style: 12 floors of 3.0-3.6 m, 5-8 bays of 2.6-3.6 m, 4 cm texels.
    pub fn random(rng: &mut Rng) -> Self {
        let floor_height_m = f64::from(rng.range(3.0, 3.6));
        let bay_width_m = f64::from(rng.range(2.6, 3.6));
        Self {
            floors: 12,
            bays: 5 + rng.below(4),
            floor_height_m,
            bay_width_m,
            window_width_m: bay_width_m * f64::from(rng.range(0.35, 0.6)),
            window_height_m: floor_height_m * f64::from(rng.range(0.4, 0.55)),
            sill_height_m: f64::from(rng.range(0.8, 1.0)),
            wall: if rng.chance(0.6) {
                WallKind::Brick
            } else {
                WallKind::Plaster
            },
            wall_tone: rng.range(90.0, 190.0),
            wall_contrast: rng.range(12.0, 28.0),
            frame_tone: if rng.chance(0.5) {
                rng.range(190.0, 235.0)
            } else {
                rng.range(25.0, 60.0)
            },
            mullions: rng.chance(0.5),
            lit_fraction: rng.range(0.05, 0.25),
            shopfront: rng.chance(0.7),
            metres_per_texel: 0.04,
        }
    }
}

/// A facade texture of `bays · bay_width / mpt` × `floors · floor_height / mpt` texels.
pub fn facade(brick_photo: &Texture, style: &FacadeStyle, seed: u64) -> Texture {
    let mpt = style.metres_per_texel.max(1e-3);
    let px = |m: f64| (m / mpt).round() as i64;
    let (bay_px, floor_px) = (
        px(style.bay_width_m).max(4),
        px(style.floor_height_m).max(4),
    );
    let (w, h) = (
        bay_px * i64::from(style.bays.max(1)),
        floor_px * i64::from(style.floors.max(1)),
    );
    let mut rng = Rng::new(seed);
    let mut c = wall(brick_photo, style, w as u32, h as u32, seed);
    // Floor lines: a light string course at every floor level.
    for f in 1..i64::from(style.floors) {
        let y = h - f * floor_px;
        let tone = (style.wall_tone + 35.0).min(240.0);
        c.fill_rect(0, y - 2, w, y, tone);
        c.fill_rect(0, y, w, y + 1, style.wall_tone * 0.55);
    }
    // What the glass shows (reflections outside, rooms inside): noise from 1 m down to 0.12 m
    // over the whole facade, so no two windows match.
    let glow = fractal_noise(
        w as u32,
        h as u32,
        ((w as f64 * mpt).round() as u32).max(1),
        5,
        0.8,
        seed ^ 0x676c,
    );
    let (win_w, win_h, sill) = (
        px(style.window_width_m).max(3),
        px(style.window_height_m).max(3),
        px(style.sill_height_m),
    );
    for f in 0..i64::from(style.floors) {
        let floor_bottom = h - f * floor_px;
        for b in 0..i64::from(style.bays) {
            let centre = b * bay_px + bay_px / 2;
            if f == 0 && style.shopfront {
                continue;
            }
            let x0 = centre - win_w / 2;
            let y1 = floor_bottom - sill;
            window(
                &mut c,
                &mut rng,
                style,
                &glow,
                [x0, y1 - win_h, x0 + win_w, y1],
            );
        }
    }
    if style.shopfront {
        shopfront(&mut c, &mut rng, style, &glow, bay_px, floor_px, h);
    } else {
        let b = i64::from(rng.below(style.bays.max(1)));
        door(&mut c, &mut rng, style, b * bay_px + bay_px / 2, h);
    }
    // A drainpipe with brackets down one bay boundary.
    let px_pipe = i64::from(rng.below(style.bays.max(1))) * bay_px + 1;
    c.fill_rect(px_pipe, 0, px_pipe + 3, h, style.wall_tone * 0.45);
    for y in (7..h).step_by(floor_px.max(8) as usize / 2) {
        c.fill_rect(px_pipe - 1, y, px_pipe + 4, y + 1, style.wall_tone * 0.3);
    }
    // Tags and posters at street level.
    for _ in 0..1 + rng.below(3) {
        let tx = i64::from(rng.below(w as u32));
        let ty = h - px(2.0) - i64::from(rng.below(px(0.8).max(1) as u32));
        let tone = rng.range(10.0, 245.0);
        glyph_line(
            &mut c,
            &mut rng,
            [tx, ty, tx + px(1.5), ty + px(0.35).max(7)],
            tone,
        );
    }
    c.to_texture()
}

fn wall(brick_photo: &Texture, style: &FacadeStyle, w: u32, h: u32, seed: u64) -> Canvas {
    let mpt = style.metres_per_texel;
    let mut c = match style.wall {
        WallKind::Brick => {
            let bricks = Canvas::from_texture(brick_photo).transposed();
            Canvas::resampled(&bricks, w, h, mpt)
        }
        WallKind::Plaster => {
            let mut c = Canvas::new(w, h, mpt, 0.0);
            c.data = fractal_noise(w, h, (w / 4).max(1), 3, 0.6, seed ^ 0x706c);
            c
        }
    };
    c.set_mean_std(style.wall_tone, style.wall_contrast);
    // Weathering: 0.5-3 m blotches.
    let cells = ((f64::from(w) * mpt / 3.0).round() as u32).max(1);
    let dirt = fractal_noise(w, h, cells, 4, 0.5, seed ^ 0x6469_7274);
    c.add_noise(
        &dirt,
        0.5 * style.wall_tone.min(255.0 - style.wall_tone) + 10.0,
    );
    c
}

fn door(c: &mut Canvas, rng: &mut Rng, style: &FacadeStyle, centre: i64, street: i64) {
    let mpt = style.metres_per_texel;
    let (dw, dh) = (((1.1 / mpt) as i64).max(3), ((2.3 / mpt) as i64).max(4));
    let (x0, y0) = (centre - dw / 2, street - dh);
    let tone = rng.range(20.0, 90.0);
    c.fill_rect(x0, y0, x0 + dw, street, tone);
    // Panels and a handle.
    c.frame_rect(x0 + 3, y0 + 3, x0 + dw - 3, y0 + dh / 2, 1, tone + 40.0);
    c.frame_rect(
        x0 + 3,
        y0 + dh / 2 + 2,
        x0 + dw - 3,
        street - 3,
        1,
        tone + 40.0,
    );
    c.fill_rect(
        x0 + dw - 5,
        y0 + dh / 2,
        x0 + dw - 3,
        y0 + dh / 2 + 2,
        230.0,
    );
    c.frame_rect(x0 - 2, y0 - 2, x0 + dw + 2, street, 2, style.frame_tone);
}

fn shopfront(
    c: &mut Canvas,
    rng: &mut Rng,
    style: &FacadeStyle,
    glow: &[f32],
    bay_px: i64,
    floor_px: i64,
    street: i64,
) {
    let door_bay = i64::from(rng.below(style.bays.max(1)));
    let sign_top = street - floor_px + floor_px / 8;
    let sign_bottom = sign_top + (floor_px / 4).max(8);
    for b in 0..i64::from(style.bays) {
        let centre = b * bay_px + bay_px / 2;
        if b == door_bay {
            door(c, rng, style, centre, street);
            continue;
        }
        // A tall shop window from 0.4 m up to just under the sign band.
        let margin = bay_px / 10 + 1;
        let (x0, x1) = (b * bay_px + margin, (b + 1) * bay_px - margin);
        let y0 = sign_bottom + 3;
        let y1 = street - (0.4 / style.metres_per_texel) as i64;
        window(c, rng, style, glow, [x0, y0, x1, y1.max(y0 + 4)]);
    }
    // Sign band over a random run of bays, bright glyphs on dark or dark on bright.
    let first = i64::from(rng.below(style.bays.max(1)));
    let run = 1 + i64::from(rng.below(style.bays.max(1)));
    let (x0, x1) = (
        first * bay_px + 2,
        ((first + run) * bay_px - 2).min(i64::from(c.width) - 2),
    );
    let dark = rng.chance(0.5);
    let (bg, fg) = if dark {
        (rng.range(15.0, 50.0), rng.range(200.0, 250.0))
    } else {
        (rng.range(200.0, 240.0), rng.range(10.0, 60.0))
    };
    c.fill_rect(x0, sign_top, x1, sign_bottom, bg);
    c.frame_rect(x0, sign_top, x1, sign_bottom, 1, 0.5 * (bg + fg));
    glyph_line(c, rng, [x0 + 3, sign_top + 2, x1 - 3, sign_bottom - 2], fg);
}

/// Random blocky 5 × 7-cell glyphs (each cell on with p = 0.45, at least 8 on) filling the box
/// `[x0, y0, x1, y1)` left to right, one texel of spacing between cells' glyphs.
pub fn glyph_line(c: &mut Canvas, rng: &mut Rng, r: [i64; 4], tone: f32) {
    let [x0, y0, x1, y1] = r;
    let cell = ((y1 - y0) / 7).max(1);
    let (gw, gap) = (5 * cell, cell.max(2));
    let mut x = x0;
    while x + gw <= x1 {
        if rng.chance(0.12) {
            x += gw / 2 + gap;
            continue;
        }
        let mut bits: u64 = 0;
        while bits.count_ones() < 8 {
            bits = (0..35).fold(0, |acc, i| acc | (u64::from(rng.chance(0.45)) << i));
        }
        for gy in 0..7 {
            for gx in 0..5 {
                if bits >> (gy * 5 + gx) & 1 == 1 {
                    let (cx, cy) = (x + gx * cell, y0 + gy * cell);
                    c.fill_rect(cx, cy, cx + cell, cy + cell, tone);
                }
            }
        }
        x += gw + gap;
    }
}
