//! The generator's zones on the route: tunnels (100-1000 m; straight, or holding a left or a
//! right turn, sometimes rounded as a curve), canyon streets, GPS outage streets and the start
//! inside one of them; the corner radii that fit the streets; the one-line description.
//!
//! GPS-less zones (tunnels, outage streets) are kept [`CLEAR_M`] of open sky apart along the
//! route: two zones closer than that are one long outage with no fix to place the vision
//! between them, which is neither what a road looks like nor a test of the fusion's exits.

use super::{draw, int, leg_geometry, pair};
use crate::rng::SplitMix64;
use crate::sim::grid::{Grid, SegmentId};
use crate::sim::scenario::{
    largest_corner_radius_m, CanyonSection, CurveSection, OutageSection, Scenario, TunnelSection,
};

/// Tunnel lengths drawn, metres (centre line, node centre to node centre).
const TUNNEL_M: [f64; 2] = [100.0, 1000.0];

/// Open sky along the route between two GPS-less zones, metres (at 50 km/h about 11 s, the
/// receiver's reacquisition included: a few fixes between them).
pub(super) const CLEAR_M: f64 = 150.0;

/// A corner: its waypoint and the turn (+1 left, −1 right).
type Turn = (usize, i32);

/// What was drawn beyond the scenario's keys (for the description and the curves).
#[derive(Debug, Default)]
pub(super) struct Drawn {
    /// Per `[[tunnel]]`: the waypoint of the corner inside it and the turn (+1 left, −1 right).
    tunnel_corner: Vec<Option<Turn>>,
    /// `"an outage"` or `"a tunnel"` when the drive starts inside one.
    start: Option<&'static str>,
}

