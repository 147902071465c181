//! The navigator must get the receiver's own time and date: measured on nine
//! shared gpsd regression logs from different receivers (`receiver_harness::LOGS`: 2 Hz and
//! 10 Hz receivers, a log of concatenated sessions whose time steps back 52 min, GGA-only
//! epochs that take their date from a ZDA or RMC once a second, positions that repeat).
//!
//! Each log is split into the receiver's epochs (a new epoch at each GGA/RMC/GLL/GNS whose
//! time differs from the current epoch's; `#` comment lines dropped), each with its UTC time of
//! day and, where an RMC/ZDA of the log gives one, its date (carried forward, +1 day at
//! midnight). The output rate matches the receiver's (`NAVGATE_OUTPUT_RATE_HZ`: 10 for rst39,
//! 2 for bt451 and hemi, else 1), so no epoch is decimated. Then:
//!
//! - `gpsd_sees_the_receivers_time_at_the_logs_own_rate`: each log in its own thread, with its
//!   own ptys and gpsd: `navgate run --gps <receiver pty> --nmea-out <navigator pty> --camera
//!   none`, this test carrying the navigator pty into a pty gpsd 3.22 reads. Each epoch is
//!   written into the receiver pty at `start + (epoch UTC − first UTC)`, the log's own rate;
//!   where the log's time steps backwards or jumps forward by more than 5 s (concatenated
//!   sessions, gaps) or is missing, one nominal interval after the previous epoch instead.
//!   Logs are cut to their first 100 epochs from the first timed one. Every gpsd TPV with a
//!   position must carry a receiver epoch's position (|Δ| ≤ 1e-6°, an epoch written in the
//!   3 s before the TPV; the nearest in time where positions repeat), that epoch's UTC within
//!   ±0.2 s and its date; a date moved by an exact multiple of 1024 GPS weeks counts as the
//!   receiver's (gpsd 3.22's rollover heuristic for dates older than its reference, see
//!   tests/real_receivers_disagreements.md), and an epoch with no date in the log has its
//!   time of day checked only. ≥ 99 % of the
//!   TPVs with a position must pass. Not counted: the gateway's designed repeat of its latest
//!   fix (up to `fix_timeout_ms`, 1.5 s) once the receiver has been silent for more than 1.2
//!   output periods (after the last epoch, or before an epoch cut short, which the gateway
//!   closes after 300 ms), which carries the fix's position at a later time. gpsd may report
//!   one cycle in two or three TPVs; each counts.
//! - `file_replay_keeps_every_epochs_time`: `navgate run --gps FILE --nmea-out OUT` over each
//!   whole log (replayed on the fake clock, no waiting); every output cycle with a receiver
//!   epoch's position must carry that epoch's time (the same 10 ms) and date, all of them but
//!   [`ALLOWED_FILE_EXCEPTIONS`] (held repeats apart, as above: the fake clock runs 3 s on
//!   after the log's end). The fake clock takes `bytes · 10 / baud` per line, so each log is
//!   replayed at the smallest standard `gps.baud` that brings its largest epoch in half its
//!   interval (115200 for rst39's 10 Hz; 9600 would deliver it at a third of its rate).
//!
//! - `the_file_check_tells_the_receivers_time_from_a_frozen_one`: the file check passes on
//!   cycles written here with each epoch's own time and date, and fails on the same cycles
//!   with a frozen clock and the system date (the check can pass and can fail).
//! - `reference_gpsd_on_the_receivers_own_sentences` (ignored): the live run without navgate,
//!   gpsd on the receivers' own sentences; 99.5 % pass, the rest is gpsd's own day advance
//!   where bt451's time steps back.
//!
//! Per-log figures are printed, with the first failures (gpsd's or our time and the epoch's);
//! each run's output and logs are kept under the target's temp dir (`receiver_time/`).
//! `RECEIVER_TIME_LOGS=hemi.log,bt451.log` runs only the logs named.

mod daemon_harness;
mod gpsd_harness;
mod receiver_harness;

use gpsd_harness::have_program;
use receiver_harness::check::{self, Tally};
use receiver_harness::live::{self, LiveRun};
use receiver_harness::{in_parallel, load_all, logs_dir};
use std::path::Path;
use std::time::Instant;

/// Output cycles of the file replay allowed not to carry their epoch's time and date (a design
/// that holds a suspect epoch back would list and justify them here): none.
const ALLOWED_FILE_EXCEPTIONS: usize = 0;
/// Share of gpsd's TPVs with a position that must carry the receiver's position, time, date.
const MIN_LIVE_SHARE: f64 = 0.99;

/// Saves a run's files under `CARGO_TARGET_TMPDIR/receiver_time/<log>/` for a look later.
fn keep(name: &str, files: &[(&str, &str)]) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("receiver_time")
        .join(name);
    let _ = std::fs::create_dir_all(&dir);
    for (file, text) in files {
        let _ = std::fs::write(dir.join(file), text);
    }
}

