//! Corner checks of the route: every rounded corner must fit its legs and stay on the street.
//!
//! [`Path`](crate::sim::path::Path) rounds the corner at `waypoints[k]` with a quarter circle of
//! radius `r` tangent to both lane lines, `r` before and after the lane lines' crossing point.
//! The street surface is rectangular (no curved roads), so a large radius cuts across the block
//! on the inside of the turn: the arc's middle lies `r(1 − 1/√2) ≈ 0.29 r` inside the lane
//! corner in both axes. Outdoors the car's centre may use the sidewalk (up to
//! [`CAR_HALF_WIDTH_M`] short of the building line); in a tunnel it must stay that far inside
//! the walls, which stand on the kerbs. A radius that does not fit is an error naming the key
//! (`route.turn_radius_m` or `route.curve[c].radius_m`) and the largest radius that fits.

use super::check::{fail, Check};
use super::Scenario;
use crate::sim::grid::{Grid, SegmentId, Zone};
use crate::sim::path::MAX_RADIUS_LEG_FRACTION;

/// Half the width of a car: how close its centre line may get to a wall or building line.
pub const CAR_HALF_WIDTH_M: f64 = 1.0;
/// Up to this radius a corner is silently reduced to [`MAX_RADIUS_LEG_FRACTION`] of its shorter leg (the historic
/// behaviour); beyond it the radius must fit.
const REDUCIBLE_RADIUS_M: f64 = 30.0;

/// One corner's geometry in world metres.
struct Corner {
    /// Lane corner: the crossing point of the two lane lines.
    c: [f64; 2],
    din: [f64; 2],
    dout: [f64; 2],
    /// Signs of the inside of the turn, per axis.
    inside: [f64; 2],
    /// Inside corner of the intersection square (kerb corner on the inside of the turn).
    q: [f64; 2],
    /// Allowed incursion beyond `q` (negative: must stay short of it).
    margin_m: f64,
    shorter_leg_m: f64,
    /// Inside a tunnel (walls on the kerbs).
    covered: bool,
}

impl Corner {
    /// Whether the arc of radius `r` stays out of the block on the inside of the turn.
    fn fits(&self, r: f64) -> bool {
        let cross = self.din[0] * self.dout[1] - self.din[1] * self.dout[0];
        let inside = self.inside;
        let entry = [self.c[0] - self.din[0] * r, self.c[1] - self.din[1] * r];
        let left = [-self.din[1], self.din[0]];
        let sign = cross.signum();
        let centre = [entry[0] + left[0] * sign * r, entry[1] + left[1] * sign * r];
        let a0 = (entry[1] - centre[1]).atan2(entry[0] - centre[0]);
        (0..=64).all(|k| {
            let a = a0 + sign * std::f64::consts::FRAC_PI_2 * f64::from(k) / 64.0;
            let p = [centre[0] + r * a.cos(), centre[1] + r * a.sin()];
            let beyond = [
                (p[0] - self.q[0]) * inside[0],
                (p[1] - self.q[1]) * inside[1],
            ];
            !(beyond[0] > self.margin_m && beyond[1] > self.margin_m)
        })
    }

    /// The most a radius may be on its legs.
    fn leg_cap_m(&self) -> f64 {
        MAX_RADIUS_LEG_FRACTION * self.shorter_leg_m
    }

