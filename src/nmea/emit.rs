//! Corrected sentences out: our own emitter (the `nmea` crate only parses).
//!
//! Fix kinds map to the fields navigators and gpsd read (see README, "NMEA output policy"):
//! | kind        | GGA quality | RMC status/mode | GSA fix | gpsd TPV |
//! |-------------|-------------|-----------------|---------|----------|
//! | `gps`       | 1 (2 DGPS)  | A / A (D)       | 2/3     | status 1 (2) |
//! | `fused`     | 1           | A / A           | 2/3     | status 1 |
//! | `estimated` | 6 (compat 1)| A / E (compat A)| 2/3     | status 5 |
//! | `none`      | 0           | V / N           | 1       | mode 1   |

use super::checksum::{hex_pair, xor_checksum};
use super::fix::{GpsFix, MPS_PER_KNOT};
use chrono::{Datelike, NaiveDateTime, Timelike};
use std::fmt::Write;

/// What the emitted position is, and so how it is flagged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FixKind {
    /// The receiver's own fix, validated and re-emitted.
    Gps,
    /// GPS fused with vision.
    Fused,
    /// No GPS: vision-only or map-based estimate (dead reckoning in NMEA terms).
    Estimated,
    /// No position.
    None,
}

/// Talker of the emitted sentences.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Talker {
    GP,
    GN,
}

/// NMEA version: 4.1 adds RMC's navigational status and GSA's system id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum NmeaVersion {
    #[serde(rename = "2.3")]
    V23,
    #[serde(rename = "4.1")]
    V41,
}

/// Which sentences each output cycle carries, in this order: RMC VTG GLL GGA GSA GSV GST ZDA.
///
/// The order is u-blox's, and it matters: gpsd ends its reporting cycle on the last sentence that
/// carries a time, and an RMC with status V carries none. With GGA last among the timed sentences
/// in every cycle, valid or not, gpsd learns one cycle end and reports each fix exactly once
/// (with RMC last, the first no-fix cycle taught gpsd a second end, and it then reported every
/// later fix twice: once without track).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SentenceSet {
    pub gga: bool,
    pub rmc: bool,
    pub vtg: bool,
    pub gsa: bool,
    pub gst: bool,
    pub gll: bool,
    pub zda: bool,
    /// Pass the receiver's GSV through (navit reads GSV only as `$GPGSV`).
    pub gsv: bool,
}

/// Emitter options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmitConfig {
    pub talker: Talker,
    pub version: NmeaVersion,
    pub sentences: SentenceSet,
    /// Report `estimated` as quality 1 / mode A, for navigators that reject quality 6.
    pub compat_estimated: bool,
}

/// 1σ of the emitted position, metres (GST fields 6-8), from our covariance.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OutputSigma {
    pub lat_m: f64,
    pub lon_m: f64,
    pub alt_m: Option<f64>,
}

/// The position of one output cycle. `lat_deg`/`lon_deg` are ignored for [`FixKind::None`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OutputFix {
    pub utc: Option<NaiveDateTime>,
    pub kind: FixKind,
    pub differential: bool,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_msl_m: Option<f64>,
    pub geoid_sep_m: Option<f64>,
    pub sats_used: Option<u32>,
    pub hdop: Option<f64>,
    pub pdop: Option<f64>,
    pub vdop: Option<f64>,
    pub used_prns: Vec<u32>,
    pub speed_mps: Option<f64>,
    pub course_deg: Option<f64>,
    pub sigma: Option<OutputSigma>,
}

impl OutputFix {
    /// A cycle without a position at `utc` (every optional field empty).
    pub fn none(utc: Option<NaiveDateTime>) -> Self {
        OutputFix {
            utc,
            kind: FixKind::None,
            differential: false,
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_msl_m: None,
            geoid_sep_m: None,
            sats_used: None,
            hdop: None,
            pdop: None,
            vdop: None,
            used_prns: Vec::new(),
            speed_mps: None,
            course_deg: None,
            sigma: None,
        }
    }

