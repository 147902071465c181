//! The camera side of the daemon: the `navgate-camera` capture thread and the `navgate-slam`
//! thread (both SLAM levels with GPS, [`LiveSlam`]; MLR on its own `navgate-graph` worker).
//!
//! ```text
//! camera ──CameraFrame (bounded 4, drop oldest)──▶ navgate-slam ◀──GpsFix (bounded 256, never dropped)── core
//! navgate-slam ──FrameNews (a watch: the latest only)──▶ core (output cycles)
//! ```

use super::live_slam::{LiveSlam, LiveSlamStats};
use super::PipelineError;
use crate::gateway::Estimate;
use crate::nmea::GpsFix;
use crate::sensors::camera::{spawn_camera, CameraCounters, Pacing};
use crate::sensors::FrameSource;
use crate::time::Timestamp;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Nice steps of the SLAM thread below the real-time path (the graph worker's are the same).
pub const SLAM_NICE: i32 = 5;

/// Frames queued between capture and SLAM.
const FRAME_QUEUE: usize = 4;
/// Fixes queued for the SLAM (a minute of a 4 Hz receiver; a full queue means the SLAM thread
/// is stuck, and the fix is then counted as lost).
const FIX_QUEUE: usize = 256;

/// Where the frames come from, and at what pace.
pub struct CameraInput {
    pub source: Box<dyn FrameSource>,
    pub pacing: Pacing,
    /// For the log: what the source is.
    pub name: String,
    /// The daemon's `[slam]` and `[fusion]`.
    pub estimator: crate::slam::EstimatorConfig,
    /// The stored route map driven or learnt.
    pub route: Option<super::route::RouteSession>,
}

/// What the SLAM thread says of its latest frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameNews {
    /// Capture time of the frame.
    pub t: Timestamp,
    /// Its estimate, once on the globe.
    pub estimate: Option<Estimate>,
}

/// A single-slot channel holding the latest value (a watch).
#[derive(Debug)]
pub struct Watch<T> {
    slot: Mutex<Option<T>>,
}

impl<T> Default for Watch<T> {
    fn default() -> Self {
        Self {
            slot: Mutex::new(None),
        }
    }
}

impl<T: Clone> Watch<T> {
    /// The latest value, leaving it in place.
    pub fn latest(&self) -> Option<T> {
        self.slot.lock().ok().and_then(|s| s.clone())
    }
}

impl<T> Watch<T> {
    pub fn publish(&self, v: T) {
        if let Ok(mut s) = self.slot.lock() {
            *s = Some(v);
        }
    }

    /// The value published since the last take, if any.
    pub fn take(&self) -> Option<T> {
        self.slot.lock().ok().and_then(|mut s| s.take())
    }
}

/// The running camera side.
pub struct VisionStage {
    pub news: Arc<Watch<FrameNews>>,
    fixes: crossbeam_channel::Sender<GpsFix>,
    pub camera: Arc<CameraCounters>,
    pub slam_stats: Arc<Mutex<LiveSlamStats>>,
    pub fixes_lost: u64,
    stop: Arc<AtomicBool>,
    camera_thread: std::thread::JoinHandle<()>,
    slam_thread: std::thread::JoinHandle<Result<LiveSlamStats, PipelineError>>,
}

impl VisionStage {
    /// Starts capture and SLAM; dataset time 0 of the camera is the SLAM's time origin.
    pub fn spawn(mut input: CameraInput) -> Result<Self, PipelineError> {
        let rig = *input.source.rig();
        let dashboard_rows = input.source.dashboard_rows();
        let stop = Arc::new(AtomicBool::new(false));
        let camera = Arc::new(CameraCounters::default());
        let pacing = input.pacing;
        let (camera_thread, frames) = spawn_camera(
            input.source,
            pacing,
            FRAME_QUEUE,
            stop.clone(),
            camera.clone(),
        )
        .map_err(|e| PipelineError::Thread("camera", e))?;
        let (fixes, fix_rx) = crossbeam_channel::bounded::<GpsFix>(FIX_QUEUE);
        let news = Arc::new(Watch::default());
        let slam_stats = Arc::new(Mutex::new(LiveSlamStats::default()));
        let (news_tx, stats_tx, slam_stop) = (news.clone(), slam_stats.clone(), stop.clone());
        let mut slam = LiveSlam::new(
            rig,
            &input.estimator,
            dashboard_rows,
            pacing.start_t,
            pacing.speed,
            input.route.take(),
        )?;
        let slam_thread = std::thread::Builder::new()
            .name("navgate-slam".into())
            .spawn(move || {
                crate::time::lower_thread_priority(SLAM_NICE);
                let tick = crossbeam_channel::tick(Duration::from_millis(50));
                let mut frames_open = true;
                while !slam_stop.load(Ordering::Relaxed) {
                    crossbeam_channel::select! {
                        recv(fix_rx) -> f => match f {
                            Ok(f) => slam.on_fix(&f),
                            Err(_) => break,
                        },
                        recv(frames) -> f => match f {
                            Ok(f) => {
                                let estimate = slam.on_frame(f.t, &f.left, &f.right);
                                news_tx.publish(FrameNews { t: f.t, estimate });
                                if let Ok(mut s) = stats_tx.lock() {
                                    *s = slam.stats();
                                }
                            }
                            // The camera ended: keep taking fixes until told to stop.
                            Err(_) if frames_open => frames_open = false,
                            Err(_) => {}
                        },
                        recv(tick) -> _ => {}
                    }
                    if !frames_open {
                        // Only fixes and ticks can wake the loop from now on.
                        while let Ok(f) = fix_rx.try_recv() {
                            slam.on_fix(&f);
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    }
                }
                slam.finish()
            })
            .map_err(|e| PipelineError::Thread("slam", e))?;
        Ok(Self {
            news,
            fixes,
            camera,
            slam_stats,
            fixes_lost: 0,
            stop,
            camera_thread,
            slam_thread,
        })
    }

    /// A receiver epoch for the SLAM (never blocks the caller).
    pub fn send_fix(&mut self, fix: GpsFix) {
        if self.fixes.try_send(fix).is_err() {
            self.fixes_lost += 1;
        }
    }

    /// Stops capture and SLAM; the SLAM's final counters.
    pub fn finish(self) -> Result<LiveSlamStats, PipelineError> {
        self.stop.store(true, Ordering::Relaxed);
        drop(self.fixes);
        let _ = self.camera_thread.join();
        self.slam_thread.join().map_err(|_| {
            PipelineError::Thread("slam", std::io::Error::other("SLAM thread panicked"))
        })?
    }
}
