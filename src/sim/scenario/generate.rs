//! Random scenarios (`navgate sim --random SEED`): a complete, valid [`Scenario`] drawn
//! deterministically from a seed with [`SplitMix64`]; pure (no I/O): the CLI writes the TOML.
//!
//! What is drawn, and from which ranges (realistic for a car in a city, a suburb or on an
//! urban highway):
//! - **City style** (downtown 35 %, mixed 35 %, suburb 30 %): 2-5 block columns × 2-4 rows;
//!   blocks 60-140 m (downtown), 80-200 m (mixed), 120-300 m (suburb); streets 8-20 m,
//!   sidewalks 1.5-4 m; building heights from 6-12 m (suburb) to 10-40 m (downtown), setbacks
//!   0-2 m downtown and 3-18 m in suburbs, density 0.15-1; trees 0-8, lamps 1-6, parked cars
//!   0-8 per 100 m.
//! - **Highway-like legs** (half the scenarios): one block column (and, 30 %, one row) of
//!   400-900 m with its route streets widened to 20-28 m: limits 80-130 km/h there.
//! - **Route**: a rectangle of the grid (60 % with a notch, which adds a right turn to the
//!   left turns), either direction, starting at any corner; limits 30-50 km/h on urban legs,
//!   50-70 km/h on legs over 250 m; corners 6-12 m, curves (`[[route.curve]]`) up to what the
//!   street surface allows on long legs; accel 1-2.5, decel 2-3.5, lateral 1.5-3 m/s²; 0-2
//!   red lights of 5-40 s; laps so that the drive lasts about `minutes` (the profile is
//!   computed, not guessed), else `duration_s` cuts a long lap.
//! - **Zones** (`generate/zones.rs`): 0-3 tunnels of 100-1000 m (straight, or holding a left or a right
//!   turn), 0-2 canyon streets (24-40 m buildings, multipath), 0-2 outage streets, and in about
//!   1 of 4 scenarios a start inside a tunnel or outage.
//! - **Lighting**: one time of day per lap in 07:00-22:00 (sorted; with 2+ laps one is at dusk
//!   or night, after 19:30), sun 0.8-1.2, sky 0.25-0.45; a date in 2024.
//! - **Receiver** (`[gps]`): bias σ 0.5-3 m (a phone to a 2008 receiver), τ 30-300 s, white σ
//!   0.2-2 m, vertical factor 1.4-2.2, 7-14 satellites, multipath 0-1/min (2-6/min with canyon
//!   streets), jumps 5-15 to 20-60 m for 1-3 to 4-10 s, reacquisition 1-4 to 5-15 s.
//! - **Traffic**: 0-3 vehicles (cars 30-70 km/h, buses 20-40 km/h) on route legs, same
//!   direction (overtaking, inner lane) or oncoming.
//! - The city's own `seed` (buildings, furniture, GPS noise), 63 bits.

mod zones;

use super::{BuildingSection, FurnitureSection, GpsSection};
use super::{
    CameraSection, CitySection, Lighting, Meta, Node, Origin, RouteSection, Scenario,
    ScenarioError, SpeedLimitSection, StopSection, VehicleKind, VehicleSection,
};
use crate::rng::SplitMix64;
use crate::sim::grid::Grid;
use crate::sim::route::Route;
use chrono::{Duration, TimeZone, Utc};

/// Drive lengths `--minutes` accepts.
pub const MINUTES_RANGE: [f64; 2] = [0.05, 120.0];

/// Why no scenario came out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    #[error("`--minutes` = {value}: allowed: {} to {}", MINUTES_RANGE[0], MINUTES_RANGE[1])]
    Minutes { value: f64 },
    #[error("scenario random-{seed}: cannot write it as TOML: {message}")]
    Toml { seed: u64, message: String },
    #[error("scenario random-{seed}: its TOML loads back into another scenario (a generator bug)")]
    RoundTrip { seed: u64 },
    #[error("scenario random-{seed} does not validate (a generator bug): {source}")]
    Invalid { seed: u64, source: ScenarioError },
}

/// `x` rounded to `d` decimals (the nearest double to that decimal: short TOML).
pub(super) fn round(x: f64, d: i32) -> f64 {
    let m = 10f64.powi(d);
    (x * m).round() / m
}

