//! Byte framer: receiver bytes → checksum-verified sentence lines, surviving any input.
//!
//! Survives partial reads (state is kept between [`Framer::push`] calls), `\r\n`, `\n`, `\r` and
//! `\n\r` line ends, leading garbage, interleaved UBX (`B5 62 cls id len:u16le payload ck:2`) and
//! SiRF (`A0 A2 len:u16be payload ck:2 B0 B3`) frames, non-ASCII bytes, and lines longer than
//! [`MAX_LINE`] (rejected without buffering more than `MAX_LINE` bytes).

use super::checksum::{hex_pair, parse_hex_pair, xor_checksum};
use super::{BadReason, BadSentence};

/// Longest line accepted (NMEA 0183 allows 82 characters; real receivers exceed it a little).
pub const MAX_LINE: usize = 1024;

/// A framed line: starts with `$` or `!`, printable ASCII, with a verified (or, if allowed,
/// absent) checksum. `text` always ends in `*hh` (computed when the receiver sent none).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawSentence {
    pub text: String,
    pub checksum_present: bool,
}

impl RawSentence {
    /// The bytes between the start character and `*`.
    pub fn body(&self) -> &str {
        let end = self.text.len().saturating_sub(3);
        self.text.get(1..end).unwrap_or("")
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Between lines: skipping bytes until a start character or a binary sync.
    Idle,
    /// Inside a `$`/`!` line.
    Line,
    /// An over-long or broken line: skip to the next line end or start character.
    Discard,
    /// Saw a binary sync's first byte (0xB5 for UBX, 0xA0 for SiRF).
    Sync1(u8),
    /// Reading a binary header: `need` more header bytes; `kind` 0xB5 / 0xA0.
    BinHeader { kind: u8, got: u8 },
    /// Skipping `left` bytes of a binary frame.
    BinSkip { left: u32 },
}

/// Counters kept by the framer for bytes that never formed a sentence.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FramerStats {
    pub binary_frames: u64,
    pub garbage_bytes: u64,
}

/// Incremental framer. Wrong checksums are always rejected. A line without `*hh` is accepted
/// with `allow_missing_checksum`, and otherwise only while the stream has shown no checksum at
/// all: some old receivers never send one (gpsd accepts them too), but once a receiver has sent
/// `*hh`, a line without it is cut short or corrupt.
#[derive(Debug)]
pub struct Framer {
    allow_missing_checksum: bool,
    /// A line with a `*` checksum field has been seen on this stream.
    checksums_seen: bool,
    state: State,
    line: Vec<u8>,
    header: [u8; 4],
    out: Vec<Result<RawSentence, BadSentence>>,
    pub stats: FramerStats,
}

impl Framer {
    pub fn new(allow_missing_checksum: bool) -> Self {
        Self {
            allow_missing_checksum,
            checksums_seen: false,
            state: State::Idle,
            line: Vec::with_capacity(128),
            header: [0; 4],
            out: Vec::new(),
            stats: FramerStats::default(),
        }
    }