    /// A received fix as output with `utc`, `kind` and `sigma`; lat/lon 0 when absent (ignored
    /// for [`FixKind::None`]).
    pub fn from_gps_fix(
        f: &GpsFix,
        utc: Option<NaiveDateTime>,
        kind: FixKind,
        sigma: Option<OutputSigma>,
    ) -> Self {
        OutputFix {
            utc,
            kind,
            differential: f.quality.is_differential(),
            lat_deg: f.lat_deg.unwrap_or(0.0),
            lon_deg: f.lon_deg.unwrap_or(0.0),
            alt_msl_m: f.alt_msl_m,
            geoid_sep_m: f.geoid_sep_m,
            sats_used: f.sats_used,
            hdop: f.hdop,
            pdop: f.pdop,
            vdop: f.vdop,
            used_prns: f.used_prns.clone(),
            speed_mps: f.speed_mps,
            course_deg: f.course_deg,
            sigma,
        }
    }
}

/// Appends `*hh\r\n` to a sentence started with `$`.
fn finish(mut s: String) -> String {
    let [h, l] = hex_pair(xor_checksum(&s.as_bytes()[1..]));
    s.push('*');
    s.push(h as char);
    s.push(l as char);
    s.push_str("\r\n");
    s
}

/// `ddmm.mmmmm,N` / `dddmm.mmmmm,E`: rounded once in units of 10⁻⁵ minute, so minutes never
/// print as 60.
fn push_coord(s: &mut String, deg: f64, deg_digits: usize, pos: char, neg: char) {
    let units = (deg.abs() * 60.0 * 1e5).round() as u64;
    let d = units / 6_000_000;
    let m = units % 6_000_000;
    let hemi = if deg < 0.0 && units > 0 { neg } else { pos };
    let _ = write!(
        s,
        "{d:0deg_digits$}{:02}.{:05},{hemi}",
        m / 100_000,
        m % 100_000
    );
}

/// `hhmmss.ss`, or `hhmmss.sss` when the time has a millisecond the centiseconds do not show
/// (a receiver's epoch time keeps its precision; our own cycle times are on 10 ms). Truncated,
/// never rounded up, so the order of times is kept. A leap second (chrono's nanosecond
/// ≥ 10⁹ on second 59) prints as second 60: `235960.00`.
fn push_time(s: &mut String, utc: Option<NaiveDateTime>) {
    if let Some(t) = utc {
        let (sec, ns) = match t.nanosecond() {
            ns if ns >= 1_000_000_000 => (60, ns - 1_000_000_000),
            ns => (t.second(), ns),
        };
        let ms = (ns / 1_000_000).min(999);
        let _ = write!(s, "{:02}{:02}{sec:02}.", t.hour(), t.minute());
        let _ = if ms % 10 == 0 {
            write!(s, "{:02}", ms / 10)
        } else {
            write!(s, "{ms:03}")
        };
    }
}

/// Course over ground in [0, 360) after rounding to 2 decimals (359.996 prints as 0.00); absurd
/// values (≥ 10⁶ degrees) are left empty like any other garbage field.
fn push_course(s: &mut String, course_deg: Option<f64>) {
    let c = course_deg
        .filter(|c| c.is_finite() && c.abs() < MAX_FIELD)
        .map(|c| ((c.rem_euclid(360.0) * 100.0).round() / 100.0) % 360.0);
    push_opt(s, c, 2);
}

/// No field here (DOP, metres, knots, km/h, degrees) is ever a million or more: such a value is
/// garbage and is left empty, which also keeps every sentence within the decoder's 102 characters
/// (a 3·10³⁸-knot speed from a corrupt RMC once made a 110-character RMC).
const MAX_FIELD: f64 = 1e6;

fn push_opt(s: &mut String, v: Option<f64>, decimals: usize) {
    if let Some(v) = v.filter(|v| v.is_finite() && v.abs() < MAX_FIELD) {
        let _ = write!(s, "{v:.decimals$}");
    }
}

impl EmitConfig {
    fn start(&self, kind: &str) -> String {
        let mut s = String::with_capacity(88);
        s.push('$');
        s.push_str(match self.talker {
            Talker::GP => "GP",
            Talker::GN => "GN",
        });
        s.push_str(kind);
        s.push(',');
        s
    }