/// Uniform in `[lo, hi)`, rounded to `d` decimals.
pub(super) fn draw(rng: &mut SplitMix64, lo: f64, hi: f64, d: i32) -> f64 {
    round(rng.range(lo, hi), d)
}

/// Uniform integer in `lo..=hi`.
pub(super) fn int(rng: &mut SplitMix64, lo: u32, hi: u32) -> u32 {
    lo + (rng.next_u64() % u64::from(hi - lo + 1)) as u32
}

/// `[min, max]` with `min` in `lo` and `max` in `hi` (and `max ≥ min`).
fn pair(rng: &mut SplitMix64, lo: [f64; 2], hi: [f64; 2], d: i32) -> [f64; 2] {
    let a = draw(rng, lo[0], lo[1], d);
    [a, draw(rng, hi[0], hi[1], d).max(a)]
}

/// The scenario of `seed`, for a drive of about `minutes`.
pub fn generate(seed: u64, minutes: f64) -> Result<Scenario, GenerateError> {
    if !(minutes.is_finite() && (MINUTES_RANGE[0]..=MINUTES_RANGE[1]).contains(&minutes)) {
        return Err(GenerateError::Minutes { value: minutes });
    }
    let mut rng = SplitMix64::new(seed, 0x5CE4_A210);
    let (city, rect) = draw_city(&mut rng);
    let mut sc = Scenario {
        scenario: Meta {
            name: format!("random-{seed}"),
            description: String::new(),
            seed: rng.next_u64() >> 1,
            drive_seed: None,
            utc_start: Utc.timestamp_opt(0, 0).single().unwrap_or_default(),
            duration_s: None,
        },
        origin: Origin {
            lat_deg: draw(&mut rng, -55.0, 60.0, 4),
            lon_deg: draw(&mut rng, -180.0, 180.0, 4),
            h_m: draw(&mut rng, 0.0, 1500.0, 1),
            geoid_sep_m: draw(&mut rng, -50.0, 60.0, 1),
        },
        camera: CameraSection {
            rig: "thesis-320x240".into(),
            width: 320,
            height: 240,
            fps: 30.0,
            height_m: draw(&mut rng, 1.2, 1.6, 2),
            dashboard_fraction: draw(&mut rng, 0.08, 0.15, 2),
        },
        lighting: Vec::new(),
        city,
        route: draw_route(&mut rng, rect),
        tunnel: Vec::new(),
        outage: Vec::new(),
        gps: GpsSection::default(),
        vehicle: Vec::new(),
        change: Vec::new(),
    };
    let drawn = zones::draw_zones(&mut rng, &mut sc);
    draw_speeds(&mut rng, &mut sc);
    zones::fit_corners(&mut rng, &mut sc, &drawn);
    sc.gps = draw_gps(&mut rng, !sc.city.canyon.is_empty());
    // Laps from the computed speed profile of one lap.
    let grid = Grid::new(&sc.city);
    let lap_s = Route::new(&sc, &grid).end_t_s.max(1.0);
    let want_s = minutes * 60.0;
    sc.route.laps = ((want_s / lap_s).round() as u32).clamp(1, 50);
    if lap_s > 1.5 * want_s {
        sc.scenario.duration_s = Some(round(want_s.max(0.1), 1));
    }
    let drive_s = sc
        .scenario
        .duration_s
        .unwrap_or(lap_s * f64::from(sc.route.laps));
    sc.lighting = draw_lighting(&mut rng, sc.route.laps);
    let date = Utc
        .with_ymd_and_hms(2024, 1, 1, 0, 0, 0)
        .single()
        .unwrap_or_default()
        + Duration::days(i64::from(int(&mut rng, 0, 365)));
    // UTC ≈ local solar time − longitude / 15°, to the minute.
    let utc_min = (sc.lighting[0].time_of_day_h - sc.origin.lon_deg / 15.0) * 60.0;
    sc.scenario.utc_start = date + Duration::minutes(utc_min.round() as i64);
    sc.vehicle = draw_vehicles(&mut rng, &sc, drive_s);
    sc.scenario.description = zones::describe(&sc, &drawn);
    // The generated text must load back into this very scenario.
    let text = to_toml(&sc)?;
    let back = Scenario::from_toml(&text, &sc.scenario.name)
        .map_err(|source| GenerateError::Invalid { seed, source })?;
    if back != sc {
        return Err(GenerateError::RoundTrip { seed });
    }
    Ok(sc)
}

