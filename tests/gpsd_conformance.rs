//! gpsd conformance: our emitter's cycles, written into a pty that a real gpsd (3.22) reads,
//! must come back from gpsd's JSON as the TPVs we meant: same position (within the 10⁻⁵-minute
//! rounding), speed, track, fix mode and dead-reckoning status, one TPV per cycle, none dropped.
//!
//! One gpsd per configuration (talker × NMEA version × sentence set, plus a 5 Hz variant), each
//! on its own pty, loopback port and control socket, killed on drop. The client is a plain
//! `TcpStream` sending `?WATCH={"enable":true,"json":true}` (what `gpspipe -w` does).
//!
//! What gpsd 3.22 needs: nothing about timing (the result is the same at 0 ms between cycles;
//! we pace 5 ms). Its NMEA driver reports a TPV when a sentence it has learned as the "cycle
//! ender" arrives: the last sentence with a latched time before the time changes (GGA, RMC with
//! status A/D, GLL, GNS; not GST, ZDA or RMC with status V). Before the first time change it
//! reports after every sentence, hence the [`LEAD_IN`] cycles. Learned enders are never
//! forgotten, so a cycle whose last timed sentence differs (a `none` cycle ends its timed
//! sentences at GGA, RMC V does not latch) makes gpsd report twice per cycle from then on.

mod gpsd_harness;

use chrono::{Duration as ChronoDuration, NaiveDate, NaiveDateTime};
use gpsd_harness::*;
use navgate::nmea::{
    EmitConfig, FixKind, NmeaVersion, OutputFix, OutputSigma, SentenceSet, Talker,
};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::process::Command;
use std::thread;
use std::time::{Duration, Instant};

/// Cycles of each kind per configuration (at least).
const PER_KIND: usize = 100;
/// Uncounted `gps` cycles first: gpsd learns where a cycle ends from the first time change.
const LEAD_IN: usize = 2;
/// Pause between two cycles written into the pty (gpsd does not need any; see above).
const PACE: Duration = Duration::from_millis(5);
/// The whole test, gpsd start-ups included, must end well before this.
const BUDGET: Duration = Duration::from_secs(170);
/// Position tolerance, degrees: 10⁻⁵ minute rounds to ≤ 8.4·10⁻⁸°.
const TOL_DEG: f64 = 1e-7;
const TOL_SPEED: f64 = 0.01;
const TOL_TRACK: f64 = 0.01;

// ---------- fixes ----------

/// What a cycle reports; `EstimatedCompat` is `estimated` emitted with `compat_estimated`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Case {
    Gps,
    Dgps,
    Fused,
    Estimated,
    EstimatedCompat,
    None,
}

impl Case {
    const ALL: [Case; 6] = [
        Case::Gps,
        Case::Dgps,
        Case::Fused,
        Case::Estimated,
        Case::EstimatedCompat,
        Case::None,
    ];

    fn name(self) -> &'static str {
        match self {
            Case::Gps => "gps",
            Case::Dgps => "gps+dgps",
            Case::Fused => "fused",
            Case::Estimated => "estimated",
            Case::EstimatedCompat => "est.compat",
            Case::None => "none",
        }
    }

    fn kind(self) -> FixKind {
        match self {
            Case::Gps | Case::Dgps => FixKind::Gps,
            Case::Fused => FixKind::Fused,
            Case::Estimated | Case::EstimatedCompat => FixKind::Estimated,
            Case::None => FixKind::None,
        }
    }
}

/// splitmix64: deterministic, seedable.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Cases in runs of 1-12 cycles, in random order, until each case has `PER_KIND` cycles.
fn schedule(rng: &mut Rng) -> Vec<Case> {
    let mut count: HashMap<Case, usize> = HashMap::new();
    let mut out = Vec::new();
    loop {
        let open: Vec<Case> = Case::ALL
            .into_iter()
            .filter(|c| count.get(c).copied().unwrap_or(0) < PER_KIND)
            .collect();
        if open.is_empty() {
            return out;
        }
        let c = open[rng.below(open.len())];
        let n = 1 + rng.below(12);
        out.extend(std::iter::repeat_n(c, n));
        *count.entry(c).or_default() += n;
    }
}