    fn quality(&self, f: &OutputFix) -> u8 {
        match f.kind {
            FixKind::Gps if f.differential => 2,
            FixKind::Gps | FixKind::Fused => 1,
            FixKind::Estimated if self.compat_estimated => 1,
            FixKind::Estimated => 6,
            FixKind::None => 0,
        }
    }

    /// FAA mode letter (RMC, VTG, GLL).
    fn mode(&self, f: &OutputFix) -> char {
        match f.kind {
            FixKind::Gps if f.differential => 'D',
            FixKind::Gps | FixKind::Fused => 'A',
            FixKind::Estimated if self.compat_estimated => 'A',
            FixKind::Estimated => 'E',
            FixKind::None => 'N',
        }
    }

    /// Emits one cycle, in the [`SentenceSet`] order; `passthrough` holds the receiver's GSA/GSV of a fresh epoch (GSA is
    /// passed only for `gps`/`fused` fixes; otherwise ours, consistent with the fix kind).
    pub fn emit_cycle(&self, f: &OutputFix, passthrough: &[String], out: &mut Vec<String>) {
        let have = f.kind != FixKind::None;
        let set = self.sentences;
        if set.rmc {
            out.push(self.rmc(f, have));
        }
        if set.vtg {
            out.push(self.vtg(f, have));
        }
        if set.gll {
            out.push(self.gll(f, have));
        }
        if set.gga {
            out.push(self.gga(f, have));
        }
        if set.gsa {
            let receiver_gsa: Vec<&String> = passthrough
                .iter()
                .filter(|s| s.get(3..6) == Some("GSA"))
                .collect();
            if matches!(f.kind, FixKind::Gps | FixKind::Fused) && !receiver_gsa.is_empty() {
                out.extend(receiver_gsa.into_iter().map(|s| format!("{s}\r\n")));
            } else {
                out.push(self.gsa(f, have));
            }
        }
        if set.gsv {
            out.extend(
                passthrough
                    .iter()
                    .filter(|s| s.get(3..6) == Some("GSV"))
                    .map(|s| format!("{s}\r\n")),
            );
        }
        if set.gst && have && f.sigma.is_some() {
            out.push(self.gst(f));
        }
        if set.zda && f.utc.is_some() {
            out.push(self.zda(f));
        }
    }

    /// `GGA,time,lat,N,lon,E,quality,sats,hdop,alt,M,sep,M,,`
    pub fn gga(&self, f: &OutputFix, have: bool) -> String {
        let mut s = self.start("GGA");
        push_time(&mut s, f.utc);
        s.push(',');
        if have {
            push_coord(&mut s, f.lat_deg, 2, 'N', 'S');
            s.push(',');
            push_coord(&mut s, f.lon_deg, 3, 'E', 'W');
        } else {
            s.push_str(",,,");
        }
        let _ = write!(
            s,
            ",{},{:02},",
            self.quality(f),
            f.sats_used.unwrap_or(0).min(99)
        );
        push_opt(&mut s, f.hdop, 2);
        s.push(',');
        if have {
            push_opt(&mut s, f.alt_msl_m, 2);
        }
        s.push_str(",M,");
        if have {
            push_opt(&mut s, f.geoid_sep_m, 2);
        }
        s.push_str(",M,,");
        finish(s)
    }

    /// `RMC,time,status,lat,N,lon,E,speed kn,course,ddmmyy,,,mode[,nav status]`
    pub fn rmc(&self, f: &OutputFix, have: bool) -> String {
        let mut s = self.start("RMC");
        push_time(&mut s, f.utc);
        s.push_str(if have { ",A," } else { ",V," });
        if have {
            push_coord(&mut s, f.lat_deg, 2, 'N', 'S');
            s.push(',');
            push_coord(&mut s, f.lon_deg, 3, 'E', 'W');
            s.push(',');
            push_opt(&mut s, Some(f.speed_mps.unwrap_or(0.0) / MPS_PER_KNOT), 3);
            s.push(',');
            push_course(&mut s, f.course_deg);
        } else {
            s.push_str(",,,,,");
        }
        s.push(',');
        if let Some(t) = f.utc {
            let _ = write!(
                s,
                "{:02}{:02}{:02}",
                t.day(),
                t.month(),
                t.year().rem_euclid(100)
            );
        }
        let _ = write!(s, ",,,{}", self.mode(f));
        if self.version == NmeaVersion::V41 {
            // Navigational status: V = "not provided" (what u-blox sends in NMEA 4.1).
            s.push_str(",V");
        }
        finish(s)
    }

