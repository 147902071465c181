//! The only place that wires the stages.
//!
//! `navgate run` / `navgate demo`:
//! ```text
//! sensors::gps_serial ──SourceEvent (bounded 64, blocking send: GPS data is never dropped)──▶
//!   "navgate-core" thread: GatewayCore (decoder → epochs → output policy), ticks every ≤ 10 ms
//!   ──Cycle (bounded 4, try_send: a stale cycle is dropped and counted)──▶ outputs::nmea_port
//! with a camera (vision_stage):
//!   "navgate-camera" ──CameraFrame (bounded 4, drop oldest)──▶ "navgate-slam" (LiveSlam: the
//!   [`crate::slam::Estimator`] on the pipeline's clock; its graph jobs on "navgate-graph")
//!   ──FrameNews (watch)──▶ core; core ──GpsFix──▶ slam
//! ```
//! The core emits a cycle at once when a receiver epoch completes (a fix is never delayed by
//! the SLAM) and on its own schedule between epochs; each cycle carries the SLAM's latest
//! estimate moved on to the cycle's time, as the degradation mode allows
//! ([`crate::gateway::Gateway`]). The snapshot ([`Snapshot`]) is refreshed at every cycle.
//!
//! Stages are OS threads joined by bounded crossbeam channels, stopped by shared flags and
//! joined on shutdown (the role tokio-util's `CancellationToken` and `TaskTracker` would play):
//! every stage is either blocking device I/O or CPU-bound estimation, so an async runtime would
//! add a scheduler between them and buy nothing; a thread per stage also keeps the SLAM's frame
//! time free of other stages' work. The panel's HTTP server, when it comes, is the natural
//! place for an async runtime, fed from [`Snapshot`].
//!
//! `navgate replay` ([`replay_dataset`]): a frame-decoding thread feeds the estimator on the
//! calling thread through a bounded queue; with the high level, a `navgate-graph` worker
//! ([`GraphWorker`]) does its jobs (bounded [`GRAPH_QUEUE`]) in lockstep, at most
//! [`REPLAY_LAG_FRAMES`] frames behind, so that a replay gives the same numbers on every run
//! ([`GraphPacing`]). This module holds only threads, queues and clocks: what a frame does is
//! the estimator's.
//!
//! A regular file as GPS input is replayed on the 9600-baud fake clock of
//! [`crate::gateway::replay`] (deterministic, as fast as the machine goes; pass-through only).

use crate::config::Config;
use crate::gateway::{replay, GatewayCore, GatewayStats, OutputCycle, ReplayEvent};
use crate::nmea::NmeaStats;
use crate::outputs::nmea_port::{Cycle, NmeaOutput, OutputCounters, OutputTarget};
use crate::sensors::gps_serial::{spawn_gps_reader, GpsInputSpec, SourceEvent};
use crate::sensors::FrameSource;
use crate::slam::highlevel::topo::{SiftOutcome, Topo};
use crate::slam::{Estimator, FrameResult};
use crate::time::Timestamp;
use crate::vision::GrayImage;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Capacity of the source → core channel (chunks of ≤ 4 KiB).
const SOURCE_QUEUE: usize = 64;
/// Longest the core sleeps between ticks.
const MAX_WAIT: Duration = Duration::from_millis(10);
/// In a file replay the core outpaces any port: wait this long for room before dropping.
const REPLAY_SEND_TIMEOUT: Duration = Duration::from_secs(2);

