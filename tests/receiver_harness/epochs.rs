//! A receiver log split into the receiver's epochs, each with the time, date and positions the
//! receiver itself gave it. Written independently of `navgate::nmea` so that the tests measure
//! the gateway against the log, not against its own decoder.

use chrono::{Days, NaiveDate};

/// Milliseconds in a day.
pub const DAY_MS: i64 = 86_400_000;
/// A step of the log's time larger than this (or any step backwards) is a gap or a new session.
pub const MAX_STEP_MS: i64 = 5_000;

/// One receiver epoch: the lines from a GGA/RMC/GLL/GNS whose time differs from the current
/// epoch's up to the next such sentence.
#[derive(Debug, Clone)]
pub struct Epoch {
    /// UTC time of day of its GGA/RMC/GLL/GNS, ms (`None`: the receiver sent no time).
    pub tod_ms: Option<i64>,
    /// The date of the epoch's own RMC/ZDA, else carried from the previous epoch (+1 day when
    /// the time of day falls by more than 12 h: midnight); `None` before the log gives one.
    pub date: Option<NaiveDate>,
    /// Positions of its sentences that claim a fix (GGA quality ≠ 0, RMC/GLL status `A`, GNS
    /// mode not `N`), degrees; receivers may round GGA and RMC differently.
    pub positions: Vec<(f64, f64)>,
    /// The lines, byte for byte as in the log.
    pub bytes: Vec<u8>,
    /// The date of its own RMC/ZDA, with that sentence's time of day.
    own_date: Option<(NaiveDate, Option<i64>)>,
    /// Sentence kinds seen (a second timeless GGA, say, starts the next epoch).
    kinds: Vec<String>,
}

impl Epoch {
    fn new(tod_ms: Option<i64>) -> Epoch {
        Epoch {
            tod_ms,
            date: None,
            positions: Vec::new(),
            bytes: Vec::new(),
            own_date: None,
            kinds: Vec::new(),
        }
    }

    /// Whether this epoch lacks the sentence kind that ended `prev` (a receiver cut short, as
    /// bt451 between sessions): the gateway can only close it after its idle time.
    pub fn cut_short_after(&self, prev: &Epoch) -> bool {
        prev.kinds.last().is_some_and(|k| !self.kinds.contains(k))
    }

    /// Whether `pos` is one of the epoch's positions within `tol` degrees.
    pub fn has_position(&self, pos: (f64, f64), tol: f64) -> bool {
        self.positions
            .iter()
            .any(|p| (p.0 - pos.0).abs() <= tol && (p.1 - pos.1).abs() <= tol)
    }
}

/// A checksummed sentence: its kind (`GGA`, after the 2-letter talker) and its fields.
fn sentence(line: &str) -> Option<(String, Vec<&str>)> {
    let body = line.strip_prefix('$')?;
    let (body, sum) = body.split_once('*')?;
    let want = u8::from_str_radix(sum.get(..2)?, 16).ok()?;
    if body.bytes().fold(0u8, |a, b| a ^ b) != want {
        return None;
    }
    let fields: Vec<&str> = body.split(',').collect();
    let kind = fields.first()?.get(2..5)?.to_string();
    Some((kind, fields))
}

/// `hhmmss[.sss]` → ms of the day.
pub fn tod_ms(s: &str) -> Option<i64> {
    let (hms, frac) = s.split_once('.').unwrap_or((s, ""));
    if hms.len() != 6 || !hms.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let n = |r: std::ops::Range<usize>| hms[r].parse::<i64>().ok();
    let (h, m, sec) = (n(0..2)?, n(2..4)?, n(4..6)?);
    if h > 23 || m > 59 || sec > 60 || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let ms = match frac {
        "" => 0,
        f => (format!("0.{f}").parse::<f64>().ok()? * 1000.0).round() as i64,
    };
    Some((h * 3600 + m * 60 + sec) * 1000 + ms)
}

/// `ddmm.mmmm,N,dddmm.mmmm,E` → degrees.
pub fn position(f: &[&str]) -> Option<(f64, f64)> {
    let deg = |v: &str, d: usize, hemi: &str| -> Option<f64> {
        let x = v.get(..d)?.parse::<f64>().ok()? + v.get(d..)?.parse::<f64>().ok()? / 60.0;
        match hemi {
            "N" | "E" => Some(x),
            "S" | "W" => Some(-x),
            _ => None,
        }
    };
    let (lat, lon) = (
        deg(f.first()?, 2, f.get(1)?)?,
        deg(f.get(2)?, 3, f.get(3)?)?,
    );
    (lat.abs() <= 90.0 && lon.abs() <= 180.0).then_some((lat, lon))
}

/// RMC's `ddmmyy` (years 80-99 are the 1900s).
pub fn rmc_date(s: &str) -> Option<NaiveDate> {
    if s.len() != 6 {
        return None;
    }
    let n = |r: std::ops::Range<usize>| s.get(r)?.parse::<u32>().ok();
    let yy = i32::try_from(n(4..6)?).ok()?;
    NaiveDate::from_ymd_opt(
        if yy >= 80 { 1900 + yy } else { 2000 + yy },
        n(2..4)?,
        n(0..2)?,
    )
}

/// The time field of an epoch-starting sentence, `None` for other kinds.
fn starter_time<'a>(kind: &str, f: &[&'a str]) -> Option<&'a str> {
    let i = match kind {
        "GGA" | "RMC" | "GNS" => 1,
        "GLL" => 5,
        _ => return None,
    };
    Some(f.get(i).copied().unwrap_or(""))
}