/// The scenario as TOML text (what `DIR/scenario.toml` holds).
pub fn to_toml(sc: &Scenario) -> Result<String, GenerateError> {
    let body = toml::to_string(sc).map_err(|e| GenerateError::Toml {
        seed: sc.scenario.seed,
        message: e.to_string(),
    })?;
    Ok(format!(
        "# Generated by `navgate sim --random`; keys in config/scenarios/README.md.\n{body}"
    ))
}

/// The rectangle of the grid the route goes round: `[i0, j0, i1, j1]`.
type Rect4 = [u32; 4];

fn draw_city(rng: &mut SplitMix64) -> (CitySection, Rect4) {
    let style = rng.uniform();
    let (block, b) = if style < 0.35 {
        let b = BuildingSection {
            height_m: pair(rng, [10.0, 16.0], [24.0, 40.0], 1),
            frontage_m: pair(rng, [8.0, 14.0], [20.0, 35.0], 1),
            depth_m: pair(rng, [10.0, 15.0], [18.0, 30.0], 1),
            setback_m: pair(rng, [0.0, 0.0], [0.0, 2.0], 1),
            density: draw(rng, 0.85, 1.0, 2),
        };
        ([60.0, 140.0], b)
    } else if style < 0.7 {
        let b = BuildingSection {
            height_m: pair(rng, [6.0, 10.0], [14.0, 24.0], 1),
            frontage_m: pair(rng, [10.0, 15.0], [20.0, 30.0], 1),
            depth_m: pair(rng, [8.0, 12.0], [14.0, 22.0], 1),
            setback_m: pair(rng, [0.0, 1.0], [2.0, 5.0], 1),
            density: draw(rng, 0.6, 0.95, 2),
        };
        ([80.0, 200.0], b)
    } else {
        let b = BuildingSection {
            height_m: pair(rng, [6.0, 7.0], [8.0, 12.0], 1),
            frontage_m: pair(rng, [10.0, 15.0], [18.0, 30.0], 1),
            depth_m: pair(rng, [8.0, 12.0], [12.0, 18.0], 1),
            setback_m: pair(rng, [3.0, 8.0], [10.0, 18.0], 1),
            density: draw(rng, 0.15, 0.5, 2),
        };
        ([120.0, 300.0], b)
    };
    let (cols, rows) = (int(rng, 2, 5), int(rng, 2, 4));
    let mut widths: Vec<f64> = (0..cols)
        .map(|_| draw(rng, block[0], block[1], 0))
        .collect();
    let mut depths: Vec<f64> = (0..rows)
        .map(|_| draw(rng, block[0], block[1], 0))
        .collect();
    let mut ns: Vec<f64> = (0..=cols).map(|_| draw(rng, 8.0, 20.0, 0)).collect();
    let mut ew: Vec<f64> = (0..=rows).map(|_| draw(rng, 8.0, 20.0, 0)).collect();
    let i0 = if cols >= 3 && rng.chance(0.3) { 1 } else { 0 };
    let i1 = if cols - i0 >= 3 && rng.chance(0.3) {
        cols - 1
    } else {
        cols
    };
    let j0 = if rows >= 3 && rng.chance(0.3) { 1 } else { 0 };
    let j1 = if rows - j0 >= 3 && rng.chance(0.3) {
        rows - 1
    } else {
        rows
    };
    if rng.chance(0.5) {
        // A long column: the route's east-west streets become highway-like.
        widths[int(rng, i0, i1 - 1) as usize] = draw(rng, 400.0, 900.0, 0);
        for j in [j0, j1] {
            ew[j as usize] = draw(rng, 20.0, 28.0, 0);
        }
        if rng.chance(0.3) {
            depths[int(rng, j0, j1 - 1) as usize] = draw(rng, 400.0, 900.0, 0);
            for i in [i0, i1] {
                ns[i as usize] = draw(rng, 20.0, 28.0, 0);
            }
        }
    }
    let city = CitySection {
        block_widths_m: widths,
        block_depths_m: depths,
        ns_street_widths_m: ns,
        ew_street_widths_m: ew,
        sidewalk_m: draw(rng, 1.5, 4.0, 1),
        buildings: b,
        furniture: FurnitureSection {
            trees_per_100m: draw(rng, 0.0, 8.0, 1),
            lamps_per_100m: draw(rng, 1.0, 6.0, 1),
            parked_cars_per_100m: draw(rng, 0.0, 8.0, 1),
        },
        canyon: Vec::new(),
    };
    (city, [i0, j0, i1, j1])
}

