//! The ego vehicle's drive: the route's path, a speed profile under the speed limits, the
//! acceleration, deceleration and lateral limits and the traffic-light stops, and the pose at
//! any time.
//!
//! Speed profile: on a grid of arc lengths, `v_max(s) = min(limit(s), √(a_lat / |κ|))`, 0 at
//! stops and at both ends; a forward pass `v_{k+1} ≤ √(v_k² + 2 a ds)` and a backward pass
//! `v_k ≤ √(v_{k+1}² + 2 d ds)`; then `v²` is smoothed by a moving average and clipped back
//! under the unsmoothed `v²` (both keep the `v²` slope within `[−2d, 2a]`, so the limits still
//! hold) to round the onsets of braking. Between grid points the acceleration is constant.

use super::grid::Grid;
use super::path::Path;
use super::scenario::Scenario;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

/// Arc-length step of the speed profile, metres.
const DS_M: f64 = 0.25;
/// Half-width of the `v²` smoothing window, metres.
const SMOOTH_M: f64 = 4.0;

/// One knot of the motion timeline: from here to the next knot the acceleration is constant
/// (`s` equal in both: standing still).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knot {
    pub t_s: f64,
    pub s_m: f64,
    pub v_mps: f64,
}

/// A red light: the car stands at `s_m` from `t_s` for `duration_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopEvent {
    pub lap: u32,
    pub waypoint: usize,
    pub s_m: f64,
    pub t_s: f64,
    pub duration_s: f64,
}

/// The vehicle (= left camera, thesis §4.2) at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    pub t_s: f64,
    /// Travelled arc length over all laps.
    pub s_m: f64,
    pub east_m: f64,
    pub north_m: f64,
    /// Heading from east, counter-clockwise, radians in (−π, π].
    pub yaw_rad: f64,
    pub speed_mps: f64,
    pub accel_mps2: f64,
    /// Signed path curvature, 1/m (+ = turning left).
    pub curvature: f64,
    pub lap: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub path: Path,
    pub laps: u32,
    pub knots: Vec<Knot>,
    pub stops: Vec<StopEvent>,
    /// Speed limit at each profile grid point (spaced `total_length_m / (len − 1)`), m/s.
    pub limit_mps: Vec<f64>,
    pub max_lateral_mps2: f64,
    pub camera_height_m: f64,
    /// End of the drive (the car then stays parked).
    pub end_t_s: f64,
}

