//! `navgate demo`: the full daemon on a simulated scenario (default `city-loop`): the simulator
//! renders the stereo camera live and writes its receiver's NMEA into a pty, the daemon fuses
//! them, and the corrected NMEA goes to a second pty whose path is printed (point gpsd, navit or
//! `cat` at it), with a live status line. `--log FILE` instead replays a real receiver log
//! through the pass-through gateway and prints every emitted fix.

use super::run::{load_config, shutdown_on_signals};
use super::DemoArgs;
use crate::geo::{LocalTangentPlane, Wgs84};
use crate::nmea::{parse_sentence, Framer, SentenceKind};
use crate::outputs::nmea_port::OutputTarget;
use crate::pipeline::{self, CameraInput, PipelineEvent, PipelineIo, Snapshot, Watch};
use crate::sensors::camera::Pacing;
use crate::sensors::sim_camera::SimCamera;
use crate::sim::gps_model::nmea_out::{epoch_lines, receiver_emit_config};
use crate::sim::gps_model::simulate;
use anyhow::Context;
use chrono::NaiveTime;
use nix::pty::openpty;
use std::io::Write;
use std::os::fd::{AsRawFd, OwnedFd};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Built-in fallback: a real u-blox ANTARIS receiver log from gpsd's regression suite (BSD-2).
const BUILTIN_LOG: &[u8] = include_bytes!("../../tests/data/bt451.nmea");
/// A real 1 Hz drive (Mountain View, GSDC 2021), used when `../shared/data` is beside us.
const SHARED_DRIVE: &str =
    "shared/data/nmea_drives/gsdc2021/2020-05-14-US-MTV-1/SPAN_Pixel4_1Hz.nmea";

fn default_log() -> (String, Vec<u8>) {
    let candidates = [
        PathBuf::from("..").join(SHARED_DRIVE),
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(SHARED_DRIVE),
    ];
    for c in candidates {
        if let Ok(b) = std::fs::read(&c) {
            return (c.display().to_string(), b);
        }
    }
    (
        "built-in gpsd log bt451 (BSD-2)".to_string(),
        BUILTIN_LOG.to_vec(),
    )
}

/// Splits a log into receiver epochs: a new epoch starts where a position sentence's time of day
/// changes. Returns `(time of day, bytes)` per epoch.
pub fn split_epochs(bytes: &[u8]) -> Vec<(Option<NaiveTime>, Vec<u8>)> {
    let mut epochs: Vec<(Option<NaiveTime>, Vec<u8>)> = Vec::new();
    let mut framer = Framer::new(true);
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        let tod = framer
            .push(line)
            .filter_map(|r| r.ok())
            .filter_map(|r| parse_sentence(r).ok())
            .find_map(|s| {
                use crate::nmea::Body;
                match (&s.kind, &s.body) {
                    (SentenceKind::Gga, Body::Gga(d)) => d.fix_time,
                    (SentenceKind::Rmc, Body::Rmc(d)) => d.fix_time,
                    (SentenceKind::Gll, Body::Gll(d)) => d.fix_time,
                    (SentenceKind::Gns, Body::Gns(d)) => d.fix_time,
                    _ => None,
                }
            });
        let new_epoch = match (epochs.last(), tod) {
            (None, _) => true,
            (Some((Some(cur), _)), Some(t)) => *cur != t,
            _ => false,
        };
        if new_epoch {
            epochs.push((tod, Vec::new()));
        }
        if let Some(last) = epochs.last_mut() {
            last.0 = last.0.or(tod);
            last.1.extend_from_slice(line);
        }
    }
    epochs
}

fn pty_path(fd: &OwnedFd) -> anyhow::Result<PathBuf> {
    let link = format!("/proc/self/fd/{}", fd.as_raw_fd());
    std::fs::read_link(&link).with_context(|| format!("resolving {link}"))
}

