//! The Manhattan street grid of a scenario: street centre lines, intersections, street
//! segments between them, blocks, and zones (tunnels, GPS outages) made of segments.
//!
//! World frame: ENU metres, `z = 0` the road; intersection `[0, 0]` at the origin. North-south
//! street `i` runs along `x = ns_x_m[i]`, east-west street `j` along `y = ew_y_m[j]`.

use super::scenario::{CitySection, Node, Span};

/// Which way a street runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// North-south street (`x` constant).
    Ns,
    /// East-west street (`y` constant).
    Ew,
}

/// One street between two neighbouring intersections: `Ns { i, j }` joins `[i, j]` and
/// `[i, j + 1]`; `Ew { i, j }` joins `[i, j]` and `[i + 1, j]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SegmentId {
    Ns { i: u32, j: u32 },
    Ew { i: u32, j: u32 },
}

/// An axis-aligned rectangle, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Rect {
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }
}

/// Street centre lines and widths.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub ns_x_m: Vec<f64>,
    pub ns_width_m: Vec<f64>,
    pub ew_y_m: Vec<f64>,
    pub ew_width_m: Vec<f64>,
    pub sidewalk_m: f64,
}

impl Grid {
    /// Centre lines: `x₀ = 0`, `x_{i+1} = x_i + w_i/2 + block_i + w_{i+1}/2` (same for `y`).
    pub fn new(city: &CitySection) -> Self {
        let lines = |blocks: &[f64], widths: &[f64]| {
            let mut c = vec![0.0];
            for (k, b) in blocks.iter().enumerate() {
                c.push(c[k] + widths[k] / 2.0 + b + widths[k + 1] / 2.0);
            }
            c
        };
        Self {
            ns_x_m: lines(&city.block_widths_m, &city.ns_street_widths_m),
            ns_width_m: city.ns_street_widths_m.clone(),
            ew_y_m: lines(&city.block_depths_m, &city.ew_street_widths_m),
            ew_width_m: city.ew_street_widths_m.clone(),
            sidewalk_m: city.sidewalk_m,
        }
    }

    pub fn columns(&self) -> u32 {
        self.ns_x_m.len() as u32 - 1
    }

    pub fn rows(&self) -> u32 {
        self.ew_y_m.len() as u32 - 1
    }

    /// Centre of intersection `n`.
    pub fn node_xy(&self, n: Node) -> [f64; 2] {
        [self.ns_x_m[n[0] as usize], self.ew_y_m[n[1] as usize]]
    }

    /// The square where streets `i` and `j` cross.
    pub fn node_rect(&self, n: Node) -> Rect {
        let [x, y] = self.node_xy(n);
        let (hw, hh) = (
            self.ns_width_m[n[0] as usize] / 2.0,
            self.ew_width_m[n[1] as usize] / 2.0,
        );
        Rect {
            min: [x - hw, y - hh],
            max: [x + hw, y + hh],
        }
    }

    pub fn axis(s: SegmentId) -> Axis {
        match s {
            SegmentId::Ns { .. } => Axis::Ns,
            SegmentId::Ew { .. } => Axis::Ew,
        }
    }

    /// Both end intersections, south/west first.
    pub fn ends(s: SegmentId) -> [Node; 2] {
        match s {
            SegmentId::Ns { i, j } => [[i, j], [i, j + 1]],
            SegmentId::Ew { i, j } => [[i, j], [i + 1, j]],
        }
    }

    /// Kerb-to-kerb width, metres.
    pub fn width(&self, s: SegmentId) -> f64 {
        match s {
            SegmentId::Ns { i, .. } => self.ns_width_m[i as usize],
            SegmentId::Ew { j, .. } => self.ew_width_m[j as usize],
        }
    }

    /// The street surface between the two intersection squares (kerb to kerb).
    pub fn segment_rect(&self, s: SegmentId) -> Rect {
        let [a, b] = Self::ends(s);
        let (ra, rb) = (self.node_rect(a), self.node_rect(b));
        match s {
            SegmentId::Ns { .. } => Rect {
                min: [ra.min[0], ra.max[1]],
                max: [ra.max[0], rb.min[1]],
            },
            SegmentId::Ew { .. } => Rect {
                min: [ra.max[0], ra.min[1]],
                max: [rb.min[0], ra.max[1]],
            },
        }
    }

