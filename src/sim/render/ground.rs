//! Ground patches on a uniform grid: each cell lists the patches overlapping it, highest
//! layer first (later scene index first among equal layers), so the first one containing a
//! point is the visible one.

use super::grid::{grid_shape, span};
use super::mip::floor_i32;

/// A ground rectangle in the render frame with its index in [`crate::sim::scene::Scene::ground`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PackedPatch {
    pub(crate) min: [f32; 2],
    pub(crate) max: [f32; 2],
    pub(crate) id: u32,
}

/// Grid of ground patches.
#[derive(Debug, Clone)]
pub(crate) struct GroundGrid {
    inv_cell: f32,
    nx: i32,
    ny: i32,
    cells: Vec<(u32, u32)>,
    items: Vec<PackedPatch>,
}

impl GroundGrid {
    /// `patches` with their layers, in scene order.
    pub(crate) fn new(patches: &[(PackedPatch, u8)], extent: [f32; 2], cell_m: f32) -> Self {
        let (cell, nx, ny) = grid_shape(extent, cell_m, 1 << 22);
        let inv_cell = 1.0 / cell;
        let mut order: Vec<&(PackedPatch, u8)> = patches.iter().collect();
        order.sort_by(|a, b| b.1.cmp(&a.1).then(b.0.id.cmp(&a.0.id)));
        let mut lists: Vec<Vec<PackedPatch>> = vec![Vec::new(); (nx * ny) as usize];
        for (p, _) in order {
            let (x0, x1) = span(p.min[0], p.max[0], inv_cell, nx);
            let (y0, y1) = span(p.min[1], p.max[1], inv_cell, ny);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    lists[(y * nx + x) as usize].push(*p);
                }
            }
        }
        let mut cells = Vec::with_capacity(lists.len());
        let mut items = Vec::new();
        for l in lists {
            cells.push((items.len() as u32, l.len() as u32));
            items.extend(l);
        }
        Self {
            inv_cell,
            nx,
            ny,
            cells,
            items,
        }
    }

    /// Index of the visible patch at render-frame `(x, y)`.
    #[inline]
    pub(crate) fn lookup(&self, x: f32, y: f32) -> Option<u32> {
        let (cx, cy) = (floor_i32(x * self.inv_cell), floor_i32(y * self.inv_cell));
        if cx < 0 || cy < 0 || cx >= self.nx || cy >= self.ny {
            return None;
        }
        let (start, len) = self.cells[(cy * self.nx + cx) as usize];
        self.items[start as usize..(start + len) as usize]
            .iter()
            .find(|p| x >= p.min[0] && x <= p.max[0] && y >= p.min[1] && y <= p.max[1])
            .map(|p| p.id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_lookup_prefers_higher_layers_then_later_patches() {
        let p = |id, x0, x1| PackedPatch {
            min: [x0, 0.0],
            max: [x1, 10.0],
            id,
        };
        let grid = GroundGrid::new(
            &[
                (p(0, 0.0, 10.0), 0),
                (p(1, 2.0, 4.0), 2),
                (p(2, 3.0, 8.0), 1),
                (p(3, 5.0, 6.0), 1),
            ],
            [10.0, 10.0],
            3.0,
        );
        assert_eq!(grid.lookup(1.0, 5.0), Some(0));
        assert_eq!(grid.lookup(3.5, 5.0), Some(1));
        assert_eq!(grid.lookup(4.5, 5.0), Some(2));
        assert_eq!(grid.lookup(5.5, 5.0), Some(3));
        assert_eq!(grid.lookup(11.0, 5.0), None);
    }
}