pub(super) fn demo(args: DemoArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.speed > 0.0 && args.speed.is_finite() && args.speed <= 100.0,
        "--speed must be a number in (0, 100], got {}",
        args.speed
    );
    if let Some(s) = args.seconds {
        anyhow::ensure!(
            s.is_finite() && s > 0.0,
            "--seconds must be positive, got {s}"
        );
    }
    if args.log.is_some() {
        return demo_log(args);
    }
    demo_scenario(args)
}

/// The navigator side of a demo: `--nmea-out`, else a new raw pty (and the
/// `$TMPDIR/navgate-demo-nmea` link to it); with how to show it.
fn navigator_output(nmea_out: Option<&str>, baud: u32) -> anyhow::Result<(OutputTarget, String)> {
    if let Some(p) = nmea_out {
        return Ok((pipeline::output_target(p, baud), p.to_string()));
    }
    let out_pty = openpty(None, None).context("creating the navigator pty")?;
    let path = pty_path(&out_pty.slave)?;
    let link = std::env::temp_dir().join("navgate-demo-nmea");
    let _ = std::fs::remove_file(&link);
    let shown = match std::os::unix::fs::symlink(&path, &link) {
        Ok(()) => format!("{} (link {})", path.display(), link.display()),
        Err(_) => path.display().to_string(),
    };
    // Raw, so a reader sees our bytes as sent (no CR/LF translation, no echo).
    if let Some(speed) = crate::serial::baud_rate(baud) {
        crate::serial::make_raw_tty(&out_pty.slave, speed)
            .context("setting the navigator pty raw")?;
    }
    // Keep the slave open so the pty lives while no navigator is attached.
    std::mem::forget(out_pty.slave);
    Ok((OutputTarget::Fd(out_pty.master), shown))
}

/// Tells where the corrected NMEA goes (`out_desc` from [`navigator_output`]) and how to read it.
fn announce_output(out_desc: &str) -> anyhow::Result<()> {
    let path = out_desc.split(' ').next().unwrap_or("");
    println!("corrected NMEA on {out_desc}  (try: gpsd -N -n {path} or cat it)");
    std::io::stdout().flush()?;
    Ok(())
}

