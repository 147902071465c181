//! Forms the `nmea` crate (0.8) rejects although real receivers send them and gpsd decodes
//! them (all seen in gpsd's real-receiver captures, or standard UTC), rewritten to a form the
//! crate parses. Only sentences the crate rejected (or placed off the globe) come here, so a
//! sentence it decodes is never changed.

use super::checksum::{hex_pair, xor_checksum};
use super::parse::{check_position, crate_parse, Body, SentenceKind};
use chrono::{NaiveTime, Timelike};

/// What to change in the decoded body after the crate parsed the rewritten text.
#[derive(Debug, Default, Clone, Copy)]
struct After {
    /// The GGA quality was empty: `fix_type: None` (parsed as `0` only to get past the crate).
    empty_quality: bool,
    /// The seconds were `60`: parsed as `59`, then made chrono's leap second.
    leap_second: bool,
}

/// Rewrites the `body` (between `$` and `*`) of a `kind` sentence by every rule below that
/// applies and decodes it; `None` if no rule applies (the caller keeps its own error).
/// - GLL without NMEA 2.3's mode field (Garmin, Magellan, pre-2001 receivers): empty mode added;
/// - ZDA with a `+hh` local zone (SiRF, Garmin): the `+` is dropped;
/// - GGA with an empty quality field (Typhoon MyGuide 3100): parsed with no quality
///   (`fix_type: None`, which the accumulator treats as no fix);
/// - GNS with one mode letter per constellation (NMEA 4.x `ANNA`; the crate takes two): the
///   first letter other than `N` (no fix), or `N`;
/// - seconds `60` in the time of a GGA, RMC, GLL, GNS, GST or ZDA: a leap second (UTC inserts
///   23:59:60), which the crate refuses (it takes seconds < 60). It becomes chrono's leap
///   second, `hh:mm:59` with one more second in the nanoseconds. Seconds 61 and above stay
///   rejected: no leap second is longer than one second;
/// - last, when the sentence still does not decode or lies off the globe: a void RMC or GLL
///   (status `V`) is decoded with its position emptied. gpsd never reads the position of a void
///   sentence (it reports mode 1, no position), and SiRF-II receivers fill it with the
///   placeholder `36000.0000,N,72000.0000,E` (720° east) until their first fix (tn200).
pub(super) fn repaired(body: &str, kind: SentenceKind) -> Option<Result<Body, &'static str>> {
    let mut f: Vec<String> = body.split(',').map(str::to_owned).collect();
    let after = rewrite_forms(&mut f, kind);
    let void_position = void_position_fields(&f, kind);
    match (after.map(|a| decode(&f, kind, a)), void_position) {
        (Some(Ok(decoded)), _) => Some(Ok(decoded)),
        (first, None) => first,
        (_, Some(position)) => {
            f[position].iter_mut().for_each(String::clear);
            Some(decode(&f, kind, after.unwrap_or_default()))
        }
    }
}

/// Applies the form rules to the fields (`f[0]` is the address); `Some` if any applied.
fn rewrite_forms(f: &mut Vec<String>, kind: SentenceKind) -> Option<After> {
    let mut after = After::default();
    let mut any = true;
    match kind {
        SentenceKind::Gll if f.len() == 7 => f.push(String::new()),
        SentenceKind::Zda if f.len() == 7 && f[5].starts_with('+') => {
            f[5].remove(0);
        }
        SentenceKind::Gga if f.get(6).is_some_and(String::is_empty) => {
            f[6] = "0".to_owned();
            after.empty_quality = true;
        }
        SentenceKind::Gns if f.get(6).is_some_and(|m| m.len() > 2) => {
            f[6] = f[6].chars().find(|&c| c != 'N').unwrap_or('N').to_string();
        }
        _ => any = false,
    }
    let time_field = match kind {
        SentenceKind::Gga
        | SentenceKind::Rmc
        | SentenceKind::Gns
        | SentenceKind::Zda
        | SentenceKind::Gst => Some(1),
        SentenceKind::Gll => Some(5),
        _ => None,
    };
    if let Some(t) = time_field.and_then(|i| f.get_mut(i)) {
        if let Some(as_59) = leap_second_as_59(t) {
            *t = as_59;
            after.leap_second = true;
            any = true;
        }
    }
    any.then_some(after)
}

/// `hhmm60` or `hhmm60.f…` (a leap second) as `hhmm59…`; `None` for any other field.
fn leap_second_as_59(t: &str) -> Option<String> {
    let (hhmm, rest) = (t.get(..4)?, t.get(4..)?);
    let frac = rest.strip_prefix("60")?;
    let digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    let frac_ok = frac.is_empty() || frac.strip_prefix('.').is_some_and(digits);
    (digits(hhmm) && frac_ok).then(|| format!("{hhmm}59{frac}"))
}

