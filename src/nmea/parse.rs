//! Framed line → typed [`Sentence`], by table: talker stripped, `match` on the sentence kind.
//!
//! GGA, RMC, GLL, VTG, GST, ZDA and GNS are decoded with the `nmea` crate (0.8); GSA and GSV
//! with the small field parsers below, because the crate rejects talkers it does not map to a
//! constellation (and we only need counts, DOPs and PRNs from them). Any two-letter talker is
//! accepted (GP, GN, GL, GA, GB, BD, GQ, QZ, GI, …). A sentence the crate rejects (or places
//! off the globe) in a form receivers really send, and gpsd decodes, is rewritten by the `repair`
//! module and decoded again.

use super::framer::RawSentence;
use super::repair::repaired;
use super::{BadReason, BadSentence};
use nmea::sentences::{GgaData, GllData, GnsData, GstData, RmcData, VtgData, ZdaData};

/// The sentence kinds this gateway reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SentenceKind {
    Gga,
    Rmc,
    Gll,
    Vtg,
    Gsa,
    Gsv,
    Gst,
    Zda,
    Gns,
}

impl SentenceKind {
    fn from_id(id: &str) -> Option<Self> {
        Some(match id {
            "GGA" => Self::Gga,
            "RMC" => Self::Rmc,
            "GLL" => Self::Gll,
            "VTG" => Self::Vtg,
            "GSA" => Self::Gsa,
            "GSV" => Self::Gsv,
            "GST" => Self::Gst,
            "ZDA" => Self::Zda,
            "GNS" => Self::Gns,
            _ => return None,
        })
    }
}

/// GSA: DOP and active satellites.
#[derive(Debug, Clone, PartialEq)]
pub struct Gsa {
    /// 1 = no fix, 2 = 2D, 3 = 3D (`None` if empty).
    pub fix_dim: Option<u8>,
    pub prns: Vec<u32>,
    pub pdop: Option<f64>,
    pub hdop: Option<f64>,
    pub vdop: Option<f64>,
}

/// GSV: satellites in view (one part of a multi-sentence group).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gsv {
    pub total_parts: u16,
    pub part: u16,
    pub sats_in_view: u16,
}

/// The decoded fields of a sentence.
#[derive(Debug, PartialEq)]
pub enum Body {
    Gga(GgaData),
    Rmc(RmcData),
    Gll(GllData),
    Vtg(VtgData),
    Gsa(Gsa),
    Gsv(Gsv),
    Gst(GstData),
    Zda(ZdaData),
    Gns(GnsData),
}

/// A decoded sentence with its talker and the framed text (kept for pass-through).
#[derive(Debug, PartialEq)]
pub struct Sentence {
    pub talker: [u8; 2],
    pub kind: SentenceKind,
    pub body: Body,
    pub raw: RawSentence,
}

impl Sentence {
    pub fn talker_str(&self) -> &str {
        std::str::from_utf8(&self.talker).unwrap_or("??")
    }
}