impl Route {
    pub fn new(sc: &Scenario, grid: &Grid) -> Self {
        let r = &sc.route;
        let path = Path::new(
            grid,
            &r.waypoints,
            true,
            |w| r.lane_offset_m.unwrap_or(w / 4.0),
            |k| r.corner_radius_m(k),
        );
        let lap_len = path.length_m;
        let total = lap_len * f64::from(r.laps);
        let n = (total / DS_M).ceil() as usize;
        let ds = total / n as f64;
        // Legal limit of the street under each grid point (kept through intersections).
        let limited: Vec<(Vec<super::grid::SegmentId>, f64)> = r
            .speed_limit
            .iter()
            .map(|l| {
                (
                    l.spans
                        .iter()
                        .flat_map(|s| Grid::span_segments(*s))
                        .collect(),
                    l.kmh / 3.6,
                )
            })
            .collect();
        let street_limit = |seg: super::grid::SegmentId| {
            limited
                .iter()
                .filter(|(segs, _)| segs.contains(&seg))
                .fold(r.speed_limit_kmh / 3.6, |v, (_, l)| v.min(*l))
        };
        let s_of = |k: usize| k as f64 * ds;
        // Lateral limit over both neighbouring intervals: v is monotone between grid points, so
        // bounding both ends by the interval's largest curvature bounds every point.
        let lateral = |s: f64| {
            let (a, b) = ((s - ds).max(0.0), (s + ds).min(total));
            let (la, lb) = ((a / lap_len).floor(), (b / lap_len).floor());
            let k = if la == lb {
                path.max_curvature(a - la * lap_len, b - la * lap_len)
            } else {
                path.max_curvature(a - la * lap_len, lap_len)
                    .max(path.max_curvature(0.0, b - lb * lap_len))
            };
            if k > 0.0 {
                (r.max_lateral_mps2 / k).sqrt()
            } else {
                f64::INFINITY
            }
        };
        let mut limit = vec![r.speed_limit_kmh / 3.6; n + 1];
        let mut vmax = vec![0.0; n + 1];
        for k in 0..=n {
            let s = s_of(k);
            limit[k] = match grid.segment_at(path.at(s.rem_euclid(lap_len)).xy) {
                Some(seg) => street_limit(seg),
                None if k > 0 => limit[k - 1],
                None => limit[k],
            };
            vmax[k] = limit[k].min(lateral(s));
        }
        vmax[0] = 0.0;
        vmax[n] = 0.0;
        let mut stops = Vec::new();
        let mut stop_grid = Vec::new();
        for lap in 1..=r.laps {
            for st in &r.stop {
                if st.laps.as_ref().is_some_and(|l| !l.contains(&lap)) {
                    continue;
                }
                let s = f64::from(lap - 1) * lap_len + path.stop_s[st.waypoint];
                let k = (s / ds).round() as usize;
                vmax[k.min(n)] = 0.0;
                stop_grid.push((k.min(n), lap, st.waypoint, st.duration_s));
            }
        }
        stop_grid.sort_by_key(|x| x.0);
        let mut v2: Vec<f64> = vmax.iter().map(|v| v * v).collect();
        for k in 0..n {
            v2[k + 1] = v2[k + 1].min(v2[k] + 2.0 * r.max_accel_mps2 * ds);
        }
        for k in (0..n).rev() {
            v2[k] = v2[k].min(v2[k + 1] + 2.0 * r.max_decel_mps2 * ds);
        }
        let w = (SMOOTH_M / ds).round() as usize;
        let mut prefix = vec![0.0; n + 2];
        for k in 0..=n {
            prefix[k + 1] = prefix[k] + v2[k];
        }
        let smooth: Vec<f64> = (0..=n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(w), (k + w).min(n));
                ((prefix[b + 1] - prefix[a]) / (b + 1 - a) as f64).min(v2[k])
            })
            .collect();
        let v: Vec<f64> = smooth.iter().map(|x| x.max(0.0).sqrt()).collect();
        // Timeline: constant acceleration between grid points, exact from rest
        // (`Δt = 2 ds / (v_k + v_{k+1})`), a dwell at each stop.
        let mut knots = Vec::with_capacity(n + 2 * stop_grid.len() + 1);
        let mut t = 0.0;
        let mut next_stop = 0;
        for k in 0..=n {
            if k > 0 {
                let dv = v[k - 1] + v[k];
                t += if dv > 0.0 { 2.0 * ds / dv } else { 0.0 };
            }
            knots.push(Knot {
                t_s: t,
                s_m: s_of(k),
                v_mps: v[k],
            });
            while next_stop < stop_grid.len() && stop_grid[next_stop].0 == k {
                let (_, lap, waypoint, d) = stop_grid[next_stop];
                stops.push(StopEvent {
                    lap,
                    waypoint,
                    s_m: s_of(k),
                    t_s: t,
                    duration_s: d,
                });
                t += d;
                knots.push(Knot {
                    t_s: t,
                    s_m: s_of(k),
                    v_mps: 0.0,
                });
                next_stop += 1;
            }
        }
        Self {
            path,
            laps: r.laps,
            knots,
            stops,
            limit_mps: limit,
            max_lateral_mps2: r.max_lateral_mps2,
            camera_height_m: sc.camera.height_m,
            end_t_s: t,
        }
    }

    pub fn lap_length_m(&self) -> f64 {
        self.path.length_m
    }

    pub fn total_length_m(&self) -> f64 {
        self.path.length_m * f64::from(self.laps)
    }

    /// `(s, v, a)` at `t`: `s = s_k + v_k τ + a τ²/2`, `a = (v_{k+1}² − v_k²) / 2Δs`.
    pub fn motion(&self, t_s: f64) -> (f64, f64, f64) {
        let i = self.knots.partition_point(|k| k.t_s <= t_s);
        if i == 0 {
            return (0.0, 0.0, 0.0);
        }
        if i >= self.knots.len() {
            return (self.knots[i - 1].s_m, 0.0, 0.0);
        }
        let (k0, k1) = (self.knots[i - 1], self.knots[i]);
        let ds = k1.s_m - k0.s_m;
        if ds <= 0.0 {
            return (k0.s_m, 0.0, 0.0);
        }
        let a = (k1.v_mps * k1.v_mps - k0.v_mps * k0.v_mps) / (2.0 * ds);
        let tau = (t_s - k0.t_s).min(k1.t_s - k0.t_s);
        let s = (k0.s_m + k0.v_mps * tau + 0.5 * a * tau * tau).min(k1.s_m);
        (s, (k0.v_mps + a * tau).max(0.0), a)
    }

    pub fn state(&self, t_s: f64) -> VehicleState {
        let (s, v, a) = self.motion(t_s);
        let lap_len = self.path.length_m;
        let lap = ((s / lap_len).floor() as u32).min(self.laps - 1);
        let p = self.path.at(s - f64::from(lap) * lap_len);
        VehicleState {
            t_s,
            s_m: s,
            east_m: p.xy[0],
            north_m: p.xy[1],
            yaw_rad: p.heading_rad,
            speed_mps: v,
            accel_mps2: a,
            curvature: p.curvature,
            lap,
        }
    }

    /// The left camera in the world: at the vehicle point, `camera_height_m` up, looking along
    /// the heading; camera axes x right, y down, z forward, so the rotation's columns are
    /// `(sin ψ, −cos ψ, 0)`, `(0, 0, −1)`, `(cos ψ, sin ψ, 0)` for yaw ψ.
    pub fn world_from_left_camera(&self, t_s: f64) -> Isometry3<f64> {
        camera_pose(&self.state(t_s), self.camera_height_m)
    }
}

/// See [`Route::world_from_left_camera`].
pub fn camera_pose(st: &VehicleState, height_m: f64) -> Isometry3<f64> {
    let (s, c) = st.yaw_rad.sin_cos();
    #[rustfmt::skip]
    let m = Matrix3::new(
        s, 0.0, c,
        -c, 0.0, s,
        0.0, -1.0, 0.0,
    );
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Isometry3::from_parts(Translation3::new(st.east_m, st.north_m, height_m), rot)
}

#[cfg(test)]
mod tests;
