//! The navigator's own behaviour as a baseline: the receiver's fixes as received and, through
//! each gap, constant speed and heading from the last valid fix (what an unmodified navigator
//! does in a tunnel; it misses a turn inside).
//!
//! `p(t) = p₀ + v₀·(t − t₀)`, `v₀ = s₀·(sin c₀, cos c₀)` in (east, north) from the last valid
//! fix's RMC speed `s₀` and course `c₀` (clockwise from north), or, when it has none, from the
//! last two valid fixes. One row per receiver period (the median spacing of valid fixes)
//! through missing epochs, and one at each invalid epoch.

use super::trajectory_from_gps_log;
use crate::drive::{GpsLog, Source, TrajectoryRow};
use crate::geo::{Enu, LocalTangentPlane};
use nalgebra::Vector2;

/// A gap between epochs longer than this many periods gets extrapolated rows.
const GAP_PERIODS: f64 = 1.5;

/// The receiver's fixes, with constant-velocity dead reckoning through every gap (see the
/// module doc); rows before the first valid fix carry no position.
pub fn trajectory_dead_reckoning(log: &GpsLog, ltp: &LocalTangentPlane) -> Vec<TrajectoryRow> {
    let raw = trajectory_from_gps_log(log, ltp);
    let period_s = median_valid_spacing_s(&raw).unwrap_or(1.0);
    let mut out: Vec<TrajectoryRow> = Vec::with_capacity(raw.len());
    // (t, position, velocity) of the last valid fix.
    let mut last: Option<(f64, Vector2<f64>, Option<Vector2<f64>>)> = None;
    for (row, tf) in raw.iter().zip(&log.fixes) {
        if let Some((t0, p0, v0)) = last {
            let mut t = out.last().map_or(t0, |r| r.t_s) + period_s;
            while row.t_s - t > (GAP_PERIODS - 1.0) * period_s {
                out.push(extrapolated(ltp, t, p0, v0.unwrap_or_default(), t0));
                t += period_s;
            }
        }
        if row.has_position() {
            let p = Vector2::new(row.east_m, row.north_m);
            let v = match (tf.fix.speed_mps, tf.fix.course_deg) {
                (Some(s), Some(c)) => {
                    Some(s * Vector2::new(c.to_radians().sin(), c.to_radians().cos()))
                }
                _ => last
                    .filter(|(t0, _, _)| row.t_s - t0 > 0.0 && row.t_s - t0 <= 2.0 * period_s)
                    .map(|(t0, p0, _)| (p - p0) / (row.t_s - t0)),
            };
            last = Some((row.t_s, p, v));
            out.push(*row);
        } else if let Some((t0, p0, v0)) = last {
            out.push(extrapolated(ltp, row.t_s, p0, v0.unwrap_or_default(), t0));
        } else {
            out.push(*row);
        }
    }
    out
}

fn extrapolated(
    ltp: &LocalTangentPlane,
    t_s: f64,
    p0: Vector2<f64>,
    v0: Vector2<f64>,
    t0_s: f64,
) -> TrajectoryRow {
    let p = p0 + v0 * (t_s - t0_s);
    let g = ltp.wgs84_from_enu(Enu::new(p.x, p.y, 0.0));
    TrajectoryRow {
        t_s,
        lat_deg: g.lat_deg,
        lon_deg: g.lon_deg,
        east_m: p.x,
        north_m: p.y,
        sigma_e_m: f64::NAN,
        sigma_n_m: f64::NAN,
        source: Source::DeadReckoning,
    }
}

/// Median time between consecutive valid rows.
fn median_valid_spacing_s(rows: &[TrajectoryRow]) -> Option<f64> {
    let t: Vec<f64> = rows
        .iter()
        .filter(|r| r.has_position())
        .map(|r| r.t_s)
        .collect();
    let mut d: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

#[cfg(test)]
mod tests;