/// Decodes one framed line. Proprietary (`$P…`), AIS (`!…`) and unknown kinds are
/// [`BadReason::Unsupported`]; fields that do not parse are [`BadReason::Field`].
pub fn parse_sentence(raw: RawSentence) -> Result<Sentence, BadSentence> {
    let unsupported = |detail, raw: &RawSentence| {
        BadSentence::new(BadReason::Unsupported, detail, raw.text.clone())
    };
    let field =
        |detail, raw: &RawSentence| BadSentence::new(BadReason::Field, detail, raw.text.clone());
    let body = raw.body();
    let header = body.split(',').next().unwrap_or("");
    if raw.text.starts_with('!') {
        return Err(unsupported("AIS or encapsulated sentence", &raw));
    }
    if header.starts_with('P') {
        return Err(unsupported("proprietary sentence", &raw));
    }
    if header.len() != 5 || !header.bytes().all(|c| c.is_ascii_alphanumeric()) {
        return Err(field("address field is not talker + 3-letter kind", &raw));
    }
    let hb = header.as_bytes();
    let talker = [hb[0], hb[1]];
    let Some(kind) = SentenceKind::from_id(&header[2..]) else {
        return Err(unsupported("sentence kind not used by the gateway", &raw));
    };
    if raw.text.len() > nmea::SENTENCE_MAX_LEN {
        // The crate's limit, for GSA/GSV too: nothing over-long is passed through to navigators.
        return Err(field(
            "longer than the 102 characters the decoder accepts",
            &raw,
        ));
    }
    let fields = body.get(6..).unwrap_or("");
    if fields.split(',').any(is_float_syntax_not_nmea) {
        return Err(field(
            "a number field holds nan, inf or an exponent (not NMEA)",
            &raw,
        ));
    }
    let parsed = match kind {
        SentenceKind::Gsa => parse_gsa(fields).map(Body::Gsa),
        SentenceKind::Gsv => parse_gsv(fields).map(Body::Gsv),
        _ => crate_parse(&raw.text, kind)
            .and_then(check_position)
            .or_else(|e| repaired(body, kind).unwrap_or(Err(e))),
    };
    match parsed {
        Ok(body) => Ok(Sentence {
            talker,
            kind,
            body,
            raw,
        }),
        Err(detail) => Err(field(detail, &raw)),
    }
}

pub(super) fn crate_parse(text: &str, kind: SentenceKind) -> Result<Body, &'static str> {
    use nmea::ParseResult as P;
    if text.len() > nmea::SENTENCE_MAX_LEN {
        return Err("longer than the 102 characters the decoder accepts");
    }
    match (nmea::parse_str(text), kind) {
        (Ok(P::GGA(d)), SentenceKind::Gga) => Ok(Body::Gga(d)),
        (Ok(P::RMC(d)), SentenceKind::Rmc) => Ok(Body::Rmc(d)),
        (Ok(P::GLL(d)), SentenceKind::Gll) => Ok(Body::Gll(d)),
        (Ok(P::VTG(d)), SentenceKind::Vtg) => Ok(Body::Vtg(d)),
        (Ok(P::GST(d)), SentenceKind::Gst) => Ok(Body::Gst(d)),
        (Ok(P::ZDA(d)), SentenceKind::Zda) => Ok(Body::Zda(d)),
        (Ok(P::GNS(d)), SentenceKind::Gns) => Ok(Body::Gns(d)),
        (Ok(_), _) => Err("decoded as another sentence kind"),
        (Err(nmea::Error::ParsingError(_)), _) => Err("a field does not parse"),
        (Err(nmea::Error::ParameterLength { .. }), _) => Err("a field is too long"),
        (Err(_), _) => Err("rejected by the sentence decoder"),
    }
}

/// A field Rust's `f64` parser (and so the decoding crate) would take as a number although no
/// receiver writes it: `nan`, `inf`, `infinity` (any case, signed) or a decimal with an
/// exponent (`1e3`). They would carry NaN or ∞ into a fix (found by the fuzzer: a GGA altitude
/// of `nan`). Letters that NMEA fields do hold (`N`, `E`, `M`, `A`, …) never match.
fn is_float_syntax_not_nmea(field: &str) -> bool {
    let t = field.strip_prefix(['-', '+']).unwrap_or(field);
    let lower = t.to_ascii_lowercase();
    if lower.starts_with("nan") || lower.starts_with("inf") {
        return true;
    }
    let Some((mantissa, exponent)) = lower.split_once('e') else {
        return false;
    };
    let exponent = exponent.strip_prefix(['-', '+']).unwrap_or(exponent);
    let digits = |x: &str| !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit() || b == b'.');
    digits(mantissa) && mantissa.bytes().any(|b| b.is_ascii_digit()) && digits(exponent)
}

