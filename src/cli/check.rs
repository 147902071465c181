//! `navgate nmea check FILE...`: per-file counts, then one JSON line.

use crate::nmea::{Decoder, FixAccumulator, NmeaStats};
use crate::time::Timestamp;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Counts of one stream: the decoder's, plus epochs and valid fixes.
pub fn check_bytes(bytes: &[u8], allow_missing_checksum: bool) -> (NmeaStats, u64) {
    let mut dec = Decoder::new(allow_missing_checksum);
    let mut acc = FixAccumulator::new();
    let mut fixes = Vec::new();
    let mut valid = 0u64;
    dec.push(bytes, |r| {
        if let Ok(s) = r {
            acc.push(&s, Timestamp::default(), &mut fixes);
        }
    });
    dec.finish(|r| {
        if let Ok(s) = r {
            acc.push(&s, Timestamp::default(), &mut fixes);
        }
    });
    fixes.extend(acc.flush());
    valid += fixes.iter().filter(|f| f.valid).count() as u64;
    let stats = NmeaStats {
        fixes: valid,
        ..dec.stats
    };
    (stats, acc.stats.epochs)
}

pub(super) fn check(files: &[PathBuf], allow_missing_checksum: bool) -> anyhow::Result<ExitCode> {
    let mut total = NmeaStats::default();
    let mut read = 0u64;
    let mut unreadable = 0u64;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for path in files {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("{}: cannot read: {e}", path.display());
                unreadable += 1;
                continue;
            }
        };
        read += 1;
        let (s, epochs) = check_bytes(&bytes, allow_missing_checksum);
        writeln!(
            out,
            "{}: sentences {} ok {} bad {} (framing {}, checksum {}, field {}, unsupported {}) epochs {} fixes {}",
            path.display(),
            s.sentences,
            s.ok,
            s.bad(),
            s.framing,
            s.checksum,
            s.field,
            s.unsupported,
            epochs,
            s.fixes
        )?;
        total.add(&s);
    }
    let json = serde_json::json!({
        "files": read,
        "sentences": total.sentences,
        "ok": total.ok,
        "bad": total.bad(),
        "fixes": total.fixes,
    });
    writeln!(out, "{json}")?;
    Ok(if unreadable > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
