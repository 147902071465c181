//! Arbitrary bytes → decoder (in two partial reads) → accumulator → emitter → decoder again.
//!
//! Invariants, not just "no panic":
//! - the split point does not change anything (same counts, lines and fixes as one read);
//! - every framed line is counted exactly once, as ok or as one bad reason;
//! - every accepted line is `$…*hh` / `!…*hh`, printable ASCII, with a correct checksum;
//! - a valid fix has a position;
//! - every sentence the emitter writes for a fix is accepted by our own decoder, and the GGA it
//!   writes decodes back to the same position (to the 10⁻⁵ minute it is printed with).
#![no_main]

use libfuzzer_sys::fuzz_target;
use navgate::nmea::{
    BadSentence, Body, Decoder, EmitConfig, FixAccumulator, FixKind, GpsFix, NmeaStats,
    NmeaVersion, OutputFix, OutputSigma, Sentence, SentenceSet, Talker,
};
use navgate::time::Timestamp;

struct Outcome {
    stats: NmeaStats,
    lines: Vec<Result<String, BadSentence>>,
    fixes: Vec<GpsFix>,
}

fn decode(parts: &[&[u8]], allow_missing: bool) -> Outcome {
    let mut dec = Decoder::new(allow_missing);
    let mut acc = FixAccumulator::new();
    let mut lines = Vec::new();
    let mut fixes = Vec::new();
    let mut on = |r: Result<Sentence, BadSentence>| {
        let t = Timestamp::from_ms(lines.len() as i64);
        match r {
            Ok(s) => {
                acc.push(&s, t, &mut fixes);
                lines.push(Ok(s.raw.text.clone()));
            }
            Err(b) => lines.push(Err(b)),
        }
    };
    for p in parts {
        dec.push(p, &mut on);
    }
    dec.finish(&mut on);
    fixes.extend(acc.flush());
    Outcome {
        stats: dec.stats,
        lines,
        fixes,
    }
}

fn check_line(text: &str) {
    let b = text.as_bytes();
    assert!(b.len() >= 6, "{text:?}");
    assert!(b[0] == b'$' || b[0] == b'!', "{text:?}");
    assert!(b.iter().all(|c| (0x20..=0x7e).contains(c)), "{text:?}");
    let star = b.len() - 3;
    assert_eq!(b[star], b'*', "{text:?}");
    let sum = b[1..star].iter().fold(0u8, |a, c| a ^ c);
    assert_eq!(
        text.get(star + 1..),
        Some(format!("{sum:02X}").as_str()),
        "{text:?}"
    );
}

/// The fix as the gateway would emit it: a valid fix as `kind` (chosen by the input), else none.
fn output_fix(f: &GpsFix, kind: FixKind) -> OutputFix {
    let kind = if f.valid { kind } else { FixKind::None };
    let sigma = f.sigma.map(|s| OutputSigma {
        lat_m: s.lat_m,
        lon_m: s.lon_m,
        alt_m: s.alt_m,
    });
    OutputFix::from_gps_fix(f, f.utc(), kind, sigma)
}

/// Emits `f`, decodes the sentences back and checks them.
fn round_trip(f: &GpsFix, kind: FixKind, cfg: &EmitConfig) {
    let of = output_fix(f, kind);
    let mut out = Vec::new();
    cfg.emit_cycle(&of, &f.passthrough, &mut out);
    let mut dec = Decoder::new(false);
    for s in &out {
        let mut got = Vec::new();
        dec.push(s.as_bytes(), |r| got.push(r));
        assert_eq!(got.len(), 1, "one line per emitted string: {s:?}");
        let back = match got.pop() {
            Some(Ok(back)) => back,
            other => panic!("emitted sentence rejected by our decoder: {s:?}: {other:?} ({f:?})"),
        };
        if let (Body::Gga(g), true) = (&back.body, of.kind != FixKind::None) {
            // 10⁻⁵ minute, and the crate's own float rounding.
            let tol = 0.5e-5 / 60.0 + 1e-9 * of.lat_deg.abs().max(of.lon_deg.abs()).max(1.0);
            let lat = g.latitude.unwrap_or(f64::NAN);
            let lon = g.longitude.unwrap_or(f64::NAN);
            assert!(
                (lat - of.lat_deg).abs() <= tol,
                "{s:?}: lat {lat} vs {}",
                of.lat_deg
            );
            assert!(
                (lon - of.lon_deg).abs() <= tol,
                "{s:?}: lon {lon} vs {}",
                of.lon_deg
            );
        }
    }
    assert_eq!(dec.stats.ok as usize, out.len());
}

fuzz_target!(|data: &[u8]| {
    let Some((&ctl, input)) = data.split_first() else {
        return;
    };
    let cut = usize::from(ctl) * input.len() / 256;
    let allow_missing = ctl & 1 == 1;
    let (a, b) = input.split_at(cut);
    let split = decode(&[a, b], allow_missing);
    let whole = decode(&[input], allow_missing);

    let s = split.stats;
    assert_eq!(s, whole.stats, "split at {cut}");
    assert_eq!(split.lines, whole.lines, "split at {cut}");
    assert_eq!(split.fixes, whole.fixes, "split at {cut}");
    assert_eq!(s.sentences, s.ok + s.bad());
    assert_eq!(s.sentences as usize, split.lines.len());
    for l in split.lines.iter().flatten() {
        check_line(l);
    }

    let cfg = EmitConfig {
        talker: if ctl & 2 == 0 { Talker::GP } else { Talker::GN },
        version: if ctl & 4 == 0 {
            NmeaVersion::V23
        } else {
            NmeaVersion::V41
        },
        sentences: SentenceSet {
            gga: true,
            rmc: true,
            vtg: true,
            gsa: true,
            gst: true,
            gll: true,
            zda: true,
            gsv: true,
        },
        compat_estimated: ctl & 8 == 0,
    };
    let kind = [
        FixKind::Gps,
        FixKind::Fused,
        FixKind::Estimated,
        FixKind::Gps,
    ][usize::from(ctl >> 6)];
    for f in &split.fixes {
        if f.valid {
            assert!(f.lat_deg.is_some() && f.lon_deg.is_some(), "{f:?}");
        }
        round_trip(f, kind, &cfg);
    }
});
