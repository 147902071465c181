//! Four-ray packets: the anti-aliasing samples of one pixel traversed together along their
//! centre ray.
//!
//! Boxes are listed in every cell within `margin` of their footprint. A unit ray at angle
//! `≤ θ` from the unit centre ray (same origin) is within `t·θ` of the centre ray's point at the
//! same `t`, so up to `t_max = margin/θ` every box it hits is listed in the cell the centre
//! ray is in at that `t`: one DDA walk and one read of each cell serve all four rays, and the
//! slab tests run four lanes at a time. Past `t_max` unresolved rays continue alone. Needs
//! every box at least `margin` inside the grid extent (the renderer leaves 1 m).

use super::grid::{inverse_direction, mn, mx, BoxGrid};
use super::mip::floor_i32;

/// The samples of one pixel: shared origin, four unit directions, their unit centre and the
/// largest angle (radians) between the centre and a sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Packet {
    pub(crate) o: [f32; 3],
    pub(crate) d: [[f32; 3]; 4],
    pub(crate) inv: [[f32; 3]; 4],
    pub(crate) centre: [f32; 3],
    pub(crate) theta: f32,
}

/// Boxes remembered by the per-packet mailbox.
const RECENT: usize = 8;

type F4 = [f32; 4];

#[inline(always)]
fn lanes<T>(f: impl Fn(usize) -> T) -> [T; 4] {
    [f(0), f(1), f(2), f(3)]
}

#[inline(always)]
fn scale4(a: f32, v: &F4) -> F4 {
    [a * v[0], a * v[1], a * v[2], a * v[3]]
}

#[inline(always)]
fn min4(a: F4, b: F4) -> F4 {
    [
        mn(a[0], b[0]),
        mn(a[1], b[1]),
        mn(a[2], b[2]),
        mn(a[3], b[3]),
    ]
}

#[inline(always)]
fn max4(a: F4, b: F4) -> F4 {
    [
        mx(a[0], b[0]),
        mx(a[1], b[1]),
        mx(a[2], b[2]),
        mx(a[3], b[3]),
    ]
}

impl BoxGrid {
    /// For each lane, the nearest box hit at `0 < t < limits[lane]`.
    pub(crate) fn cast4(&self, p: &Packet, limits: [f32; 4]) -> [Option<(f32, u32)>; 4] {
        let mut best = limits;
        let mut hit = [u32::MAX; 4];
        let t_packet = if p.theta > 0.0 {
            0.999 * self.margin / p.theta
        } else {
            f32::INFINITY
        };
        let t_all = mx(mx(limits[0], limits[1]), mx(limits[2], limits[3]));
        let t_end = self.walk4(p, t_packet.min(t_all), &mut best, &mut hit);
        let mut out = [None; 4];
        for lane in 0..4 {
            if hit[lane] != u32::MAX {
                out[lane] = Some((best[lane], hit[lane]));
            }
            if t_end < best[lane] {
                let d = &p.d[lane];
                if let Some(h) = self.cast(&p.o, d, &p.inv[lane], t_end, best[lane]) {
                    out[lane] = Some(h);
                }
            }
        }
        out
    }