    /// The largest radius that fits (bisection; 0 if none).
    fn largest_fit(&self) -> f64 {
        let (mut lo, mut hi) = (0.0, 1000.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if self.fits(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

fn unit(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let n = dx.hypot(dy);
    [dx / n, dy / n]
}

/// The corner at `waypoints[k]` (`None` where the route goes straight on).
fn corner_at(sc: &Scenario, grid: &Grid, tunnels: &[Zone], k: usize) -> Option<Corner> {
    let r = &sc.route;
    let n = r.waypoints.len();
    let node = |k: usize| r.waypoints[k % n];
    let offset = |s: SegmentId| r.lane_offset_m.unwrap_or(grid.width(s) / 4.0);
    let in_tunnel = |s: SegmentId| tunnels.iter().any(|z| z.segments.contains(&s));
    let (prev, here, next) = (node(k + n - 1), node(k), node(k + 1));
    let (p0, p1, p2) = (grid.node_xy(prev), grid.node_xy(here), grid.node_xy(next));
    let (din, dout) = (unit(p0, p1), unit(p1, p2));
    if (din[0] * dout[1] - din[1] * dout[0]).abs() < 1e-9 {
        return None;
    }
    let seg_in = *Grid::span_segments([prev, here]).last()?;
    let seg_out = *Grid::span_segments([here, next]).first()?;
    let (oin, oout) = (offset(seg_in), offset(seg_out));
    let c = [
        p1[0] + din[1] * oin + dout[1] * oout,
        p1[1] - din[0] * oin - dout[0] * oout,
    ];
    let rect = grid.node_rect(here);
    let inside = [(dout[0] - din[0]).signum(), (dout[1] - din[1]).signum()];
    let q = [
        if inside[0] < 0.0 {
            rect.min[0]
        } else {
            rect.max[0]
        },
        if inside[1] < 0.0 {
            rect.min[1]
        } else {
            rect.max[1]
        },
    ];
    let covered = in_tunnel(seg_in) || in_tunnel(seg_out);
    Some(Corner {
        c,
        din,
        dout,
        inside,
        q,
        covered,
        margin_m: if covered { 0.0 } else { grid.sidewalk_m } - CAR_HALF_WIDTH_M,
        shorter_leg_m: (p1[0] - p0[0])
            .hypot(p1[1] - p0[1])
            .min((p2[0] - p1[0]).hypot(p2[1] - p1[1])),
    })
}

/// The scenario's tunnels on its grid.
fn tunnel_zones(sc: &Scenario, grid: &Grid) -> Vec<Zone> {
    sc.tunnel
        .iter()
        .map(|t| Zone::new(grid, &t.spans))
        .collect()
}

/// Checks every corner of the route (the grid and the path must already be valid).
pub(super) fn check_corners(sc: &Scenario) -> Result<(), Check> {
    let r = &sc.route;
    let grid = Grid::new(&sc.city);
    let tunnels = tunnel_zones(sc, &grid);
    for k in 0..r.waypoints.len() {
        let Some(corner) = corner_at(sc, &grid, &tunnels, k) else {
            continue;
        };
        let here = r.waypoints[k];
        let radius = r.corner_radius_m(k);
        let key = r.curve.iter().position(|cv| cv.waypoint == k).map_or_else(
            || "route.turn_radius_m".to_string(),
            |c| format!("route.curve[{c}].radius_m"),
        );
        let leg_cap = corner.leg_cap_m();
        if radius > REDUCIBLE_RADIUS_M && radius > leg_cap {
            return fail(
                key,
                radius,
                format!(
                    "at most {leg_cap:.1} m at waypoint {k} {here:?} ({MAX_RADIUS_LEG_FRACTION} of its shorter leg)"
                ),
            );
        }
        if !corner.fits(radius.min(leg_cap)) {
            let where_ = if corner.covered {
                "inside the tunnel walls"
            } else {
                "short of the building line"
            };
            return fail(
                key,
                radius,
                format!(
                    "at most {:.1} m at waypoint {k} {here:?}: a larger arc leaves the street \
                     surface (the car's centre must stay {CAR_HALF_WIDTH_M} m {where_}; widen \
                     the streets or the sidewalk)",
                    (corner.largest_fit() * 10.0).floor() / 10.0
                ),
            );
        }
    }
    Ok(())
}

/// The largest radius the corner at `route.waypoints[k]` of `sc` takes (fitting the street
/// surface and [`MAX_RADIUS_LEG_FRACTION`] of the shorter leg); `None` where the route goes
/// straight on.
pub fn largest_corner_radius_m(sc: &Scenario, k: usize) -> Option<f64> {
    let grid = Grid::new(&sc.city);
    let tunnels = tunnel_zones(sc, &grid);
    corner_at(sc, &grid, &tunnels, k).map(|c| c.largest_fit().min(c.leg_cap_m()))
}
