//! Buildings of every block: rows of boxes along each block side with random frontage,
//! depth, setback and height (canyon streets get their own heights, no gaps, no setback),
//! and the facades along each street for the GPS sky mask.

use super::grid::{Axis, Grid, Rect, SegmentId};
use super::scenario::{ChangeSection, CitySection};
use crate::rng::SplitMix64;
use std::collections::HashMap;

/// Which side of a street: lower or higher cross coordinate (south/west or north/east).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Lo,
    Hi,
}

/// One building, an axis-aligned box standing on the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Building {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub height_m: f64,
    /// Facade variant (picks a texture and albedo).
    pub variant: u32,
}

/// A stretch of facade along a street: along-street range, the facade plane's cross
/// coordinate, and the height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FacadeSpan {
    pub along: [f64; 2],
    pub plane: f64,
    pub height_m: f64,
}

/// Facades bounding the street at a point: `(distance to the facade plane, height)` per side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreetWalls {
    pub axis: Axis,
    pub lo: Option<(f64, f64)>,
    pub hi: Option<(f64, f64)>,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Buildings {
    pub list: Vec<Building>,
    pub facades: HashMap<(SegmentId, Side), Vec<FacadeSpan>>,
}

/// Generation parameters of one block side.
#[derive(Clone, Copy)]
struct SideStyle {
    height_m: [f64; 2],
    density: f64,
    setback_m: [f64; 2],
}

impl Buildings {
    /// Deterministic in `seed`; the sides of the streets in `changes` are drawn from the
    /// change's seed (the city's stream still advances over them, so nothing else moves).
    pub fn generate(grid: &Grid, city: &CitySection, seed: u64, changes: &[ChangeSection]) -> Self {
        let mut rng = SplitMix64::new(seed, 0xB1D6);
        let mut changed: HashMap<SegmentId, u64> = HashMap::new();
        for c in changes {
            for span in &c.spans {
                for s in Grid::span_segments(*span) {
                    changed.insert(s, c.seed);
                }
            }
        }
        // The rng a side draws from: the city's, or (having advanced the city's over a
        // scratch copy of the side) the change's own stream for that street.
        let side_rng = |seg: SegmentId, side: Side| {
            changed.get(&seg).map(|&s| {
                let key = match seg {
                    SegmentId::Ew { i, j } => (u64::from(i) << 33) | (u64::from(j) << 2),
                    SegmentId::Ns { i, j } => (u64::from(i) << 33) | (u64::from(j) << 2) | 1,
                };
                SplitMix64::new(s, key ^ (u64::from(side == Side::Hi) << 1))
            })
        };
        let mut canyon: HashMap<SegmentId, [f64; 2]> = HashMap::new();
        for c in &city.canyon {
            for span in &c.spans {
                for s in Grid::span_segments(*span) {
                    canyon.insert(s, c.height_m);
                }
            }
        }
        let b = &city.buildings;
        let style = |s: SegmentId| match canyon.get(&s) {
            Some(h) => SideStyle {
                height_m: *h,
                density: 1.0,
                setback_m: [0.0, 0.0],
            },
            None => SideStyle {
                height_m: b.height_m,
                density: b.density,
                setback_m: b.setback_m,
            },
        };
        let mut out = Buildings::default();
        for bi in 0..grid.columns() {
            for bj in 0..grid.rows() {
                let r = grid.block_rect([bi, bj]);
                let sw = grid.sidewalk_m;
                let inner = Rect {
                    min: [r.min[0] + sw, r.min[1] + sw],
                    max: [r.max[0] - sw, r.max[1] - sw],
                };
                let (w, h) = (inner.max[0] - inner.min[0], inner.max[1] - inner.min[1]);
                let band_y = b.depth_m[1].min(h / 2.0 - 0.5).max(1.0);
                let band_x = b.depth_m[1].min(w / 2.0 - 0.5).max(1.0);
                // South row faces street j = bj (its Hi side), north row street bj + 1 (Lo side).
                let south = SegmentId::Ew { i: bi, j: bj };
                let north = SegmentId::Ew { i: bi, j: bj + 1 };
                let west = SegmentId::Ns { i: bi, j: bj };
                let east = SegmentId::Ns { i: bi + 1, j: bj };
                let rows = [
                    (
                        south,
                        Side::Hi,
                        [inner.min[0], inner.max[0]],
                        inner.min[1],
                        1.0,
                        band_y,
                    ),
                    (
                        north,
                        Side::Lo,
                        [inner.min[0], inner.max[0]],
                        inner.max[1],
                        -1.0,
                        band_y,
                    ),
                    (
                        west,
                        Side::Hi,
                        [inner.min[1] + band_y, inner.max[1] - band_y],
                        inner.min[0],
                        1.0,
                        band_x,
                    ),
                    (
                        east,
                        Side::Lo,
                        [inner.min[1] + band_y, inner.max[1] - band_y],
                        inner.max[0],
                        -1.0,
                        band_x,
                    ),
                ];
                for (seg, side, along, kerb, inward, band) in rows {
                    let st = style(seg);
                    let fill = |out: &mut Buildings, rng: &mut SplitMix64| {
                        out.fill_side(
                            rng,
                            Grid::axis(seg),
                            along,
                            kerb,
                            inward,
                            band,
                            b.frontage_m,
                            b.depth_m,
                            st,
                        )
                    };
                    let spans = match side_rng(seg, side) {
                        Some(mut own) => {
                            fill(&mut Buildings::default(), &mut rng);
                            fill(&mut out, &mut own)
                        }
                        None => fill(&mut out, &mut rng),
                    };
                    out.facades.entry((seg, side)).or_default().extend(spans);
                }
            }
        }
        // The far side of the outer streets: one row of buildings facing the grid.
        let (columns, rows) = (grid.columns(), grid.rows());
        let sw = grid.sidewalk_m;
        for seg in grid.segments() {
            let (side, outward) = match seg {
                SegmentId::Ew { j: 0, .. } | SegmentId::Ns { i: 0, .. } => (Side::Lo, -1.0),
                SegmentId::Ew { j, .. } if j == rows => (Side::Hi, 1.0),
                SegmentId::Ns { i, .. } if i == columns => (Side::Hi, 1.0),
                _ => continue,
            };
            let r = grid.segment_rect(seg);
            let axis = Grid::axis(seg);
            let (a, c) = match axis {
                Axis::Ew => (0, 1),
                Axis::Ns => (1, 0),
            };
            let kerb = if outward < 0.0 {
                r.min[c] - sw
            } else {
                r.max[c] + sw
            };
            // Across a T-junction the row continues (to the node centre), so a street ending at
            // the outer street faces buildings; at the grid's corners it runs on past the
            // crossing street (the two outer rows overlap there) so no view ends in the void.
            let corner =
                |n: [u32; 2]| (n[0] == 0 || n[0] == columns) && (n[1] == 0 || n[1] == rows);
            let beyond = |n: [u32; 2]| {
                let crossing = match axis {
                    Axis::Ew => grid.ns_width_m[n[0] as usize],
                    Axis::Ns => grid.ew_width_m[n[1] as usize],
                };
                if corner(n) {
                    crossing / 2.0 + sw + b.depth_m[1]
                } else {
                    0.0
                }
            };
            let [na, nb] = Grid::ends(seg);
            let along = [
                grid.node_xy(na)[a] - beyond(na),
                grid.node_xy(nb)[a] + beyond(nb),
            ];
            let fill = |out: &mut Buildings, rng: &mut SplitMix64| {
                out.fill_side(
                    rng,
                    axis,
                    along,
                    kerb,
                    outward,
                    b.depth_m[1],
                    b.frontage_m,
                    b.depth_m,
                    style(seg),
                )
            };
            let spans = match side_rng(seg, side) {
                Some(mut own) => {
                    fill(&mut Buildings::default(), &mut rng);
                    fill(&mut out, &mut own)
                }
                None => fill(&mut out, &mut rng),
            };
            out.facades.entry((seg, side)).or_default().extend(spans);
        }
        out
    }

