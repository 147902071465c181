//! The daemon's SLAM stage: both levels with GPS fused as the fixes arrive, one frame at a time,
//! on the `navgate-slam` thread (see [`super::run`]).
//!
//! Time: the stage runs on seconds since `t0` (the pipeline's start on the monotonic clock);
//! frames carry their capture time. A fix's time of validity is its receiver UTC placed on the
//! monotonic clock by the smallest `arrival − UTC` seen so far ([`FixClock`]): the epoch that
//! arrived quickest bounds the receiver's output latency, and the serial transfer of a long
//! epoch (≈ 0.6 s for GGA+GSA+GSV+RMC at 9600 baud) does not shift the fix into the future.
//! The tangent plane is the first usable fix's.

use super::graph_worker::{GraphPacing, GraphWorker};
use super::route::{
    drive_matches, georef_of, learn_map, LearnPlan, MapSaver, RouteSession, SaveJob,
};
use super::PipelineError;
use crate::camera::StereoRig;
use crate::gateway::Estimate;
use crate::maps::refresh::DriveMatch;
use crate::nmea::GpsFix;
use crate::slam::{Estimator, EstimatorConfig, EstimatorStats};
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

/// Counters of the stage: the estimator's, and the SIFT fingerprints the worker could not
/// take in time.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct LiveSlamStats {
    #[serde(flatten)]
    pub estimator: EstimatorStats,
    pub sift_dropped: usize,
}

/// A route map learnt live: its plan, its saver, when the next checkpoint is due, and which
/// live fingerprints the stored map matched.
struct LiveRoute {
    plan: LearnPlan,
    saver: MapSaver,
    every_m: f64,
    next_at_m: f64,
    matches: Vec<DriveMatch>,
}

/// The estimator, live: its graph on the worker, its times on the pipeline's clock.
pub struct LiveSlam {
    estimator: Estimator,
    worker: GraphWorker,
    clock: FixClock,
    t0: Timestamp,
    speed: f64,
    learning: Option<LiveRoute>,
}

impl LiveSlam {
    /// The estimator configured by `cfg` (the daemon's `[slam]` and `[fusion]`) for `rig`;
    /// `t0`: the stage's time origin; `speed`: how much faster than real the sources play (the
    /// SLAM runs on their time, the output's velocity on the wall clock).
    pub fn new(
        rig: StereoRig,
        cfg: &EstimatorConfig,
        dashboard_rows: u32,
        t0: Timestamp,
        speed: f64,
        route: Option<RouteSession>,
    ) -> Result<Self, PipelineError> {
        let mut cfg = cfg.clone();
        if let Some(r) = &route {
            r.configure(&mut cfg);
        }
        let (mut estimator, topo) = Estimator::new(rig, &cfg, dashboard_rows)?;
        let mut topo = topo.ok_or(PipelineError::NoHighLevel)?;
        let mut learning = None;
        if let Some(r) = route {
            r.attach(&mut estimator, Some(&mut topo))
                .map_err(|e| PipelineError::Route(format!("{e:#}")))?;
            if r.learn {
                let every_m = r.save_every_km * 1e3;
                let plan = r.plan();
                let saver = r
                    .into_saver()
                    .map_err(|e| PipelineError::Route(format!("{e:#}")))?;
                learning = Some(LiveRoute {
                    plan,
                    saver,
                    every_m,
                    next_at_m: every_m,
                    matches: Vec::new(),
                });
            }
        }
        Ok(Self {
            estimator,
            worker: GraphWorker::spawn(topo, GraphPacing::Free)?,
            clock: FixClock::default(),
            t0,
            speed,
            learning,
        })
    }

    /// A checkpoint of the learnt map when `every_m` more were driven: the frame side copied,
    /// the map made on the graph worker, saved by the saver (the frame loop only copies).
    fn checkpoint(&mut self) {
        let Some(l) = self.learning.as_mut() else {
            return;
        };
        let Some(front) = self.estimator.high_level() else {
            return;
        };
        if front.travelled_m() < l.next_at_m {
            return;
        }
        let Some(georef) = georef_of(&self.estimator) else {
            return;
        };
        let Some(tx) = l.saver.sender() else {
            return;
        };
        l.next_at_m = front.travelled_m() + l.every_m;
        let (front, plan, matches) = (front.clone(), l.plan.clone(), l.matches.clone());
        let task = Box::new(move |topo: &crate::slam::highlevel::topo::Topo| {
            let started = std::time::Instant::now();
            match learn_map(&plan, &front, topo, Some(georef), &matches) {
                Ok((map, refresh)) => {
                    let make_ms = started.elapsed().as_secs_f64() * 1e3;
                    // Full: the previous checkpoint is still being saved; the next one comes.
                    let _ = tx.try_send(SaveJob {
                        map,
                        refresh,
                        make_ms,
                    });
                }
                Err(e) => tracing::warn!("route map checkpoint: {e:#}"),
            }
        });
        if !self.worker.run_task(task) {
            tracing::warn!("route map checkpoint skipped: the graph worker is behind");
        }
    }