/// Writes each `(dataset time, bytes)` into `master` when `pacing` says it is due, then stops
/// the pipeline (after a moment for the last cycles).
fn spawn_feeder(
    chunks: Vec<(f64, Vec<u8>)>,
    mut master: std::fs::File,
    pacing: Pacing,
    shutdown: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<std::thread::JoinHandle<()>> {
    Ok(std::thread::Builder::new()
        .name("demo-gps".into())
        .spawn(move || {
            for (t_s, bytes) in &chunks {
                let (due, _) = pacing.due(*t_s);
                while Instant::now() < due && !shutdown.load(Ordering::Relaxed) {
                    std::thread::sleep((due - Instant::now()).min(Duration::from_millis(50)));
                }
                if shutdown.load(Ordering::Relaxed) || master.write_all(bytes).is_err() {
                    break;
                }
            }
            std::thread::sleep(Duration::from_secs_f64(
                (2.0 / pacing.speed).clamp(0.3, 2.0),
            ));
            shutdown.store(true, Ordering::Relaxed);
        })?)
}

/// The main demo: the simulator drives `--scenario`, renders its stereo camera live and sends
/// its receiver's NMEA through a pty; the full daemon fuses them.
fn demo_scenario(args: DemoArgs) -> anyhow::Result<ExitCode> {
    let cfg = load_config(args.config.as_deref(), &[])?;
    super::init_logging(&cfg.log.level);
    let shutdown = shutdown_on_signals()?;
    println!("navgate demo: building the {} scenario ...", args.scenario);
    std::io::stdout().flush()?;
    let (sc, rig, world, route_s) = super::sim::sim_world(&args.scenario)?;
    let seconds = args.seconds.map_or(route_s, |s| s.min(route_s));
    let o = sc.origin;
    let ltp = LocalTangentPlane::new(Wgs84::new(o.lat_deg, o.lon_deg, o.h_m))
        .context("the scenario's origin")?;
    let track = simulate(&sc, &world.city, &world.route, seconds);
    let emit = receiver_emit_config();
    let chunks: Vec<(f64, Vec<u8>)> = track
        .epochs
        .iter()
        .map(|e| {
            (
                e.t_s,
                epoch_lines(e, &ltp, o.geoid_sep_m, &emit)
                    .concat()
                    .into_bytes(),
            )
        })
        .collect();
    let gps_pty = openpty(None, None).context("creating the GPS pty")?;
    let gps_path = pty_path(&gps_pty.slave)?;
    let (output, out_desc) = navigator_output(args.nmea_out.as_deref(), cfg.output.baud)?;
    println!(
        "navgate demo: {} ({:.0} s of drive, {} GPS epochs, outages {:.0} s) at {}x; camera rendered live",
        sc.scenario.name,
        seconds,
        chunks.len(),
        track.outage_seconds(),
        args.speed
    );
    announce_output(&out_desc)?;
    let pacing = Pacing::now(args.speed);
    let camera = SimCamera::new(std::sync::Arc::new(world), rig, pacing, seconds);
    let feeder = spawn_feeder(
        chunks,
        std::fs::File::from(gps_pty.master),
        pacing,
        shutdown.clone(),
    )?;
    let snapshot: std::sync::Arc<Watch<Snapshot>> = Default::default();
    let io = PipelineIo {
        gps: gps_path,
        output,
        heartbeat: Default::default(),
        camera: super::run::with_route(
            Some(CameraInput {
                source: Box::new(camera),
                pacing,
                name: format!("simulator {}", sc.scenario.name),
                estimator: cfg.estimator(true, true)?,
                route: None,
            }),
            &args.route,
            &cfg,
        )?,
        snapshot: snapshot.clone(),
    };
    let mut status = StatusLine::new(pacing);
    let summary = pipeline::run(&cfg, io, shutdown.clone(), move |ev| {
        if let PipelineEvent::Cycle(_) = ev {
            if let Some(s) = snapshot.latest() {
                status.show(&s);
            }
        }
    })?;
    shutdown.store(true, Ordering::Relaxed);
    let _ = feeder.join();
    println!();
    println!("{}", serde_json::to_string(&summary)?);
    Ok(ExitCode::SUCCESS)
}

/// The live one-line status, at most once a second: drive time, mode, fix kind, σ, landmarks,
/// frame time, frames, outage timer. Rewritten in place on a terminal, a line each otherwise.
struct StatusLine {
    pacing: Pacing,
    last: Option<Instant>,
    tty: bool,
}

impl StatusLine {
    fn new(pacing: Pacing) -> Self {
        use std::io::IsTerminal;
        Self {
            pacing,
            last: None,
            tty: std::io::stdout().is_terminal(),
        }
    }

    fn show(&mut self, s: &Snapshot) {
        if self
            .last
            .is_some_and(|l| l.elapsed() < Duration::from_secs(1))
        {
            return;
        }
        self.last = Some(Instant::now());
        let t = self.pacing.dataset_s(crate::time::Timestamp::now());
        let mode = s
            .mode
            .map_or("-".to_string(), |m| format!("{m:?}").to_lowercase());
        let (kind, lat, lon, sigma) = match &s.last_cycle {
            Some(c) => (
                c.kind.as_str(),
                c.lat_deg,
                c.lon_deg,
                c.sigma_m.map_or("-".into(), |x| format!("{x:.1}")),
            ),
            None => ("-", 0.0, 0.0, "-".into()),
        };
        let outage = s.outage_s.map_or("-".into(), |o| format!("{o:.0} s"));
        let line = format!(
            "t {t:6.1} s  {mode:<10} {kind:<9} lat {lat:11.6} lon {lon:11.6}  σ {sigma:>5} m  landmarks {:>3}  frame {:5.2} ms  frames {} (dropped {})  outage {outage}  loops {}",
            s.landmarks, s.frame_ms, s.frames, s.frames_dropped, s.loops_closed
        );
        if self.tty {
            print!("\r{line}\x1b[K");
        } else {
            println!("{line}");
        }
        let _ = std::io::stdout().flush();
    }
}

/// `--log`: a receiver log, paced at its own epoch times, through the pass-through gateway.
fn demo_log(args: DemoArgs) -> anyhow::Result<ExitCode> {
    let (name, bytes) = match &args.log {
        Some(p) => (
            p.display().to_string(),
            std::fs::read(p).with_context(|| format!("reading {}", p.display()))?,
        ),
        None => default_log(),
    };
    let cfg = load_config(args.config.as_deref(), &[])?;
    super::init_logging(&cfg.log.level);
    let shutdown = shutdown_on_signals()?;

    let gps_pty = openpty(None, None).context("creating the GPS pty")?;
    let gps_path = pty_path(&gps_pty.slave)?;
    let (output, out_desc) = navigator_output(args.nmea_out.as_deref(), cfg.output.baud)?;
    let epochs = split_epochs(&bytes);
    println!(
        "navgate demo: replaying {name} ({} epochs) at {}x",
        epochs.len(),
        args.speed
    );
    announce_output(&out_desc)?;

    let feeder_shutdown = shutdown.clone();
    let speed = args.speed;
    let max_s = args.seconds;
    let mut master = std::fs::File::from(gps_pty.master);
    let feeder = std::thread::Builder::new()
        .name("demo-feeder".into())
        .spawn(move || {
            let start = Instant::now();
            let t0 = epochs.iter().find_map(|(t, _)| *t);
            let mut last_offset = 0.0;
            for (tod, chunk) in &epochs {
                if feeder_shutdown.load(Ordering::Relaxed) {
                    break;
                }
                let offset = match (t0, tod) {
                    (Some(a), Some(b)) => {
                        let d = (*b - a).num_milliseconds() as f64 / 1000.0;
                        if d < last_offset {
                            last_offset
                        } else {
                            d
                        }
                    }
                    _ => last_offset,
                };
                if max_s.is_some_and(|m| offset > m) {
                    break;
                }
                last_offset = offset;
                let due = Duration::from_secs_f64(offset / speed);
                while start.elapsed() < due && !feeder_shutdown.load(Ordering::Relaxed) {
                    std::thread::sleep((due - start.elapsed()).min(Duration::from_millis(50)));
                }
                if master.write_all(chunk).is_err() {
                    break;
                }
            }
            // Let the last epoch's cycles out, then stop the gateway.
            std::thread::sleep(Duration::from_secs_f64((2.0 / speed).clamp(0.3, 2.0)));
            feeder_shutdown.store(true, Ordering::Relaxed);
        })?;

    let io = PipelineIo {
        gps: gps_path,
        output,
        heartbeat: Default::default(),
        camera: None,
        snapshot: Default::default(),
    };
    let summary = pipeline::run(&cfg, io, shutdown.clone(), |ev| {
        if let PipelineEvent::Cycle(c) = ev {
            let f = &c.fix;
            let utc = f
                .utc
                .map(|u| u.format("%H:%M:%S%.3f").to_string())
                .unwrap_or_else(|| "--:--:--".into());
            let sigma = f
                .sigma
                .map(|s| format!("{:.1}", (s.lat_m.powi(2) + s.lon_m.powi(2)).sqrt()))
                .unwrap_or_else(|| "-".into());
            println!(
                "{utc} {:<9} lat {:>12.7} lon {:>12.7} speed {:>6.2} m/s course {:>6.1} sigma {sigma} m sats {}",
                format!("{:?}", f.kind).to_lowercase(),
                f.lat_deg,
                f.lon_deg,
                f.speed_mps.unwrap_or(0.0),
                f.course_deg.unwrap_or(0.0),
                f.sats_used.unwrap_or(0)
            );
        }
    })?;
    shutdown.store(true, Ordering::Relaxed);
    let _ = feeder.join();
    println!("{}", serde_json::to_string(&summary)?);
    Ok(ExitCode::SUCCESS)
}