fn seg_len(grid: &Grid, s: SegmentId) -> f64 {
    let [a, b] = Grid::ends(s).map(|n| grid.node_xy(n));
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// Per leg `k` (waypoint `k` → `k + 1`): its segments in driving order.
fn legs(sc: &Scenario) -> Vec<Vec<SegmentId>> {
    let w = &sc.route.waypoints;
    (0..w.len())
        .map(|k| Grid::span_segments([w[k], w[(k + 1) % w.len()]]))
        .collect()
}

/// Whether `segs` keep [`CLEAR_M`] of route from every segment of `gpsless` (on the lap, a
/// circle: the gap between segments `a` and `b` is the shorter of the route from `a`'s end to
/// `b`'s start and from `b`'s end to `a`'s start).
pub(super) fn clear_of(sc: &Scenario, segs: &[SegmentId], gpsless: &[SegmentId]) -> bool {
    let grid = Grid::new(&sc.city);
    let flat: Vec<SegmentId> = legs(sc).concat();
    let mut at = Vec::with_capacity(flat.len());
    let mut s = 0.0;
    for seg in &flat {
        let l = seg_len(&grid, *seg);
        at.push((*seg, s, s + l));
        s += l;
    }
    let lap = s;
    let spans = |x: &SegmentId| {
        at.iter()
            .filter(move |a| a.0 == *x)
            .map(|a| (a.1, a.2))
            .collect::<Vec<_>>()
    };
    segs.iter().flat_map(spans).all(|(a0, a1)| {
        gpsless.iter().flat_map(spans).all(|(b0, b1)| {
            let gap = (b0 - a1).rem_euclid(lap).min((a0 - b1).rem_euclid(lap));
            gap >= CLEAR_M - 1e-6
        })
    })
}

/// The turn at waypoint `k`: +1 left, −1 right, 0 straight on.
pub(super) fn turn(sc: &Scenario, k: usize) -> i32 {
    let w = &sc.route.waypoints;
    let n = w.len();
    let d = |a: [u32; 2], b: [u32; 2]| {
        [
            (i64::from(b[0]) - i64::from(a[0])).signum(),
            (i64::from(b[1]) - i64::from(a[1])).signum(),
        ]
    };
    let (din, dout) = (d(w[(k + n - 1) % n], w[k]), d(w[k], w[(k + 1) % n]));
    (din[0] * dout[1] - din[1] * dout[0]).signum() as i32
}

fn widen(sc: &mut Scenario, rng: &mut SplitMix64, s: SegmentId, min_m: f64) {
    let w = match s {
        SegmentId::Ns { i, .. } => &mut sc.city.ns_street_widths_m[i as usize],
        SegmentId::Ew { j, .. } => &mut sc.city.ew_street_widths_m[j as usize],
    };
    if *w < min_m {
        *w = draw(rng, min_m, min_m + 4.0, 0);
    }
}

fn tunnel(rng: &mut SplitMix64, segs: &[SegmentId]) -> TunnelSection {
    TunnelSection {
        spans: segs.iter().map(|s| Grid::ends(*s)).collect(),
        height_m: draw(rng, 4.5, 7.0, 1),
        lamp_spacing_m: draw(rng, 8.0, 25.0, 0),
        light: draw(rng, 0.08, 0.2, 2),
        lamp_emissive: draw(rng, 1.2, 2.2, 1),
    }
}

/// Tries one tunnel of `kind` (0 straight, 1 left turn, 2 right turn) on unused segments.
fn try_tunnel(
    rng: &mut SplitMix64,
    sc: &mut Scenario,
    used: &mut Vec<SegmentId>,
    gpsless: &mut Vec<SegmentId>,
    kind: u32,
) -> Option<(Vec<SegmentId>, Option<Turn>)> {
    let legs = legs(sc);
    let n = legs.len();
    let free = |s: &SegmentId| !used.contains(s);
    let (mut segs, corner) = if kind == 0 {
        let leg = &legs[int(rng, 0, n as u32 - 1) as usize];
        let from = int(rng, 0, leg.len() as u32 - 1) as usize;
        (vec![leg[from]], None)
    } else {
        let want = if kind == 1 { 1 } else { -1 };
        let corners: Vec<usize> = (0..n).filter(|k| turn(sc, *k) == want).collect();
        if corners.is_empty() {
            return None;
        }
        let k = corners[int(rng, 0, corners.len() as u32 - 1) as usize];
        let (a, b) = (*legs[(k + n - 1) % n].last()?, *legs[k].first()?);
        // Walls on the kerbs: the turn needs room (see `corners`).
        widen(sc, rng, a, 12.0);
        widen(sc, rng, b, 12.0);
        (vec![a, b], Some((k, want)))
    };
    let grid = Grid::new(&sc.city);
    let len = |segs: &[SegmentId]| segs.iter().map(|s| seg_len(&grid, *s)).sum::<f64>();
    // Grow along the route (both ways) until long enough.
    let flat: Vec<SegmentId> = legs.concat();
    while len(&segs) < TUNNEL_M[0] {
        let first = flat.iter().position(|s| *s == segs[0])?;
        let last = flat.iter().position(|s| Some(s) == segs.last())?;
        let before = flat[(first + flat.len() - 1) % flat.len()];
        let after = flat[(last + 1) % flat.len()];
        if rng.chance(0.5) && free(&after) && !segs.contains(&after) {
            segs.push(after);
        } else if free(&before) && !segs.contains(&before) {
            segs.insert(0, before);
        } else {
            return None;
        }
    }
    // A tunnel never holds a corner it was not drawn (and widened) for.
    let holds = |k: &usize| {
        legs[(k + n - 1) % n]
            .last()
            .is_some_and(|a| segs.contains(a))
            && legs[*k].first().is_some_and(|b| segs.contains(b))
    };
    let corners_inside = (0..n).filter(|k| turn(sc, *k) != 0).filter(holds).count();
    if !segs.iter().all(free)
        || len(&segs) > TUNNEL_M[1] - 30.0
        || corners_inside > usize::from(corner.is_some())
        || !clear_of(sc, &segs, gpsless)
    {
        return None;
    }
    used.extend(&segs);
    gpsless.extend(&segs);
    Some((segs, corner))
}

/// Tunnels, canyon streets, outage streets and (1 in 4) the start inside one of them.
pub(super) fn draw_zones(rng: &mut SplitMix64, sc: &mut Scenario) -> Drawn {
    let mut drawn = Drawn::default();
    let mut used: Vec<SegmentId> = Vec::new();
    let mut gpsless: Vec<SegmentId> = Vec::new();
    // The start first: the segments round the middle of leg 0.
    if rng.chance(0.25) {
        let grid = Grid::new(&sc.city);
        let leg0 = &legs(sc)[0];
        let (leg_len, _) = leg_geometry(sc, &grid, 0);
        let (mut s, mut mid) = (0.0, Vec::new());
        for seg in leg0 {
            let l = seg_len(&grid, *seg);
            if s + l >= leg_len / 2.0 - 15.0 && s <= leg_len / 2.0 + 15.0 {
                mid.push(*seg);
            }
            s += l;
        }
        let long = mid.iter().map(|x| seg_len(&grid, *x)).sum::<f64>();
        if rng.chance(0.5) && (TUNNEL_M[0]..TUNNEL_M[1] - 30.0).contains(&long) {
            sc.tunnel.push(tunnel(rng, &mid));
            drawn.tunnel_corner.push(None);
            drawn.start = Some("a tunnel");
        } else {
            sc.outage.push(OutageSection {
                spans: mid.iter().map(|x| Grid::ends(*x)).collect(),
            });
            drawn.start = Some("an outage");
        }
        gpsless.extend(&mid);
        used.extend(mid);
    }
    for _ in sc.tunnel.len()..int(rng, 0, 3) as usize {
        let kind = int(rng, 0, 2);
        if let Some((segs, corner)) = try_tunnel(rng, sc, &mut used, &mut gpsless, kind) {
            sc.tunnel.push(tunnel(rng, &segs));
            drawn.tunnel_corner.push(corner);
        }
    }
    let flat: Vec<SegmentId> = legs(sc).concat();
    let pick = |rng: &mut SplitMix64, used: &mut Vec<SegmentId>| {
        let s = flat[int(rng, 0, flat.len() as u32 - 1) as usize];
        (!used.contains(&s)).then(|| {
            used.push(s);
            Grid::ends(s)
        })
    };
    for _ in 0..int(rng, 0, 2) {
        if let Some(span) = pick(rng, &mut used) {
            sc.city.canyon.push(CanyonSection {
                spans: vec![span],
                height_m: pair(rng, [24.0, 30.0], [32.0, 40.0], 1),
            });
            let seg = Grid::span_segments(span)[0];
            if rng.chance(0.4) && clear_of(sc, &[seg], &gpsless) {
                sc.outage.push(OutageSection { spans: vec![span] });
                gpsless.push(seg);
            }
        }
    }
    for _ in 0..int(rng, 0, 1) {
        if let Some(span) = pick(rng, &mut used) {
            let seg = Grid::span_segments(span)[0];
            if clear_of(sc, &[seg], &gpsless) {
                sc.outage.push(OutageSection { spans: vec![span] });
                gpsless.push(seg);
            }
        }
    }
    drawn
}

/// Corner radii: a curve (60-95 % of the largest radius that fits) at the corners inside
/// tunnels and, 60 %, between two legs over 300 m; elsewhere `turn_radius_m`, or the largest
/// fit where that is smaller (narrow streets).
pub(super) fn fit_corners(rng: &mut SplitMix64, sc: &mut Scenario, drawn: &Drawn) {
    let grid = Grid::new(&sc.city);
    let n = sc.route.waypoints.len();
    let floor = |x: f64| (x * 10.0).floor() / 10.0;
    for k in 0..n {
        let Some(largest) = largest_corner_radius_m(sc, k) else {
            continue;
        };
        let largest = largest.min(300.0);
        let long = leg_geometry(sc, &grid, k).0 > 300.0
            && leg_geometry(sc, &grid, (k + n - 1) % n).0 > 300.0;
        let in_tunnel = drawn.tunnel_corner.iter().flatten().any(|c| c.0 == k);
        let r = sc.route.turn_radius_m;
        let radius = if (in_tunnel || (long && rng.chance(0.6))) && largest * 0.6 > r + 2.0 {
            Some(floor(largest * rng.range(0.6, 0.95)))
        } else {
            (largest < r).then(|| floor(largest * 0.95).max(3.0))
        };
        if let Some(radius_m) = radius {
            sc.route.curve.push(CurveSection {
                waypoint: k,
                radius_m,
            });
        }
    }
}

fn clock(h: f64) -> String {
    let m = (h * 60.0).round() as u32;
    format!("{:02}:{:02}", m / 60, m % 60)
}

/// "3x2 blocks, 2 tunnels (412 m, right turn inside; 230 m straight), 1 canyon street, …".
pub(super) fn describe(sc: &Scenario, drawn: &Drawn) -> String {
    let grid = Grid::new(&sc.city);
    let plural = |n: usize, one: &str| format!("{n} {one}{}", if n == 1 { "" } else { "s" });
    let mut parts = vec![format!(
        "{}x{} blocks, {} waypoints",
        sc.city.block_widths_m.len(),
        sc.city.block_depths_m.len(),
        sc.route.waypoints.len()
    )];
    let tunnels: Vec<String> = sc
        .tunnel
        .iter()
        .zip(&drawn.tunnel_corner)
        .map(|(t, corner)| {
            let len: f64 = t
                .spans
                .iter()
                .flat_map(|s| Grid::span_segments(*s))
                .map(|s| seg_len(&grid, s))
                .sum();
            let inside = match corner {
                None => "straight".to_string(),
                Some((k, dir)) => {
                    let side = if *dir > 0 { "left" } else { "right" };
                    match sc.route.curve.iter().find(|c| c.waypoint == *k) {
                        Some(c) if c.radius_m > sc.route.turn_radius_m => {
                            format!("{side} curve r {:.0} m inside", c.radius_m)
                        }
                        _ => format!("{side} turn inside"),
                    }
                }
            };
            format!("{len:.0} m, {inside}")
        })
        .collect();
    parts.push(if tunnels.is_empty() {
        "no tunnel".into()
    } else {
        format!(
            "{} ({})",
            plural(tunnels.len(), "tunnel"),
            tunnels.join("; ")
        )
    });
    if !sc.city.canyon.is_empty() {
        parts.push(plural(sc.city.canyon.len(), "canyon street"));
    }
    if !sc.outage.is_empty() {
        parts.push(plural(sc.outage.len(), "outage street"));
    }
    if let Some(z) = drawn.start {
        parts.push(format!("start in {z}"));
    }
    let times: Vec<String> = sc.lighting.iter().map(|l| clock(l.time_of_day_h)).collect();
    let shown = if times.len() > 4 {
        format!("{}/…/{}", times[..3].join("/"), times[times.len() - 1])
    } else {
        times.join("/")
    };
    parts.push(format!(
        "{} at {shown}",
        plural(sc.route.laps as usize, "lap")
    ));
    parts.push(format!("top speed {:.0} km/h", sc.route.speed_limit_kmh));
    if let Some(d) = sc.scenario.duration_s {
        parts.push(format!("cut at {d} s"));
    }
    parts.join(", ")
}