mod graph_worker;
mod live_slam;
pub mod route;
pub use graph_worker::{GraphPacing, GraphWorker, GRAPH_QUEUE, REPLAY_LAG_FRAMES};
mod core_side;
mod vision_stage;
use core_side::CoreSide;
pub use core_side::{Snapshot, SnapshotFix, VisionSummary, SNAPSHOT_TRANSITIONS};
pub use live_slam::{LiveSlam, LiveSlamStats};
pub use vision_stage::{CameraInput, FrameNews, VisionStage, Watch};

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("GPS input: {0}")]
    Source(#[from] crate::sensors::SensorError),
    #[error("navigator output: {0}")]
    Output(#[from] crate::outputs::OutputError),
    #[error("cannot start the {0} thread: {1}")]
    Thread(&'static str, std::io::Error),
    #[error("GPS input {0} is a log file: with a camera the GPS must be live (a serial port, pty or FIFO); log files are replayed only in pass-through (camera.source = \"none\")")]
    FileWithCamera(PathBuf),
    #[error("SLAM: {0}")]
    Estimator(#[from] crate::slam::EstimatorError),
    #[error("the daemon's SLAM needs the high level (it fuses the fixes into its fingerprints)")]
    NoHighLevel,
    #[error("route map: {0}")]
    Route(String),
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// What the pipeline reports while it runs (for the CLI's live lines).
#[derive(Debug, Clone)]
pub enum PipelineEvent {
    Cycle(Box<OutputCycle>),
    SourceOpened(String),
    SourceLost(String),
    SourceEnded,
}

/// Totals at the end of a run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub nmea: NmeaStats,
    pub gateway: GatewayStats,
    pub sentences_written: u64,
    pub sentences_dropped: u64,
    pub output_reopens: u64,
    /// With a camera: the SLAM's and the capture's counters, and every change of mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vision: Option<VisionSummary>,
}

/// Where the pipeline reads and writes.
pub struct PipelineIo {
    pub gps: PathBuf,
    pub output: OutputTarget,
    /// Set to [`Timestamp::now`] (ns, at least 1) on every pass of the core loop: the health
    /// loop's proof of life for the service watchdog.
    pub heartbeat: Arc<std::sync::atomic::AtomicI64>,
    /// Frames for the SLAM; `None`: pass-through gateway.
    pub camera: Option<CameraInput>,
    /// Refreshed at every cycle.
    pub snapshot: Arc<Watch<Snapshot>>,
}

fn beat(heartbeat: &std::sync::atomic::AtomicI64) {
    heartbeat.store(Timestamp::now().0.max(1), Ordering::Relaxed);
}

/// Output target for a config path: "-" is stdout.
pub fn output_target(path: &str, baud: u32) -> OutputTarget {
    if path == "-" {
        OutputTarget::Stdout
    } else {
        OutputTarget::Path {
            path: PathBuf::from(path),
            baud,
        }
    }
}

/// Runs until `shutdown` is set, or the GPS input (a file) ends. `on_event` is called on the
/// core thread; keep it short.
pub fn run(
    cfg: &Config,
    mut io: PipelineIo,
    shutdown: Arc<AtomicBool>,
    mut on_event: impl FnMut(PipelineEvent) + Send + 'static,
) -> Result<RunSummary, PipelineError> {
    // The core stops on `shutdown`; the reader and the writer have their own flags, set after
    // the core has stopped, so the writer can first finish what is queued.
    let writer_stop = Arc::new(AtomicBool::new(false));
    let reader_stop = Arc::new(AtomicBool::new(false));
    let counters = Arc::new(OutputCounters::default());
    let is_file = std::fs::metadata(&io.gps)
        .map(|m| m.is_file())
        .unwrap_or(false);
    if is_file && io.camera.is_some() {
        return Err(PipelineError::FileWithCamera(io.gps.clone()));
    }
    let (output, writer) = NmeaOutput::spawn(io.output, counters.clone(), writer_stop.clone())?;
    // The system date dates only the epochs of a receiver that has sent no date (and is logged
    // when it does); an appliance without an RTC may boot in 1970.
    let system_date = Some(chrono::Utc::now().date_naive());
    let mut core = GatewayCore::new(cfg.gateway(), system_date);

    let heartbeat = io.heartbeat.clone();
    beat(&heartbeat);
    if is_file {
        let bytes = std::fs::read(&io.gps).map_err(|source| PipelineError::Read {
            path: io.gps.clone(),
            source,
        })?;
        on_event(PipelineEvent::SourceOpened(io.gps.display().to_string()));
        replay(
            &mut core,
            Timestamp::now(),
            &bytes,
            cfg.gps.baud,
            3_000_000_000,
            |ev| {
                beat(&heartbeat);
                if let ReplayEvent::Cycle(c) = ev {
                    let c = *c;
                    output.send_wait(
                        Cycle {
                            t: c.t,
                            sentences: c.sentences.clone(),
                        },
                        REPLAY_SEND_TIMEOUT,
                    );
                    on_event(PipelineEvent::Cycle(Box::new(c)));
                }
            },
        );
        log_clock_events(&mut core);
        on_event(PipelineEvent::SourceEnded);
        let summary = finish(core, output, writer, counters, writer_stop, None);
        return Ok(summary);
    }

    let vision = match io.camera.take() {
        Some(c) => {
            tracing::info!(camera = %c.name, speed = c.pacing.speed, "camera open");
            core.enable_vision(cfg.degrade());
            core.keep_fixes();
            Some(VisionStage::spawn(c)?)
        }
        None => None,
    };
    let mut side = CoreSide {
        vision,
        snapshot: Snapshot::default(),
        publish: io.snapshot.clone(),
        transitions: Vec::new(),
        outages: 0,
        last_usable_fix: None,
        counters: counters.clone(),
    };
    let (tx, rx) = crossbeam_channel::bounded(SOURCE_QUEUE);
    let spec = GpsInputSpec {
        path: io.gps.clone(),
        baud: cfg.gps.baud,
    };
    let reader = spawn_gps_reader(spec, tx, reader_stop.clone())?;
    let core_shutdown = shutdown.clone();
    let core_thread = std::thread::Builder::new()
        .name("navgate-core".into())
        .spawn(move || {
            let mut cycles = Vec::new();
            while !core_shutdown.load(Ordering::Relaxed) {
                beat(&heartbeat);
                let now = Timestamp::now();
                let wait = core
                    .next_deadline()
                    .map(|d| Duration::from_nanos(d.since_ns(now).clamp(0, MAX_WAIT.as_nanos() as i64) as u64))
                    .unwrap_or(MAX_WAIT);
                let got = rx.recv_timeout(wait);
                side.take_news(&mut core, Timestamp::now());
                match got {
                    Ok(SourceEvent::Data(chunk)) => core.push_bytes(chunk.t, &chunk.bytes, &mut cycles),
                    Ok(SourceEvent::Opened { kind }) => {
                        tracing::info!(?kind, "GPS input open");
                        on_event(PipelineEvent::SourceOpened(format!("{kind:?}")));
                    }
                    Ok(SourceEvent::Disconnected { reason }) => {
                        on_event(PipelineEvent::SourceLost(reason));
                    }
                    Ok(SourceEvent::Eof) => {
                        core.finish(Timestamp::now(), &mut cycles);
                        on_event(PipelineEvent::SourceEnded);
                    }
                    Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
                    Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
                }
                if let Some(bad) = core.last_bad.take() {
                    tracing::debug!(reason = bad.reason.as_str(), detail = bad.detail, text = %bad.text, "bad sentence skipped");
                }
                core.tick(Timestamp::now(), &mut cycles);
                log_clock_events(&mut core);
                side.after_bytes(&mut core);
                for c in cycles.drain(..) {
                    output.send(Cycle { t: c.t, sentences: c.sentences.clone() });
                    side.on_cycle(&core, &c);
                    on_event(PipelineEvent::Cycle(Box::new(c)));
                }
            }
            (core, output, side)
        })
        .map_err(|e| PipelineError::Thread("core", e))?;
    let joined = core_thread.join();
    reader_stop.store(true, Ordering::Relaxed);
    let _ = reader.join();
    match joined {
        Ok((core, output, side)) => {
            let vision = side.finish();
            let summary = finish(core, output, writer, counters, writer_stop, None);
            Ok(RunSummary {
                vision: vision?,
                ..summary
            })
        }
        Err(_) => {
            writer_stop.store(true, Ordering::Relaxed);
            let _ = writer.join();
            Err(PipelineError::Thread(
                "core",
                std::io::Error::other("core thread panicked"),
            ))
        }
    }
}

/// The output timeline's changes, each logged once (a receiver time jump, the system date).
fn log_clock_events(core: &mut GatewayCore) {
    for e in core.take_clock_events() {
        tracing::warn!(kind = ?e.kind, "output time: {e}");
    }
}

fn finish(
    core: GatewayCore,
    output: NmeaOutput,
    writer: std::thread::JoinHandle<()>,
    counters: Arc<OutputCounters>,
    writer_stop: Arc<AtomicBool>,
    vision: Option<VisionSummary>,
) -> RunSummary {
    // Dropping the sender lets the writer finish what is queued (it lingers ≤ 500 ms), then exit.
    drop(output);
    let _ = writer.join();
    writer_stop.store(true, Ordering::Relaxed);
    RunSummary {
        nmea: core.stats(),
        gateway: core.gateway_stats(),
        sentences_written: counters.sentences_written.load(Ordering::Relaxed),
        sentences_dropped: counters.sentences_dropped.load(Ordering::Relaxed),
        output_reopens: counters.reopens.load(Ordering::Relaxed),
        vision,
    }
}

/// Frames decoded ahead of the SLAM in a replay.
const REPLAY_FRAME_QUEUE: usize = 8;

/// Totals of a dataset replay.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ReplayCounts {
    pub frames: usize,
    /// Frames the reader could not decode (counted and skipped).
    pub bad_frames: usize,
}

/// Offline replay, as fast as the machine goes: a `navgate-frames` thread decodes the dataset's
/// frames into a bounded queue (blocking: a replay drops nothing) and the calling thread runs
/// the estimator on each, so PNG decoding never counts in the SLAM's frame time; with the high
/// level its graph runs on a `navgate-graph` worker in lockstep ([`GraphPacing::Lockstep`]: the
/// same numbers on every run). `on_frame` sees every frame's result, with the left image, in
/// frame order; the SIFT outcomes and the final graph are returned.
pub fn replay_dataset(
    mut source: Box<dyn FrameSource>,
    estimator: &mut Estimator,
    topo: Option<Topo>,
    mut on_frame: impl FnMut(&FrameResult, &Estimator, &GrayImage),
) -> Result<ReplayOutcome, PipelineError> {
    let (tx, rx) = std::sync::mpsc::sync_channel(REPLAY_FRAME_QUEUE);
    let reader = std::thread::Builder::new()
        .name("navgate-frames".into())
        .spawn(move || {
            while let Some(frame) = source.next_frame() {
                if tx.send(frame).is_err() {
                    break;
                }
            }
        })
        .map_err(|e| PipelineError::Thread("frames", e))?;
    let pacing = GraphPacing::Lockstep {
        lag_frames: REPLAY_LAG_FRAMES,
    };
    let mut worker = topo.map(|t| GraphWorker::spawn(t, pacing)).transpose()?;
    let mut out = ReplayOutcome::default();
    let mut take = |news: Vec<crate::slam::highlevel::topo::GraphNews>, est: &mut Estimator| {
        for n in news {
            out.sift.extend(est.on_graph_news(n));
        }
    };
    for frame in rx {
        match frame {
            Ok(f) => {
                if let Some(w) = worker.as_mut() {
                    take(w.news(), estimator);
                }
                let t_s = f.t.as_secs_f64();
                let mut result = estimator.step(&f.left, &f.right, t_s);
                let jobs = std::mem::take(&mut result.jobs);
                if let Some(w) = worker.as_mut() {
                    w.send(jobs);
                }
                out.counts.frames += 1;
                on_frame(&result, estimator, &f.left);
            }
            Err(e) => {
                out.counts.bad_frames += 1;
                tracing::warn!("frame skipped: {e}");
            }
        }
    }
    reader.join().map_err(|_| {
        PipelineError::Thread("frames", std::io::Error::other("frame reader panicked"))
    })?;
    if let Some(w) = worker {
        out.sift_dropped = w.sift_dropped;
        let (topo, news) = w.finish()?;
        take(news, estimator);
        out.topo = Some(topo);
    }
    Ok(out)
}

/// What a dataset replay leaves besides its frames' results.
#[derive(Default)]
pub struct ReplayOutcome {
    pub counts: ReplayCounts,
    /// The final graph (MLR converged), with the high level.
    pub topo: Option<Topo>,
    /// Every SIFT fingerprint's outcome, in order.
    pub sift: Vec<SiftOutcome>,
    pub sift_dropped: usize,
}
