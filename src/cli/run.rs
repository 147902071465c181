//! `navgate run`: the gateway daemon.

use super::sd_notify::{spawn_health, Notifier};
use super::RunArgs;
use crate::config::{CameraSource, Config};
use crate::pipeline::{self, CameraInput, PipelineEvent, PipelineIo};
use crate::sensors::camera::Pacing;
use crate::sensors::dataset::open_dataset;
use crate::sensors::sim_camera::SimCamera;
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

/// The configured camera, its dataset time 0 now.
pub(super) fn camera_input(cfg: &Config) -> anyhow::Result<Option<CameraInput>> {
    let path = &cfg.camera.path;
    let estimator = cfg.estimator(true, true)?;
    Ok(match cfg.camera.source {
        CameraSource::None => None,
        CameraSource::Dataset => {
            let source = open_dataset(std::path::Path::new(path))
                .with_context(|| format!("camera.path = {path:?}"))?;
            Some(CameraInput {
                source,
                pacing: Pacing::first_frame_now(cfg.camera.speed),
                name: format!("dataset {path}"),
                estimator: estimator.clone(),
                route: None,
            })
        }
        CameraSource::V4l2 => {
            let rig_text = std::fs::read_to_string(&cfg.camera.rig)
                .with_context(|| format!("camera.rig = {:?}", cfg.camera.rig))?;
            let rig = crate::camera::rig_from_toml(&rig_text)
                .with_context(|| format!("camera.rig = {:?}", cfg.camera.rig))?;
            let devices: Vec<std::path::PathBuf> = path
                .split(',')
                .map(|p| std::path::PathBuf::from(p.trim()))
                .collect();
            let source =
                crate::sensors::v4l2::V4l2Stereo::open(&devices, rig, cfg.camera.max_skew_ms)
                    .with_context(|| format!("camera.path = {path:?}"))?;
            Some(CameraInput {
                source: Box::new(source),
                pacing: Pacing::live(),
                name: format!("V4L2 {path}"),
                estimator: estimator.clone(),
                route: None,
            })
        }
        CameraSource::Sim => {
            let (_, rig, world, seconds) =
                super::sim::sim_world(path).with_context(|| format!("camera.path = {path:?}"))?;
            let pacing = Pacing::now(cfg.camera.speed);
            let source = SimCamera::new(Arc::new(world), rig, pacing, seconds);
            Some(CameraInput {
                source: Box::new(source),
                pacing,
                name: format!("simulator {path}"),
                estimator: estimator.clone(),
                route: None,
            })
        }
    })
}

/// The camera input with the route map the flags or `maps.active` name (none without a
/// camera: pass-through has no SLAM to constrain).
pub(super) fn with_route(
    camera: Option<CameraInput>,
    route: &super::route::RouteArgs,
    cfg: &Config,
) -> anyhow::Result<Option<CameraInput>> {
    let Some(mut camera) = camera else {
        if route.route.is_some() {
            tracing::warn!("--route needs the camera (camera.source): the route map is not used");
        }
        return Ok(None);
    };
    camera.route = route.open(cfg)?;
    if let Some(r) = &camera.route {
        r.check_learn(true)?;
        tracing::info!(route = %r.name, learn = r.learn, stored = r.stored.is_some(), "route map");
    }
    Ok(Some(camera))
}

pub(super) fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let mut overrides = Vec::new();
    if let Some(gps) = &args.gps {
        overrides.push(("gps.path", format!("{:?}", gps.display().to_string())));
    }
    if let Some(out) = &args.nmea_out {
        overrides.push(("output.path", format!("{out:?}")));
    }
    if let Some(camera) = &args.camera {
        let (source, path) = camera.split_once(':').unwrap_or((camera.as_str(), ""));
        overrides.push(("camera.source", format!("{source:?}")));
        overrides.push(("camera.path", format!("{path:?}")));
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
        camera: with_route(camera_input(&cfg)?, &args.route, &cfg)?,
        snapshot: Default::default(),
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
