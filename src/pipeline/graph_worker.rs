//! The graph worker: [`Topo`] (fingerprints, SIFT loops, MLR) on its own `navgate-graph`
//! thread, fed by the frame side through a bounded queue.

use super::PipelineError;
use crate::slam::gps_fusion::GpsFusion;
use crate::slam::graph::Pose2;
use crate::slam::highlevel::{GraphRequest, HighLevel};
use crate::slam::topo::{Odometry, SiftOutcome, Topo};
use crate::vision::GrayImage;
use std::time::Duration;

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
    pub(super) fn send(&mut self, requests: &[GraphRequest], left: &GrayImage, right: &GrayImage) {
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
    pub(super) fn latest_correction(&mut self) -> Option<Vec<Pose2>> {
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
