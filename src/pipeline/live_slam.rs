//! The daemon's SLAM stage: both levels with GPS fused as the fixes arrive, one frame at a time,
//! on the `navgate-slam` thread (see [`super::run`]).
//!
//! Time: the stage runs on seconds since `t0` (the pipeline's start on the monotonic clock);
//! frames carry their capture time. A fix's time of validity is its receiver UTC placed on the
//! monotonic clock by the smallest `arrival − UTC` seen so far ([`FixClock`]): the epoch that
//! arrived quickest bounds the receiver's output latency, and the serial transfer of a long
//! epoch (≈ 0.6 s for GGA+GSA+GSV+RMC at 9600 baud) does not shift the fix into the future.
//! The tangent plane is the first usable fix's.

use super::graph_worker::{GraphWorker, HighLevelRun};
use super::{step_frame, PipelineError};
use crate::camera::StereoRig;
use crate::gateway::Estimate;
use crate::geo::{Enu, LocalTangentPlane, Wgs84};
use crate::nmea::GpsFix;
use crate::slam::fingerprint::FingerprintConfig;
use crate::slam::gps::{measurement, GpsConfig};
use crate::slam::gps_fusion::{GpsFusion, GpsFusionStats};
use crate::slam::highlevel::HighLevel;
use crate::slam::loop_closure::LoopConfig;
use crate::slam::topo::Topo;
use crate::slam::{LowLevel, LowLevelConfig};
use crate::time::Timestamp;
use crate::vision::GrayImage;
use nalgebra::Vector2;

/// Receiver UTC → monotonic time (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct FixClock {
    /// Smallest `arrival − UTC` seen, ns.
    offset_ns: Option<i128>,
}

impl FixClock {
    /// The time of validity of `fix` on the monotonic clock: `UTC + min(arrival − UTC)`; the
    /// arrival time when the fix has no UTC.
    pub fn valid_at(&mut self, fix: &GpsFix) -> Timestamp {
        let Some(utc_ns) = fix
            .time_of_day
            .zip(fix.date)
            .and_then(|(tod, date)| date.and_time(tod).and_utc().timestamp_nanos_opt())
        else {
            return fix.t;
        };
        let offset = i128::from(fix.t.0) - i128::from(utc_ns);
        let min = self.offset_ns.map_or(offset, |o| o.min(offset));
        self.offset_ns = Some(min);
        Timestamp((i128::from(utc_ns) + min) as i64)
    }
}

/// Counters of the stage.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct LiveSlamStats {
    pub frames: u64,
    pub lost_frames: u64,
    pub fixes_in: u64,
    /// Fixes without a usable measured position (invalid, not measured, no position).
    pub fixes_unusable: u64,
    pub gps: GpsFusionStats,
    pub loops_closed: usize,
    pub sift_dropped: usize,
}

/// Both SLAM levels and the GPS fusion, live.
pub struct LiveSlam {
    slam: LowLevel,
    high: HighLevelRun,
    always_refine: bool,
    gps_cfg: GpsConfig,
    ltp: Option<LocalTangentPlane>,
    clock: FixClock,
    t0: Timestamp,
    speed: f64,
    pub stats: LiveSlamStats,
}

impl LiveSlam {
    /// The thesis's defaults at both levels for `rig`; `t0`: the stage's time origin; `speed`:
    /// how much faster than real the sources play (the SLAM runs on their time, the output's
    /// velocity on the wall clock).
    pub fn new(
        rig: StereoRig,
        dashboard_rows: u32,
        t0: Timestamp,
        speed: f64,
    ) -> Result<Self, PipelineError> {
        let fingerprints = FingerprintConfig::default();
        let cfg = LowLevelConfig::default().under_high_level(fingerprints.ordinary_spacing_m);
        let slam = LowLevel::new(rig, cfg, dashboard_rows);
        let topo = Topo::new(rig, slam.init_params(), LoopConfig::default());
        let gps_cfg = GpsConfig::default();
        let high = HighLevelRun {
            front: HighLevel::new(fingerprints),
            worker: GraphWorker::spawn(topo)?,
            gps: Some(GpsFusion::new(gps_cfg, Vec::new())),
            gps_fix_ms: Vec::new(),
        };
        Ok(Self {
            always_refine: slam.config().track_refine,
            slam,
            high,
            gps_cfg,
            ltp: None,
            clock: FixClock::default(),
            t0,
            speed,
            stats: LiveSlamStats::default(),
        })
    }

    fn t_s(&self, t: Timestamp) -> f64 {
        t.since_ns(self.t0) as f64 * 1e-9 * self.speed
    }