fn print_row(name: &str, t: &Tally, extra: &str) {
    println!("{name:<34} {}  {extra}", t.row());
    for f in &t.failures {
        println!("    {f}");
    }
}

/// Whether gpsd is there (under `CI=true` it must be).
fn have_gpsd() -> bool {
    if have_program("gpsd", "-V") {
        return true;
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("gpsd not installed (CI: tests/run-all.sh installs gpsd and gpsd-clients)");
    }
    println!("SKIPPED: gpsd not installed (apt-get install -y gpsd gpsd-clients)");
    false
}

/// Checks and prints the live runs (kept under `tag`), asserts that gpsd reported positions
/// for every log, and returns the total.
fn live_report(tag: &str, runs: &[LiveRun], wall: Instant) -> Tally {
    println!("{tag}, through gpsd: items = TPVs with a position");
    println!("{:<34} {}  fed/rate", "log", Tally::HEADER);
    let mut total = Tally::default();
    for run in runs {
        let t = check::live(run);
        let cycles = check::out_cycles(&run.ours);
        let positioned = cycles.iter().filter(|c| c.pos.is_some()).count();
        let extra = format!(
            "{} epochs at {} Hz, {positioned} of our cycles with a position, {} TPVs",
            run.fed.len(),
            run.rate_hz,
            run.tpvs.len()
        );
        print_row(&run.name, &t, &extra);
        let tpvs: Vec<&str> = run.tpvs.iter().map(|t| t.raw.as_str()).collect();
        keep(
            &format!("{tag}-{}", run.name),
            &[
                ("tpv.json", &tpvs.join("\n")),
                ("output.nmea", &run.ours),
                ("navgate.log", &run.daemon_log),
                ("gpsd.log", &run.gpsd_log),
                ("summary.json", &run.summary.to_string()),
            ],
        );
        assert!(
            t.items > 0,
            "{}: gpsd reported no TPV with a position ({:?}); gpsd: {}",
            run.name,
            run.classes,
            run.gpsd_log
        );
        total.add(&t);
    }
    println!(
        "TOTAL: {} TPVs with a position, {} with a receiver epoch's position, {} its time, {} its \
         date ({} by gpsd's 1024-week rollover, {} from epochs without a date); {} ({:.2} %) \
         carry the receiver's position, time and date; {} more repeat a held fix while the \
         receiver was silent; {} of {} epochs with a position reported; wall time {:.1} s",
        total.items,
        total.matched,
        total.time_ok,
        total.date_ok,
        total.rollover,
        total.no_date,
        total.ok,
        100.0 * total.share_ok(),
        total.held,
        total.epochs_matched,
        total.epochs_with_position,
        wall.elapsed().as_secs_f64()
    );
    total
}

fn assert_share(total: &Tally) {
    assert!(
        total.share_ok() >= MIN_LIVE_SHARE,
        "{:.2} % of gpsd's TPVs with a position carry the receiver's position, time and date \
         (< {:.0} %): {} not the position of an epoch, {} wrong time, {} wrong date",
        100.0 * total.share_ok(),
        100.0 * MIN_LIVE_SHARE,
        total.items - total.matched,
        total.matched - total.time_ok,
        total.matched - total.date_ok
    );
}

#[test]
fn gpsd_sees_the_receivers_time_at_the_logs_own_rate() {
    if !have_gpsd() {
        return;
    }
    let Some(dir) = logs_dir() else { return };
    let wall = Instant::now();
    let runs: Vec<LiveRun> = in_parallel(load_all(&dir), |log| live::run(&log));
    assert_share(&live_report("live", &runs, wall));
}

/// The reference for the test above: the same logs at the same rate straight into gpsd, no
/// navgate, so gpsd sees the receiver's own sentences. Shows what gpsd itself makes of each
/// receiver's time (its day advance when bt451's time steps back, say) and that the checks
/// can pass; ignored as it adds a minute and a half and tests gpsd, not us. TPVs without a
/// time are left out: gpsd withholds the time until it has a date, so a GGA-first receiver's
/// first epoch has none (we always send an RMC with the date).
#[test]
#[ignore = "the reference: gpsd on the receivers' own sentences (1.5 min)"]
fn reference_gpsd_on_the_receivers_own_sentences() {
    if !have_gpsd() {
        return;
    }
    let Some(dir) = logs_dir() else { return };
    let wall = Instant::now();
    let mut runs: Vec<LiveRun> = in_parallel(load_all(&dir), |log| live::run_direct(&log));
    for run in &mut runs {
        let before = run.tpvs.len();
        run.tpvs.retain(|t| t.t_ms.is_some());
        println!(
            "{}: {} TPVs without a time left out",
            run.name,
            before - run.tpvs.len()
        );
    }
    assert_share(&live_report("direct", &runs, wall));
}