/// A vehicle at 5-20 m/s, turning, on a sphere; lon wraps at ±180°.
struct Track {
    lat: f64,
    lon: f64,
    speed: f64,
    course: f64,
    phase: f64,
    k: u64,
}

impl Track {
    fn step(&mut self, dt: f64, rng: &mut Rng) {
        const R: f64 = 6_371_000.0;
        self.k += 1;
        let turn = 12.0 * (self.k as f64 * dt * 0.021).sin() + rng.range(-4.0, 4.0); // deg/s
        self.course = (self.course + turn * dt).rem_euclid(360.0);
        // Speed wanders over 5-20 m/s (about a 60 s period at 1 Hz) with some jitter.
        let t = self.k as f64 * dt;
        let target = 12.5 + 7.0 * (t * 0.105 + self.phase).sin();
        self.speed = (target + rng.range(-0.3, 0.3)).clamp(5.0, 20.0);
        let d = self.speed * dt;
        let c = self.course.to_radians();
        self.lat += (d * c.cos() / R).to_degrees();
        self.lon += (d * c.sin() / (R * self.lat.to_radians().cos())).to_degrees();
        if self.lon >= 180.0 {
            self.lon -= 360.0;
        } else if self.lon < -180.0 {
            self.lon += 360.0;
        }
    }
}

/// One cycle as sent.
struct Sent {
    case: Case,
    fix: OutputFix,
    t_ms: i64,
    text: String,
    /// Lead-out cycles are sent only so the last counted one is followed by more data.
    counted: bool,
}

// ---------- configurations ----------

struct Conf {
    name: String,
    talker: Talker,
    version: NmeaVersion,
    navit: bool,
    rate_hz: u32,
    start: (f64, f64),
    start_utc: NaiveDateTime,
}

impl Conf {
    fn emit(&self, compat: bool) -> EmitConfig {
        let sentences = if self.navit {
            SentenceSet {
                gga: true,
                rmc: true,
                vtg: true,
                zda: true,
                ..Default::default()
            }
        } else {
            SentenceSet {
                gga: true,
                gsa: true,
                rmc: true,
                vtg: true,
                gst: true,
                ..Default::default()
            }
        };
        EmitConfig {
            talker: self.talker,
            version: self.version,
            sentences,
            compat_estimated: compat,
        }
    }
}

fn utc(y: i32, m: u32, d: u32, h: u32, mi: u32, s: u32) -> NaiveDateTime {
    NaiveDate::from_ymd_opt(y, m, d)
        .and_then(|d| d.and_hms_opt(h, mi, s))
        .expect("valid date")
}

fn matrix() -> Vec<Conf> {
    // Start points in every hemisphere, across the equator + Greenwich, and the antimeridian.
    let starts = [
        ((48.137, 11.575), "N/E"),
        ((-33.868, 151.209), "S/E"),
        ((40.713, -74.006), "N/W"),
        ((-22.907, -43.173), "S/W"),
        ((-0.0004, -0.0006), "equator+greenwich"),
        ((-17.713, 179.9992), "antimeridian"),
        ((64.146, -21.942), "N/W high"),
        ((-54.801, -68.303), "S/W high"),
        ((35.690, 139.692), "N/E"),
    ];
    let mut out = Vec::new();
    let mut i = 0;
    for navit in [false, true] {
        for talker in [Talker::GP, Talker::GN] {
            for version in [NmeaVersion::V23, NmeaVersion::V41] {
                let (start, place) = starts[i];
                out.push(Conf {
                    name: format!(
                        "{:?} {} {} 1Hz {}",
                        talker,
                        if version == NmeaVersion::V23 {
                            "2.3"
                        } else {
                            "4.1"
                        },
                        if navit { "navit" } else { "default" },
                        place
                    ),
                    talker,
                    version,
                    navit,
                    rate_hz: 1,
                    start,
                    // One run crosses midnight into a new year (RMC's 2-digit year included).
                    start_utc: if i == 3 {
                        utc(2025, 12, 31, 23, 55, 0)
                    } else {
                        utc(2025, 1 + i as u32, 3 + 2 * i as u32, 7 + i as u32, 0, 0)
                    },
                });
                i += 1;
            }
        }
    }
    let (start, place) = starts[i];
    out.push(Conf {
        name: format!("GN 4.1 default 5Hz {place}"),
        talker: Talker::GN,
        version: NmeaVersion::V41,
        navit: false,
        rate_hz: 5,
        start,
        start_utc: utc(2028, 2, 28, 23, 58, 30), // crosses midnight into a leap day
    });
    out
}

