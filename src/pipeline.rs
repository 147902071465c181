//! The only place that wires the stages: GPS source thread → core loop thread → navigator port.
//!
//! ```text
//! sensors::gps_serial ──SourceEvent (bounded 64, blocking send: GPS data is never dropped)──▶
//!   "navgate-core" thread: GatewayCore (decoder → epochs → output policy), ticks every ≤ 10 ms
//!   ──Cycle (bounded 4, try_send: a stale cycle is dropped and counted)──▶ outputs::nmea_port
//! ```
//! `navgate replay` ([`replay_dataset`]): a frame-decoding thread feeds the SLAM on the calling
//! thread through a bounded queue; with the high level, a `navgate-graph` worker
//! ([`GraphWorker`]) takes the fingerprint nodes and SIFT fingerprints (bounded
//! [`GRAPH_QUEUE`]; a node is never dropped, a SIFT fingerprint is when the worker lags) and
//! sends back MLR's corrected node poses, which the frame loop picks up without waiting.
//!
//! A regular file as GPS input is replayed on the 9600-baud fake clock of
//! [`crate::gateway::replay`] (deterministic, as fast as the machine goes).

use crate::config::Config;
use crate::gateway::{replay, GatewayCore, GatewayStats, OutputCycle, ReplayEvent};
use crate::nmea::NmeaStats;
use crate::outputs::nmea_port::{Cycle, NmeaOutput, OutputCounters, OutputTarget};
use crate::sensors::dataset::FrameSource;
use crate::sensors::gps_serial::{spawn_gps_reader, GpsInputSpec, SourceEvent};
use crate::slam::gps_fusion::GpsFusion;
use crate::slam::graph::Pose2;
use crate::slam::highlevel::{GraphRequest, HighLevel, HighLevelFrame};
use crate::slam::topo::{Odometry, SiftOutcome, Topo};
use crate::slam::{LocalEstimate, LowLevel};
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

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("GPS input: {0}")]
    Source(#[from] crate::sensors::SensorError),
    #[error("navigator output: {0}")]
    Output(#[from] crate::outputs::OutputError),
    #[error("cannot start the {0} thread: {1}")]
    Thread(&'static str, std::io::Error),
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
}

/// Where the pipeline reads and writes.
pub struct PipelineIo {
    pub gps: PathBuf,
    pub output: OutputTarget,
    /// Set to [`Timestamp::now`] (ns, at least 1) on every pass of the core loop: the health
    /// loop's proof of life for the service watchdog.
    pub heartbeat: Arc<std::sync::atomic::AtomicI64>,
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
    io: PipelineIo,
    shutdown: Arc<AtomicBool>,
    mut on_event: impl FnMut(PipelineEvent) + Send + 'static,
) -> Result<RunSummary, PipelineError> {
    // The core stops on `shutdown`; the reader and the writer have their own flags, set after
    // the core has stopped, so the writer can first finish what is queued.
    let writer_stop = Arc::new(AtomicBool::new(false));
    let reader_stop = Arc::new(AtomicBool::new(false));
    let counters = Arc::new(OutputCounters::default());
    let (output, writer) = NmeaOutput::spawn(io.output, counters.clone(), writer_stop.clone())?;
    let date_hint = Some(chrono::Utc::now().date_naive());
    let mut core = GatewayCore::new(cfg.gateway(), date_hint);

    let heartbeat = io.heartbeat.clone();
    beat(&heartbeat);
    let is_file = std::fs::metadata(&io.gps)
        .map(|m| m.is_file())
        .unwrap_or(false);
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
        on_event(PipelineEvent::SourceEnded);
        return Ok(finish(core, output, writer, counters, writer_stop));
    }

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
                match rx.recv_timeout(wait) {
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
                for c in cycles.drain(..) {
                    output.send(Cycle { t: c.t, sentences: c.sentences.clone() });
                    on_event(PipelineEvent::Cycle(Box::new(c)));
                }
            }
            (core, output)
        })
        .map_err(|e| PipelineError::Thread("core", e))?;
    let joined = core_thread.join();
    reader_stop.store(true, Ordering::Relaxed);
    let _ = reader.join();
    match joined {
        Ok((core, output)) => Ok(finish(core, output, writer, counters, writer_stop)),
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

fn finish(
    core: GatewayCore,
    output: NmeaOutput,
    writer: std::thread::JoinHandle<()>,
    counters: Arc<OutputCounters>,
    writer_stop: Arc<AtomicBool>,
) -> RunSummary {
    // Dropping the sender lets the writer finish what is queued (it lingers ≤ 500 ms), then exit.
    drop(output);
    let _ = writer.join();
    writer_stop.store(true, Ordering::Relaxed);
    RunSummary {
        nmea: core.stats(),
        gateway: core.gateway.stats,
        sentences_written: counters.sentences_written.load(Ordering::Relaxed),
        sentences_dropped: counters.sentences_dropped.load(Ordering::Relaxed),
        output_reopens: counters.reopens.load(Ordering::Relaxed),
    }
}

/// Jobs queued for the graph worker (nodes come every ~10 m, SIFT fingerprints at turns).
pub const GRAPH_QUEUE: usize = 64;

/// What the frame loop hands the graph worker.
enum GraphJob {
    Node {
        odometry: Odometry,
        travelled_m: f64,
    },
    Sift {
        node: usize,
        left: GrayImage,
        right: GrayImage,
    },
    Anchor {
        node: usize,
        world_from_node: Pose2,
        covariance: nalgebra::Matrix3<f64>,
    },
}

/// What the graph worker reports: a SIFT fingerprint's outcome (with MLR's first step after a
/// loop), or a further step's correction while the loop converges.
enum GraphNews {
    Sift(SiftOutcome),
    Refined(Vec<Pose2>),
}

/// The worker refines an unconverged loop correction after this long without a job.
const GRAPH_IDLE: Duration = Duration::from_millis(5);

/// The graph worker: [`Topo`] on its own thread.
pub struct GraphWorker {
    jobs: std::sync::mpsc::SyncSender<GraphJob>,
    news: std::sync::mpsc::Receiver<GraphNews>,
    handle: std::thread::JoinHandle<Topo>,
    /// SIFT fingerprints dropped because the worker lagged.
    pub sift_dropped: usize,
    /// Every SIFT fingerprint's outcome, in order.
    pub outcomes: Vec<SiftOutcome>,
}

impl GraphWorker {
    /// Starts the `navgate-graph` thread around `topo`.
    pub fn spawn(mut topo: Topo) -> Result<Self, PipelineError> {
        let (jobs, job_rx) = std::sync::mpsc::sync_channel::<GraphJob>(GRAPH_QUEUE);
        let (news_tx, news) = std::sync::mpsc::channel();
        let handle = std::thread::Builder::new()
            .name("navgate-graph".into())
            .spawn(move || loop {
                use std::sync::mpsc::RecvTimeoutError;
                match job_rx.recv_timeout(GRAPH_IDLE) {
                    Ok(GraphJob::Node {
                        odometry,
                        travelled_m,
                    }) => {
                        topo.add_node(&odometry, travelled_m);
                    }
                    Ok(GraphJob::Sift { node, left, right }) => {
                        let _ = news_tx.send(GraphNews::Sift(topo.add_sift(node, &left, &right)));
                    }
                    Ok(GraphJob::Anchor {
                        node,
                        world_from_node,
                        covariance,
                    }) => {
                        topo.add_anchor(node, world_from_node, &covariance);
                    }
                    Err(RecvTimeoutError::Timeout) => {
                        if let Some(nodes) = topo.refine() {
                            let _ = news_tx.send(GraphNews::Refined(nodes));
                        }
                    }
                    Err(RecvTimeoutError::Disconnected) => break topo,
                }
            })
            .map_err(|e| PipelineError::Thread("graph", e))?;
        Ok(Self {
            jobs,
            news,
            handle,
            sift_dropped: 0,
            outcomes: Vec::new(),
        })
    }

    /// Passes one frame's requests on: nodes always (blocking only if 64 are queued), SIFT
    /// fingerprints only if there is room.
    fn send(&mut self, requests: &[GraphRequest], left: &GrayImage, right: &GrayImage) {
        for r in requests {
            match *r {
                GraphRequest::Node {
                    odometry,
                    travelled_m,
                    ..
                } => {
                    let _ = self.jobs.send(GraphJob::Node {
                        odometry,
                        travelled_m,
                    });
                }
                GraphRequest::Anchor {
                    node,
                    world_from_node,
                    covariance,
                } => {
                    let _ = self.jobs.send(GraphJob::Anchor {
                        node,
                        world_from_node,
                        covariance,
                    });
                }
                GraphRequest::Sift { node } => {
                    let job = GraphJob::Sift {
                        node,
                        left: left.clone(),
                        right: right.clone(),
                    };
                    if self.jobs.try_send(job).is_err() {
                        self.sift_dropped += 1;
                    }
                }
            }
        }
    }

    /// The latest correction that arrived since the last call, if any (never waits).
    fn latest_correction(&mut self) -> Option<Vec<Pose2>> {
        let mut latest = None;
        while let Ok(news) = self.news.try_recv() {
            match news {
                GraphNews::Sift(o) => {
                    if let Some(c) = &o.corrected {
                        latest = Some(c.clone());
                    }
                    self.outcomes.push(o);
                }
                GraphNews::Refined(nodes) => latest = Some(nodes),
            }
        }
        latest
    }

    /// Lets the worker finish its queue and returns the final graph with every outcome.
    pub fn finish(mut self) -> Result<(Topo, Vec<SiftOutcome>, usize), PipelineError> {
        drop(self.jobs);
        let mut topo = self.handle.join().map_err(|_| {
            PipelineError::Thread("graph", std::io::Error::other("graph worker panicked"))
        })?;
        topo.finish();
        for news in self.news.try_iter() {
            if let GraphNews::Sift(o) = news {
                self.outcomes.push(o);
            }
        }
        Ok((topo, self.outcomes, self.sift_dropped))
    }
}

/// The high level of a replay: the frame-side [`HighLevel`] and its worker.
pub struct HighLevelRun {
    pub front: HighLevel,
    pub worker: GraphWorker,
    /// GPS fused at both levels (`replay --gps on`).
    pub gps: Option<GpsFusion>,
    /// Wall time of each fix's fusion on the frame side (the frames that took one), ms.
    pub gps_fix_ms: Vec<f64>,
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
/// `slam` on each, so PNG decoding never counts in the SLAM's frame time. `on_estimate` sees (with the left image)
/// every estimate in frame order.
///
/// With `high`, each estimate goes to the high level, its requests to the graph worker, a
/// hand-over it asks for to `slam`, and the worker's corrections back to it; `on_estimate`
/// then also gets the frame's [`HighLevelFrame`].
pub fn replay_dataset(
    mut source: Box<dyn FrameSource>,
    slam: &mut LowLevel,
    mut high: Option<&mut HighLevelRun>,
    mut on_estimate: impl FnMut(&LocalEstimate, &GrayImage, Option<(&HighLevelFrame, &HighLevelRun)>),
) -> Result<ReplayCounts, PipelineError> {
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
    let mut counts = ReplayCounts::default();
    let always_refine = slam.config().track_refine;
    for frame in rx {
        match frame {
            Ok(f) => {
                let t_s = f.t.as_secs_f64();
                if high
                    .as_deref()
                    .and_then(|h| h.gps.as_ref())
                    .is_some_and(|g| g.fix_due(t_s))
                {
                    // Fingerprints in step with the fixes: this frame starts the fix's node.
                    slam.request_handover();
                }
                let estimate = slam.step(&f.left, &f.right, t_s);
                counts.frames += 1;
                let frame = high.as_deref_mut().map(|h| {
                    if let Some(c) = h.worker.latest_correction() {
                        h.front.apply_correction(&c);
                    }
                    let mut frame = h.front.on_estimate(&estimate);
                    if let Some(g) = h.gps.as_mut() {
                        let before = (g.stats.fused, g.stats.rejected, g.stats.aligning);
                        let started = std::time::Instant::now();
                        g.on_estimate(&estimate, &mut h.front, &mut frame);
                        let took_ms = started.elapsed().as_secs_f64() * 1e3;
                        if (g.stats.fused, g.stats.rejected, g.stats.aligning) != before {
                            h.gps_fix_ms.push(took_ms);
                        }
                        if g.config().refine_without_fixes {
                            slam.set_track_refine(always_refine || !g.fused_recently(t_s));
                        }
                    }
                    h.worker.send(&frame.requests, &f.left, &f.right);
                    if frame.request_handover {
                        slam.request_handover();
                    }
                    frame
                });
                on_estimate(&estimate, &f.left, frame.as_ref().zip(high.as_deref()));
            }
            Err(e) => {
                counts.bad_frames += 1;
                tracing::warn!("frame skipped: {e}");
            }
        }
    }
    reader.join().map_err(|_| {
        PipelineError::Thread("frames", std::io::Error::other("frame reader panicked"))
    })?;
    Ok(counts)
}