    /// Feeds bytes; yields every line completed by them, good or bad.
    pub fn push(&mut self, bytes: &[u8]) -> std::vec::Drain<'_, Result<RawSentence, BadSentence>> {
        for &b in bytes {
            self.byte(b);
        }
        self.out.drain(..)
    }

    /// Ends the stream: a pending unterminated line is reported as truncated.
    pub fn finish(&mut self) -> std::vec::Drain<'_, Result<RawSentence, BadSentence>> {
        if self.state == State::Line && !self.line.is_empty() {
            let text = String::from_utf8_lossy(&self.line).into_owned();
            self.out.push(Err(BadSentence::new(
                BadReason::Framing,
                "unterminated line at end of stream",
                text,
            )));
        }
        self.line.clear();
        self.state = State::Idle;
        self.out.drain(..)
    }

    fn byte(&mut self, b: u8) {
        match self.state {
            State::Idle => self.idle(b),
            State::Line => self.in_line(b),
            State::Discard => match b {
                b'\r' | b'\n' => self.state = State::Idle,
                b'$' | b'!' => self.start_line(b),
                _ => {}
            },
            State::Sync1(first) => {
                let second = if first == 0xB5 { 0x62 } else { 0xA2 };
                if b == second {
                    self.state = State::BinHeader {
                        kind: first,
                        got: 0,
                    };
                } else {
                    self.stats.garbage_bytes += 1;
                    self.state = State::Idle;
                    self.idle(b);
                }
            }
            State::BinHeader { kind, got } => {
                self.header[got as usize] = b;
                let need = if kind == 0xB5 { 4 } else { 2 };
                if got + 1 < need {
                    self.state = State::BinHeader { kind, got: got + 1 };
                    return;
                }
                self.stats.binary_frames += 1;
                let left = if kind == 0xB5 {
                    // UBX: class, id, length (LE), then payload + 2 checksum bytes.
                    u32::from(u16::from_le_bytes([self.header[2], self.header[3]])) + 2
                } else {
                    // SiRF: 15-bit length (BE), then payload + 2 checksum + B0 B3.
                    u32::from(u16::from_be_bytes([self.header[0], self.header[1]]) & 0x7fff) + 4
                };
                self.state = State::BinSkip { left };
            }
            State::BinSkip { left } => {
                self.state = if left <= 1 {
                    State::Idle
                } else {
                    State::BinSkip { left: left - 1 }
                };
            }
        }
    }

    fn idle(&mut self, b: u8) {
        match b {
            b'$' | b'!' => self.start_line(b),
            0xB5 | 0xA0 => self.state = State::Sync1(b),
            b'\r' | b'\n' => {}
            _ => self.stats.garbage_bytes += 1,
        }
    }

    fn start_line(&mut self, b: u8) {
        self.line.clear();
        self.line.push(b);
        self.state = State::Line;
    }

    fn in_line(&mut self, b: u8) {
        match b {
            b'\r' | b'\n' => {
                self.state = State::Idle;
                let line = std::mem::take(&mut self.line);
                let result = self.finish_line(&line);
                self.line = line;
                self.line.clear();
                self.out.push(result);
            }
            b'$' | b'!' => {
                let text = String::from_utf8_lossy(&self.line).into_owned();
                self.out.push(Err(BadSentence::new(
                    BadReason::Framing,
                    "line cut by a new start character",
                    text,
                )));
                self.start_line(b);
            }
            0x20..=0x7e => {
                if self.line.len() >= MAX_LINE {
                    let text = String::from_utf8_lossy(&self.line[..80]).into_owned();
                    self.out.push(Err(BadSentence::new(
                        BadReason::Framing,
                        "line longer than 1024 bytes",
                        text,
                    )));
                    self.line.clear();
                    self.state = State::Discard;
                } else {
                    self.line.push(b);
                }
            }
            _ => {
                let text = String::from_utf8_lossy(&self.line).into_owned();
                self.out.push(Err(BadSentence::new(
                    BadReason::Framing,
                    "non-ASCII or control byte in line",
                    text,
                )));
                self.line.clear();
                self.state = State::Idle;
                if b == 0xB5 || b == 0xA0 {
                    self.state = State::Sync1(b);
                }
            }
        }
    }

    fn finish_line(&mut self, line: &[u8]) -> Result<RawSentence, BadSentence> {
        let lossy = || String::from_utf8_lossy(line).into_owned();
        if line.len() < 6 {
            return Err(BadSentence::new(
                BadReason::Framing,
                "line too short",
                lossy(),
            ));
        }
        let star = line.iter().rposition(|&c| c == b'*');
        self.checksums_seen |= star.is_some();
        let (body, checksum_present) = match star {
            Some(i) if i + 3 == line.len() => {
                let body = &line[1..i];
                let Some(cs) = parse_hex_pair(line[i + 1], line[i + 2]) else {
                    return Err(BadSentence::new(
                        BadReason::Checksum,
                        "checksum is not two hex digits",
                        lossy(),
                    ));
                };
                if xor_checksum(body) != cs {
                    return Err(BadSentence::new(
                        BadReason::Checksum,
                        "checksum mismatch",
                        lossy(),
                    ));
                }
                (body, true)
            }
            Some(_) => {
                return Err(BadSentence::new(
                    BadReason::Checksum,
                    "'*' not followed by exactly two hex digits",
                    lossy(),
                ));
            }
            None if self.allow_missing_checksum || !self.checksums_seen => (&line[1..], false),
            None => {
                return Err(BadSentence::new(
                    BadReason::Checksum,
                    "missing checksum (this receiver sends checksums)",
                    lossy(),
                ))
            }
        };
        let mut text = String::with_capacity(body.len() + 4);
        text.push(line[0] as char);
        // Every byte was checked to be printable ASCII when it was pushed.
        text.push_str(std::str::from_utf8(body).unwrap_or_default());
        text.push('*');
        let [h, l] = hex_pair(xor_checksum(body));
        text.push(h as char);
        text.push(l as char);
        Ok(RawSentence {
            text,
            checksum_present,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GGA: &str = "$GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,*7D";
    const RMC: &str = "$GPRMC,193221.00,A,2037.7279,N,08704.0848,W,00.1,201.8,231207,01,W,A*2D";

    fn collect(f: &mut Framer, bytes: &[u8]) -> Vec<Result<RawSentence, BadSentence>> {
        f.push(bytes).collect()
    }

    fn texts(v: &[Result<RawSentence, BadSentence>]) -> Vec<String> {
        v.iter()
            .filter_map(|r| r.as_ref().ok().map(|s| s.text.clone()))
            .collect()
    }

    #[test]
    fn every_line_end_variant() {
        for end in ["\r\n", "\n", "\r", "\n\r"] {
            let mut f = Framer::new(false);
            let input = format!("{GGA}{end}{RMC}{end}");
            let got = collect(&mut f, input.as_bytes());
            assert_eq!(
                texts(&got),
                vec![GGA.to_string(), RMC.to_string()],
                "line end {end:?}"
            );
            assert_eq!(got.len(), 2);
        }
    }

    #[test]
    fn byte_at_a_time_equals_all_at_once() {
        let input = format!("garbage{GGA}\r\n\x00\x01{RMC}\r\n");
        let mut whole = Framer::new(false);
        let a = collect(&mut whole, input.as_bytes());
        let mut bytewise = Framer::new(false);
        let mut b = Vec::new();
        for byte in input.as_bytes() {
            b.extend(bytewise.push(std::slice::from_ref(byte)));
        }
        assert_eq!(a, b);
        assert_eq!(texts(&a).len(), 2);
    }

    #[test]
    fn skips_interleaved_ubx_and_sirf_frames() {
        // UBX NAV-PVT-like frame whose payload contains '$' and line ends.
        let mut ubx = vec![0xB5, 0x62, 0x01, 0x07, 8, 0];
        ubx.extend_from_slice(b"$GP,\r\n*Z");
        ubx.extend_from_slice(&[0x11, 0x22]);
        // SiRF frame: A0 A2, len 0x0005, payload, ck(2), B0 B3.
        let sirf = [
            0xA0, 0xA2, 0x00, 0x05, b'$', b'\n', 3, 4, 5, 0x00, 0x0C, 0xB0, 0xB3,
        ];
        let mut input = Vec::new();
        input.extend_from_slice(GGA.as_bytes());
        input.extend_from_slice(b"\r\n");
        input.extend_from_slice(&ubx);
        input.extend_from_slice(&sirf);
        input.extend_from_slice(RMC.as_bytes());
        input.extend_from_slice(b"\r\n");
        let mut f = Framer::new(false);
        let got = collect(&mut f, &input);
        assert_eq!(texts(&got), vec![GGA.to_string(), RMC.to_string()]);
        assert!(got.iter().all(|r| r.is_ok()), "{got:?}");
        assert_eq!(f.stats.binary_frames, 2);
    }

    #[test]
    fn rejects_bad_and_missing_checksums() {
        let mut f = Framer::new(false);
        let bad = GGA.replace("*7D", "*7E");
        let missing = GGA.trim_end_matches("*7D");
        let got = collect(
            &mut f,
            format!("{bad}\r\n{missing}\r\n{GGA}\r\n").as_bytes(),
        );
        assert_eq!(got.len(), 3);
        assert_eq!(
            got[0].as_ref().err().map(|e| e.reason),
            Some(BadReason::Checksum)
        );
        assert_eq!(
            got[1].as_ref().err().map(|e| e.reason),
            Some(BadReason::Checksum)
        );
        assert!(got[2].is_ok());
    }

    #[test]
    fn a_receiver_that_never_sends_checksums_is_read_and_one_that_does_is_held_to_them() {
        // hp58534a.log: no sentence has a checksum.
        let mut f = Framer::new(false);
        let missing = GGA.trim_end_matches("*7D");
        let got = collect(&mut f, format!("{missing}\r\n{missing}\r\n").as_bytes());
        assert!(got.iter().all(Result::is_ok), "{got:?}");
        let got = collect(&mut f, format!("{GGA}\r\n{missing}\r\n").as_bytes());
        assert!(got[0].is_ok());
        assert_eq!(
            got[1].as_ref().err().map(|e| e.reason),
            Some(BadReason::Checksum)
        );
    }

    #[test]
    fn missing_checksum_accepted_only_when_configured() {
        let mut f = Framer::new(true);
        let missing = GGA.trim_end_matches("*7D");
        let got = collect(&mut f, format!("{missing}\r\n").as_bytes());
        let s = got[0].as_ref().expect("accepted");
        assert_eq!(s.text, GGA);
        assert!(!s.checksum_present);
        assert!(s.body().starts_with("GPGGA,"));
    }

    #[test]
    fn over_long_line_rejected_without_buffering() {
        let mut f = Framer::new(false);
        let mut input = b"$GPGGA,".to_vec();
        input.extend(std::iter::repeat_n(b'1', 100_000));
        input.extend_from_slice(b"\r\n");
        input.extend_from_slice(GGA.as_bytes());
        input.extend_from_slice(b"\r\n");
        let got = collect(&mut f, &input);
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(
            got[0].as_ref().err().map(|e| e.reason),
            Some(BadReason::Framing)
        );
        assert!(f.line.capacity() <= 2 * MAX_LINE + 128);
        assert_eq!(texts(&got), vec![GGA.to_string()]);
    }

    #[test]
    fn non_ascii_breaks_only_its_line() {
        let mut f = Framer::new(false);
        let input = format!("$GPGGA,19\u{e9}3221\r\n{GGA}\r\n");
        let got = collect(&mut f, input.as_bytes());
        assert_eq!(got.len(), 2);
        assert_eq!(
            got[0].as_ref().err().map(|e| e.reason),
            Some(BadReason::Framing)
        );
        assert!(got[1].is_ok());
    }

    #[test]
    fn unterminated_line_reported_at_finish() {
        let mut f = Framer::new(false);
        assert_eq!(collect(&mut f, GGA.as_bytes()).len(), 0);
        let fin: Vec<_> = f.finish().collect();
        assert_eq!(fin.len(), 1);
        assert!(fin[0].is_err());
    }
}