/// Rejects positions off the globe: the crate takes any minutes (`4860.5`, `48e9`, `nan`), and
/// an impossible latitude would reach the navigator as a valid fix.
pub(super) fn check_position(body: Body) -> Result<Body, &'static str> {
    let (lat, lon) = match &body {
        Body::Gga(d) => (d.latitude, d.longitude),
        Body::Rmc(d) => (d.lat, d.lon),
        Body::Gll(d) => (d.latitude, d.longitude),
        Body::Gns(d) => (d.lat, d.lon),
        _ => (None, None),
    };
    let on_globe = lat.is_none_or(|v| v.is_finite() && v.abs() <= 90.0)
        && lon.is_none_or(|v| v.is_finite() && v.abs() <= 180.0);
    if on_globe {
        Ok(body)
    } else {
        Err("latitude or longitude outside the globe")
    }
}

/// An NMEA number: optional sign, digits, optional `.` and digits (at least one digit). Rust's
/// `f64` parser also takes `nan`, `inf` and exponents, which no receiver writes and which
/// would carry a NaN or ∞ into a fix.
fn opt_f64(s: &str) -> Result<Option<f64>, &'static str> {
    if s.is_empty() {
        return Ok(None);
    }
    let digits = s.strip_prefix(['-', '+']).unwrap_or(s);
    let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
    let all_digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
    if !(all_digits(int) && all_digits(frac) && !(int.is_empty() && frac.is_empty())) {
        return Err("a number field does not parse");
    }
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .map(Some)
        .ok_or("a number field does not parse")
}

/// `GSA,mode1,mode2,prn×12,pdop,hdop,vdop[,system id]`.
fn parse_gsa(fields: &str) -> Result<Gsa, &'static str> {
    let f: Vec<&str> = fields.split(',').collect();
    if f.len() < 17 {
        return Err("GSA has fewer than 17 fields");
    }
    let fix_dim = match f[1] {
        "" => None,
        s => Some(
            s.parse::<u8>()
                .ok()
                .filter(|d| (1..=3).contains(d))
                .ok_or("GSA fix mode is not 1, 2 or 3")?,
        ),
    };
    let mut prns = Vec::with_capacity(12);
    for p in &f[2..14] {
        if !p.is_empty() {
            prns.push(p.parse::<u32>().map_err(|_| "GSA PRN does not parse")?);
        }
    }
    Ok(Gsa {
        fix_dim,
        prns,
        pdop: opt_f64(f[14])?,
        hdop: opt_f64(f[15])?,
        vdop: opt_f64(f[16])?,
    })
}

/// `GSV,total,part,in view,(prn,el,az,snr)×≤4[,signal id]`.
fn parse_gsv(fields: &str) -> Result<Gsv, &'static str> {
    let mut f = fields.split(',');
    let mut num = |what| -> Result<u16, &'static str> {
        let s = f.next().ok_or(what)?;
        if s.is_empty() {
            return Ok(0);
        }
        s.parse::<u16>().map_err(|_| what)
    };
    let total_parts = num("GSV total parts does not parse")?;
    let part = num("GSV part number does not parse")?;
    let sats_in_view = num("GSV satellites in view does not parse")?;
    if part > total_parts || total_parts == 0 {
        return Err("GSV part number outside the group");
    }
    Ok(Gsv {
        total_parts,
        part,
        sats_in_view,
    })
}

