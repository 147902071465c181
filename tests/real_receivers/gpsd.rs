//! Replays a gpsd `.chk` (input sentences, each followed by the JSON gpsd produced for it) and
//! compares every TPV that has a position with our decoder's state after the same sentence.

use chrono::{NaiveDate, NaiveDateTime};
use navgate::nmea::{Decoder, FixAccumulator, GpsFix};
use navgate::time::Timestamp;
use std::collections::BTreeMap;
use std::path::Path;

/// 1024 GPS weeks (the 10-bit week counter's period) in milliseconds.
const ROLLOVER_MS: i64 = 1024 * 7 * 86_400 * 1000;
/// Position agreement, degrees (gpsd prints 9 decimals; NMEA carries 4-5 decimal minutes).
const POS_TOL_DEG: f64 = 1e-6;
/// Slack on the capture's header date (a log submitted a few days after it was recorded).
const HEADER_SLACK_DAYS: i64 = 7;
/// Disagreement lines printed per file.
const MAX_DETAILS: usize = 6;

/// Agreement counts of one file (or of all): `tpvs = agree + position + time + rollover`.
#[derive(Debug, Default)]
pub struct Tally {
    pub tpvs: u64,
    pub agree: u64,
    /// No position, or one further than [`POS_TOL_DEG`] from gpsd's.
    pub position: u64,
    /// Same position, but a different UTC (not by a multiple of 1024 weeks).
    pub time: u64,
    /// Same position, UTC differs by an exact non-zero multiple of 1024 GPS weeks, and the
    /// capture's `# Date:` header shows gpsd's date is impossible (after the log was recorded)
    /// and ours possible (not after it, give or take [`HEADER_SLACK_DAYS`]).
    pub rollover: u64,
    pub rollover_files: Vec<String>,
    pub details: Vec<String>,
}

impl Tally {
    pub fn add(&mut self, o: &Tally) {
        self.tpvs += o.tpvs;
        self.agree += o.agree;
        self.position += o.position;
        self.time += o.time;
        self.rollover += o.rollover;
        self.rollover_files.extend(o.rollover_files.iter().cloned());
    }

    fn note(&mut self, line_no: usize, what: String) {
        if self.details.len() < MAX_DETAILS {
            self.details.push(format!("line {line_no}: {what}"));
        }
    }
}

/// gpsd's `"time":"2027-08-08T19:32:21.000Z"`.
fn parse_time(s: &str) -> Option<NaiveDateTime> {
    NaiveDateTime::parse_from_str(s.trim_end_matches('Z'), "%Y-%m-%dT%H:%M:%S%.f").ok()
}

/// Our state after a sentence: the epoch in progress where it has the value, else the last
/// completed fix (gpsd, too, reports the last position until a sentence brings a new one).
fn position(cur: Option<&GpsFix>, last: Option<&GpsFix>) -> Option<(f64, f64)> {
    let of = |f: &GpsFix| Some((f.lat_deg?, f.lon_deg?));
    cur.and_then(of).or_else(|| last.and_then(of))
}

fn utc(cur: Option<&GpsFix>, last: Option<&GpsFix>) -> Option<NaiveDateTime> {
    cur.and_then(GpsFix::utc)
        .or_else(|| last.and_then(GpsFix::utc))
}

/// The capture date of a gpsd log: its first `# Date: 2007-12-23` (or `# Date = …`) header.
pub fn header_date(log: &str) -> Option<NaiveDate> {
    let line = log
        .lines()
        .take_while(|l| l.starts_with('#'))
        .find(|l| l.trim_start_matches(['#', ' ']).starts_with("Date"))?;
    let v = line.split_once([':', '='])?.1.trim();
    let mut n = v.split('-').map(|p| p.trim().parse::<u32>().ok());
    let (y, m, d) = (n.next()??, n.next()??, n.next()??);
    NaiveDate::from_ymd_opt(i32::try_from(y).ok()?, m, d)
}