fn build_cycles(conf: &Conf, seed: u64) -> Vec<Sent> {
    let mut rng = Rng(seed);
    let plain = conf.emit(false);
    let compat = conf.emit(true);
    // Lead-in: gpsd learns the cycle end from the first time change (before that it reports
    // after every sentence); lead-out: the last counted cycle is followed by more data.
    let mut cases = vec![Case::Gps; LEAD_IN];
    cases.extend(schedule(&mut rng));
    let counted = LEAD_IN..cases.len();
    cases.extend([Case::Gps; 3]);
    let period_ms = 1000 / i64::from(conf.rate_hz);
    let dt = period_ms as f64 / 1000.0;
    let mut track = Track {
        lat: conf.start.0,
        lon: conf.start.1,
        speed: rng.range(5.0, 20.0),
        course: if conf.start.0.abs() < 1.0 {
            45.0
        } else if conf.start.1.abs() > 179.0 {
            90.0
        } else {
            rng.range(0.0, 360.0)
        },
        phase: rng.range(0.0, std::f64::consts::TAU),
        k: 0,
    };
    let mut out = Vec::with_capacity(cases.len());
    for (i, case) in cases.into_iter().enumerate() {
        track.step(dt, &mut rng);
        let t = conf.start_utc + ChronoDuration::milliseconds(period_ms * i as i64);
        let mut course = track.course;
        // Now and then a course that prints as 360.00 or 0.00 (heading through north).
        match i % 53 {
            17 => course = 359.996,
            18 => course = 0.004,
            _ => {}
        }
        let valid = case != Case::None;
        let alt = (case != Case::Estimated || i % 3 != 0).then(|| 520.0 + 30.0 * rng.f());
        let fix = OutputFix {
            utc: Some(t),
            kind: case.kind(),
            differential: case == Case::Dgps,
            lat_deg: track.lat,
            lon_deg: track.lon,
            alt_msl_m: alt.filter(|_| valid),
            geoid_sep_m: valid.then_some(46.9),
            sats_used: Some(if valid { 5 + rng.below(8) as u32 } else { 0 }),
            hdop: valid.then(|| rng.range(0.6, 2.5)),
            pdop: valid.then(|| rng.range(1.0, 3.5)),
            vdop: valid.then(|| rng.range(0.8, 3.0)),
            used_prns: if valid {
                vec![2, 5, 7, 13, 15, 18, 20, 24, 29, 30]
            } else {
                Vec::new()
            },
            speed_mps: valid.then_some(track.speed),
            course_deg: valid.then_some(course),
            sigma: valid.then(|| OutputSigma {
                lat_m: rng.range(0.5, 6.0),
                lon_m: rng.range(0.5, 6.0),
                alt_m: Some(rng.range(1.0, 9.0)),
            }),
        };
        let emitter = if case == Case::EstimatedCompat {
            &compat
        } else {
            &plain
        };
        let mut lines = Vec::new();
        emitter.emit_cycle(&fix, &[], &mut lines);
        out.push(Sent {
            case,
            t_ms: t.and_utc().timestamp_millis(),
            fix,
            text: lines.concat(),
            counted: counted.contains(&i),
        });
    }
    out
}

// ---------- one configuration against gpsd ----------

/// Failures of one kind: how many, and the first few in full.
#[derive(Default)]
struct Failures {
    n: usize,
    examples: Vec<String>,
}