    /// Buildings along one block side from `along[0]` to `along[1]`, facade at `kerb` (plus
    /// setback) growing `inward` (±1) by at most `band` metres.
    #[allow(clippy::too_many_arguments)]
    fn fill_side(
        &mut self,
        rng: &mut SplitMix64,
        axis: Axis,
        along: [f64; 2],
        kerb: f64,
        inward: f64,
        band: f64,
        frontage: [f64; 2],
        depth: [f64; 2],
        st: SideStyle,
    ) -> Vec<FacadeSpan> {
        let mut spans = Vec::new();
        let mut a = along[0];
        while along[1] - a >= frontage[0].min(along[1] - along[0]) && along[1] - a > 1.0 {
            let mut len = rng.in_range(frontage);
            if along[1] - (a + len) < frontage[0] {
                len = along[1] - a;
            }
            let (a0, a1) = (a, a + len);
            a = a1;
            let height = rng.in_range(st.height_m);
            let setback = rng.in_range(st.setback_m).min(band * 0.5);
            let d = rng
                .range(depth[0].min(band), band)
                .min(band - setback)
                .max(1.0);
            let variant = rng.next_u64() as u32;
            if !rng.chance(st.density) {
                continue;
            }
            let plane = kerb + inward * setback;
            let back = plane + inward * d;
            let (c0, c1) = (plane.min(back), plane.max(back));
            // 0.2 m gaps between neighbours keep facades apart for the renderer.
            let (m0, m1) = (a0 + 0.1, a1 - 0.1);
            let (min, max) = match axis {
                Axis::Ew => ([m0, c0], [m1, c1]),
                Axis::Ns => ([c0, m0], [c1, m1]),
            };
            self.list.push(Building {
                min,
                max,
                height_m: height,
                variant,
            });
            spans.push(FacadeSpan {
                along: [a0, a1],
                plane,
                height_m: height,
            });
        }
        spans
    }

