//! Acceleration structures: a uniform 2D grid over the ground plane whose cells list the boxes
//! overlapping them (traversed by 2D DDA, Amanatides & Woo 1987), and a grid of ground patches.
//!
//! Coordinates are `f32` in the render frame: world ENU shifted by the scene's south-west
//! corner (x, y only; z stays world z), which keeps millimetre precision over 10 km.

use super::mip::floor_i32;

/// An axis-aligned box in the render frame, with its index (static or dynamic list); 32
/// bytes, aligned, so a cell's run is read in whole cache lines.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct PackedBox {
    pub(crate) min: [f32; 3],
    pub(crate) id: u32,
    pub(crate) max: [f32; 3],
}

impl PackedBox {
    /// Slab test: the entry distance `t_near` when the ray `o + t·d` (`inv = 1/d`) enters the
    /// box at `0 < t_near < t_best`. A ray starting inside the box does not see it.
    #[inline(always)]
    pub(crate) fn hit(&self, o: &[f32; 3], inv: &[f32; 3], t_best: f32) -> Option<f32> {
        let tx1 = (self.min[0] - o[0]) * inv[0];
        let tx2 = (self.max[0] - o[0]) * inv[0];
        let ty1 = (self.min[1] - o[1]) * inv[1];
        let ty2 = (self.max[1] - o[1]) * inv[1];
        let tz1 = (self.min[2] - o[2]) * inv[2];
        let tz2 = (self.max[2] - o[2]) * inv[2];
        let near = mx(mx(mn(tx1, tx2), mn(ty1, ty2)), mn(tz1, tz2));
        let far = mn(mn(mx(tx1, tx2), mx(ty1, ty2)), mx(tz1, tz2));
        ((near <= far) & (near > 0.0) & (near < t_best)).then_some(near)
    }

    /// Face entered by the ray (order of [`crate::sim::scene::FACE_NAMES`]: −x, +x, −y, +y, −z, +z).
    #[inline]
    pub(crate) fn entry_face(&self, o: &[f32; 3], inv: &[f32; 3]) -> usize {
        let near = |a: usize| mn((self.min[a] - o[a]) * inv[a], (self.max[a] - o[a]) * inv[a]);
        let (nx, ny, nz) = (near(0), near(1), near(2));
        // The slab entered last is the face hit; ties go to the lower axis.
        let axis = if nx >= ny && nx >= nz {
            0
        } else if ny >= nz {
            1
        } else {
            2
        };
        2 * axis + usize::from(inv[axis] < 0.0)
    }
}