/// A loop round the rectangle (counter-clockwise corners), maybe notched at one corner (a
/// right turn between two left turns), maybe reversed, started at any waypoint.
fn draw_route(rng: &mut SplitMix64, [i0, j0, i1, j1]: Rect4) -> RouteSection {
    let corners: [Node; 4] = [[i0, j0], [i1, j0], [i1, j1], [i0, j1]];
    let mut nodes: Vec<Node> = Vec::new();
    let notch = (i1 - i0 >= 2 && j1 - j0 >= 2 && rng.chance(0.6)).then(|| {
        let m: Node = [int(rng, i0 + 1, i1 - 1), int(rng, j0 + 1, j1 - 1)];
        (int(rng, 0, 3) as usize, m)
    });
    for (c, p) in corners.iter().enumerate() {
        match notch {
            Some((nc, m)) if nc == c => {
                let (pp, pn) = (corners[(c + 3) % 4], corners[(c + 1) % 4]);
                let on = |a: Node, b: Node| {
                    if a[0] == b[0] {
                        [b[0], m[1]]
                    } else {
                        [m[0], b[1]]
                    }
                };
                nodes.extend([on(pp, *p), m, on(pn, *p)]);
            }
            _ => nodes.push(*p),
        }
    }
    if rng.chance(0.5) {
        nodes.reverse();
    }
    let start = int(rng, 0, nodes.len() as u32 - 1) as usize;
    nodes.rotate_left(start);
    RouteSection {
        waypoints: nodes,
        laps: 1,
        speed_limit_kmh: 50.0,
        turn_radius_m: draw(rng, 6.0, 12.0, 1),
        lane_offset_m: None,
        max_accel_mps2: draw(rng, 1.0, 2.5, 2),
        max_decel_mps2: draw(rng, 2.0, 3.5, 2),
        max_lateral_mps2: draw(rng, 1.5, 3.0, 2),
        speed_limit: Vec::new(),
        stop: Vec::new(),
        curve: Vec::new(),
    }
}

/// Length of leg `k` (node centre to node centre) and its narrowest street width.
pub(super) fn leg_geometry(sc: &Scenario, grid: &Grid, k: usize) -> (f64, f64) {
    let w = &sc.route.waypoints;
    let (a, b) = (w[k], w[(k + 1) % w.len()]);
    let (pa, pb) = (grid.node_xy(a), grid.node_xy(b));
    let width = Grid::span_segments([a, b])
        .iter()
        .map(|s| grid.width(*s))
        .fold(f64::INFINITY, f64::min);
    ((pb[0] - pa[0]).hypot(pb[1] - pa[1]), width)
}

/// A limit per leg (highway 80-130 km/h on long wide legs, 50-70 on long ones, 30-50
/// elsewhere; the default is the highest, every leg gets its own), and 0-2 red lights.
fn draw_speeds(rng: &mut SplitMix64, sc: &mut Scenario) {
    let grid = Grid::new(&sc.city);
    let n = sc.route.waypoints.len();
    let urban = [30.0, 40.0, 50.0][int(rng, 0, 2) as usize];
    let mut limits: Vec<SpeedLimitSection> = Vec::new();
    for k in 0..n {
        let (len, width) = leg_geometry(sc, &grid, k);
        let kmh = if len >= 400.0 && width >= 20.0 {
            f64::from(int(rng, 8, 13) * 10)
        } else if len > 250.0 {
            f64::from(int(rng, 5, 7) * 10)
        } else {
            urban
        };
        let span = [sc.route.waypoints[k], sc.route.waypoints[(k + 1) % n]];
        match limits.iter_mut().find(|l| l.kmh == kmh) {
            Some(l) => l.spans.push(span),
            None => limits.push(SpeedLimitSection {
                spans: vec![span],
                kmh,
            }),
        }
    }
    sc.route.speed_limit_kmh = limits.iter().map(|l| l.kmh).fold(30.0, f64::max);
    limits.retain(|l| l.kmh < sc.route.speed_limit_kmh);
    sc.route.speed_limit = limits;
    let mut used = Vec::new();
    for _ in 0..int(rng, 0, 2) {
        let w = int(rng, 0, n as u32 - 1) as usize;
        if !used.contains(&w) {
            used.push(w);
            sc.route.stop.push(StopSection {
                waypoint: w,
                duration_s: draw(rng, 5.0, 40.0, 0),
                laps: None,
            });
        }
    }
}

