//! NMEA 0183: bytes in, typed fixes out; corrected sentences out. Pure: no I/O.
//!
//! `bytes → Framer → RawSentence → parse → Sentence → FixAccumulator → GpsFix` and
//! `OutputFix → emit → sentences`. Every bad line is a [`BadSentence`] with a [`BadReason`],
//! counted in [`NmeaStats`] and skipped; nothing here panics on input.

pub mod checksum;
pub mod emit;
pub mod epochs;
pub mod fix;
pub mod framer;
pub mod parse;
mod repair;

pub use emit::{EmitConfig, FixKind, NmeaVersion, OutputFix, OutputSigma, SentenceSet, Talker};
pub use epochs::EpochDecoder;
pub use fix::{EpochStats, FixAccumulator, FixQuality, GpsFix, GstSigma};
pub use framer::{Framer, RawSentence};
pub use parse::{parse_sentence, Body, Sentence, SentenceKind};

/// Why a line was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BadReason {
    /// Not a well-formed line: truncated, over-long, non-ASCII, too short.
    Framing,
    /// Checksum missing (when required), malformed or wrong.
    Checksum,
    /// A supported sentence whose fields do not parse.
    Field,
    /// Well-formed, but a sentence (or talker) this gateway does not use.
    Unsupported,
}

impl BadReason {
    pub const ALL: [BadReason; 4] = [
        Self::Framing,
        Self::Checksum,
        Self::Field,
        Self::Unsupported,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Framing => "framing",
            Self::Checksum => "checksum",
            Self::Field => "field",
            Self::Unsupported => "unsupported",
        }
    }
}

/// A rejected line: the reason, a short detail and the (lossy, truncated) text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason:?}: {detail}: {text}")]
pub struct BadSentence {
    pub reason: BadReason,
    pub detail: &'static str,
    pub text: String,
}

impl BadSentence {
    pub fn new(reason: BadReason, detail: &'static str, mut text: String) -> Self {
        if text.len() > 120 {
            let mut cut = 120;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text.truncate(cut);
        }
        Self {
            reason,
            detail,
            text,
        }
    }
}

/// Per-stream counters: every framed line is exactly one of `ok` or a bad reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct NmeaStats {
    pub sentences: u64,
    pub ok: u64,
    pub framing: u64,
    pub checksum: u64,
    pub field: u64,
    pub unsupported: u64,
    pub fixes: u64,
}

impl NmeaStats {
    /// All rejected lines.
    pub fn bad(&self) -> u64 {
        self.framing + self.checksum + self.field + self.unsupported
    }

    pub fn count_ok(&mut self) {
        self.sentences += 1;
        self.ok += 1;
    }

    pub fn count_bad(&mut self, reason: BadReason) {
        self.sentences += 1;
        match reason {
            BadReason::Framing => self.framing += 1,
            BadReason::Checksum => self.checksum += 1,
            BadReason::Field => self.field += 1,
            BadReason::Unsupported => self.unsupported += 1,
        }
    }

    pub fn add(&mut self, o: &NmeaStats) {
        self.sentences += o.sentences;
        self.ok += o.ok;
        self.framing += o.framing;
        self.checksum += o.checksum;
        self.field += o.field;
        self.unsupported += o.unsupported;
        self.fixes += o.fixes;
    }
}

/// Bytes → parsed sentences with counting: the framer and the parser in one value.
#[derive(Debug)]
pub struct Decoder {
    pub framer: Framer,
    pub stats: NmeaStats,
}

impl Decoder {
    pub fn new(allow_missing_checksum: bool) -> Self {
        Self {
            framer: Framer::new(allow_missing_checksum),
            stats: NmeaStats::default(),
        }
    }

    /// Feeds bytes; calls `f` with every line's outcome (counted before the call).
    pub fn push(&mut self, bytes: &[u8], mut f: impl FnMut(Result<Sentence, BadSentence>)) {
        let stats = &mut self.stats;
        for framed in self.framer.push(bytes) {
            let parsed = framed.and_then(parse_sentence);
            match &parsed {
                Ok(_) => stats.count_ok(),
                Err(bad) => stats.count_bad(bad.reason),
            }
            f(parsed);
        }
    }

    /// Ends the stream (an unterminated last line counts as framing).
    pub fn finish(&mut self, mut f: impl FnMut(Result<Sentence, BadSentence>)) {
        let stats = &mut self.stats;
        for framed in self.framer.finish() {
            let parsed = framed.and_then(parse_sentence);
            match &parsed {
                Ok(_) => stats.count_ok(),
                Err(bad) => stats.count_bad(bad.reason),
            }
            f(parsed);
        }
    }
}