    /// A receiver epoch: queued for the frame at or after its time of validity.
    pub fn on_fix(&mut self, fix: &GpsFix) {
        self.stats.fixes_in += 1;
        if self.ltp.is_none() && fix.valid && fix.quality.is_measured() {
            if let (Some(lat), Some(lon)) = (fix.lat_deg, fix.lon_deg) {
                self.ltp = LocalTangentPlane::new(Wgs84::new(lat, lon, 0.0)).ok();
            }
        }
        let valid_at = self.clock.valid_at(fix);
        let t_s = self.t_s(valid_at);
        let m = self
            .ltp
            .as_ref()
            .and_then(|ltp| measurement(fix, ltp, &self.gps_cfg).ok());
        match (m, self.high.gps.as_mut()) {
            (Some(m), Some(g)) => g.push_fix(t_s, m),
            _ => self.stats.fixes_unusable += 1,
        }
    }

    /// One frame captured at `t`: its estimate on the globe, or `None` until the fixes have
    /// placed the vision frame in the tangent plane.
    pub fn on_frame(
        &mut self,
        t: Timestamp,
        left: &GrayImage,
        right: &GrayImage,
    ) -> Option<Estimate> {
        let t_s = self.t_s(t);
        let (e, frame) = step_frame(
            &mut self.slam,
            Some(&mut self.high),
            left,
            right,
            t_s,
            self.always_refine,
        );
        self.stats.frames += 1;
        self.stats.lost_frames += u64::from(e.lost);
        let frame = frame?;
        let g = self.high.gps.as_ref()?;
        self.stats.gps = g.stats;
        let (p, ltp) = (
            g.enu_from_vehicle(&frame.world_from_vehicle)?,
            self.ltp.as_ref()?,
        );
        let geo = ltp.wgs84_from_enu(Enu::new(p.x, p.z, 0.0));
        let scale = self.high.front.odometry_scale();
        let node_pose = self.high.front.world_from_node()[frame.node];
        let sigma = g.vehicle_sigma_enu_m(&node_pose, &e, scale);
        // The vehicle's forward axis is the camera's z: (0, 1) in the planar (x, z).
        let v = p.rotation() * Vector2::new(0.0, 1.0) * (e.speed_mps * scale * self.speed);
        Some(Estimate {
            t,
            lat_deg: geo.lat_deg,
            lon_deg: geo.lon_deg,
            velocity_en_mps: (v.x, v.y),
            sigma_en_m: sigma,
            gps_fused: g.fused_recently(t_s),
            landmarks: e.landmarks.len(),
            frame_ms: e.times.total_ms,
            lost: e.lost,
        })
    }

    /// Lets the graph worker finish; the final counters.
    pub fn finish(mut self) -> Result<LiveSlamStats, PipelineError> {
        if let Some(g) = &self.high.gps {
            self.stats.gps = g.stats;
        }
        let (_, outcomes, dropped) = self.high.worker.finish()?;
        self.stats.loops_closed = outcomes.iter().filter(|o| o.corrected.is_some()).count();
        self.stats.sift_dropped = dropped;
        Ok(self.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::{NaiveDate, NaiveTime};

    fn fix_at(arrival_ms: i64, utc_ms: u32) -> GpsFix {
        let mut f = GpsFix::empty(Timestamp(arrival_ms * 1_000_000));
        f.date = NaiveDate::from_ymd_opt(2024, 5, 14);
        f.time_of_day = NaiveTime::from_num_seconds_from_midnight_opt(
            36_000 + utc_ms / 1000,
            (utc_ms % 1000) * 1_000_000,
        );
        f
    }

    #[test]
    fn fix_clock_takes_the_quickest_epoch_as_the_latency() {
        let mut c = FixClock::default();
        // Epoch 0 arrived 600 ms after its UTC, epoch 1 only 100 ms after: both are placed on
        // the 100 ms offset from then on.
        let a = c.valid_at(&fix_at(10_600, 0));
        assert_eq!(a, Timestamp(10_600_000_000));
        let b = c.valid_at(&fix_at(11_100, 1000));
        assert_eq!(b, Timestamp(11_100_000_000));
        let d = c.valid_at(&fix_at(12_600, 2000));
        assert_eq!(d, Timestamp(12_100_000_000));
    }

    #[test]
    fn fix_clock_without_utc_uses_the_arrival() {
        let mut c = FixClock::default();
        let f = GpsFix::empty(Timestamp(42));
        assert_eq!(c.valid_at(&f), Timestamp(42));
    }
}
