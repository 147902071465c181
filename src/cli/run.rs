//! `navgate run`: the gateway daemon.

use super::sd_notify::{spawn_health, Notifier};
use super::RunArgs;
use crate::config::Config;
use crate::pipeline::{self, PipelineEvent, PipelineIo};
use anyhow::Context;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;

/// Loads the layered config for `run`/`demo`: default → file → env → flags.
pub(super) fn load_config(
    file: Option<&std::path::Path>,
    overrides: &[(&str, String)],
) -> anyhow::Result<Config> {
    Config::load(file, std::env::vars(), overrides).context("configuration")
}

/// SIGINT and SIGTERM set the returned flag.
pub(super) fn shutdown_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, flag.clone()).context("installing signal handlers")?;
    }
    Ok(flag)
}

pub(super) fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let mut overrides = Vec::new();
    if let Some(gps) = &args.gps {
        overrides.push(("gps.path", format!("{:?}", gps.display().to_string())));
    }
    if let Some(out) = &args.nmea_out {
        overrides.push(("output.path", format!("{out:?}")));
    }
    let cfg = load_config(args.config.as_deref(), &overrides)?;
    super::init_logging(&cfg.log.level);
    let shutdown = shutdown_on_signals()?;
    tracing::info!(gps = %cfg.gps.path.display(), out = %cfg.output.path, rate_hz = cfg.output.rate_hz, "navgate run");
    let heartbeat = Arc::new(AtomicI64::new(0));
    let io = PipelineIo {
        gps: cfg.gps.path.clone(),
        output: pipeline::output_target(&cfg.output.path, cfg.output.baud),
        heartbeat: heartbeat.clone(),
    };
    let health_stop = Arc::new(AtomicBool::new(false));
    let health = spawn_health(Notifier::from_env(), heartbeat, health_stop.clone())
        .context("starting the health thread")?;
    let result = pipeline::run(&cfg, io, shutdown, |ev| {
        if let PipelineEvent::Cycle(c) = ev {
            tracing::debug!(kind = ?c.fix.kind, lat = c.fix.lat_deg, lon = c.fix.lon_deg, "cycle");
        }
    });
    health_stop.store(true, Ordering::Relaxed);
    if let Ok(notifier) = health.join() {
        notifier.notify("STOPPING=1");
    }
    let summary = result?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(ExitCode::SUCCESS)
}