#[derive(Default)]
struct Report {
    name: String,
    /// Counted cycles written, and the valid (positioned) ones among them.
    sent: usize,
    sent_valid: usize,
    /// Valid cycles with at least one TPV at their time, and with exactly one.
    matched: usize,
    matched_once: usize,
    tpvs: usize,
    tpvs_untimed: usize,
    /// Over the last TPV of each valid cycle (the one that closes gpsd's cycle).
    max_dlat: f64,
    max_dlon: f64,
    max_dspeed: f64,
    max_dtrack: f64,
    /// Earlier TPVs of a cycle reported more than once: how many, how many without track,
    /// and their worst speed error.
    early_tpvs: usize,
    early_no_track: usize,
    early_max_dspeed: f64,
    /// gpsd's track for the cycles whose course we printed as `360.00`.
    track_at_360: BTreeMap<String, usize>,
    /// (case, "status=s mode=m") → count, over the last TPV of each cycle.
    status: BTreeMap<Case, BTreeMap<String, usize>>,
    from_gpsd: usize,
    driver: String,
    failures: BTreeMap<&'static str, Failures>,
    elapsed: Duration,
}

impl Report {
    fn fail(&mut self, what: &'static str, detail: String) {
        let f = self.failures.entry(what).or_default();
        f.n += 1;
        if f.examples.len() < 2 {
            f.examples.push(detail);
        }
    }
    fn failed(&self) -> usize {
        self.failures.values().map(|f| f.n).sum()
    }
}

fn ang_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

fn pace() -> Duration {
    std::env::var("NAVGATE_GPSD_PACE_MS")
        .ok()
        .and_then(|s| s.parse().ok())
        .map_or(PACE, Duration::from_millis)
}

fn run_conf(conf: &Conf, seed: u64, deadline: Instant) -> Report {
    let t0 = Instant::now();
    let mut rep = Report {
        name: conf.name.clone(),
        ..Default::default()
    };
    let cycles = build_cycles(conf, seed);
    let dir = TempDir::new(&conf.name.replace([' ', '/', '+', '.'], "_"));
    let mut pty = Pty::open();
    // The free port is only free until gpsd binds it: retry on a lost race.
    let mut started = None;
    let mut why = String::new();
    for _ in 0..3 {
        match start_gpsd(&dir, &pty.path) {
            Ok(g) => match Client::connect(g.port, Duration::from_secs(5)) {
                Ok(c) => {
                    started = Some((g, c));
                    break;
                }
                Err(e) => why = format!("{e}\ngpsd log:\n{}", g.log_tail()),
            },
            Err(e) => why = e,
        }
    }
    let Some((gpsd, client)) = started else {
        rep.fail("gpsd did not start", why);
        return rep;
    };
    let dev = pty.path.display().to_string();
    if !client.wait_for(Duration::from_secs(3), |r| r.devices.contains(&dev)) {
        let log = gpsd.log_tail();
        rep.fail(
            "device not opened",
            format!("gpsd did not list {dev}; log:\n{log}"),
        );
        return rep;
    }
    if conf.name.starts_with("GP 2.3 default") {
        println!("gpsd {}", gpsd.args.join(" "));
    }

    let pace = pace();
    for c in &cycles {
        if Instant::now() > deadline {
            rep.fail("time budget", "exceeded while writing".into());
            break;
        }
        if let Err(e) = pty.write_all(c.text.as_bytes(), Duration::from_secs(3)) {
            rep.fail("pty write", e);
            break;
        }
        if !pace.is_zero() {
            thread::sleep(pace);
        }
    }
    let last_ms = cycles.last().map_or(0, |c| c.t_ms);
    let seen_last = client.wait_for(Duration::from_secs(3), |r| {
        r.tpvs.iter().any(|t| t.t_ms == Some(last_ms))
    });
    if !seen_last {
        rep.fail("no TPV for the last lead-out cycle", "within 3 s".into());
    }
    pty.drain();
    rep.from_gpsd = pty.from_gpsd;
    let rx = client.finish();
    if let Some(e) = &rx.error {
        rep.fail("gpsd ERROR", e.clone());
    }
    rep.driver = rx.driver.clone().unwrap_or_else(|| "?".into());
    drop(gpsd);
    check(conf, &cycles, &rx, &mut rep);
    rep.elapsed = t0.elapsed();
    rep
}

