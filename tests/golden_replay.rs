//! gpsd-style golden replay: each `tests/data/*.nmea` goes through the gateway core on the
//! 9600-baud fake clock; the input lines interleaved with what we emitted are compared with the
//! reviewed `tests/data/*.chk`. `BLESS=1` rewrites the `.chk` files for review.

use navgate::config::Config;
use navgate::gateway::{replay, GatewayCore, ReplayEvent};
use navgate::time::Timestamp;
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// The transcript of one replay: `< input`, then `@ t kind` and `> sentence` per cycle.
fn transcript(bytes: &[u8]) -> String {
    let cfg = Config::default_config().expect("default config");
    let date_hint = chrono::NaiveDate::from_ymd_opt(2000, 1, 1);
    let mut core = GatewayCore::new(cfg.gateway(), date_hint);
    let mut out = String::new();
    replay(
        &mut core,
        Timestamp::from_ns(0),
        bytes,
        9600,
        3_000_000_000,
        |ev| match ev {
            ReplayEvent::Input(_, line) => {
                let text = String::from_utf8_lossy(line);
                let _ = writeln!(
                    out,
                    "< {}",
                    text.trim_end_matches(['\r', '\n']).escape_debug()
                );
            }
            ReplayEvent::Cycle(c) => {
                let _ = writeln!(out, "@ {:.3} {:?}", c.t.as_secs_f64(), c.fix.kind);
                for s in &c.sentences {
                    let _ = writeln!(out, "> {}", s.trim_end());
                }
            }
        },
    );
    let s = core.stats();
    let g = core.gateway_stats();
    let _ = writeln!(
        out,
        "# sentences {} ok {} framing {} checksum {} field {} unsupported {} epochs {} cycles {} gps {} estimated {} none {}",
        s.sentences, s.ok, s.framing, s.checksum, s.field, s.unsupported, s.fixes, g.cycles, g.gps, g.estimated, g.none
    );
    out
}

#[test]
fn golden_replays_match_reviewed_chk_files() {
    let bless = std::env::var_os("BLESS").is_some();
    let mut logs: Vec<PathBuf> = std::fs::read_dir(data_dir())
        .expect("tests/data")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "nmea"))
        .collect();
    logs.sort();
    assert!(logs.len() >= 5, "golden logs missing: {logs:?}");
    let mut failures = Vec::new();
    for log in &logs {
        let bytes = std::fs::read(log).expect("read log");
        let got = transcript(&bytes);
        // Deterministic: a second run gives the same transcript.
        assert_eq!(
            got,
            transcript(&bytes),
            "{} replay is not deterministic",
            log.display()
        );
        let chk = log.with_extension("chk");
        if bless {
            std::fs::write(&chk, &got).expect("write chk");
            println!("blessed {}", chk.display());
            continue;
        }
        match std::fs::read_to_string(&chk) {
            Ok(want) if want == got => println!("ok {}", log.display()),
            Ok(want) => {
                let line = want
                    .lines()
                    .zip(got.lines())
                    .position(|(a, b)| a != b)
                    .unwrap_or(0);
                failures.push(format!(
                    "{}: differs from {} at line {}:\n  want {:?}\n  got  {:?}",
                    log.display(),
                    chk.display(),
                    line + 1,
                    want.lines().nth(line),
                    got.lines().nth(line)
                ));
            }
            Err(e) => failures.push(format!(
                "{}: {e} (run with BLESS=1 and review)",
                chk.display()
            )),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn transcripts_show_valid_fixes_and_advancing_time() {
    let bytes = std::fs::read(data_dir().join("bt451.nmea")).expect("bt451");
    let t = transcript(&bytes);
    assert!(
        t.lines().any(|l| l.starts_with("@ ") && l.ends_with("Gps")),
        "no gps cycle"
    );
    let times: Vec<String> = t
        .lines()
        .filter_map(|l| l.strip_prefix("> $GPGGA,"))
        .filter_map(|l| l.split(',').next().map(str::to_string))
        .filter(|s| !s.is_empty())
        .collect();
    assert!(times.len() > 10);
    // The log is sessions concatenated: its time steps back once (15:25:08 → 14:33:06). The
    // output follows the receiver's time, so it goes back exactly there and advances elsewhere.
    let input: Vec<String> = t
        .lines()
        .filter_map(|l| l.strip_prefix("< $GPGGA,"))
        .filter_map(|l| l.split(',').next().map(str::to_string))
        .filter(|s| !s.is_empty())
        .collect();
    let back = |v: &[String]| v.windows(2).filter(|w| w[1] <= w[0]).count();
    assert_eq!(back(&input), 1, "{input:?}");
    assert_eq!(
        back(&times),
        1,
        "GGA time must advance but where the receiver's went back: {times:?}"
    );
    assert!(times.contains(&"143306.00".to_string()), "{times:?}");
}