    /// The facades on both sides of the street at `p`; `None` off the street segments.
    pub fn walls_at(&self, grid: &Grid, p: [f64; 2]) -> Option<StreetWalls> {
        let seg = grid.segment_at(p)?;
        let axis = Grid::axis(seg);
        let (along, cross) = match axis {
            Axis::Ew => (p[0], p[1]),
            Axis::Ns => (p[1], p[0]),
        };
        let find = |side: Side| {
            self.facades
                .get(&(seg, side))?
                .iter()
                .find(|f| along >= f.along[0] && along <= f.along[1])
                .map(|f| ((f.plane - cross).abs(), f.height_m))
        };
        Some(StreetWalls {
            axis,
            lo: find(Side::Lo),
            hi: find(Side::Hi),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::Scenario;

    #[test]
    fn buildings_stay_inside_blocks_and_canyons_are_tall() {
        let s = Scenario::builtin("city-loop")
            .expect("shipped")
            .expect("valid");
        let g = Grid::new(&s.city);
        let b = Buildings::generate(&g, &s.city, s.scenario.seed, &s.change);
        assert!(b.list.len() > 50, "{} buildings", b.list.len());
        let blocks: Vec<Rect> = (0..g.columns())
            .flat_map(|i| (0..g.rows()).map(move |j| [i, j]))
            .map(|k| g.block_rect(k))
            .collect();
        for x in &b.list {
            let centre = [(x.min[0] + x.max[0]) / 2.0, (x.min[1] + x.max[1]) / 2.0];
            let Some(r) = blocks.iter().find(|r| r.contains(centre)) else {
                let (lo, hi) = (
                    g.node_rect([0, 0]).min,
                    g.node_rect([g.columns(), g.rows()]).max,
                );
                let outside = x.max[0] <= lo[0] - g.sidewalk_m + 1e-9
                    || x.max[1] <= lo[1] - g.sidewalk_m + 1e-9
                    || x.min[0] >= hi[0] + g.sidewalk_m - 1e-9
                    || x.min[1] >= hi[1] + g.sidewalk_m - 1e-9;
                assert!(
                    outside,
                    "{x:?} neither in a block nor beyond the outer streets"
                );
                continue;
            };
            assert!(
                x.min[0] >= r.min[0] + g.sidewalk_m - 1e-9
                    && x.max[0] <= r.max[0] - g.sidewalk_m + 1e-9
            );
            assert!(
                x.min[1] >= r.min[1] + g.sidewalk_m - 1e-9
                    && x.max[1] <= r.max[1] - g.sidewalk_m + 1e-9
            );
            assert!((6.0..=40.0).contains(&x.height_m));
        }
        let canyon = &s.city.canyon[0];
        let seg = Grid::span_segments(canyon.spans[0])[0];
        let r = g.segment_rect(seg);
        let mid = [(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0];
        let walls = b.walls_at(&g, mid).expect("on a street");
        for (d, h) in [walls.lo.expect("south wall"), walls.hi.expect("north wall")] {
            assert!(h >= canyon.height_m[0] && h <= canyon.height_m[1], "{h}");
            assert!(
                d >= g.width(seg) / 2.0 && d <= g.width(seg) / 2.0 + g.sidewalk_m + 1e-9,
                "{d}"
            );
        }
    }

    #[test]
    fn a_change_rebuilds_its_streets_and_nothing_else() {
        let s = Scenario::builtin("bus-line")
            .expect("shipped")
            .expect("valid");
        let g = Grid::new(&s.city);
        let before = Buildings::generate(&g, &s.city, s.scenario.seed, &[]);
        // The block of 5th street between the 1st and 3rd crossings, rebuilt.
        let change = ChangeSection {
            spans: vec![[[5, 1], [5, 3]]],
            seed: 99,
        };
        let after = Buildings::generate(&g, &s.city, s.scenario.seed, &[change]);
        let changed = Grid::span_segments([[5, 1], [5, 3]]);
        assert_eq!(changed.len(), 2);
        let mut moved = 0;
        for (key, spans) in &before.facades {
            let other = after.facades.get(key).expect("same sides");
            if changed.contains(&key.0) {
                moved += usize::from(spans != other);
            } else {
                assert_eq!(spans, other, "{key:?} moved");
            }
        }
        assert!(moved >= 2, "{moved} changed sides differ");
    }
}