/// One time of day per lap, sorted, 07:00-22:00 to the 5 minutes; with 2+ laps the last is
/// at dusk or night (after 19:30).
fn draw_lighting(rng: &mut SplitMix64, laps: u32) -> Vec<Lighting> {
    let five = |rng: &mut SplitMix64, lo: f64, hi: f64| (rng.range(lo, hi) * 12.0).floor() / 12.0;
    let mut t: Vec<f64> = (0..laps).map(|_| five(rng, 7.0, 22.0)).collect();
    t.sort_by(f64::total_cmp);
    if laps >= 2 && t.last().is_some_and(|x| *x < 19.5) {
        let last = t.len() - 1;
        t[last] = five(rng, 19.5, 22.0);
    }
    t.into_iter()
        .map(|h| Lighting {
            time_of_day_h: h,
            sun: draw(rng, 0.8, 1.2, 2),
            sky: draw(rng, 0.25, 0.45, 2),
        })
        .collect()
}

fn draw_gps(rng: &mut SplitMix64, canyon: bool) -> GpsSection {
    GpsSection {
        bias_sigma_m: draw(rng, 0.5, 3.0, 2),
        bias_tau_s: draw(rng, 30.0, 300.0, 0),
        white_sigma_m: draw(rng, 0.2, 2.0, 2),
        vertical_factor: draw(rng, 1.4, 2.2, 2),
        satellites: int(rng, 7, 14),
        multipath_per_min: if canyon {
            draw(rng, 2.0, 6.0, 1)
        } else {
            draw(rng, 0.0, 1.0, 1)
        },
        multipath_jump_m: pair(rng, [5.0, 15.0], [20.0, 60.0], 0),
        multipath_duration_s: pair(rng, [1.0, 3.0], [4.0, 10.0], 1),
        reacquisition_s: pair(rng, [1.0, 4.0], [5.0, 15.0], 1),
        degraded_fixes: int(rng, 0, 10),
        degraded_factor: draw(rng, 1.5, 5.0, 1),
        speed_sigma_mps: draw(rng, 0.05, 0.3, 2),
    }
}

/// 0-3 vehicles on route legs: same direction in the inner lane (overtaking) or oncoming.
fn draw_vehicles(rng: &mut SplitMix64, sc: &Scenario, drive_s: f64) -> Vec<VehicleSection> {
    let w = &sc.route.waypoints;
    let grid = Grid::new(&sc.city);
    (0..int(rng, 0, 3))
        .map(|_| {
            let k = int(rng, 0, w.len() as u32 - 1) as usize;
            let (_, width) = leg_geometry(sc, &grid, k);
            let bus = width >= 10.0 && rng.chance(0.3);
            let oncoming = width < 14.0 || rng.chance(0.5);
            let (a, b) = (w[k], w[(k + 1) % w.len()]);
            VehicleSection {
                kind: if bus {
                    VehicleKind::Bus
                } else {
                    VehicleKind::Car
                },
                waypoints: if oncoming { vec![b, a] } else { vec![a, b] },
                speed_kmh: if bus {
                    draw(rng, 20.0, 40.0, 0)
                } else {
                    draw(rng, 30.0, 70.0, 0)
                },
                start_t_s: draw(rng, 0.0, drive_s.max(1.0), 1),
                lane_offset_m: (!oncoming && !bus).then(|| round(width / 4.0 - 2.5, 1).max(0.5)),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