/// chrono's leap second for a time the crate parsed as `hh:mm:59.f`: `hh:mm:59` with
/// 1 s + f in the nanoseconds (at most 1.999999999 s, chrono's limit).
fn as_leap_second(t: NaiveTime) -> NaiveTime {
    let nanos = (1_000_000_000 + t.nanosecond()).min(1_999_999_999);
    NaiveTime::from_hms_nano_opt(t.hour(), t.minute(), 59, nanos).unwrap_or(t)
}

/// The position fields of a void RMC or GLL that has a position, else `None`.
fn void_position_fields(f: &[String], kind: SentenceKind) -> Option<std::ops::Range<usize>> {
    let (status, position) = match kind {
        SentenceKind::Rmc => (2, 3..7),
        SentenceKind::Gll => (6, 1..5),
        _ => return None,
    };
    let has_position = f.get(position.clone())?.iter().any(|p| !p.is_empty());
    (f.get(status).is_some_and(|s| s == "V") && has_position).then_some(position)
}

/// Decodes the rewritten fields with a fresh checksum, then applies `after`.
fn decode(f: &[String], kind: SentenceKind, after: After) -> Result<Body, &'static str> {
    let body = f.join(",");
    let [h, l] = hex_pair(xor_checksum(body.as_bytes()));
    let mut decoded = crate_parse(&format!("${body}*{}{}", h as char, l as char), kind)?;
    if after.empty_quality {
        if let Body::Gga(d) = &mut decoded {
            d.fix_type = None;
        }
    }
    if after.leap_second {
        let time = match &mut decoded {
            Body::Gga(d) => &mut d.fix_time,
            Body::Rmc(d) => &mut d.fix_time,
            Body::Gll(d) => &mut d.fix_time,
            Body::Gns(d) => &mut d.fix_time,
            Body::Zda(d) => &mut d.utc_time,
            Body::Gst(d) => &mut d.time,
            _ => return check_position(decoded),
        };
        *time = time.map(as_leap_second);
    }
    check_position(decoded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmea::parse::one;
    use crate::nmea::{BadReason, Decoder, FixAccumulator};
    use crate::time::Timestamp;
    use nmea::sentences::rmc::RmcStatusOfFix;
    use nmea::sentences::FixType;

    fn body(line: &str) -> Body {
        one(line).unwrap_or_else(|e| panic!("{line}: {e}")).body
    }

    fn time_of(b: &Body) -> Option<NaiveTime> {
        match b {
            Body::Gga(d) => d.fix_time,
            Body::Rmc(d) => d.fix_time,
            Body::Gll(d) => d.fix_time,
            Body::Gns(d) => d.fix_time,
            Body::Zda(d) => d.utc_time,
            _ => None,
        }
    }

    #[test]
    fn repairs_forms_real_receivers_send() {
        let Body::Gll(d) = body("$GPGLL,3348.452,N,11821.142,W,142214,A*3B") else {
            panic!("GLL, no mode")
        };
        assert!(d.valid && d.faa_mode.is_none());
        assert!((d.latitude.unwrap_or(0.0) - (33.0 + 48.452 / 60.0)).abs() < 1e-12);
        assert_eq!(d.fix_time, NaiveTime::from_hms_opt(14, 22, 14));
        let Body::Zda(d) = body("$GPZDA,222449,25,10,2010,+00,00*6D") else {
            panic!("ZDA, +hh zone")
        };
        assert_eq!((d.day, d.month, d.year), (Some(25), Some(10), Some(2010)));
        let gga = "$GPGGA,105027.80,5612.9956,N,00306.6983,W,,3,2.506,160.002,M,,M,,*6D";
        let Body::Gga(d) = body(gga) else {
            panic!("{gga}")
        };
        assert_eq!((d.fix_type, d.fix_satellites), (None, Some(3)));
        assert!(d.latitude.is_some());
        let gns = "$GNGNS,053232.438,3114.8789,N,12135.2442,E,ANNA,07,1.2,153.8,8.3,,0000*5F";
        let Body::Gns(d) = body(gns) else {
            panic!("{gns}")
        };
        assert_eq!(FixType::from(d.faa_modes), FixType::Gps);
        let Body::Gns(d) = body("$GNGNS,053229.438,,,,,NNNN,00,,,0.0,,0000*63") else {
            panic!("GNS, no fix")
        };
        assert_eq!(FixType::from(d.faa_modes), FixType::Invalid);
        // The rules do not widen anything else: a GLL with a wrong status still fails.
        assert!(one("$GPGLL,3348.452,N,11821.142,W,142214,X").is_err());
    }

    /// tn200-all (SiRF-II) before its first fix; gpsd reports `{"class":"TPV","mode":1}`.
    #[test]
    fn void_sentences_with_a_placeholder_position_decode_without_it() {
        let rmc = "$GPRMC,000452.981,V,36000.0000,N,72000.0000,E,0.000000,,190120,,*32";
        let Body::Rmc(d) = body(rmc) else {
            panic!("{rmc}")
        };
        assert_eq!(d.status_of_fix, RmcStatusOfFix::Invalid);
        assert_eq!((d.lat, d.lon), (None, None));
        assert_eq!(d.fix_time, NaiveTime::from_hms_milli_opt(0, 4, 52, 981));
        let Body::Gll(d) = body("$GPGLL,36000.0000,N,72000.0000,E,000452.981,V*10") else {
            panic!("GLL")
        };
        assert!(!d.valid);
        assert_eq!((d.latitude, d.longitude), (None, None));
        assert_eq!(d.fix_time, NaiveTime::from_hms_milli_opt(0, 4, 52, 981));
        // A void sentence off the globe that the crate does parse (95° N) loses its position too.
        let Body::Rmc(d) = body("$GPRMC,112257.00,V,9500.000,N,01131.000,E,,,230394,,,N") else {
            panic!("void RMC at 95° N")
        };
        assert_eq!((d.lat, d.lon), (None, None));
        // A valid (`A`) sentence with that position is still refused, and so is a void one
        // whose other fields are broken too.
        for bad in [
            "$GPRMC,000452.981,A,36000.0000,N,72000.0000,E,0.000000,,190120,,",
            "$GPGLL,36000.0000,N,72000.0000,E,000452.981,A,A",
            "$GPRMC,000452.981,V,36000.0000,N,72000.0000,E,0.000000,,191320,,",
            "$GPRMC,112257.00,A,9500.000,N,01131.000,E,,,230394,,,A",
        ] {
            assert_eq!(
                one(bad).err().map(|e| e.reason),
                Some(BadReason::Field),
                "{bad}"
            );
        }
    }

    #[test]
    fn leap_second_60_is_chrono_leap_second() {
        let leap = |nanos| NaiveTime::from_hms_nano_opt(23, 59, 59, nanos);
        let gga = "$GPGGA,235960.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,";
        let rmc = "$GPRMC,235960.50,A,2037.7279,N,08704.0848,W,00.1,201.8,311216,01,W,A";
        assert_eq!(time_of(&body(gga)), leap(1_000_000_000));
        assert_eq!(time_of(&body(rmc)), leap(1_500_000_000));
        for (line, nanos) in [
            (
                "$GPGLL,2037.7279,N,08704.0848,W,235960.25,A,A",
                1_250_000_000,
            ),
            ("$GPGLL,3348.452,N,11821.142,W,235960,A", 1_000_000_000),
            ("$GPZDA,235960.00,31,12,2016,00,00", 1_000_000_000),
            ("$GPZDA,235960,31,12,2016,+00,00", 1_000_000_000),
            (
                "$GNGNS,235960.438,3114.8789,N,12135.2442,E,ANNA,07,1.2,153.8,8.3,,0000",
                1_438_000_000,
            ),
        ] {
            assert_eq!(time_of(&body(line)), leap(nanos), "{line}");
        }
        let Body::Gga(d) = body("$GPGGA,235960.00,5612.9956,N,00306.6983,W,,3,2.5,160.0,M,,M,,")
        else {
            panic!("GGA, empty quality, leap second")
        };
        assert_eq!((d.fix_type, d.fix_time), (None, leap(1_000_000_000)));
        for bad in [
            "$GPGGA,235961.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,",
            "$GPRMC,235961,A,2037.7279,N,08704.0848,W,00.1,201.8,311216,01,W,A",
            "$GPRMC,235960x5,A,2037.7279,N,08704.0848,W,00.1,201.8,311216,01,W,A",
            "$GPZDA,235999.00,31,12,2016,00,00",
            "$GPGLL,2037.7279,N,08704.0848,W,236060,A,A",
        ] {
            assert_eq!(
                one(bad).err().map(|e| e.reason),
                Some(BadReason::Field),
                "{bad}"
            );
        }
    }

    /// The epochs 23:59:59, 23:59:60 and 00:00:00 stay three fixes, in UTC order.
    #[test]
    fn leap_second_epoch_is_its_own_fix_between_its_neighbours() {
        let mut dec = Decoder::new(true);
        let mut acc = FixAccumulator::new();
        let mut fixes = Vec::new();
        for (tod, date) in [
            ("235959", "311216"),
            ("235960", "311216"),
            ("000000", "010117"),
        ] {
            let text = format!(
                "$GPGGA,{tod}.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,\r\n\
                 $GPRMC,{tod}.00,A,2037.7279,N,08704.0848,W,00.1,201.8,{date},01,W,A\r\n"
            );
            dec.push(text.as_bytes(), |r| {
                let s = r.unwrap_or_else(|e| panic!("{e}"));
                acc.push(&s, Timestamp::default(), &mut fixes);
            });
        }
        fixes.extend(acc.flush());
        let utc: Vec<_> = fixes.iter().filter_map(|f| f.utc()).collect();
        assert_eq!(utc.len(), 3, "{fixes:?}");
        assert!(utc.windows(2).all(|w| w[0] < w[1]), "{utc:?}");
        assert_eq!(utc[1].to_string(), "2016-12-31 23:59:60");
    }
}