/// A position the sentence claims as a fix.
fn fix_position(kind: &str, f: &[&str]) -> Option<(f64, f64)> {
    let field = |i: usize| f.get(i).copied().unwrap_or("");
    let (from, valid) = match kind {
        "GGA" => (2, !matches!(field(6), "" | "0")),
        "RMC" => (3, field(2) == "A"),
        "GLL" => (1, field(6) == "A"),
        "GNS" => (2, field(6).chars().any(|c| c != 'N')),
        _ => return None,
    };
    valid.then(|| position(f.get(from..)?)).flatten()
}

/// Splits a log (comment lines `#…` dropped) into epochs and dates them (see [`Epoch`]).
pub fn split(log: &[u8]) -> Vec<Epoch> {
    let mut epochs: Vec<Epoch> = vec![Epoch::new(None)];
    for raw in log.split_inclusive(|&b| b == b'\n') {
        let text = String::from_utf8_lossy(raw);
        let line = text.trim();
        if line.starts_with('#') {
            continue;
        }
        let parsed = sentence(line);
        if let Some((kind, f)) = &parsed {
            if let Some(time) = starter_time(kind, f) {
                let t = tod_ms(time);
                let cur = epochs.last().expect("an epoch");
                let repeated = t.is_none() && cur.kinds.contains(kind);
                if t != cur.tod_ms || repeated {
                    epochs.push(Epoch::new(t));
                }
            }
        }
        let cur = epochs.last_mut().expect("an epoch");
        cur.bytes.extend_from_slice(raw);
        let Some((kind, f)) = parsed else { continue };
        cur.positions.extend(fix_position(&kind, &f));
        let field = |i: usize| f.get(i).copied().unwrap_or("");
        let own = match kind.as_str() {
            "RMC" => rmc_date(field(9)).map(|d| (d, tod_ms(field(1)))),
            "ZDA" => field(2)
                .parse()
                .ok()
                .zip(field(3).parse().ok())
                .zip(field(4).parse().ok())
                .and_then(|((d, m), y)| NaiveDate::from_ymd_opt(y, m, d))
                .map(|d| (d, tod_ms(field(1)))),
            _ => None,
        };
        cur.own_date = cur.own_date.or(own);
        cur.kinds.push(kind);
    }
    if epochs[0].bytes.is_empty() {
        epochs.remove(0);
    }
    date(&mut epochs);
    epochs
}

/// Gives each epoch its own date or the carried one (see [`Epoch::date`]).
fn date(epochs: &mut [Epoch]) {
    let day = Days::new(1);
    let (mut carry, mut last_tod): (Option<NaiveDate>, Option<i64>) = (None, None);
    for e in epochs {
        if let (Some(t), Some(l)) = (e.tod_ms, last_tod) {
            if t < l - DAY_MS / 2 {
                carry = carry.and_then(|c| c.checked_add_days(day));
            }
        }
        if let Some((d, at)) = e.own_date {
            // A ZDA just before midnight in an epoch just after it, or the other way round.
            let skew = at.zip(e.tod_ms).map_or(0, |(a, t)| a - t);
            carry = match skew {
                s if s > DAY_MS / 2 => d.checked_add_days(day),
                s if s < -DAY_MS / 2 => d.checked_sub_days(day),
                _ => Some(d),
            };
        }
        e.date = carry;
        last_tod = e.tod_ms.or(last_tod);
    }
}

/// `b − a` in ms across midnight (a fall of more than 12 h is the next day).
pub fn step_ms(a: i64, b: i64) -> i64 {
    let d = b - a;
    if d < -DAY_MS / 2 {
        d + DAY_MS
    } else {
        d
    }
}

/// The log's epoch interval: the median step between consecutive timed epochs in
/// `(0, MAX_STEP_MS]`, else 1 s.
pub fn nominal_interval_ms(epochs: &[Epoch]) -> i64 {
    let mut steps: Vec<i64> = epochs
        .windows(2)
        .filter_map(|w| Some(step_ms(w[0].tod_ms?, w[1].tod_ms?)))
        .filter(|d| (1..=MAX_STEP_MS).contains(d))
        .collect();
    steps.sort_unstable();
    steps.get(steps.len() / 2).copied().unwrap_or(1000)
}

/// When each epoch is written, ms after the first: `epoch UTC − first UTC` (as the receiver
/// sent them); where the time steps backwards, jumps forward by more than [`MAX_STEP_MS`]
/// (concatenated sessions, gaps) or is missing, one `nominal_ms` after the previous epoch.
pub fn schedule(epochs: &[Epoch], nominal_ms: i64) -> Vec<i64> {
    let mut out: Vec<i64> = Vec::with_capacity(epochs.len());
    let mut last_timed: Option<(i64, i64)> = None;
    for e in epochs {
        let prev = out.last().copied();
        let off = match (prev, e.tod_ms, last_timed) {
            (None, _, _) => 0,
            (Some(p), Some(t), Some((lt, lo))) => match step_ms(lt, t) {
                d if (1..=MAX_STEP_MS).contains(&d) => (lo + d).max(p),
                _ => p + nominal_ms,
            },
            (Some(p), _, _) => p + nominal_ms,
        };
        if let Some(t) = e.tod_ms {
            last_timed = Some((t, off));
        }
        out.push(off);
    }
    out
}
