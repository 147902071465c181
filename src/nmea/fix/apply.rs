//! One sentence into the epoch in progress: which fields each sentence kind sets, and how
//! validity and quality follow from GGA's quality, RMC/GLL status and the FAA mode letters.

use super::{Epoch, FixQuality, GstSigma, MPS_PER_KNOT};
use crate::nmea::parse::{Body, Sentence};
use chrono::{NaiveDate, NaiveTime, Timelike};
use nmea::sentences::rmc::RmcStatusOfFix;
use nmea::sentences::{FaaMode, FixType};

fn set_position(e: &mut Epoch, lat: Option<f64>, lon: Option<f64>) {
    if let (Some(lat), Some(lon)) = (lat, lon) {
        e.fix.lat_deg = Some(lat);
        e.fix.lon_deg = Some(lon);
    }
}

fn set_time(e: &mut Epoch, tod: Option<NaiveTime>) {
    if e.fix.time_of_day.is_none() {
        e.fix.time_of_day = tod;
    }
}

fn faa_quality(m: FaaMode) -> Option<FixQuality> {
    Some(match m {
        FaaMode::Autonomous | FaaMode::Caution | FaaMode::Unsafe => FixQuality::Gps,
        FaaMode::Differential | FaaMode::Precise => FixQuality::Dgps,
        FaaMode::Estimated => FixQuality::Estimated,
        FaaMode::FloatRtk => FixQuality::FloatRtk,
        FaaMode::FixedRtk => FixQuality::Rtk,
        FaaMode::Manual => FixQuality::Manual,
        FaaMode::Simulator => FixQuality::Simulation,
        FaaMode::DataNotValid => return None,
    })
}

/// Merges one sentence into the epoch in progress.
pub(super) fn apply(e: &mut Epoch, s: &Sentence) {
    let f32o = |v: Option<f32>| v.map(f64::from);
    match &s.body {
        Body::Gga(d) => {
            set_time(e, d.fix_time);
            let q = d
                .fix_type
                .map(FixQuality::from_crate)
                .unwrap_or(FixQuality::Invalid);
            e.gga_quality = Some(q);
            if q == FixQuality::Invalid {
                e.invalid = true;
            } else {
                set_position(e, d.latitude, d.longitude);
                e.fix.alt_msl_m = f32o(d.altitude).or(e.fix.alt_msl_m);
                e.fix.geoid_sep_m = f32o(d.geoid_separation).or(e.fix.geoid_sep_m);
            }
            e.fix.sats_used = d.fix_satellites.or(e.fix.sats_used);
            e.fix.hdop = f32o(d.hdop).or(e.fix.hdop);
        }
        Body::Rmc(d) => {
            set_time(e, d.fix_time);
            if let (Some(tod), Some(date)) = (d.fix_time, d.fix_date) {
                if e.fix.time_of_day == Some(tod) {
                    e.fix.date = Some(date);
                }
            }
            let mode = d.faa_mode.map(faa_quality);
            let invalid = d.status_of_fix == RmcStatusOfFix::Invalid || mode == Some(None);
            if invalid {
                e.invalid = true;
            } else {
                set_position(e, d.lat, d.lon);
                let q = match (mode.flatten(), d.status_of_fix) {
                    (Some(q), _) => q,
                    (None, RmcStatusOfFix::Differential) => FixQuality::Dgps,
                    (None, _) => FixQuality::Gps,
                };
                e.other_quality = e.other_quality.or(Some(q));
                e.fix.speed_mps = f32o(d.speed_over_ground).map(|kn| kn * MPS_PER_KNOT);
                e.fix.course_deg = f32o(d.true_course).or(e.fix.course_deg);
            }
        }
        Body::Gll(d) => {
            set_time(e, d.fix_time);
            let mode = d.faa_mode.map(faa_quality);
            if !d.valid || mode == Some(None) {
                e.invalid = true;
            } else {
                set_position(e, d.latitude, d.longitude);
                e.other_quality = e
                    .other_quality
                    .or(Some(mode.flatten().unwrap_or(FixQuality::Gps)));
            }
        }
        Body::Gns(d) => {
            set_time(e, d.fix_time);
            let q = FixQuality::from_crate(FixType::from(d.faa_modes));
            if q == FixQuality::Invalid {
                e.invalid = true;
            } else {
                set_position(e, d.lat, d.lon);
                e.other_quality = e.other_quality.or(Some(q));
                e.fix.alt_msl_m = f32o(d.alt).or(e.fix.alt_msl_m);
                e.fix.geoid_sep_m = f32o(d.geoid_separation).or(e.fix.geoid_sep_m);
                e.fix.sats_used = e.fix.sats_used.or(Some(u32::from(d.nsattelites)));
            }
            e.fix.hdop = e.fix.hdop.or(f32o(d.hdop));
        }
        Body::Vtg(d) => {
            e.fix.course_deg = e.fix.course_deg.or(f32o(d.true_course));
            e.fix.speed_mps = e
                .fix
                .speed_mps
                .or(f32o(d.speed_over_ground).map(|kn| kn * MPS_PER_KNOT));
        }
        Body::Gsa(g) => {
            e.fix.fix_dim = match (e.fix.fix_dim, g.fix_dim) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            for p in &g.prns {
                if !e.fix.used_prns.contains(p) {
                    e.fix.used_prns.push(*p);
                }
            }
            e.fix.pdop = e.fix.pdop.or(g.pdop);
            e.fix.hdop = e.fix.hdop.or(g.hdop);
            e.fix.vdop = e.fix.vdop.or(g.vdop);
            e.fix.passthrough.push(s.raw.text.clone());
        }
        Body::Gsv(g) => {
            if g.part == 1 {
                let v = e.fix.sats_in_view.unwrap_or(0) + u32::from(g.sats_in_view);
                e.fix.sats_in_view = Some(v);
            }
            e.fix.passthrough.push(s.raw.text.clone());
        }
        Body::Gst(d) => {
            if let (Some(lat), Some(lon)) = (d.lat_sd, d.long_sd) {
                e.fix.sigma = Some(GstSigma {
                    lat_m: f64::from(lat),
                    lon_m: f64::from(lon),
                    alt_m: f32o(d.alt_sd),
                });
            }
        }
        Body::Zda(d) => {
            if let (Some(tod), Some(day), Some(month), Some(year)) =
                (d.utc_time, d.day, d.month, d.year)
            {
                let date =
                    NaiveDate::from_ymd_opt(i32::from(year), u32::from(month), u32::from(day));
                e.zda = date.map(|dt| dt.and_time(tod.with_nanosecond(0).unwrap_or(tod)));
            }
        }
    }
}
