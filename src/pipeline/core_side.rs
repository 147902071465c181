//! The core thread's side of the camera: the SLAM's news into the gateway, the fixes out to
//! the SLAM, the mode changes logged, and the [`Snapshot`] refreshed at every cycle.

use super::live_slam::LiveSlamStats;
use super::vision_stage::{VisionStage, Watch};
use super::PipelineError;
use crate::gateway::{passthrough_kind, GatewayCore, Mode, OutputCycle, Transition};
use crate::nmea::FixKind;
use crate::outputs::nmea_port::OutputCounters;
use crate::time::Timestamp;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// The camera side's totals.
#[derive(Debug, Clone, serde::Serialize)]
pub struct VisionSummary {
    pub slam: LiveSlamStats,
    pub frames_captured: u64,
    pub frames_dropped: u64,
    pub bad_frames: u64,
    /// Fixes the SLAM could not take (its queue was full).
    pub fixes_lost: u64,
    /// Times the output lost GPS (into `vision`, `predicting` or `none` from a mode with it).
    pub outages: u64,
    pub transitions: Vec<Transition>,
}

/// The daemon's state for the panel and the CLI's status line, refreshed at every cycle.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Snapshot {
    /// Which sources carry the output (`None` without a camera).
    pub mode: Option<Mode>,
    pub last_cycle: Option<SnapshotFix>,
    /// Seconds since the last usable fix, while GPS is lost.
    pub outage_s: Option<f64>,
    /// A stored route map carries the estimate (its constraints within the last tens of
    /// metres, no fix fused).
    pub map: bool,
    pub landmarks: usize,
    pub frame_ms: f64,
    pub frames: u64,
    pub frames_dropped: u64,
    pub bad_sentences: u64,
    pub sentences_dropped: u64,
    pub loops_closed: usize,
    pub outages: u64,
    /// The latest mode changes (at most [`SNAPSHOT_TRANSITIONS`]).
    pub transitions: Vec<Transition>,
}

/// Mode changes kept in the snapshot.
pub const SNAPSHOT_TRANSITIONS: usize = 32;

/// The last output cycle, in brief.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SnapshotFix {
    pub kind: String,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// `sqrt(σ_lat² + σ_lon²)`, metres.
    pub sigma_m: Option<f64>,
}

/// The core thread's state besides the gateway: the camera side and the snapshot.
pub(super) struct CoreSide {
    pub(super) vision: Option<VisionStage>,
    pub(super) snapshot: Snapshot,
    pub(super) publish: Arc<Watch<Snapshot>>,
    pub(super) transitions: Vec<Transition>,
    pub(super) outages: u64,
    pub(super) last_usable_fix: Option<Timestamp>,
    pub(super) counters: Arc<OutputCounters>,
}

impl CoreSide {
    /// Before the bytes: the SLAM's latest frame to the gateway.
    pub(super) fn take_news(&mut self, core: &mut GatewayCore, now: Timestamp) {
        if let Some(n) = self.vision.as_ref().and_then(|v| v.news.take()) {
            if let Some(e) = &n.estimate {
                self.snapshot.landmarks = e.landmarks;
                self.snapshot.map = e.map && !e.gps_fused;
                self.snapshot.frame_ms = e.frame_ms;
            }
            core.on_frame(n.t, n.estimate, now);
        }
    }

    /// After the bytes: fixes to the SLAM, mode changes logged.
    pub(super) fn after_bytes(&mut self, core: &mut GatewayCore) {
        let Some(v) = &mut self.vision else {
            return;
        };
        for f in core.take_kept_fixes() {
            if passthrough_kind(&f) == FixKind::Gps {
                self.last_usable_fix = Some(f.t);
            }
            v.send_fix(f);
        }
        for t in core.take_transitions() {
            let had_gps = matches!(t.from, Mode::Fused | Mode::Gps);
            if had_gps && matches!(t.to, Mode::Vision | Mode::Predicting | Mode::None) {
                self.outages += 1;
            }
            tracing::warn!(from = ?t.from, to = ?t.to, reason = t.reason, "output mode");
            self.snapshot.transitions.push(t);
            if self.snapshot.transitions.len() > SNAPSHOT_TRANSITIONS {
                self.snapshot.transitions.remove(0);
            }
            self.transitions.push(t);
        }
    }

    pub(super) fn on_cycle(&mut self, core: &GatewayCore, c: &OutputCycle) {
        let s = &mut self.snapshot;
        s.mode = core.mode();
        s.last_cycle = Some(SnapshotFix {
            kind: format!("{:?}", c.fix.kind).to_lowercase(),
            lat_deg: c.fix.lat_deg,
            lon_deg: c.fix.lon_deg,
            sigma_m: c.fix.sigma.map(|x| x.lat_m.hypot(x.lon_m)),
        });
        let gps_lost = matches!(s.mode, Some(Mode::Vision | Mode::Predicting | Mode::None));
        s.outage_s = match (gps_lost, self.last_usable_fix) {
            (true, Some(f)) => Some(c.t.since_ns(f) as f64 * 1e-9),
            _ => None,
        };
        s.bad_sentences = core.stats().bad();
        s.sentences_dropped = self.counters.sentences_dropped.load(Ordering::Relaxed);
        s.outages = self.outages;
        if let Some(v) = &self.vision {
            s.frames = v.camera.frames.load(Ordering::Relaxed);
            s.frames_dropped = v.camera.dropped.load(Ordering::Relaxed);
            if let Ok(st) = v.slam_stats.lock() {
                s.loops_closed = st.estimator.loops_closed as usize;
            }
        }
        self.publish.publish(s.clone());
    }

    pub(super) fn finish(self) -> Result<Option<VisionSummary>, PipelineError> {
        let Some(v) = self.vision else {
            return Ok(None);
        };
        let camera = v.camera.clone();
        let fixes_lost = v.fixes_lost;
        let slam = v.finish()?;
        Ok(Some(VisionSummary {
            slam,
            frames_captured: camera.frames.load(Ordering::Relaxed),
            frames_dropped: camera.dropped.load(Ordering::Relaxed),
            bad_frames: camera.bad.load(Ordering::Relaxed),
            fixes_lost,
            outages: self.outages,
            transitions: self.transitions,
        }))
    }
}