    /// `VTG,course,T,,M,speed kn,N,speed km/h,K,mode`
    pub fn vtg(&self, f: &OutputFix, have: bool) -> String {
        let mut s = self.start("VTG");
        if have {
            push_course(&mut s, f.course_deg);
            s.push_str(",T,,M,");
            let v = f.speed_mps.unwrap_or(0.0);
            push_opt(&mut s, Some(v / MPS_PER_KNOT), 3);
            s.push_str(",N,");
            push_opt(&mut s, Some(v * 3.6), 3);
            s.push_str(",K,");
        } else {
            s.push_str(",T,,M,,N,,K,");
        }
        s.push(self.mode(f));
        finish(s)
    }

    /// `GSA,A,dim,prn×12,pdop,hdop,vdop[,system id]`
    pub fn gsa(&self, f: &OutputFix, have: bool) -> String {
        let mut s = self.start("GSA");
        let dim = if !have {
            1
        } else if f.alt_msl_m.is_some() {
            3
        } else {
            2
        };
        let _ = write!(s, "A,{dim},");
        for i in 0..12 {
            if let Some(p) = f.used_prns.get(i).filter(|_| have) {
                let _ = write!(s, "{p:02}");
            }
            s.push(',');
        }
        push_opt(&mut s, f.pdop.filter(|_| have), 2);
        s.push(',');
        push_opt(&mut s, f.hdop.filter(|_| have), 2);
        s.push(',');
        push_opt(&mut s, f.vdop.filter(|_| have), 2);
        if self.version == NmeaVersion::V41 {
            s.push_str(",1");
        }
        finish(s)
    }

    /// `GST,time,rms,σmajor,σminor,orientation,σlat,σlon,σalt`: σ from our covariance; the range
    /// residual RMS is left empty (it is the receiver's, not ours).
    pub fn gst(&self, f: &OutputFix) -> String {
        let mut s = self.start("GST");
        push_time(&mut s, f.utc);
        s.push_str(",,");
        if let Some(sg) = f.sigma {
            let (major, minor, orient) = if sg.lat_m >= sg.lon_m {
                (sg.lat_m, sg.lon_m, 0.0)
            } else {
                (sg.lon_m, sg.lat_m, 90.0)
            };
            push_opt(&mut s, Some(major), 2);
            s.push(',');
            push_opt(&mut s, Some(minor), 2);
            s.push(',');
            push_opt(&mut s, Some(orient), 1);
            s.push(',');
            push_opt(&mut s, Some(sg.lat_m), 2);
            s.push(',');
            push_opt(&mut s, Some(sg.lon_m), 2);
            s.push(',');
            push_opt(&mut s, sg.alt_m, 2);
        } else {
            s.push_str(",,,,,");
        }
        finish(s)
    }

    /// `GLL,lat,N,lon,E,time,status,mode`
    pub fn gll(&self, f: &OutputFix, have: bool) -> String {
        let mut s = self.start("GLL");
        if have {
            push_coord(&mut s, f.lat_deg, 2, 'N', 'S');
            s.push(',');
            push_coord(&mut s, f.lon_deg, 3, 'E', 'W');
        } else {
            s.push_str(",,,");
        }
        s.push(',');
        push_time(&mut s, f.utc);
        let _ = write!(s, ",{},{}", if have { 'A' } else { 'V' }, self.mode(f));
        finish(s)
    }

    /// `ZDA,time,dd,mm,yyyy,00,00`
    pub fn zda(&self, f: &OutputFix) -> String {
        let mut s = self.start("ZDA");
        push_time(&mut s, f.utc);
        if let Some(t) = f.utc {
            let _ = write!(s, ",{:02},{:02},{:04},00,00", t.day(), t.month(), t.year());
        }
        finish(s)
    }
}

#[cfg(test)]
mod tests;
