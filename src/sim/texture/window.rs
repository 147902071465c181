//! One facade window: frame, reveal, glass showing reflections or a lit room, glazing bars,
//! blinds or curtains, things behind the glass, a sill, a rain streak and sometimes an
//! air-conditioning unit.

use super::canvas::Canvas;
use super::facade::FacadeStyle;
use super::noise::{hash3, unit_from_hash, Rng};

/// One window in `[x0, x1) × [y0, y1)`: frame, reveal shadow, glass (reflections of `glow`,
/// a 1 m-scale noise; or lit), random glazing bars, curtains or blinds, silhouettes of
/// objects behind the glass, a sill and a rain streak below it.
pub(super) fn window(
    c: &mut Canvas,
    rng: &mut Rng,
    style: &FacadeStyle,
    glow: &[f32],
    r: [i64; 4],
) {
    // Per-window jitter of the opening (±1 texel per side) and of the frame's paint, so that
    // corners differ between otherwise identical windows.
    let jitter = |rng: &mut Rng| i64::from(rng.below(3)) - 1;
    let [x0, y0, x1, y1] = [
        r[0] + jitter(rng),
        r[1] + jitter(rng),
        r[2] + jitter(rng),
        r[3] + jitter(rng),
    ];
    let frame_tone = (style.frame_tone + rng.range(-30.0, 30.0)).clamp(0.0, 255.0);
    let frame_px = 2 + i64::from(rng.chance(0.3));
    let (ww, wh) = ((x1 - x0).max(1), (y1 - y0).max(1));
    let lit = rng.chance(style.lit_fraction);
    let glass = if lit {
        rng.range(205.0, 245.0)
    } else {
        rng.range(25.0, 115.0)
    };
    let gradient = rng.range(-40.0, 40.0);
    let reflection = if lit {
        rng.range(40.0, 70.0)
    } else {
        rng.range(60.0, 110.0)
    };
    let width = c.width as i64;
    let glow_rows = (glow.len() as i64 / width.max(1)).max(1);
    c.map_rect(x0, y0, x1, y1, |x, y, _| {
        let v = (y - y0) as f32 / wh as f32;
        let i = (y.rem_euclid(glow_rows) * width + x.rem_euclid(width)) as usize;
        glass + gradient * (v - 0.5) + reflection * (glow.get(i).copied().unwrap_or(0.5) - 0.5)
    });
    if !lit {
        // The street reflected: a few blocky bright and dark panes of the facade opposite.
        for _ in 0..2 + rng.below(4) {
            let (bw, bh) = (3 + i64::from(rng.below(6)), 3 + i64::from(rng.below(8)));
            let (bx, by) = (
                x0 + i64::from(rng.below(ww.max(1) as u32)),
                y0 + i64::from(rng.below(wh.max(1) as u32)),
            );
            let delta = rng.range(-35.0, 60.0);
            c.map_rect(bx, by, (bx + bw).min(x1), (by + bh).min(y1), |_, _, v| {
                v + delta
            });
        }
    }
    // Things behind the glass: 0-3 blocky silhouettes standing on the sill; in lit rooms also
    // 2-4 lamps, shelves and pictures anywhere in the opening.
    if lit {
        for _ in 0..2 + rng.below(3) {
            let ow = 2 + i64::from(rng.below((ww / 3).max(1) as u32));
            let oh = 1 + i64::from(rng.below((wh / 3).max(1) as u32));
            let ox = x0 + i64::from(rng.below((ww - ow).max(1) as u32));
            let oy = y0 + i64::from(rng.below((wh - oh).max(1) as u32));
            let tone = rng.range(60.0, 255.0);
            if rng.chance(0.5) {
                c.fill_rect(ox, oy, ox + ow, oy + oh, tone);
            } else {
                c.frame_rect(ox, oy, ox + ow + 2, oy + oh + 2, 1, tone);
            }
        }
    }
    for _ in 0..rng.below(4) {
        let (ow, oh) = (
            2 + i64::from(rng.below((ww / 2).max(1) as u32)),
            2 + i64::from(rng.below((wh / 2).max(1) as u32)),
        );
        let ox = x0 + i64::from(rng.below((ww - ow).max(1) as u32));
        let tone = if lit {
            rng.range(40.0, 150.0)
        } else {
            rng.range(10.0, 200.0)
        };
        c.fill_rect(ox, y1 - oh, ox + ow, y1, tone);
    }
    if !lit && rng.chance(0.3) {
        // Blinds drawn down over a random fraction, slats every 2-4 texels, each slat its own
        // tilt (tone).
        let (pitch, cover) = (2 + i64::from(rng.below(3)), rng.range(0.2, 1.0));
        let tone = rng.range(150.0, 220.0);
        let bottom = y0 + (cover * wh as f32) as i64;
        let slat_seed = rng.next_u64();
        c.map_rect(x0, y0, x1, bottom, |_, y, _| {
            let slat = (y - y0) / pitch;
            let tilt = 0.8 + 0.3 * unit_from_hash(hash3(slat_seed, slat as u64, 0));
            if (y - y0) % pitch == 0 {
                tone * 0.6
            } else {
                tone * tilt
            }
        });
    } else if rng.chance(0.45) {
        // Curtains from one or both sides with irregular vertical folds.
        let tone = rng.range(110.0, 230.0);
        let (left, right) = (rng.range(0.0, 0.45), rng.range(0.0, 0.45));
        let (xl, xr) = (
            x0 + (left * ww as f32) as i64,
            x1 - (right * ww as f32) as i64,
        );
        let fold_seed = rng.next_u64();
        c.map_rect(x0, y0, x1, y1, |x, _, v| {
            if x < xl || x >= xr {
                tone * (0.7 + 0.35 * unit_from_hash(hash3(fold_seed, x as u64, 1)))
            } else {
                v
            }
        });
    }
    // Reveal: shadow under the lintel and on one side.
    c.map_rect(x0, y0, x1, y0 + 3, |_, _, v| v * 0.45);
    c.map_rect(x0, y0, x0 + 2, y1, |_, _, v| v * 0.6);
    c.frame_rect(x0, y0, x1, y1, frame_px, frame_tone);
    if style.mullions {
        let xm = x0 + (rng.range(0.35, 0.65) * ww as f32) as i64;
        let ym = y0 + (rng.range(0.2, 0.45) * wh as f32) as i64;
        let bar = 1 + i64::from(rng.chance(0.5));
        c.fill_rect(xm - 1, y0, xm - 1 + bar, y1, frame_tone);
        c.fill_rect(x0, ym, x1, ym + bar, frame_tone);
    }
    let sill_tone = (style.wall_tone + rng.range(30.0, 80.0)).min(245.0);
    let (sl, sr) = (1 + i64::from(rng.below(4)), 1 + i64::from(rng.below(4)));
    c.fill_rect(x0 - sl, y1, x1 + sr, y1 + 2, sill_tone);
    c.map_rect(x0 - sl, y1 + 2, x1 + sr, y1 + 3, |_, _, v| v * 0.5);
    let streak_len = rng.range(5.0, 20.0) as i64;
    let sx = x0 + rng.below(ww as u32) as i64;
    c.map_rect(sx, y1 + 3, sx + 2, y1 + 3 + streak_len, |_, y, v| {
        v * (0.75 + 0.25 * (y - y1 - 3) as f32 / streak_len.max(1) as f32)
    });
    if rng.chance(0.15) {
        // An air-conditioning unit under the sill: a box with a grille.
        let (ax, ay) = (x0 + i64::from(rng.below((ww / 2).max(1) as u32)), y1 + 4);
        c.fill_rect(ax, ay, ax + 14, ay + 9, 200.0);
        for k in 0..3 {
            c.fill_rect(ax + 2, ay + 2 + 2 * k, ax + 12, ay + 3 + 2 * k, 90.0);
        }
    }
}
