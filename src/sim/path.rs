//! Driven paths: intersections → lane centre lines (offset right of the street centre) joined
//! by circular arcs at the corners, parameterised by arc length `s` (metres).

use super::grid::{Grid, SegmentId};
use super::scenario::Node;

/// One piece of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    Line {
        a: [f64; 2],
        b: [f64; 2],
    },
    /// Centre, radius, start angle of the radius vector, signed sweep (+ = left turn, CCW).
    Arc {
        c: [f64; 2],
        r: f64,
        a0: f64,
        sweep: f64,
    },
}

impl Piece {
    pub fn length(&self) -> f64 {
        match *self {
            Piece::Line { a, b } => (b[0] - a[0]).hypot(b[1] - a[1]),
            Piece::Arc { r, sweep, .. } => r * sweep.abs(),
        }
    }
}

/// A point of a path: position, heading (from east, CCW, radians) and signed curvature (1/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub xy: [f64; 2],
    pub heading_rad: f64,
    pub curvature: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub pieces: Vec<Piece>,
    /// Arc length at the start of each piece.
    pub starts: Vec<f64>,
    pub length_m: f64,
    /// Per waypoint: arc length of the stop line before its intersection (closed paths; the
    /// first piece starts mid-way along the first leg).
    pub stop_s: Vec<f64>,
    /// Per leg `k` (waypoint `k` → `k + 1`): its street segments.
    pub legs: Vec<Vec<SegmentId>>,
}

fn unit(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let n = dx.hypot(dy);
    [dx / n, dy / n]
}

fn add(a: [f64; 2], b: [f64; 2], k: f64) -> [f64; 2] {
    [a[0] + k * b[0], a[1] + k * b[1]]
}

/// Right-hand normal of a direction.
fn right(d: [f64; 2]) -> [f64; 2] {
    [d[1], -d[0]]
}

/// A corner: where the path enters and leaves it, and the arc between (none if straight).
struct Corner {
    entry: [f64; 2],
    exit: [f64; 2],
    arc: Option<Piece>,
    /// Stop line before the intersection: distance before `entry` along the incoming leg.
    stop_before_entry_m: f64,
}

/// A corner's radius is at most this fraction of its shorter leg (the arc's ends stay on their
/// legs, clear of the next corner).
pub const MAX_RADIUS_LEG_FRACTION: f64 = 0.45;

impl Path {
    /// Through `nodes` (a closed loop when `closed`), `lane_offset(width)` right of each street's
    /// centre line, the corner at `nodes[k]` rounded with radius `turn_radius_m(k)` (reduced to
    /// [`MAX_RADIUS_LEG_FRACTION`] of the shorter leg; the scenario check rejects radii that need
    /// it beyond 30 m).
    pub fn new(
        grid: &Grid,
        nodes: &[Node],
        closed: bool,
        lane_offset: impl Fn(f64) -> f64,
        turn_radius_m: impl Fn(usize) -> f64,
    ) -> Self {
        let n = nodes.len();
        let pts: Vec<[f64; 2]> = nodes.iter().map(|k| grid.node_xy(*k)).collect();
        let legs_n = if closed { n } else { n - 1 };
        let legs: Vec<Vec<SegmentId>> = (0..legs_n)
            .map(|k| Grid::span_segments([nodes[k], nodes[(k + 1) % n]]))
            .collect();
        let offs: Vec<f64> = legs.iter().map(|l| lane_offset(grid.width(l[0]))).collect();
        let dirs: Vec<[f64; 2]> = (0..legs_n)
            .map(|k| unit(pts[k], pts[(k + 1) % n]))
            .collect();
        let leg_len: Vec<f64> = (0..legs_n)
            .map(|k| (pts[(k + 1) % n][0] - pts[k][0]).hypot(pts[(k + 1) % n][1] - pts[k][1]))
            .collect();
        let corner = |k: usize| -> Corner {
            let (kin, kout) = ((k + legs_n - 1) % legs_n, k % legs_n);
            let (din, dout) = (dirs[kin], dirs[kout]);
            let cross = din[0] * dout[1] - din[1] * dout[0];
            // Half the width of the street crossed when arriving at the node.
            let crossing_half = match legs[kin][0] {
                SegmentId::Ew { .. } => grid.ns_width_m[nodes[k][0] as usize] / 2.0,
                SegmentId::Ns { .. } => grid.ew_width_m[nodes[k][1] as usize] / 2.0,
            };
            if cross.abs() < 1e-9 {
                let c = add(pts[k], right(din), offs[kin]);
                return Corner {
                    entry: c,
                    exit: c,
                    arc: None,
                    stop_before_entry_m: crossing_half + 1.5,
                };
            }
            let c = add(add(pts[k], right(din), offs[kin]), right(dout), offs[kout]);
            let along_shift = (c[0] - pts[k][0]) * din[0] + (c[1] - pts[k][1]) * din[1];
            let r = turn_radius_m(k).min(MAX_RADIUS_LEG_FRACTION * leg_len[kin].min(leg_len[kout]));
            let entry = add(c, din, -r);
            let exit = add(c, dout, r);
            let left = [-din[1], din[0]];
            let sign = cross.signum();
            let centre = add(entry, left, sign * r);
            let a0 = (entry[1] - centre[1]).atan2(entry[0] - centre[0]);
            let arc = Piece::Arc {
                c: centre,
                r,
                a0,
                sweep: sign * std::f64::consts::FRAC_PI_2,
            };
            let stop = (crossing_half + 1.5 + along_shift - r).max(0.5);
            Corner {
                entry,
                exit,
                arc: Some(arc),
                stop_before_entry_m: stop,
            }
        };
        let mut pieces = Vec::new();
        let mut stop_at_entry = Vec::new();
        let push_line = |pieces: &mut Vec<Piece>, a: [f64; 2], b: [f64; 2]| {
            if (b[0] - a[0]).hypot(b[1] - a[1]) > 1e-9 {
                pieces.push(Piece::Line { a, b });
            }
        };
        if closed {
            let corners: Vec<Corner> = (0..n).map(corner).collect();
            let start = [
                (corners[0].exit[0] + corners[1].entry[0]) / 2.0,
                (corners[0].exit[1] + corners[1].entry[1]) / 2.0,
            ];
            let mut at = start;
            for k in (1..n).chain(std::iter::once(0)) {
                push_line(&mut pieces, at, corners[k].entry);
                stop_at_entry.push((k, pieces.len(), corners[k].stop_before_entry_m));
                if let Some(a) = corners[k].arc {
                    pieces.push(a);
                }
                at = corners[k].exit;
            }
            push_line(&mut pieces, at, start);
        } else {
            let mut at = add(pts[0], right(dirs[0]), offs[0]);
            for k in 1..n - 1 {
                let c = corner(k);
                push_line(&mut pieces, at, c.entry);
                if let Some(a) = c.arc {
                    pieces.push(a);
                }
                at = c.exit;
            }
            push_line(
                &mut pieces,
                at,
                add(pts[n - 1], right(dirs[legs_n - 1]), offs[legs_n - 1]),
            );
        }
        let mut starts = Vec::with_capacity(pieces.len());
        let mut s = 0.0;
        for p in &pieces {
            starts.push(s);
            s += p.length();
        }
        let piece_start = |i: usize| if i < starts.len() { starts[i] } else { s };
        let mut stop_s = vec![0.0; if closed { n } else { 0 }];
        for (k, end_piece, before) in stop_at_entry {
            stop_s[k] =
                (piece_start(end_piece) - before).max(piece_start(end_piece.saturating_sub(1)));
        }
        Self {
            pieces,
            starts,
            length_m: s,
            stop_s,
            legs,
        }
    }