/// `min` without NaN handling (one `minss`); slab distances are never NaN.
#[inline(always)]
pub(crate) fn mn(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` without NaN handling.
#[inline(always)]
pub(crate) fn mx(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `1/d` per axis with zero components replaced by `±1e-20` so slabs never produce NaN.
#[inline(always)]
pub(crate) fn inverse_direction(d: &[f32; 3]) -> [f32; 3] {
    let inv = |v: f32| {
        1.0 / if v.abs() < 1e-20 {
            1e-20f32.copysign(v)
        } else {
            v
        }
    };
    [inv(d[0]), inv(d[1]), inv(d[2])]
}

#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Cell {
    pub(super) start: u32,
    pub(super) len: u32,
    /// Highest box top in the cell.
    pub(super) zmax: f32,
}

/// Uniform grid of cells `cell_m` wide over `[0, extent_x] × [0, extent_y]`.
#[derive(Debug, Clone)]
pub(crate) struct BoxGrid {
    pub(super) cell: f32,
    pub(super) inv_cell: f32,
    pub(super) nx: i32,
    pub(super) ny: i32,
    pub(super) extent: [f32; 2],
    pub(super) zrange: [f32; 2],
    /// Box footprints are listed in every cell within this distance (see `cast4`).
    pub(super) margin: f32,
    pub(super) cells: Vec<Cell>,
    /// Boxes copied into each cell's run, so traversal reads memory in order.
    pub(super) items: Vec<PackedBox>,
}

/// Cell index range `[lo, hi]` covered by `[a, b]`.
pub(crate) fn span(a: f32, b: f32, inv_cell: f32, n: i32) -> (i32, i32) {
    let lo = ((a * inv_cell).floor() as i32).clamp(0, n - 1);
    let hi = ((b * inv_cell).floor() as i32).clamp(0, n - 1);
    (lo, hi)
}

/// Cell counts for `extent` at `cell_m`, the cell grown so there are at most `max_cells`.
pub(crate) fn grid_shape(extent: [f32; 2], cell_m: f32, max_cells: usize) -> (f32, i32, i32) {
    let mut cell = cell_m.max(0.05);
    loop {
        let nx = ((extent[0] / cell).ceil() as i32).max(1);
        let ny = ((extent[1] / cell).ceil() as i32).max(1);
        if (nx as usize) * (ny as usize) <= max_cells {
            return (cell, nx, ny);
        }
        cell *= 1.5;
    }
}

impl BoxGrid {
    /// The listed box `index` (as returned by the casts).
    #[inline]
    pub(crate) fn item(&self, index: u32) -> &PackedBox {
        &self.items[index as usize]
    }

    /// Lists each box in every cell its footprint, grown by `margin_m`, overlaps.
    pub(crate) fn new(boxes: &[PackedBox], extent: [f32; 2], cell_m: f32, margin_m: f32) -> Self {
        let margin = margin_m.max(0.0);
        let (cell, nx, ny) = grid_shape(extent, cell_m, 1 << 24);
        let inv_cell = 1.0 / cell;
        let mut counts = vec![0u32; (nx * ny) as usize];
        let mut zrange = [f32::MAX, f32::MIN];
        for b in boxes {
            let (x0, x1) = span(b.min[0] - margin, b.max[0] + margin, inv_cell, nx);
            let (y0, y1) = span(b.min[1] - margin, b.max[1] + margin, inv_cell, ny);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    counts[(y * nx + x) as usize] += 1;
                }
            }
            zrange = [zrange[0].min(b.min[2]), zrange[1].max(b.max[2])];
        }
        let mut cells = vec![Cell::default(); counts.len()];
        let mut start = 0u32;
        for (c, &n) in cells.iter_mut().zip(&counts) {
            *c = Cell {
                start,
                len: 0,
                zmax: f32::MIN,
            };
            start += n;
        }
        let filler = PackedBox {
            min: [0.0; 3],
            max: [0.0; 3],
            id: 0,
        };
        let mut items = vec![filler; start as usize];
        for b in boxes {
            let (x0, x1) = span(b.min[0] - margin, b.max[0] + margin, inv_cell, nx);
            let (y0, y1) = span(b.min[1] - margin, b.max[1] + margin, inv_cell, ny);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = &mut cells[(y * nx + x) as usize];
                    items[(c.start + c.len) as usize] = *b;
                    c.len += 1;
                    c.zmax = c.zmax.max(b.max[2]);
                }
            }
        }
        Self {
            cell,
            inv_cell,
            nx,
            ny,
            extent,
            zrange,
            margin,
            cells,
            items,
        }
    }

    /// Nearest box hit by `o + t·d` with `t_start ≤ t < t_limit` (boxes entered before
    /// `t_start` may also be returned): distance and index into [`BoxGrid::item`].
    pub(crate) fn cast(
        &self,
        o: &[f32; 3],
        d: &[f32; 3],
        inv: &[f32; 3],
        t_start: f32,
        t_limit: f32,
    ) -> Option<(f32, u32)> {
        if self.items.is_empty() {
            return None;
        }
        let (mut t0, mut t1) = (t_start.max(0.0), t_limit);
        for a in 0..2 {
            let ta = -o[a] * inv[a];
            let tb = (self.extent[a] - o[a]) * inv[a];
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        let ta = (self.zrange[0] - o[2]) * inv[2];
        let tb = (self.zrange[1] - o[2]) * inv[2];
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 >= t1 {
            return None;
        }
        let (px, py) = (o[0] + t0 * d[0], o[1] + t0 * d[1]);
        let mut ix = floor_i32(px * self.inv_cell).clamp(0, self.nx - 1);
        let mut iy = floor_i32(py * self.inv_cell).clamp(0, self.ny - 1);
        // Step signs from `inv` (never zero), so they agree with the slab distances.
        let (step_x, step_y) = (
            if inv[0] > 0.0 { 1 } else { -1 },
            if inv[1] > 0.0 { 1 } else { -1 },
        );
        let bound = |i: i32, step: i32| (if step > 0 { i + 1 } else { i }) as f32 * self.cell;
        let mut t_next_x = (bound(ix, step_x) - o[0]) * inv[0];
        let mut t_next_y = (bound(iy, step_y) - o[1]) * inv[1];
        let (dt_x, dt_y) = (self.cell * inv[0].abs(), self.cell * inv[1].abs());
        let (mut best, mut hit) = (t1, None);
        let mut t_enter = t0;
        loop {
            let t_exit = t_next_x.min(t_next_y).min(t1);
            let cell = self.cells[(iy * self.nx + ix) as usize];
            if cell.len > 0 {
                let z_low = o[2] + d[2] * if d[2] > 0.0 { t_enter } else { t_exit };
                if z_low <= cell.zmax {
                    let start = cell.start as usize;
                    let run = &self.items[start..start + cell.len as usize];
                    for (k, b) in run.iter().enumerate() {
                        if let Some(t) = b.hit(o, inv, best) {
                            best = t;
                            hit = Some((start + k) as u32);
                        }
                    }
                }
            }
            if best <= t_exit || t_exit >= t1 {
                break;
            }
            if t_next_x < t_next_y {
                ix += step_x;
                if ix < 0 || ix >= self.nx {
                    break;
                }
                t_enter = t_next_x;
                t_next_x += dt_x;
            } else {
                iy += step_y;
                if iy < 0 || iy >= self.ny {
                    break;
                }
                t_enter = t_next_y;
                t_next_y += dt_y;
            }
        }
        hit.map(|b| (best, b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::texture::Rng;

    fn brute(
        boxes: &[PackedBox],
        o: &[f32; 3],
        inv: &[f32; 3],
        t_limit: f32,
    ) -> Option<(f32, u32)> {
        let mut best = (t_limit, None);
        for b in boxes {
            if let Some(t) = b.hit(o, inv, best.0) {
                best = (t, Some(b.id));
            }
        }
        best.1.map(|id| (best.0, id))
    }

    #[test]
    fn grid_traversal_finds_the_same_nearest_box_as_brute_force() {
        let mut rng = Rng::new(3);
        let boxes: Vec<PackedBox> = (0..400)
            .map(|id| {
                let (x, y) = (rng.range(0.0, 200.0), rng.range(0.0, 150.0));
                let (w, d, h) = (
                    rng.range(0.1, 25.0),
                    rng.range(0.1, 8.0),
                    rng.range(0.5, 30.0),
                );
                let z0 = if rng.chance(0.2) {
                    rng.range(2.0, 6.0)
                } else {
                    0.0
                };
                PackedBox {
                    min: [x, y, z0],
                    max: [x + w, y + d, z0 + h],
                    id,
                }
            })
            .collect();
        for cell in [1.5f32, 4.0, 17.0] {
            let grid = BoxGrid::new(&boxes, [225.0, 160.0], cell, 0.0);
            for _ in 0..4000 {
                let o = [
                    rng.range(-30.0, 250.0),
                    rng.range(-30.0, 190.0),
                    rng.range(0.2, 40.0),
                ];
                let (az, el) = (rng.range(0.0, std::f32::consts::TAU), rng.range(-1.2, 1.2));
                let d = [az.cos() * el.cos(), az.sin() * el.cos(), el.sin()];
                let inv = inverse_direction(&d);
                let limit = if d[2] < 0.0 {
                    -o[2] / d[2]
                } else {
                    f32::INFINITY
                };
                let want = brute(&boxes, &o, &inv, limit);
                let got = grid
                    .cast(&o, &d, &inv, 0.0, limit)
                    .map(|(t, i)| (t, grid.item(i).id));
                match (want, got) {
                    (None, None) => {}
                    (Some((tw, _)), Some((tg, _))) => {
                        assert!((tw - tg).abs() < 1e-3, "cell {cell}: t {tw} vs {tg}")
                    }
                    _ => panic!("cell {cell}: brute {want:?} grid {got:?} from {o:?} along {d:?}"),
                }
            }
        }
    }

    #[test]
    fn entry_face_and_axis_parallel_rays() {
        let b = PackedBox {
            min: [1.0, 1.0, 0.0],
            max: [2.0, 2.0, 1.0],
            id: 0,
        };
        let cases = [
            ([0.0, 1.5, 0.5], [1.0, 0.0, 0.0], 0),
            ([3.0, 1.5, 0.5], [-1.0, 0.0, 0.0], 1),
            ([1.5, 0.0, 0.5], [0.0, 1.0, 0.0], 2),
            ([1.5, 3.0, 0.5], [0.0, -1.0, 0.0], 3),
            ([1.5, 1.5, 2.0], [0.0, 0.0, -1.0], 5),
        ];
        for (o, d, face) in cases {
            let inv = inverse_direction(&d);
            assert_eq!(b.hit(&o, &inv, f32::INFINITY), Some(1.0), "{o:?}");
            assert_eq!(b.entry_face(&o, &inv), face, "{o:?}");
        }
        let inside = [1.5, 1.5, 0.5];
        assert_eq!(
            b.hit(&inside, &inverse_direction(&[1.0, 0.0, 0.0]), f32::INFINITY),
            None
        );
    }
}