    /// The segments of a span, in order from `span[0]` to `span[1]`.
    pub fn span_segments(span: Span) -> Vec<SegmentId> {
        let [a, b] = span;
        if a[0] == b[0] {
            let (lo, hi) = (a[1].min(b[1]), a[1].max(b[1]));
            let mut v: Vec<_> = (lo..hi).map(|j| SegmentId::Ns { i: a[0], j }).collect();
            if a[1] > b[1] {
                v.reverse();
            }
            v
        } else {
            let (lo, hi) = (a[0].min(b[0]), a[0].max(b[0]));
            let mut v: Vec<_> = (lo..hi).map(|i| SegmentId::Ew { i, j: a[1] }).collect();
            if a[0] > b[0] {
                v.reverse();
            }
            v
        }
    }

    /// Every segment of the grid.
    pub fn segments(&self) -> Vec<SegmentId> {
        let (c, r) = (self.columns(), self.rows());
        let ns = (0..=c).flat_map(|i| (0..r).map(move |j| SegmentId::Ns { i, j }));
        let ew = (0..=r).flat_map(|j| (0..c).map(move |i| SegmentId::Ew { i, j }));
        ns.chain(ew).collect()
    }

    /// Block `[bi, bj]` between streets `bi`, `bi + 1` and `bj`, `bj + 1`, kerb to kerb.
    pub fn block_rect(&self, b: [u32; 2]) -> Rect {
        let lo = self.node_rect([b[0], b[1]]);
        let hi = self.node_rect([b[0] + 1, b[1] + 1]);
        Rect {
            min: lo.max,
            max: hi.min,
        }
    }

    /// The segment whose street surface holds `p`, if any.
    pub fn segment_at(&self, p: [f64; 2]) -> Option<SegmentId> {
        self.segments()
            .into_iter()
            .find(|s| self.segment_rect(*s).contains(p))
    }
}

/// A set of segments (and the intersections between two of them): a tunnel or an outage zone.
#[derive(Debug, Clone, PartialEq)]
pub struct Zone {
    pub segments: Vec<SegmentId>,
    /// Intersections where at least two of the segments meet: inside the zone too.
    pub nodes: Vec<Node>,
    pub rects: Vec<Rect>,
}

impl Zone {
    pub fn new(grid: &Grid, spans: &[Span]) -> Self {
        let mut segments: Vec<SegmentId> =
            spans.iter().flat_map(|s| Grid::span_segments(*s)).collect();
        segments.sort();
        segments.dedup();
        let mut nodes: Vec<Node> = segments.iter().flat_map(|s| Grid::ends(*s)).collect();
        nodes.sort();
        nodes.dedup();
        nodes.retain(|n| {
            segments
                .iter()
                .filter(|s| Grid::ends(**s).contains(n))
                .count()
                >= 2
        });
        let rects = segments
            .iter()
            .map(|s| grid.segment_rect(*s))
            .chain(nodes.iter().map(|n| grid.node_rect(*n)))
            .collect();
        Self {
            segments,
            nodes,
            rects,
        }
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.rects.iter().any(|r| r.contains(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::Scenario;

    #[test]
    fn centre_lines_follow_blocks_and_widths() {
        let s = Scenario::builtin("city-loop")
            .expect("shipped")
            .expect("valid");
        let g = Grid::new(&s.city);
        let c = &s.city;
        assert_eq!(g.ns_x_m.len(), c.block_widths_m.len() + 1);
        let x1 =
            c.ns_street_widths_m[0] / 2.0 + c.block_widths_m[0] + c.ns_street_widths_m[1] / 2.0;
        assert!((g.ns_x_m[1] - x1).abs() < 1e-9);
        let b = g.block_rect([0, 0]);
        assert!((b.max[0] - b.min[0] - c.block_widths_m[0]).abs() < 1e-9);
        assert!((b.max[1] - b.min[1] - c.block_depths_m[0]).abs() < 1e-9);
        let seg = SegmentId::Ew { i: 0, j: 0 };
        let r = g.segment_rect(seg);
        assert!((r.max[0] - r.min[0] - c.block_widths_m[0]).abs() < 1e-9);
        assert_eq!(g.segment_at([(r.min[0] + r.max[0]) / 2.0, 0.0]), Some(seg));
        assert_eq!(
            g.segment_at([0.0, 0.0]),
            None,
            "an intersection is no segment"
        );
    }

    #[test]
    fn zone_covers_the_intersection_between_its_segments_only() {
        let s = Scenario::builtin("city-loop")
            .expect("shipped")
            .expect("valid");
        let g = Grid::new(&s.city);
        let z = Zone::new(&g, &[[[0, 0], [2, 0]]]);
        assert_eq!(z.segments.len(), 2);
        assert_eq!(z.nodes, vec![[1, 0]]);
        assert!(z.contains(g.node_xy([1, 0])));
        assert!(!z.contains(g.node_xy([0, 0])));
        assert!(!z.contains(g.node_xy([2, 0])));
    }
}