#[test]
fn file_replay_keeps_every_epochs_time() {
    let Some(dir) = logs_dir() else { return };
    let wall = Instant::now();
    let results = in_parallel(load_all(&dir), |log| {
        let out = live::file_replay(&log);
        let t = check::file(&log, &out);
        (log, out, t)
    });
    println!("file replay: items = our cycles with a position");
    println!("{:<34} {}  rate/baud", "log", Tally::HEADER);
    let mut total = Tally::default();
    for (log, out, t) in &results {
        let extra = format!(
            "{} epochs, {} Hz, {} baud",
            log.epochs.len(),
            log.rate_hz,
            log.baud
        );
        print_row(&log.name, t, &extra);
        keep(&format!("file-{}", log.name), &[("output.nmea", out)]);
        assert!(t.items > 0, "{}: no output cycle with a position", log.name);
        total.add(t);
    }
    println!(
        "TOTAL: {} cycles with a position, {} with a receiver epoch's position, {} its time, {} \
         its date ({} from epochs without a date); {} carry all three, {} do not ({} allowed); \
         {} more repeat a held fix at the log's end or a silence; {} of {} epochs with a \
         position carried; wall time {:.1} s",
        total.items,
        total.matched,
        total.time_ok,
        total.date_ok,
        total.no_date,
        total.ok,
        total.failed(),
        ALLOWED_FILE_EXCEPTIONS,
        total.held,
        total.epochs_matched,
        total.epochs_with_position,
        wall.elapsed().as_secs_f64()
    );
    assert!(
        // Failures beyond the allowed ones (`<=` reads as always false to clippy while 0).
        total.failed().saturating_sub(ALLOWED_FILE_EXCEPTIONS) == 0,
        "{} of {} output cycles with a position do not carry their receiver epoch's time and \
         date ({} allowed): {} not the position of an epoch, {} wrong time, {} wrong date",
        total.failed(),
        total.items,
        ALLOWED_FILE_EXCEPTIONS,
        total.items - total.matched,
        total.matched - total.time_ok,
        total.matched - total.date_ok
    );
}

/// `$…*hh` around `body`.
fn with_checksum(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}\r\n")
}

/// An RMC + GGA cycle at `tod` (ms of the day) on `date`, at `pos`.
fn cycle(tod: i64, date: chrono::NaiveDate, pos: (f64, f64)) -> String {
    let hms = format!(
        "{:02}{:02}{:05.2}",
        tod / 3_600_000,
        tod / 60_000 % 60,
        (tod % 60_000) as f64 / 1e3
    );
    let dm = |deg: f64, w: usize| {
        let d = deg.abs().trunc();
        format!("{:0w$}{:08.5}", d as u32, (deg.abs() - d) * 60.0)
    };
    let (lat, ns) = (dm(pos.0, 2), if pos.0 < 0.0 { "S" } else { "N" });
    let (lon, ew) = (dm(pos.1, 3), if pos.1 < 0.0 { "W" } else { "E" });
    let ddmmyy = date.format("%d%m%y");
    with_checksum(&format!(
        "GPRMC,{hms},A,{lat},{ns},{lon},{ew},,,{ddmmyy},,,A"
    )) + &with_checksum(&format!(
        "GPGGA,{hms},{lat},{ns},{lon},{ew},1,08,1.0,1.0,M,,M,,"
    ))
}

/// The file check on outputs written here, so it is known to pass on the receiver's own
/// times and to fail on the bug the issue describes: for every log, a cycle per epoch with a
/// position carrying its time and date passes; the same cycles with the time frozen at the
/// first epoch's + 10 ms per cycle and the system date fail nearly all (all but the first
/// cycle, whose time is right, and any whose epoch has no date).
#[test]
fn the_file_check_tells_the_receivers_time_from_a_frozen_one() {
    let Some(dir) = logs_dir() else { return };
    let today = chrono::Utc::now().date_naive();
    for log in load_all(&dir) {
        let fixes: Vec<(i64, Option<chrono::NaiveDate>, (f64, f64))> = log
            .epochs
            .iter()
            .filter_map(|e| Some((e.tod_ms?, e.date, *e.positions.first()?)))
            .collect();
        let right: String = fixes
            .iter()
            .map(|(t, d, p)| cycle(*t, d.unwrap_or(today), *p))
            .collect();
        let t = check::file(&log, &right);
        assert!(
            t.items == fixes.len() && t.failed() == 0 && t.held == 0,
            "{}: the receiver's own times: {} {:?}",
            log.name,
            t.row(),
            t.failures
        );
        let first = fixes[0].0;
        let frozen: String = (0..)
            .zip(&fixes)
            .map(|(k, (_, _, p))| cycle(first + 10 * k, today, *p))
            .collect();
        let t = check::file(&log, &frozen);
        assert!(
            t.failed() + 1 + t.no_date >= t.items && t.items == fixes.len(),
            "{}: a frozen clock: {} {:?}",
            log.name,
            t.row(),
            t.failures
        );
    }
}
