//! The decoder against 63 real receiver captures (gpsd's regression logs, BSD-2, in
//! `../shared/data/nmea_gpsd`): it survives every log in any chunking and under corruption, and
//! the positions and times it reports agree with what gpsd decoded from the same sentences.
//! Reviewed disagreements are listed in `tests/real_receivers_disagreements.md`.

#[path = "real_receivers/gpsd.rs"]
mod gpsd;

use navgate::nmea::{BadReason, Decoder, FixAccumulator, GpsFix, NmeaStats};
use navgate::time::Timestamp;
use std::path::{Path, PathBuf};

/// `../shared/data/nmea_gpsd` beside the checkout, or `None` after printing why the test skips.
fn data_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/nmea_gpsd");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("SKIPPED: {} not present", dir.display());
        None
    }
}

/// Files in `dir` ending in `ext`, sorted by name.
fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("readable data dir")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.to_string_lossy().ends_with(ext))
        .collect();
    v.sort();
    v
}

fn name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Deterministic splitmix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// What decoding a byte stream produced: counters, rejected-line reasons and fixes.
#[derive(Debug, PartialEq)]
struct Run {
    stats: NmeaStats,
    bad_details: Vec<(BadReason, &'static str, String)>,
    fixes: Vec<GpsFix>,
}

/// Decodes `bytes` fed in the chunks `chunk` chooses (its argument: bytes left). Sentence `i`
/// is stamped `i` ms, so the result does not depend on the chunking.
fn run(bytes: &[u8], allow_missing: bool, mut chunk: impl FnMut(usize) -> usize) -> Run {
    let mut dec = Decoder::new(allow_missing);
    let mut acc = FixAccumulator::new();
    let mut fixes = Vec::new();
    let mut bad_details = Vec::new();
    let mut n = 0i64;
    let mut on = |r: Result<_, navgate::nmea::BadSentence>| {
        n += 1;
        match r {
            Ok(s) => acc.push(&s, Timestamp::from_ms(n), &mut fixes),
            Err(b) => bad_details.push((b.reason, b.detail, b.text)),
        }
    };
    let mut rest = bytes;
    while !rest.is_empty() {
        let k = chunk(rest.len()).clamp(1, rest.len());
        let (now, later) = rest.split_at(k);
        dec.push(now, &mut on);
        rest = later;
    }
    dec.finish(&mut on);
    fixes.extend(acc.flush());
    let mut stats = dec.stats;
    stats.fixes = fixes.len() as u64;
    Run {
        stats,
        bad_details,
        fixes,
    }
}

fn corrupt(bytes: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut v = bytes.to_vec();
    match rng.below(4) {
        0 => {
            for _ in 0..1 + rng.below(16) {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
        }
        1 => v.truncate(rng.below(v.len())),
        2 => {
            let at = rng.below(v.len());
            let junk: Vec<u8> = (0..1 + rng.below(64)).map(|_| rng.next() as u8).collect();
            v.splice(at..at, junk);
        }
        _ => {
            // Drop a random span (a lost serial buffer).
            let a = rng.below(v.len());
            let b = (a + rng.below(200)).min(v.len());
            v.drain(a..b);
        }
    }
    v
}

#[test]
fn every_log_parses_without_panic() {
    let Some(dir) = data_dir() else { return };
    let logs = files(&dir.join("logs"), ".log");
    assert_eq!(logs.len(), 63, "the 63 gpsd captures");
    let mut rng = Rng(0x006e_6176_6761_7465);
    let mut total = NmeaStats::default();
    println!(
        "{:<36} {:>6} {:>6} {:>5} {:>5} {:>5} {:>5} {:>6}",
        "file", "lines", "ok", "frame", "cksum", "field", "unsup", "fixes"
    );
    for (i, path) in logs.iter().enumerate() {
        let bytes = std::fs::read(path).expect("readable log");
        let whole = run(&bytes, true, |n| n);
        for _ in 0..4 {
            let cap = 1 + rng.below(300);
            let mut r = Rng(rng.next());
            let chunked = run(&bytes, true, |_| 1 + r.below(cap));
            assert_eq!(chunked, whole, "{}: chunks of 1..={cap}", name(path));
        }
        if i % 8 == 0 {
            assert_eq!(run(&bytes, true, |_| 1), whole, "{}: bytewise", name(path));
        }
        let s = whole.stats;
        assert_eq!(s.sentences, s.ok + s.bad(), "{}", name(path));
        assert!(s.ok > 0, "{}: no sentence decoded", name(path));
        println!(
            "{:<36} {:>6} {:>6} {:>5} {:>5} {:>5} {:>5} {:>6}",
            name(path),
            s.sentences,
            s.ok,
            s.framing,
            s.checksum,
            s.field,
            s.unsupported,
            s.fixes
        );
        for (reason, detail, text) in whole.bad_details.iter().filter(|(r, _, _)| {
            matches!(
                r,
                BadReason::Field | BadReason::Checksum | BadReason::Framing
            )
        }) {
            println!("    {}: {detail}: {text}", reason.as_str());
        }
        total.add(&s);
        for k in 0..24 {
            let bad = corrupt(&bytes, &mut rng);
            let cap = 1 + rng.below(64);
            let mut r = Rng(rng.next());
            let got = run(&bad, k % 2 == 0, |_| 1 + r.below(cap));
            let s = got.stats;
            assert_eq!(
                s.sentences,
                s.ok + s.bad(),
                "{}: corrupted #{k}",
                name(path)
            );
            assert_eq!(s.sentences as usize, got.bad_details.len() + s.ok as usize);
            let whole = run(&bad, k % 2 == 0, |n| n);
            assert_eq!(got, whole, "{}: corrupted #{k}, chunked", name(path));
            for f in got.fixes.iter().filter(|f| f.valid) {
                let (lat, lon) = (f.lat_deg.unwrap_or(f64::NAN), f.lon_deg.unwrap_or(f64::NAN));
                assert!(
                    lat.abs() <= 90.0 && lon.abs() <= 180.0,
                    "{}: {f:?}",
                    name(path)
                );
            }
        }
    }
    println!(
        "{:<36} {:>6} {:>6} {:>5} {:>5} {:>5} {:>5} {:>6}",
        "TOTAL",
        total.sentences,
        total.ok,
        total.framing,
        total.checksum,
        total.field,
        total.unsupported,
        total.fixes
    );
    assert_eq!(total.sentences, total.ok + total.bad());
}

/// Replays every `.chk` and compares each TPV with a position against our state after the
/// same sentence. Every disagreement must be reviewed (listed with its reason, by file and
/// category, in `tests/real_receivers_disagreements.md`); ≥ 99 % of TPVs must agree exactly or
/// differ only by gpsd's 1024-week rollover of a date the capture's header proves it wrong.
#[test]
fn fixes_agree_with_gpsd() {
    let Some(dir) = data_dir() else { return };
    let chks = files(&dir.join("expected_gpsd_json"), ".chk");
    assert!(chks.len() >= 60, "the gpsd expected outputs");
    let reviewed = gpsd::reviewed(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/real_receivers_disagreements.md"),
    );
    let mut total = gpsd::Tally::default();
    let mut regressions = Vec::new();
    let mut stale = Vec::new();
    let mut files_with_tpvs = 0;
    println!(
        "{:<36} {:>5} {:>6} {:>8} {:>5} {:>8} {:>8}",
        "file", "TPVs", "agree", "position", "time", "rollover", "reviewed"
    );
    for path in &chks {
        let text = std::fs::read(path).expect("readable .chk");
        let file = name(path).trim_end_matches(".chk").to_string();
        let log = std::fs::read(dir.join("logs").join(&file)).expect("the .chk's log");
        let captured = gpsd::header_date(&String::from_utf8_lossy(&log));
        let t = gpsd::compare(&file, &String::from_utf8_lossy(&text), captured);
        let mut allowed_total = 0;
        for cat in gpsd::Category::ALL {
            let (got, allowed) = (
                gpsd::Category::of(&t, cat),
                reviewed.get(&(file.clone(), cat)).copied().unwrap_or(0),
            );
            allowed_total += allowed;
            if got > allowed {
                regressions.push(format!(
                    "{file}: {got} {}, {allowed} reviewed",
                    cat.as_str()
                ));
            } else if got < allowed {
                stale.push(format!(
                    "{file}: {got} {}, {allowed} reviewed",
                    cat.as_str()
                ));
            }
        }
        if t.tpvs == 0 {
            continue;
        }
        files_with_tpvs += 1;
        println!(
            "{:<36} {:>5} {:>6} {:>8} {:>5} {:>8} {:>8}",
            file, t.tpvs, t.agree, t.position, t.time, t.rollover, allowed_total
        );
        for d in &t.details {
            println!("    {d}");
        }
        total.add(&t);
    }
    let pct = |n: u64| 100.0 * n as f64 / total.tpvs.max(1) as f64;
    let strict = pct(total.agree);
    let modulo_rollover = pct(total.agree + total.rollover);
    // The one line to quote (the disagreements doc carries these figures).
    println!(
        "TOTAL: {} TPVs with position in {files_with_tpvs} files: {} agree exactly \
         ({strict:.2} %); {} more differ only by gpsd's 1024-week rollover \
         ({modulo_rollover:.2} % agree modulo the rollover); {} position, {} time disagreements",
        total.tpvs, total.agree, total.rollover, total.position, total.time
    );
    println!("rollover files: {}", total.rollover_files.join(", "));
    if !stale.is_empty() {
        println!(
            "note: fewer disagreements than reviewed (update the list):\n{}",
            stale.join("\n")
        );
    }
    assert!(total.tpvs > 1000, "TPVs with position: {}", total.tpvs);
    assert!(
        regressions.is_empty(),
        "more disagreements than reviewed in tests/real_receivers_disagreements.md:\n{}",
        regressions.join("\n")
    );
    assert!(
        modulo_rollover >= 99.0,
        "agreement {modulo_rollover:.2} % < 99 % (exact {strict:.2} %)"
    );
}