/// Replays the `.chk` text of `file` (captured on `captured`, from the log's header) and
/// tallies agreement with its TPVs.
pub fn compare(file: &str, text: &str, captured: Option<NaiveDate>) -> Tally {
    let mut t = Tally::default();
    let mut dec = Decoder::new(true);
    let mut acc = FixAccumulator::new();
    let mut done: Vec<GpsFix> = Vec::new();
    let mut last_input = String::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim_end_matches('\r');
        if !line.starts_with('{') {
            if line.is_empty() {
                continue;
            }
            last_input = line.to_string();
            let n = i as i64;
            dec.push(format!("{line}\r\n").as_bytes(), |r| {
                if let Ok(s) = r {
                    acc.push(&s, Timestamp::from_ms(n), &mut done);
                }
            });
            if done.len() > 1 {
                done.drain(..done.len() - 1);
            }
            continue;
        }
        let Ok(j) = serde_json::from_str::<serde_json::Value>(line) else {
            panic!("{file}:{}: JSON does not parse", i + 1);
        };
        let (Some(lat), Some(lon)) = (j["lat"].as_f64(), j["lon"].as_f64()) else {
            continue;
        };
        if j["class"] != "TPV" {
            continue;
        }
        t.tpvs += 1;
        let cur = acc.peek();
        let (cur, last) = (cur.as_ref(), done.last());
        match position(cur, last) {
            Some((a, b)) if (a - lat).abs() <= POS_TOL_DEG && (b - lon).abs() <= POS_TOL_DEG => {}
            ours => {
                t.position += 1;
                let what =
                    format!("position gpsd {lat:.9},{lon:.9} ours {ours:?} after {last_input}");
                t.note(i + 1, what);
                continue;
            }
        }
        let Some(theirs) = j["time"].as_str() else {
            t.agree += 1;
            continue;
        };
        let Some(theirs) = parse_time(theirs) else {
            panic!("{file}:{}: TPV time {theirs} does not parse", i + 1);
        };
        let ours = utc(cur, last);
        let diff_ms = ours.map(|o| (theirs - o).num_milliseconds());
        match diff_ms {
            Some(0) => t.agree += 1,
            Some(d)
                if d % ROLLOVER_MS == 0
                    && ours.zip(captured).is_some_and(|(o, c)| {
                        let slack = chrono::Days::new(HEADER_SLACK_DAYS as u64);
                        o.date() <= c + slack && theirs.date() > c + slack
                    }) =>
            {
                t.rollover += 1;
                if !t.rollover_files.iter().any(|f| f == file) {
                    t.rollover_files.push(file.to_string());
                }
            }
            _ => {
                t.time += 1;
                let what = format!(
                    "time gpsd {theirs} ours {ours:?} (captured {captured:?}) after {last_input}"
                );
                t.note(i + 1, what);
            }
        }
    }
    t
}

/// A kind of disagreement; the first word of a reviewed row's reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Category {
    Position,
    Time,
    Rollover,
}

impl Category {
    pub const ALL: [Category; 3] = [Self::Position, Self::Time, Self::Rollover];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Time => "time",
            Self::Rollover => "rollover",
        }
    }

    pub fn of(t: &Tally, c: Category) -> u64 {
        match c {
            Self::Position => t.position,
            Self::Time => t.time,
            Self::Rollover => t.rollover,
        }
    }
}

/// The reviewed disagreement counts: rows `| file.log | TPVs | disagreements | reason |` of
/// the Markdown table, the reason starting with its category (`position`, `time`,
/// `rollover`); several rows of one file and category are summed.
pub fn reviewed(path: &Path) -> BTreeMap<(String, Category), u64> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e} (the reviewed list)", path.display()));
    let mut m = BTreeMap::new();
    for row in text.lines().filter(|l| l.trim_start().starts_with('|')) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let (Some(file), Some(n), Some(reason)) = (cells.get(1), cells.get(3), cells.get(4)) else {
            continue;
        };
        let file = file.trim_matches('`');
        let Ok(n) = n.parse::<u64>() else { continue };
        if !file.ends_with(".log") {
            continue;
        }
        let word = reason.trim_start_matches('*').split([' ', '*', ':']).next();
        let Some(cat) = Category::ALL.into_iter().find(|c| Some(c.as_str()) == word) else {
            panic!(
                "{}: row for {file}: reason must start with position, time or rollover",
                path.display()
            );
        };
        *m.entry((file.to_string(), cat)).or_insert(0) += n;
    }
    m
}