/// Matches TPVs to cycles by time and checks each cycle.
fn check(conf: &Conf, cycles: &[Sent], rx: &Received, rep: &mut Report) {
    let mut by_time: HashMap<i64, Vec<&Tpv>> = HashMap::new();
    for t in &rx.tpvs {
        match t.t_ms {
            Some(ms) => by_time.entry(ms).or_default().push(t),
            None => rep.tpvs_untimed += 1,
        }
    }
    rep.tpvs = rx.tpvs.len();
    let sent_times: std::collections::HashSet<i64> = cycles.iter().map(|c| c.t_ms).collect();
    let mut stray: Vec<_> = by_time
        .iter()
        .filter(|(ms, _)| !sent_times.contains(ms))
        .collect();
    stray.sort_by_key(|(ms, _)| **ms);
    for (_, tpvs) in stray {
        rep.fail("TPV at a time never sent", tpvs[0].raw.clone());
    }
    for c in cycles.iter().filter(|c| c.counted) {
        rep.sent += 1;
        let at: &[&Tpv] = by_time.get(&c.t_ms).map_or(&[], |v| v.as_slice());
        let ctx = || {
            let tpvs = if at.is_empty() {
                "no TPV".to_string()
            } else {
                at.iter()
                    .map(|t| t.raw.as_str())
                    .collect::<Vec<_>>()
                    .join("\n        ")
            };
            format!(
                "[{}] {} cycle at {}:\n{}  gpsd: {tpvs}",
                conf.name,
                c.case.name(),
                c.fix.utc.map(|t| t.to_string()).unwrap_or_default(),
                c.text,
            )
        };
        if c.case == Case::None {
            let e = rep.status.entry(c.case).or_default();
            for t in at {
                *e.entry(format!("mode={}", t.mode)).or_default() += 1;
            }
            if at.is_empty() {
                *e.entry("no TPV".into()).or_default() += 1;
            }
            if at.iter().any(|t| t.mode >= 2 && t.lat.is_some()) {
                rep.fail("`none` cycle came back with a position", ctx());
            }
            continue;
        }
        rep.sent_valid += 1;
        let Some((last, early)) = at.split_last() else {
            rep.fail("valid fix dropped (no TPV at its time)", ctx());
            continue;
        };
        rep.matched += 1;
        if early.is_empty() {
            rep.matched_once += 1;
        } else {
            rep.fail("valid fix reported more than once", ctx());
        }
        *rep.status
            .entry(c.case)
            .or_default()
            .entry(format!(
                "status={} mode={}",
                last.status.map_or("-".to_string(), |s| s.to_string()),
                last.mode
            ))
            .or_default() += 1;
        if c.text.contains(",360.00,") {
            let tr = last.track.map_or("none".into(), |t| format!("{t}"));
            *rep.track_at_360.entry(tr).or_default() += 1;
        }
        // Every TPV of the cycle: position, status and mode.
        for t in at {
            match (t.lat, t.lon) {
                (Some(lat), Some(lon)) => {
                    let dlat = (lat - c.fix.lat_deg).abs();
                    let dlon = ang_diff(lon, c.fix.lon_deg);
                    rep.max_dlat = rep.max_dlat.max(dlat);
                    rep.max_dlon = rep.max_dlon.max(dlon);
                    if dlat > TOL_DEG || dlon > TOL_DEG {
                        rep.fail(
                            "position off",
                            format!(
                                "Δlat {dlat:.2e}° Δlon {dlon:.2e}° (ours {:.9} {:.9}): {}",
                                c.fix.lat_deg,
                                c.fix.lon_deg,
                                ctx()
                            ),
                        );
                    }
                }
                _ => rep.fail("no lat/lon", ctx()),
            }
            let want_dr = c.case == Case::Estimated;
            if want_dr != (t.status == Some(5)) {
                let want = if want_dr { "5 (DR)" } else { "not 5" };
                rep.fail(
                    "wrong status",
                    format!("status {:?}, want {want}: {}", t.status, ctx()),
                );
            }
            if t.mode < 2 {
                rep.fail("mode < 2 on a valid fix", ctx());
            }
        }
        // Speed and track: on the TPV that closes the cycle (after RMC/VTG).
        if let Some(ours) = c.fix.speed_mps {
            match last.speed {
                Some(s) => {
                    let d = (s - ours).abs();
                    rep.max_dspeed = rep.max_dspeed.max(d);
                    if d > TOL_SPEED {
                        rep.fail("speed off", format!("Δ {d:.4} m/s: {}", ctx()));
                    }
                }
                None => rep.fail("no speed", ctx()),
            }
        }
        if let Some(ours) = c.fix.course_deg {
            match last.track {
                Some(s) => {
                    let d = ang_diff(s, ours);
                    rep.max_dtrack = rep.max_dtrack.max(d);
                    if d > TOL_TRACK {
                        rep.fail("track off", format!("Δ {d:.4}°: {}", ctx()));
                    }
                }
                None => rep.fail("no track", ctx()),
            }
        }
        for t in early {
            rep.early_tpvs += 1;
            if t.track.is_none() {
                rep.early_no_track += 1;
            }
            if let (Some(s), Some(ours)) = (t.speed, c.fix.speed_mps) {
                rep.early_max_dspeed = rep.early_max_dspeed.max((s - ours).abs());
            }
        }
    }
}

