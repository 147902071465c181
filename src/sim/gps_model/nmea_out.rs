//! The receiver's NMEA: each epoch as one cycle of our emitter (kind `gps`, or `none` during
//! outages: a real receiver keeps sending no-fix sentences) with GSV of the satellites tracked.

use super::{GpsEpoch, SimFix};
use crate::geo::{Enu, LocalTangentPlane};
use crate::nmea::checksum::{hex_pair, xor_checksum};
use crate::nmea::{EmitConfig, FixKind, NmeaVersion, OutputFix, OutputSigma, SentenceSet, Talker};
use std::fmt::Write;

/// What the simulated receiver sends each second: RMC, GGA, GSA, GSV, GST (NMEA 2.3, `GP`).
pub fn receiver_emit_config() -> EmitConfig {
    EmitConfig {
        talker: Talker::GP,
        version: NmeaVersion::V23,
        sentences: SentenceSet {
            gga: true,
            rmc: true,
            gsa: true,
            gsv: true,
            gst: true,
            ..SentenceSet::default()
        },
        compat_estimated: false,
    }
}

/// `$GPGSV,parts,part,in view,(prn,el,az,snr)×≤4*hh` (no CRLF; the emitter adds it).
pub fn gsv_sentences(in_view: &[(super::SatView, f64)]) -> Vec<String> {
    let parts = in_view.len().div_ceil(4).max(1);
    (0..parts)
        .map(|p| {
            let mut s = format!("$GPGSV,{parts},{},{:02}", p + 1, in_view.len());
            for (sat, snr) in in_view.iter().skip(p * 4).take(4) {
                let _ = write!(
                    s,
                    ",{:02},{:02},{:03},{:02}",
                    sat.prn,
                    sat.el_deg.round() as i64,
                    sat.az_deg.round() as i64 % 360,
                    snr.round() as i64
                );
            }
            let [h, l] = hex_pair(xor_checksum(&s.as_bytes()[1..]));
            s.push('*');
            s.push(h as char);
            s.push(l as char);
            s
        })
        .collect()
}

/// The emitter's view of an epoch: geodetic position through the origin's tangent plane,
/// `alt_msl = h − N`.
pub fn output_fix(epoch: &GpsEpoch, ltp: &LocalTangentPlane, geoid_sep_m: f64) -> OutputFix {
    let utc = Some(epoch.utc.naive_utc());
    match &epoch.fix {
        Some(f) => fix_output(f, utc, ltp, geoid_sep_m),
        None => OutputFix {
            sats_used: Some(0),
            ..OutputFix::none(utc)
        },
    }
}

fn fix_output(
    f: &SimFix,
    utc: Option<chrono::NaiveDateTime>,
    ltp: &LocalTangentPlane,
    geoid_sep_m: f64,
) -> OutputFix {
    let g = ltp.wgs84_from_enu(Enu::new(f.east_m, f.north_m, f.up_m));
    OutputFix {
        utc,
        kind: FixKind::Gps,
        differential: false,
        lat_deg: g.lat_deg,
        lon_deg: g.lon_deg,
        alt_msl_m: Some(g.h_m - geoid_sep_m),
        geoid_sep_m: Some(geoid_sep_m),
        sats_used: Some(f.used_prns.len() as u32),
        hdop: Some(f.dop.hdop),
        pdop: Some(f.dop.pdop),
        vdop: Some(f.dop.vdop),
        used_prns: f.used_prns.clone(),
        speed_mps: Some(f.speed_mps),
        course_deg: Some(f.course_deg),
        sigma: Some(OutputSigma {
            lat_m: f.sigma_m[1],
            lon_m: f.sigma_m[0],
            alt_m: Some(f.sigma_m[2]),
        }),
    }
}

/// The lines (each ending in CRLF) the receiver sends for `epoch`.
pub fn epoch_lines(
    epoch: &GpsEpoch,
    ltp: &LocalTangentPlane,
    geoid_sep_m: f64,
    cfg: &EmitConfig,
) -> Vec<String> {
    let mut out = Vec::with_capacity(8);
    cfg.emit_cycle(
        &output_fix(epoch, ltp, geoid_sep_m),
        &gsv_sentences(&epoch.in_view),
        &mut out,
    );
    out
}
