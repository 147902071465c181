//! The graph worker: [`Topo`] (fingerprints, SIFT loops, MLR) on its own `navgate-graph`
//! thread, fed with the estimator's [`GraphJob`]s through a bounded queue, answering with
//! [`GraphNews`].
//!
//! Two pacings:
//! - [`GraphPacing::Free`] (the daemon): the worker does the jobs as they come and an MLR step
//!   whenever it has been idle for 5 ms; the frame side takes whatever news has arrived and
//!   never waits. The frame at which a correction lands depends on the machine.
//! - [`GraphPacing::Lockstep`] (`navgate replay`): every frame's jobs end with a mark; the worker
//!   answers each mark after the frame's jobs and one MLR step, and the frame side, before
//!   frame `k`, waits for the answer to frame `k − lag`. The worker still runs beside the
//!   frames (up to `lag` frames behind), and the frame at which each correction lands is fixed,
//!   so a replay gives the same numbers on every run and every machine.

use super::PipelineError;
use crate::slam::highlevel::topo::{GraphJob, GraphNews, Topo};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::time::Duration;

/// Jobs queued for the graph worker (nodes come every ~10 m, SIFT fingerprints at turns).
pub const GRAPH_QUEUE: usize = 64;

/// The worker refines an unconverged correction after this long without a job.
const GRAPH_IDLE: Duration = Duration::from_millis(5);

/// How the frame side and the worker keep pace (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraphPacing {
    Free,
    /// The worker may be this many frames behind (at least 1).
    Lockstep {
        lag_frames: usize,
    },
}

/// Frames the replay's worker may lag (≈ 0.3 s at 30 fps: a SIFT fingerprint's time).
pub const REPLAY_LAG_FRAMES: usize = 10;

/// Work done on the worker with its graph (the daemon's route map checkpoints).
pub type GraphTask = Box<dyn FnOnce(&Topo) + Send>;

enum Message {
    Job(GraphJob),
    Task(GraphTask),
    /// End of a frame's jobs (lockstep).
    Mark,
}

enum Reply {
    News(GraphNews),
    /// A frame's jobs are done (lockstep).
    Marked,
}

/// The graph worker: [`Topo`] on its own thread.
pub struct GraphWorker {
    jobs: SyncSender<Message>,
    replies: Receiver<Reply>,
    handle: std::thread::JoinHandle<Topo>,
    pacing: GraphPacing,
    /// Marks sent and not yet answered (lockstep).
    marks_pending: usize,
    /// SIFT fingerprints dropped because the worker lagged.
    pub sift_dropped: usize,
}

impl GraphWorker {
    /// Starts the `navgate-graph` thread around `topo`.
    pub fn spawn(mut topo: Topo, pacing: GraphPacing) -> Result<Self, PipelineError> {
        let (jobs, job_rx) = std::sync::mpsc::sync_channel::<Message>(GRAPH_QUEUE);
        let (reply_tx, replies) = std::sync::mpsc::channel();
        let free = pacing == GraphPacing::Free;
        let handle = std::thread::Builder::new()
            .name("navgate-graph".into())
            .spawn(move || loop {
                let message = if free {
                    job_rx.recv_timeout(GRAPH_IDLE)
                } else {
                    job_rx.recv().map_err(|_| RecvTimeoutError::Disconnected)
                };
                match message {
                    Ok(Message::Job(job)) => {
                        if let Some(news) = topo.run_job(job) {
                            let _ = reply_tx.send(Reply::News(news));
                        }
                    }
                    Ok(Message::Task(task)) => task(&topo),
                    Ok(Message::Mark) => {
                        if let Some(news) = topo.idle_step() {
                            let _ = reply_tx.send(Reply::News(news));
                        }
                        let _ = reply_tx.send(Reply::Marked);
                    }
                    Err(RecvTimeoutError::Timeout) => {
                        if let Some(news) = topo.idle_step() {
                            let _ = reply_tx.send(Reply::News(news));
                        }
                    }
                    Err(RecvTimeoutError::Disconnected) => break topo,
                }
            })
            .map_err(|e| PipelineError::Thread("graph", e))?;
        Ok(Self {
            jobs,
            replies,
            handle,
            pacing,
            marks_pending: 0,
            sift_dropped: 0,
        })
    }

    /// Passes one frame's jobs on. Free: nodes and anchors always (blocking only if
    /// [`GRAPH_QUEUE`] are queued), a SIFT fingerprint only if there is room. Lockstep: all,
    /// then the frame's mark.
    pub fn send(&mut self, jobs: Vec<GraphJob>) {
        for job in jobs {
            if self.pacing == GraphPacing::Free && job.droppable() {
                if self.jobs.try_send(Message::Job(job)).is_err() {
                    self.sift_dropped += 1;
                }
            } else {
                let _ = self.jobs.send(Message::Job(job));
            }
        }
        if let GraphPacing::Lockstep { .. } = self.pacing {
            if self.jobs.send(Message::Mark).is_ok() {
                self.marks_pending += 1;
            }
        }
    }

    /// Runs `task` on the worker with its graph, after the jobs queued; `false` (dropped)
    /// when the queue is full.
    pub fn run_task(&mut self, task: GraphTask) -> bool {
        self.jobs.try_send(Message::Task(task)).is_ok()
    }

    /// The news for the next frame. Free: what has arrived (never waits). Lockstep: waits
    /// until at most `lag_frames` frames are unanswered, and returns the news up to the last
    /// answered mark.
    pub fn news(&mut self) -> Vec<GraphNews> {
        let mut out = Vec::new();
        match self.pacing {
            GraphPacing::Free => {
                while let Ok(Reply::News(n)) = self.replies.try_recv() {
                    out.push(n);
                }
            }
            GraphPacing::Lockstep { lag_frames } => {
                while self.marks_pending > lag_frames.max(1) - 1 {
                    match self.replies.recv() {
                        Ok(Reply::News(n)) => out.push(n),
                        Ok(Reply::Marked) => self.marks_pending -= 1,
                        // The worker is gone: nothing more will come.
                        Err(_) => {
                            self.marks_pending = 0;
                        }
                    }
                }
            }
        }
        out
    }

    /// Lets the worker finish its queue and MLR converge: the final graph and the news not
    /// yet taken (with every SIFT outcome among them).
    pub fn finish(self) -> Result<(Topo, Vec<GraphNews>), PipelineError> {
        drop(self.jobs);
        let mut topo = self.handle.join().map_err(|_| {
            PipelineError::Thread("graph", std::io::Error::other("graph worker panicked"))
        })?;
        topo.finish();
        let news = self
            .replies
            .try_iter()
            .filter_map(|r| match r {
                Reply::News(n) => Some(n),
                Reply::Marked => None,
            })
            .collect();
        Ok((topo, news))
    }
}