    fn t_s(&self, t: Timestamp) -> f64 {
        t.since_ns(self.t0) as f64 * 1e-9 * self.speed
    }

    /// A receiver epoch: queued for the frame at or after its time of validity (an unusable
    /// one is counted by the estimator).
    pub fn on_fix(&mut self, fix: &GpsFix) {
        let valid_at = self.clock.valid_at(fix);
        let t_s = self.t_s(valid_at);
        let _ = self.estimator.on_fix(t_s, fix);
    }

    /// One frame captured at `t`: its estimate on the globe, or `None` until the fixes have
    /// placed the vision frame in the tangent plane.
    pub fn on_frame(
        &mut self,
        t: Timestamp,
        left: &GrayImage,
        right: &GrayImage,
    ) -> Option<Estimate> {
        for news in self.worker.news() {
            if let (Some(l), crate::slam::highlevel::topo::GraphNews::Sift(o)) =
                (self.learning.as_mut(), &news)
            {
                l.matches.extend(drive_matches([o]));
            }
            self.estimator.on_graph_news(news);
        }
        let r = self.estimator.step(left, right, self.t_s(t));
        if let Some(reset) = r.reset {
            tracing::warn!(
                t_s = reset.t_s,
                cause = reset.cause.as_str(),
                innovation_m = reset.innovation_m,
                refused = reset.refused,
                refused_s = reset.refused_s,
                "fusion reset"
            );
        }
        self.worker.send(r.jobs);
        self.checkpoint();
        let p = r.placement?;
        let e = &r.local;
        let scale = self.estimator.odometry_scale();
        // The vehicle's forward axis is the camera's z: (0, 1) in the planar (x, z).
        let v = p.enu_from_vehicle.rotation()
            * Vector2::new(0.0, 1.0)
            * (e.speed_mps * scale * self.speed);
        Some(Estimate {
            t,
            lat_deg: p.wgs84.lat_deg,
            lon_deg: p.wgs84.lon_deg,
            velocity_en_mps: (v.x, v.y),
            sigma_en_m: p.sigma_en_m,
            gps_fused: p.gps_fused,
            map: p.map,
            landmarks: e.landmarks.len(),
            frame_ms: e.times.total_ms,
            lost: e.lost,
        })
    }

    /// The counters so far.
    pub fn stats(&self) -> LiveSlamStats {
        LiveSlamStats {
            estimator: self.estimator.stats(),
            sift_dropped: self.worker.sift_dropped,
        }
    }

    /// Lets the graph worker finish; the final counters.
    pub fn finish(mut self) -> Result<LiveSlamStats, PipelineError> {
        let sift_dropped = self.worker.sift_dropped;
        let (topo, news) = self.worker.finish()?;
        for n in news {
            if let (Some(l), crate::slam::highlevel::topo::GraphNews::Sift(o)) =
                (self.learning.as_mut(), &n)
            {
                l.matches.extend(drive_matches([o]));
            }
            self.estimator.on_graph_news(n);
        }
        if let Some(l) = self.learning.take() {
            let started = std::time::Instant::now();
            let georef = georef_of(&self.estimator);
            let job = self.estimator.high_level().and_then(|front| {
                match learn_map(&l.plan, front, &topo, georef, &l.matches) {
                    Ok((map, refresh)) => Some(SaveJob {
                        map,
                        refresh,
                        make_ms: started.elapsed().as_secs_f64() * 1e3,
                    }),
                    Err(e) => {
                        tracing::warn!("route {:?} not learnt: {e:#}", l.plan.name);
                        None
                    }
                }
            });
            l.saver.finish(job);
        }
        Ok(LiveSlamStats {
            estimator: self.estimator.stats(),
            sift_dropped,
        })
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