/// One line (without its line end) framed, checksum optional, and decoded: for tests.
#[cfg(test)]
pub(super) fn one(line: &str) -> Result<Sentence, BadSentence> {
    let mut f = super::Framer::new(true);
    let mut v: Vec<_> = f.push(format!("{line}\r\n").as_bytes()).collect();
    assert_eq!(v.len(), 1, "{line}");
    v.remove(0).and_then(parse_sentence)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_inf_and_exponents_are_not_nmea_numbers() {
        // Found by the fuzzer: Rust's f64 parser takes these, no receiver writes them.
        for alt in [
            "nan", "NaN", "inf", "-inf", "1e3", ".", "-", "+", "1.2.3", "0x10",
        ] {
            let line = format!("$GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,{alt},M,,,,");
            match one(&line) {
                Ok(Sentence {
                    body: Body::Gga(g), ..
                }) => assert!(
                    g.altitude.is_none_or(|a| a.is_finite()),
                    "{alt}: altitude {:?}",
                    g.altitude
                ),
                Ok(other) => panic!("{alt}: {other:?}"),
                Err(_) => {}
            }
        }
        for ok in ["-30.40", "+12", "7.", ".5", "0"] {
            let line = format!("$GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,{ok},M,,,,");
            assert!(one(&line).is_ok(), "{ok}");
        }
    }

    #[test]
    fn every_talker_and_kind() {
        let lines = [
            (
                "$GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,*7D",
                SentenceKind::Gga,
            ),
            (
                "$GPRMC,193221.00,A,2037.7279,N,08704.0848,W,00.1,201.8,231207,01,W,A*2D",
                SentenceKind::Rmc,
            ),
            (
                "$GPGSA,A,3,10,28,09,13,,,,,,,,,03.4,01.7,03.0*00",
                SentenceKind::Gsa,
            ),
            (
                "$GPGSV,3,1,12,28,14,150,41,09,15,254,41,10,43,192,47,13,06,081,36*7A",
                SentenceKind::Gsv,
            ),
            ("$GPZDA,193223.00,23,12,2007,00,00*69", SentenceKind::Zda),
        ];
        for (line, kind) in lines {
            let s = one(line).expect(line);
            assert_eq!(s.kind, kind);
            assert_eq!(s.talker_str(), "GP");
        }
        for talker in ["GN", "GL", "GA", "GB", "BD", "GQ", "QZ"] {
            let body = format!("{talker}GSA,A,3,10,28,09,13,,,,,,,,,03.4,01.7,03.0");
            let line = format!("${body}");
            let s = one(&line).expect(&line);
            assert_eq!(s.talker_str(), talker);
            let gga = format!(
                "${talker}GGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,"
            );
            assert_eq!(one(&gga).expect(&gga).kind, SentenceKind::Gga);
        }
    }

    #[test]
    fn reasons_for_rejection() {
        assert_eq!(
            one("$PGRME,15.0,M,45.0,M,25.0,M").err().map(|e| e.reason),
            Some(BadReason::Unsupported)
        );
        assert_eq!(
            one("$GPTXT,01,01,02,hello").err().map(|e| e.reason),
            Some(BadReason::Unsupported)
        );
        assert_eq!(
            one("!AIVDM,1,1,,A,13aEOK?P00PD2wVMdLDRhgvL289?,0")
                .err()
                .map(|e| e.reason),
            Some(BadReason::Unsupported)
        );
        assert_eq!(
            one("$GPGGA,19xx21.00,2037.72792,N,,W,1,04,1.7,-30.40,M")
                .err()
                .map(|e| e.reason),
            Some(BadReason::Field)
        );
        assert_eq!(
            one("$GPGSA,A,9,,,,,,,,,,,,,,,").err().map(|e| e.reason),
            Some(BadReason::Field)
        );
        assert_eq!(
            one("$GPGSV,1,2,00").err().map(|e| e.reason),
            Some(BadReason::Field)
        );
        for off_globe in [
            "$GPGGA,112257.00,6739501.00000,N,00908.43828,W,1,03,10.50,,M,,M,,",
            "$GPRMC,112257.00,A,4807.038,N,18130.000,E,0.1,1.0,230394,,,A",
            "$GPGLL,48nan,N,01131.000,E,112257.00,A,A",
        ] {
            assert_eq!(
                one(off_globe).err().map(|e| e.reason),
                Some(BadReason::Field),
                "{off_globe}"
            );
        }
        let long_gsv = format!("$GPGSV,3,1,12,28,14,150,41{}", ",09,15,254,41".repeat(7));
        assert_eq!(
            one(&long_gsv).err().map(|e| e.reason),
            Some(BadReason::Field)
        );
        assert_eq!(
            one("$G,1,2").err().map(|e| e.reason),
            Some(BadReason::Field)
        );
    }
}
