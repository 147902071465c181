//! `navgate nmea check [--show-bad] FILE...`: per-file counts (after the file's rejected lines
//! with `--show-bad`), then one JSON line.

use crate::nmea::{BadSentence, EpochDecoder, NmeaStats};
use crate::time::Timestamp;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Counts of one stream: the decoder's, plus epochs and valid fixes. `on_bad` gets every
/// rejected line with its 1-based line number. The stream is fed one `\n`-ended line at a time
/// (the framer's output does not depend on the chunking), so a rejection is numbered by the line
/// whose bytes completed it; lines ended by a lone `\r` share the number of their `\n` line.
pub fn check_bytes(
    bytes: &[u8],
    allow_missing_checksum: bool,
    mut on_bad: impl FnMut(usize, &BadSentence),
) -> (NmeaStats, u64) {
    let mut input = EpochDecoder::new(allow_missing_checksum);
    let mut fixes = Vec::new();
    let t = Timestamp::default();
    let mut lines = 0;
    for (i, chunk) in bytes.split_inclusive(|&b| b == b'\n').enumerate() {
        lines = i + 1;
        input.push(t, chunk, &mut fixes, |bad| on_bad(lines, &bad));
    }
    input.finish(t, &mut fixes, |bad| on_bad(lines.max(1), &bad));
    let stats = NmeaStats {
        fixes: fixes.iter().filter(|f| f.valid).count() as u64,
        ..input.nmea_stats()
    };
    (stats, input.epoch_stats().epochs)
}

/// `show_bad`: every rejected line goes to stdout as `FILE:LINE: REASON: DETAIL: TEXT` before
/// its file's counts, so a rejection can be looked up in the log.
pub(super) fn check(
    files: &[PathBuf],
    allow_missing_checksum: bool,
    show_bad: bool,
) -> anyhow::Result<ExitCode> {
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
        let mut bad_lines = Vec::new();
        let (s, epochs) = check_bytes(&bytes, allow_missing_checksum, |line, bad| {
            if show_bad {
                bad_lines.push(format!(
                    "{}:{line}: {}: {}: {}",
                    path.display(),
                    bad.reason.as_str(),
                    bad.detail,
                    bad.text
                ));
            }
        });
        for l in &bad_lines {
            writeln!(out, "{l}")?;
        }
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
        "framing": total.framing,
        "checksum": total.checksum,
        "field": total.field,
        "unsupported": total.unsupported,
        "fixes": total.fixes,
    });
    writeln!(out, "{json}")?;
    Ok(if unreadable > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
