//! The SLAM's latest estimate as an output fix, sans I/O.
//!
//! The SLAM thread publishes an [`Estimate`] per frame; each output cycle at monotonic `t`
//! reports it moved on to `t` at its velocity, `p(t) = p(t_e) + v·(t − t_e)` (the cycle goes out
//! between frames, and a fix's cycle must not wait for the next frame). σ grows while the
//! output predicts without a source ([`predicted_sigma_m`]).

use crate::geo::wgs84::meters_per_degree;
use crate::nmea::{FixKind, GpsFix, OutputFix, OutputSigma};
use crate::time::Timestamp;
use chrono::NaiveDateTime;

/// Slowest speed that still gives a course, m/s.
const MIN_COURSE_SPEED_MPS: f64 = 0.3;
/// Speed uncertainty of the prediction, m/s per second of prediction: σ grows by
/// `SPEED_SIGMA_MPS · Δt` (a car's speed changes by ~1 m/s² at most in normal driving; half of
/// it is a 1σ figure).
pub const SPEED_SIGMA_MPS: f64 = 0.5;

/// One frame's pose estimate, placed on the globe.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Monotonic capture time of the frame.
    #[serde(skip)]
    pub t: Timestamp,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Velocity in the tangent plane (east, north), m/s.
    pub velocity_en_mps: (f64, f64),
    /// 1σ east and north, metres.
    pub sigma_en_m: (f64, f64),
    /// A fix was fused recently (`fused`), else vision carries the vehicle alone (`estimated`).
    pub gps_fused: bool,
    /// A stored route map's constraints carry it (the output is still an estimated fix).
    pub map: bool,
    pub landmarks: usize,
    pub frame_ms: f64,
    /// The low level lost its track on this frame.
    pub lost: bool,
}

/// σ of a prediction `dt_s` ahead of its estimate: `σ + SPEED_SIGMA_MPS·dt` per axis.
pub fn predicted_sigma_m(sigma_m: f64, dt_s: f64) -> f64 {
    sigma_m + SPEED_SIGMA_MPS * dt_s.max(0.0)
}

/// The estimate moved on to `t` (never backwards: a cycle older than the frame reports the
/// frame's position), as an output fix of `kind` with `utc`. `context`: the receiver's latest
/// valid epoch, whose satellites, DOPs and altitude the cycle carries (gpsd reports no position
/// for a GGA/GSA without them); `predict_sigma`: grow σ with the time predicted.
pub fn estimate_fix(
    e: &Estimate,
    t: Timestamp,
    utc: Option<NaiveDateTime>,
    kind: FixKind,
    context: Option<&GpsFix>,
    predict_sigma: bool,
) -> OutputFix {
    let dt_s = (t.since_ns(e.t).max(0)) as f64 * 1e-9;
    let (ve, vn) = e.velocity_en_mps;
    let (m_per_deg_lat, m_per_deg_lon) = meters_per_degree(e.lat_deg);
    let lat_deg = e.lat_deg + vn * dt_s / m_per_deg_lat;
    let lon_deg = e.lon_deg + ve * dt_s / m_per_deg_lon.max(1.0);
    let speed = ve.hypot(vn);
    let course =
        (speed >= MIN_COURSE_SPEED_MPS).then(|| ve.atan2(vn).to_degrees().rem_euclid(360.0));
    let grow = |s: f64| {
        if predict_sigma {
            predicted_sigma_m(s, dt_s)
        } else {
            s
        }
    };
    let mut fix = OutputFix::none(utc);
    fix.kind = kind;
    fix.lat_deg = lat_deg;
    fix.lon_deg = lon_deg;
    fix.speed_mps = Some(speed);
    fix.course_deg = course;
    let (se, sn) = e.sigma_en_m;
    fix.sigma = (se.is_finite() && sn.is_finite()).then(|| OutputSigma {
        lat_m: grow(sn),
        lon_m: grow(se),
        alt_m: None,
    });
    if let Some(c) = context {
        fix.sats_used = c.sats_used;
        fix.hdop = c.hdop;
        fix.pdop = c.pdop;
        fix.vdop = c.vdop;
        fix.used_prns = c.used_prns.clone();
        fix.alt_msl_m = c.alt_msl_m;
        fix.geoid_sep_m = c.geoid_sep_m;
    }
    fix
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate() -> Estimate {
        Estimate {
            t: Timestamp(1_000_000_000),
            lat_deg: 40.0,
            lon_deg: -3.0,
            velocity_en_mps: (10.0, 0.0),
            sigma_en_m: (1.0, 2.0),
            gps_fused: true,
            map: false,
            landmarks: 20,
            frame_ms: 1.0,
            lost: false,
        }
    }

    #[test]
    fn moves_on_at_the_velocity_and_never_backwards() {
        let e = estimate();
        let half = estimate_fix(
            &e,
            Timestamp(1_500_000_000),
            None,
            FixKind::Fused,
            None,
            false,
        );
        let (_, m_per_deg_lon) = meters_per_degree(40.0);
        assert!(((half.lon_deg - -3.0) * m_per_deg_lon - 5.0).abs() < 1e-6);
        assert_eq!(half.lat_deg, 40.0);
        assert!((half.course_deg.expect("course") - 90.0).abs() < 1e-9);
        assert!((half.speed_mps.expect("speed") - 10.0).abs() < 1e-12);
        let before = estimate_fix(&e, Timestamp(0), None, FixKind::Fused, None, false);
        assert_eq!((before.lat_deg, before.lon_deg), (40.0, -3.0));
    }

    #[test]
    fn sigma_grows_only_when_predicting() {
        let e = estimate();
        let t = Timestamp(3_000_000_000);
        let s = estimate_fix(&e, t, None, FixKind::Fused, None, false)
            .sigma
            .expect("σ");
        assert_eq!((s.lon_m, s.lat_m), (1.0, 2.0));
        let p = estimate_fix(&e, t, None, FixKind::Estimated, None, true)
            .sigma
            .expect("σ");
        assert!((p.lon_m - (1.0 + 2.0 * SPEED_SIGMA_MPS)).abs() < 1e-12);
        assert!((p.lat_m - (2.0 + 2.0 * SPEED_SIGMA_MPS)).abs() < 1e-12);
    }

    #[test]
    fn no_course_when_standing_and_context_is_carried() {
        let mut e = estimate();
        e.velocity_en_mps = (0.1, 0.1);
        let mut ctx = GpsFix::empty(Timestamp(0));
        ctx.sats_used = Some(7);
        ctx.hdop = Some(1.2);
        let f = estimate_fix(&e, e.t, None, FixKind::Estimated, Some(&ctx), false);
        assert_eq!(f.course_deg, None);
        assert_eq!((f.sats_used, f.hdop), (Some(7), Some(1.2)));
        assert_eq!(f.kind, FixKind::Estimated);
    }
}