    /// The point at arc length `s` (wrapped for closed paths, clamped otherwise).
    pub fn at(&self, s: f64) -> PathPoint {
        let s = s.clamp(0.0, self.length_m);
        let i = self.starts.partition_point(|x| *x <= s).saturating_sub(1);
        let u = s - self.starts[i];
        match self.pieces[i] {
            Piece::Line { a, b } => {
                let d = unit(a, b);
                PathPoint {
                    xy: add(a, d, u),
                    heading_rad: d[1].atan2(d[0]),
                    curvature: 0.0,
                }
            }
            Piece::Arc { c, r, a0, sweep } => {
                let ang = a0 + sweep.signum() * u / r;
                let xy = [c[0] + r * ang.cos(), c[1] + r * ang.sin()];
                let heading = ang + sweep.signum() * std::f64::consts::FRAC_PI_2;
                PathPoint {
                    xy,
                    heading_rad: wrap(heading),
                    curvature: sweep.signum() / r,
                }
            }
        }
    }

    /// Largest |curvature| over the arc-length interval `[s0, s1]` (both within `[0, length]`).
    pub fn max_curvature(&self, s0: f64, s1: f64) -> f64 {
        self.pieces
            .iter()
            .zip(&self.starts)
            .filter(|(p, st)| **st <= s1 && **st + p.length() >= s0)
            .map(|(p, _)| match p {
                Piece::Line { .. } => 0.0,
                Piece::Arc { r, .. } => 1.0 / r,
            })
            .fold(0.0, f64::max)
    }
}

/// Angle in (−π, π].
pub fn wrap(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI {
        t - std::f64::consts::TAU
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::Scenario;

    #[test]
    fn closed_path_is_continuous_in_position_and_heading() {
        let s = Scenario::builtin("city-loop")
            .expect("shipped")
            .expect("valid");
        let g = Grid::new(&s.city);
        let p = Path::new(&g, &s.route.waypoints, true, |w| w / 4.0, |_| 8.0);
        let ds = 0.05;
        let mut prev = p.at(0.0);
        let mut x = ds;
        while x <= p.length_m {
            let q = p.at(x);
            let step = (q.xy[0] - prev.xy[0]).hypot(q.xy[1] - prev.xy[1]);
            assert!(step <= ds + 1e-6, "jump of {step} m at s = {x}");
            assert!(
                wrap(q.heading_rad - prev.heading_rad).abs() <= ds / 8.0 + 1e-6,
                "heading jump at s = {x}"
            );
            prev = q;
            x += ds;
        }
        let (a, b) = (p.at(0.0), p.at(p.length_m));
        assert!(
            (a.xy[0] - b.xy[0]).hypot(a.xy[1] - b.xy[1]) < 1e-6,
            "closes"
        );
        assert_eq!(p.stop_s.len(), s.route.waypoints.len());
        for (k, st) in p.stop_s.iter().enumerate() {
            assert!(*st > 0.0 && *st <= p.length_m, "stop {k} at {st}");
            assert_eq!(p.at(*st).curvature, 0.0, "stop {k} on a straight");
        }
    }
}
