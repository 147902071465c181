//! `navgate demo`: a real receiver log, paced at its own epoch times, fed through a pty into the
//! full gateway; corrected NMEA goes to a second pty whose path is printed (point gpsd, navit or
//! `cat` at it); every emitted fix is printed.

use super::run::{load_config, shutdown_on_signals};
use super::DemoArgs;
use crate::nmea::{parse_sentence, Framer, SentenceKind};
use crate::outputs::nmea_port::OutputTarget;
use crate::pipeline::{self, PipelineEvent, PipelineIo};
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
        args.speed > 0.0 && args.speed.is_finite(),
        "--speed must be a positive number, got {}",
        args.speed
    );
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
    let (output, out_desc) = match &args.nmea_out {
        Some(p) => (pipeline::output_target(p, cfg.output.baud), p.clone()),
        None => {
            let out_pty = openpty(None, None).context("creating the navigator pty")?;
            let path = pty_path(&out_pty.slave)?;
            let link = std::env::temp_dir().join("navgate-demo-nmea");
            let _ = std::fs::remove_file(&link);
            let shown = match std::os::unix::fs::symlink(&path, &link) {
                Ok(()) => format!("{} (link {})", path.display(), link.display()),
                Err(_) => path.display().to_string(),
            };
            // Raw, so a reader sees our bytes as sent (no CR/LF translation, no echo).
            if let Some(speed) = crate::sensors::baud_rate(cfg.output.baud) {
                crate::sensors::make_raw_tty(&out_pty.slave, speed)
                    .context("setting the navigator pty raw")?;
            }
            // Keep the slave open so the pty lives while no navigator is attached.
            std::mem::forget(out_pty.slave);
            (OutputTarget::Fd(out_pty.master), shown)
        }
    };
    let epochs = split_epochs(&bytes);
    println!(
        "navgate demo: replaying {name} ({} epochs) at {}x",
        epochs.len(),
        args.speed
    );
    println!(
        "corrected NMEA on {out_desc}  (try: gpsd -N -n {} or cat it)",
        out_desc.split(' ').next().unwrap_or("")
    );
    std::io::stdout().flush()?;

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