    /// Walks the centre ray up to `t_stop`, testing all lanes in every cell; returns the
    /// distance up to which the walk was exhaustive for every lane (∞ when all are resolved;
    /// beyond it lanes may diverge by more than the margin and continue alone).
    #[inline]
    fn walk4(&self, p: &Packet, t_stop: f32, best: &mut [f32; 4], hit: &mut [u32; 4]) -> f32 {
        let (o, c) = (&p.o, &p.centre);
        let cinv = inverse_direction(c);
        let m = self.margin;
        let (mut t0, mut t1) = (0.0f32, t_stop);
        for a in 0..2 {
            let ta = -o[a] * cinv[a];
            let tb = (self.extent[a] - o[a]) * cinv[a];
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        let ta = (self.zrange[0] - m - o[2]) * cinv[2];
        let tb = (self.zrange[1] + m - o[2]) * cinv[2];
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if self.items.is_empty() || t0 >= t1 {
            // Nothing within reach of the packet before t_stop.
            return t_stop;
        }
        let inv_x = [p.inv[0][0], p.inv[1][0], p.inv[2][0], p.inv[3][0]];
        let inv_y = [p.inv[0][1], p.inv[1][1], p.inv[2][1], p.inv[3][1]];
        let inv_z = [p.inv[0][2], p.inv[1][2], p.inv[2][2], p.inv[3][2]];
        let (px, py) = (o[0] + t0 * c[0], o[1] + t0 * c[1]);
        let mut ix = floor_i32(px * self.inv_cell).clamp(0, self.nx - 1);
        let mut iy = floor_i32(py * self.inv_cell).clamp(0, self.ny - 1);
        let (step_x, step_y) = (
            if cinv[0] > 0.0 { 1 } else { -1 },
            if cinv[1] > 0.0 { 1 } else { -1 },
        );
        let bound = |i: i32, step: i32| (if step > 0 { i + 1 } else { i }) as f32 * self.cell;
        let mut t_next_x = (bound(ix, step_x) - o[0]) * cinv[0];
        let mut t_next_y = (bound(iy, step_y) - o[1]) * cinv[1];
        let (dt_x, dt_y) = (self.cell * cinv[0].abs(), self.cell * cinv[1].abs());
        let mut t_enter = t0;
        // Kept in locals (registers) during the walk, written back on return.
        let (mut nearest, mut which) = (*best, *hit);
        let (mut recent, mut next_slot) = ([u32::MAX; RECENT], 0usize);
        loop {
            let t_exit = t_next_x.min(t_next_y).min(t1);
            let cell = self.cells[(iy * self.nx + ix) as usize];
            if cell.len > 0 {
                let z_low = o[2] + c[2] * if c[2] > 0.0 { t_enter } else { t_exit } - m;
                if z_low <= cell.zmax {
                    let start = cell.start as usize;
                    let run = &self.items[start..start + cell.len as usize];
                    for (k, b) in run.iter().enumerate() {
                        // Mailbox: boxes span several cells; skip the recently tested ones.
                        if recent.contains(&b.id) {
                            continue;
                        }
                        recent[next_slot % RECENT] = b.id;
                        next_slot += 1;
                        let lo = [b.min[0] - o[0], b.min[1] - o[1], b.min[2] - o[2]];
                        let hi = [b.max[0] - o[0], b.max[1] - o[1], b.max[2] - o[2]];
                        // Four lanes as separate array operations, which the compiler turns
                        // into packed SSE instructions.
                        let (x1, x2) = (scale4(lo[0], &inv_x), scale4(hi[0], &inv_x));
                        let (y1, y2) = (scale4(lo[1], &inv_y), scale4(hi[1], &inv_y));
                        let (z1, z2) = (scale4(lo[2], &inv_z), scale4(hi[2], &inv_z));
                        let near = max4(max4(min4(x1, x2), min4(y1, y2)), min4(z1, z2));
                        let far = min4(min4(max4(x1, x2), max4(y1, y2)), max4(z1, z2));
                        let ok = lanes(|l| {
                            (near[l] <= far[l]) & (near[l] > 0.0) & (near[l] < nearest[l])
                        });
                        let index = (start + k) as u32;
                        nearest = lanes(|l| if ok[l] { near[l] } else { nearest[l] });
                        which = lanes(|l| if ok[l] { index } else { which[l] });
                    }
                }
            }
            let worst = mx(mx(nearest[0], nearest[1]), mx(nearest[2], nearest[3]));
            if worst <= t_exit {
                (*best, *hit) = (nearest, which);
                return f32::INFINITY;
            }
            if t_exit >= t1 {
                (*best, *hit) = (nearest, which);
                return t1;
            }
            if t_next_x < t_next_y {
                ix += step_x;
                if ix < 0 || ix >= self.nx {
                    (*best, *hit) = (nearest, which);
                    return t_exit;
                }
                t_enter = t_next_x;
                t_next_x += dt_x;
            } else {
                iy += step_y;
                if iy < 0 || iy >= self.ny {
                    (*best, *hit) = (nearest, which);
                    return t_exit;
                }
                t_enter = t_next_y;
                t_next_y += dt_y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::grid::PackedBox;
    use super::*;
    use crate::sim::texture::Rng;

    fn unit(v: [f32; 3]) -> [f32; 3] {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    }

    #[test]
    fn packets_find_what_single_rays_find() {
        let mut rng = Rng::new(8);
        // Many thin posts and some large boxes, 2 m inside a 220 × 160 m grid.
        let boxes: Vec<PackedBox> = (0..600)
            .map(|id| {
                let (x, y) = (rng.range(2.0, 190.0), rng.range(2.0, 130.0));
                let thin = rng.chance(0.6);
                let (w, d) = if thin {
                    (0.1, 0.1)
                } else {
                    (rng.range(1.0, 25.0), rng.range(1.0, 8.0))
                };
                let h = rng.range(0.5, 30.0);
                PackedBox {
                    min: [x, y, 0.0],
                    max: [x + w, y + d, h],
                    id,
                }
            })
            .collect();
        for (cell, margin) in [(2.0f32, 0.25f32), (5.0, 0.5)] {
            let grid = BoxGrid::new(&boxes, [220.0, 160.0], cell, margin);
            let mut checked = 0;
            for _ in 0..3000 {
                let o = [
                    rng.range(-20.0, 240.0),
                    rng.range(-20.0, 180.0),
                    rng.range(0.3, 35.0),
                ];
                let (az, el) = (rng.range(0.0, std::f32::consts::TAU), rng.range(-0.8, 0.8));
                let centre = [az.cos() * el.cos(), az.sin() * el.cos(), el.sin()];
                // Four rays within ~0.02 rad (a wide pixel, to exercise the hand-over).
                let spread = rng.range(0.0005, 0.02);
                let d = [0, 1, 2, 3]
                    .map(|_| unit([0, 1, 2].map(|i| centre[i] + spread * rng.range(-0.5, 0.5))));
                let theta = d
                    .iter()
                    .map(|v| {
                        (v[0] * centre[0] + v[1] * centre[1] + v[2] * centre[2])
                            .clamp(-1.0, 1.0)
                            .acos()
                    })
                    .fold(0.0f32, f32::max);
                let centre = unit(centre);
                let inv = d.map(|v| inverse_direction(&v));
                let limits = d.map(|v| {
                    if v[2] < 0.0 {
                        -o[2] / v[2]
                    } else {
                        f32::INFINITY
                    }
                });
                let packet = Packet {
                    o,
                    d,
                    inv,
                    centre,
                    theta: theta + 1e-4,
                };
                let got = grid.cast4(&packet, limits);
                for l in 0..4 {
                    let want = grid.cast(&o, &d[l], &inv[l], 0.0, limits[l]);
                    match (want, got[l]) {
                        (None, None) => {}
                        (Some((tw, _)), Some((tg, _))) => {
                            assert!((tw - tg).abs() < 1e-3, "t {tw} vs {tg}");
                            checked += 1;
                        }
                        _ => panic!(
                            "lane {l}: single {want:?} packet {:?} (spread {spread})",
                            got[l]
                        ),
                    }
                }
            }
            assert!(checked > 3000, "only {checked} hits compared");
        }
    }
}