// ---------- the test ----------

#[test]
fn gpsd_reads_our_nmea_as_we_meant_it() {
    let start = Instant::now();
    if !have_program("gpsd", "-V") {
        if std::env::var_os("CI").is_some() {
            panic!("gpsd not installed (CI: tests/run-all.sh installs gpsd and gpsd-clients)");
        }
        println!("SKIPPED: gpsd not installed (apt-get install -y gpsd gpsd-clients)");
        return;
    }
    if let Ok(out) = Command::new("gpsd").arg("-V").output() {
        println!("{}", String::from_utf8_lossy(&out.stdout).trim());
    }
    let seed: u64 = std::env::var("NAVGATE_GPSD_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x006e_6176_6761_7465);
    println!(
        "seed {seed} (NAVGATE_GPSD_SEED), {:?} between cycles (NAVGATE_GPSD_PACE_MS)",
        pace()
    );
    let deadline = start + BUDGET;
    let reports: Vec<Report> = matrix()
        .iter()
        .enumerate()
        .map(|(i, conf)| run_conf(conf, seed.wrapping_add(i as u64 * 7919), deadline))
        .collect();

    let mut table = String::new();
    let _ = writeln!(
        table,
        "{:<38} {:>4} {:>5} {:>7} {:>5} {:>5} {:>9} {:>9} {:>7} {:>7} {:>4} {:>5}",
        "config",
        "sent",
        "valid",
        "matched",
        "once",
        "TPVs",
        "max|Δlat|",
        "max|Δlon|",
        "|Δspd|",
        "|Δtrk|",
        "dev←",
        "secs"
    );
    for r in &reports {
        let _ = writeln!(
            table,
            "{:<38} {:>4} {:>5} {:>7} {:>5} {:>5} {:>9.2e} {:>9.2e} {:>7.4} {:>7.4} {:>4} {:>5.1}",
            r.name,
            r.sent,
            r.sent_valid,
            r.matched,
            r.matched_once,
            r.tpvs,
            r.max_dlat,
            r.max_dlon,
            r.max_dspeed,
            r.max_dtrack,
            r.from_gpsd,
            r.elapsed.as_secs_f64()
        );
        let _ = writeln!(
            table,
            "    driver {}; {} TPVs without time; {} extra earlier TPVs ({} without track, \
             max |Δspeed| {:.3}); track where we sent 360.00: {:?}",
            r.driver,
            r.tpvs_untimed,
            r.early_tpvs,
            r.early_no_track,
            r.early_max_dspeed,
            r.track_at_360
        );
        for (case, counts) in &r.status {
            let cs: Vec<String> = counts.iter().map(|(k, n)| format!("{k}: {n}")).collect();
            let _ = writeln!(table, "    {:<11} {}", case.name(), cs.join(", "));
        }
    }
    println!("{table}");
    let mut total = 0;
    for r in &reports {
        for (what, f) in &r.failures {
            println!("---- {}: {what}: {} cycles; e.g.", r.name, f.n);
            for e in &f.examples {
                println!("{e}\n");
            }
        }
        total += r.failed();
    }
    let mut by_kind: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &reports {
        for (what, f) in &r.failures {
            *by_kind.entry(what).or_default() += f.n;
        }
    }
    println!("failures by kind, all configs: {by_kind:?}");
    println!("total {:.1} s", start.elapsed().as_secs_f64());
    assert!(
        start.elapsed() < Duration::from_secs(180),
        "test took over 3 minutes"
    );
    assert_eq!(total, 0, "gpsd disagreed with the emitter: {by_kind:?}");
}
