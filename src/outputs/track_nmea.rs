//! NMEA cycles of a trajectory: what the navigator receives from a replay
//! (`navgate replay --gps on` writes them to `RUNDIR/output.nmea`).
//!
//! One cycle per output period on dataset time `t_k = k / rate` (UTC = `utc_start + t_k`),
//! through outages too, from the last row at or before `t_k`. Kind from the row's source:
//! `fused` → fused, `gps` → gps, `vision`/`map`/`dead-reckoning` → estimated (GGA quality 6, RMC
//! mode E), `none` or no position → none. Speed and course from the filter: the displacement
//! since the row one period earlier, `v = |Δp|/Δt`, course `atan2(Δe, Δn)` clockwise from north
//! (smoother than the receiver's and present through outages). GST σ from the row's σ.

use crate::drive::{Source, TimedFix, TrajectoryRow};
use crate::nmea::{EmitConfig, FixKind, OutputFix, OutputSigma};
use chrono::{Duration, NaiveDateTime};

/// Slowest speed that still gives a course, m/s (below it the course is left empty).
const MIN_COURSE_SPEED_MPS: f64 = 0.3;

/// The cycles of `rows` at `rate_hz`: `(t_s, sentences)` in time order. `receiver`: the
/// receiver's epochs on dataset time (in order); each cycle with a position carries the last
/// valid one's satellites, DOPs and altitude, as the gateway does (gpsd reports no position for
/// a GGA/GSA without them).
pub fn track_cycles(
    rows: &[TrajectoryRow],
    receiver: &[TimedFix],
    utc_start: NaiveDateTime,
    emit: &EmitConfig,
    rate_hz: f64,
) -> Vec<(f64, Vec<String>)> {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return Vec::new();
    };
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Vec::new();
    }
    let period_s = 1.0 / rate_hz;
    let mut out = Vec::new();
    let mut k = (first.t_s * rate_hz).ceil() as i64;
    loop {
        let t_s = k as f64 * period_s;
        if t_s > last.t_s + 1e-9 {
            break;
        }
        let at = rows.partition_point(|r| r.t_s <= t_s + 1e-9);
        if at > 0 {
            let row = &rows[at - 1];
            let before = rows.partition_point(|r| r.t_s <= row.t_s - period_s + 1e-9);
            let earlier = (before > 0).then(|| &rows[before - 1]);
            let utc = utc_start + Duration::nanoseconds((t_s * 1e9).round() as i64);
            let valid = receiver.partition_point(|f| f.t_s <= t_s + 1e-9);
            let context = receiver[..valid].iter().rev().find(|f| f.fix.valid);
            let mut fix = output_fix(row, earlier, utc);
            if let (Some(c), true) = (context, fix.kind != FixKind::None) {
                fix.sats_used = c.fix.sats_used;
                fix.hdop = c.fix.hdop;
                fix.pdop = c.fix.pdop;
                fix.vdop = c.fix.vdop;
                fix.used_prns = c.fix.used_prns.clone();
                fix.alt_msl_m = c.fix.alt_msl_m;
                fix.geoid_sep_m = c.fix.geoid_sep_m;
            }
            let mut sentences = Vec::new();
            emit.emit_cycle(&fix, &[], &mut sentences);
            out.push((t_s, sentences));
        }
        k += 1;
    }
    out
}

fn output_fix(
    row: &TrajectoryRow,
    earlier: Option<&TrajectoryRow>,
    utc: NaiveDateTime,
) -> OutputFix {
    let positioned = row.has_position() && row.lat_deg.is_finite() && row.lon_deg.is_finite();
    let kind = match row.source {
        _ if !positioned => FixKind::None,
        Source::Fused => FixKind::Fused,
        Source::Gps => FixKind::Gps,
        Source::Vision | Source::Map | Source::DeadReckoning => FixKind::Estimated,
        Source::None => FixKind::None,
    };
    let velocity = earlier
        .filter(|e| e.has_position() && positioned && row.t_s > e.t_s)
        .map(|e| {
            let dt = row.t_s - e.t_s;
            ((row.east_m - e.east_m) / dt, (row.north_m - e.north_m) / dt)
        });
    let speed_mps = velocity.map(|(ve, vn)| ve.hypot(vn));
    let course_deg = velocity
        .filter(|(ve, vn)| ve.hypot(*vn) >= MIN_COURSE_SPEED_MPS)
        .map(|(ve, vn)| ve.atan2(vn).to_degrees().rem_euclid(360.0));
    let sigma = (row.sigma_e_m.is_finite() && row.sigma_n_m.is_finite()).then_some(OutputSigma {
        lat_m: row.sigma_n_m,
        lon_m: row.sigma_e_m,
        alt_m: None,
    });
    OutputFix {
        kind,
        lat_deg: if positioned { row.lat_deg } else { 0.0 },
        lon_deg: if positioned { row.lon_deg } else { 0.0 },
        speed_mps,
        course_deg,
        sigma,
        ..OutputFix::none(Some(utc))
    }
}

#[cfg(test)]
mod tests;
