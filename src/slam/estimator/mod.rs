//! The estimator: the low level, the high level and the GPS fusion as one pure object (no
//! threads, no files, no clocks but the task timers).
//!
//! Stereo frames and receiver fixes go in, each on the estimator's time `t_s` (seconds on one
//! monotonic clock, chosen by the caller: dataset time in a replay, the pipeline's clock live);
//! each frame gives back its estimate ([`FrameResult`]: the low level's, the high level's world
//! pose, the tangent-plane [`Placement`]) and the jobs for the graph ([`GraphJob`]: nodes,
//! SIFT fingerprints, anchors). The graph ([`Topo`]) answers with [`GraphNews`] whenever it
//! has done them, on a worker thread or inline; [`Estimator::on_graph_news`] takes the answer
//! and the next frame applies the latest correction.
//!
//! One frame (thesis §5.1-5.7): a fix due starts a new fingerprint, so that the fingerprints
//! are in step with the fixes; the low level steps (ch. 4); the graph's latest correction
//! replaces the node poses; the high level places the vehicle through its node; the due fix is
//! fused into the new node (§5.7, [`super::fusion::frame`]); the high level's requests become the
//! graph's jobs; a hand-over it asks for (a SIFT fingerprint due) goes back to the low level.

use super::fusion::frame::{FusionReset, GpsFusion, GpsFusionStats};
use super::fusion::gps::{measurement, GpsConfig, GpsError};
use super::graph::Pose2;
use super::highlevel::fingerprint::FingerprintConfig;
use super::highlevel::loop_closure::LoopConfig;
use super::highlevel::topo::{GraphJob, GraphNews, SiftOutcome, Topo};
use super::highlevel::{GraphRequest, HighLevel, HighLevelFrame};
use super::{ConfigError, LocalEstimate, LowLevel, LowLevelConfig};
use crate::camera::StereoRig;
use crate::geo::{Enu, LocalTangentPlane, Wgs84};
use crate::nmea::GpsFix;
use crate::vision::GrayImage;

/// Everything the estimator is configured with: the daemon's `[slam]` (the low level's keys)
/// and `[fusion]` (the GPS fusion's) sections, and which levels run.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatorConfig {
    pub lowlevel: LowLevelConfig,
    pub fingerprints: FingerprintConfig,
    pub loops: LoopConfig,
    pub fusion: GpsConfig,
    /// The high level (fingerprints, SIFT loops, MLR); without it, the low level alone.
    pub high_level: bool,
    /// Fuse the receiver's fixes at both levels (needs the high level).
    pub fuse_gps: bool,
}

impl EstimatorConfig {
    /// The thesis's method with its defaults; with the high level the low level is
    /// [`LowLevelConfig::under_high_level`] (one sub-map per fingerprint spacing).
    pub fn new(high_level: bool, fuse_gps: bool) -> Self {
        let fingerprints = FingerprintConfig::default();
        let lowlevel = if high_level {
            LowLevelConfig::default().under_high_level(fingerprints.ordinary_spacing_m)
        } else {
            LowLevelConfig::default()
        };
        Self {
            lowlevel,
            fingerprints,
            loops: LoopConfig::default(),
            fusion: GpsConfig::default(),
            high_level,
            fuse_gps,
        }
    }

    /// Checks every section; the error names the key.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        self.lowlevel.validate()?;
        self.fusion.validate()?;
        if self.fuse_gps && !self.high_level {
            return Err(EstimatorError::FusionWithoutHighLevel);
        }
        Ok(())
    }
}

impl Default for EstimatorConfig {
    /// Both levels with GPS fused, as the daemon runs.
    fn default() -> Self {
        Self::new(true, true)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    #[error("{0}")]
    LowLevel(#[from] ConfigError),
    #[error("{0}")]
    Fusion(#[from] GpsError),
    #[error("the GPS fusion needs the high level: it fuses the fixes into the fingerprint nodes")]
    FusionWithoutHighLevel,
    #[error("the receiver's fixes are not fused (GPS fusion off)")]
    FusionOff,
    #[error("a route map needs the high level: its constraints go to the fingerprint graph")]
    MapWithoutHighLevel,
}

/// The vehicle on the tangent plane (east = `x`, north = `z` of the pose), once the fixes have
/// placed the vision frame in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub enu_from_vehicle: Pose2,
    pub wgs84: Wgs84,
    /// 1σ (east, north): the node's fused covariance and the sub-map's compounded.
    pub sigma_en_m: (f64, f64),
    /// A fix was fused within `fusion.fused_within_s`.
    pub gps_fused: bool,
    /// A stored route map's constraint lies within `route.map_within_m` of travel.
    pub map: bool,
}

/// One frame's result.
#[derive(Debug, Clone)]
pub struct FrameResult {
    pub local: LocalEstimate,
    /// With the high level: the vehicle in the world frame, its node, the node's requests.
    pub high: Option<HighLevelFrame>,
    /// With the GPS fusion, once aligned and with an origin.
    pub placement: Option<Placement>,
    /// For the graph, in order.
    pub jobs: Vec<GraphJob>,
    /// Wall time of the fusion, ms, on a frame that fused, refused or aligned a fix.
    pub fusion_ms: Option<f64>,
    /// The fusion restarted the position from a refused fix on this frame, and why.
    pub reset: Option<FusionReset>,
}

/// Counters of the estimator.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EstimatorStats {
    pub frames: u64,
    pub lost_frames: u64,
    pub fixes_in: u64,
    /// Fixes without a usable measured position (invalid, not measured, no position), or
    /// before an origin.
    pub fixes_unusable: u64,
    pub gps: GpsFusionStats,
    /// SIFT fingerprints the graph processed.
    pub sift_fingerprints: u64,
    pub loops_closed: u64,
    /// Corrections of the node poses applied.
    pub corrections: u64,
    /// The stored route map's use (zeros without one).
    pub route: RouteStats,
}

/// The high level and its fusion.
struct High {
    front: HighLevel,
    fusion: Option<GpsFusion>,
}

/// Both SLAM levels and the GPS fusion (see the module doc).
pub struct Estimator {
    low: LowLevel,
    high: Option<High>,
    /// The low level's own `track_refine` (`refine_without_fixes` turns it on while no fix is
    /// fused).
    always_refine: bool,
    fusion_cfg: GpsConfig,
    origin: Option<LocalTangentPlane>,
    /// The graph's latest correction, applied at the next frame.
    correction: Option<Vec<Pose2>>,
    /// A stored route map in use.
    route: Option<Route>,
    /// The last frame's time.
    last_t_s: f64,
    stats: EstimatorStats,
}

impl Estimator {
    /// The estimator for `rig` (images with `dashboard_rows` masked at the bottom) and, with
    /// the high level, the graph its jobs are for.
    pub fn new(
        rig: StereoRig,
        cfg: &EstimatorConfig,
        dashboard_rows: u32,
    ) -> Result<(Self, Option<Topo>), EstimatorError> {
        cfg.validate()?;
        let low = LowLevel::new(rig, cfg.lowlevel.clone(), dashboard_rows);
        let (high, topo) = if cfg.high_level {
            let topo = Topo::new(rig, low.init_params(), cfg.loops);
            let high = High {
                front: HighLevel::new(cfg.fingerprints),
                fusion: cfg.fuse_gps.then(|| GpsFusion::new(cfg.fusion, Vec::new())),
            };
            (Some(high), Some(topo))
        } else {
            (None, None)
        };
        Ok((
            Self {
                always_refine: cfg.lowlevel.track_refine,
                low,
                high,
                fusion_cfg: cfg.fusion,
                origin: None,
                correction: None,
                route: None,
                last_t_s: 0.0,
                stats: EstimatorStats::default(),
            },
            topo,
        ))
    }

    /// The tangent plane of the output (before any fix; by default the first measured fix's).
    pub fn set_origin(&mut self, origin: LocalTangentPlane) {
        self.origin = Some(origin);
    }

    pub fn origin(&self) -> Option<&LocalTangentPlane> {
        self.origin.as_ref()
    }

    /// Drive a stored route map whose plane is the tangent plane at `origin` (its graph side:
    /// [`Topo::set_localiser`]): the origin is the map's, and the map's matches constrain the
    /// estimate ([`RouteConfig`]), with or without fixes (the fusion runs without any to
    /// place the vehicle by the map alone). Needs the high level.
    pub fn use_route_map(
        &mut self,
        origin: LocalTangentPlane,
        cfg: RouteConfig,
        print_places: Vec<Pose2>,
    ) -> Result<(), EstimatorError> {
        let high = self
            .high
            .as_mut()
            .ok_or(EstimatorError::MapWithoutHighLevel)?;
        if high.fusion.is_none() {
            high.fusion = Some(GpsFusion::new(self.fusion_cfg, Vec::new()));
        }
        self.origin = Some(origin);
        let mut route = Route::new(cfg);
        route.print_places = print_places;
        route.placed_sift_every_m = high.front.sift_every_m();
        if high
            .fusion
            .as_ref()
            .is_some_and(|f| f.enu_from_world().is_none())
        {
            high.front.set_sift_every_m(cfg.unplaced_sift_every_m);
        }
        self.route = Some(route);
        Ok(())
    }

    /// A receiver fix valid at `t_s`: queued for the frame at or after it. The first measured
    /// fix with a position sets the origin if none was set. The error says why a fix is not
    /// used (it is counted in `fixes_unusable`).
    pub fn on_fix(&mut self, t_s: f64, fix: &GpsFix) -> Result<(), EstimatorError> {
        self.stats.fixes_in += 1;
        let result = self.queue_fix(t_s, fix);
        if result.is_err() {
            self.stats.fixes_unusable += 1;
        }
        result
    }

    fn queue_fix(&mut self, t_s: f64, fix: &GpsFix) -> Result<(), EstimatorError> {
        let Some(fusion) = self.high.as_mut().and_then(|h| h.fusion.as_mut()) else {
            return Err(EstimatorError::FusionOff);
        };
        if self.origin.is_none() && fix.valid && fix.quality.is_measured() {
            if let (Some(lat), Some(lon)) = (fix.lat_deg, fix.lon_deg) {
                self.origin = LocalTangentPlane::new(Wgs84::new(lat, lon, 0.0)).ok();
            }
        }
        let origin = self.origin.as_ref().ok_or(GpsError::NoPosition)?;
        let m = measurement(fix, origin, &self.fusion_cfg)?;
        fusion.push_fix(t_s, m);
        Ok(())
    }

    /// The graph's answer to a job, or a step of its own: its correction is applied at the next
    /// frame (the latest one wins). The SIFT outcome is handed back for the caller to keep.
    pub fn on_graph_news(&mut self, news: GraphNews) -> Option<SiftOutcome> {
        match news {
            GraphNews::Sift(o) => {
                self.stats.sift_fingerprints += 1;
                if let (Some(q), Some(route)) = (&o.map_query, self.route.as_mut()) {
                    route.stats.queries += 1;
                    route.stats.max_query_ms = route.stats.max_query_ms.max(q.ms);
                }
                if !o.map_matches.is_empty() {
                    self.on_map_matches(o.node.index(), &o.map_matches);
                }
                if let Some(route) = &self.route {
                    self.stats.route = route.stats;
                }
                if let Some(c) = &o.corrected {
                    self.stats.loops_closed += 1;
                    self.correction = Some(c.clone());
                }
                Some(o)
            }
            GraphNews::Refined(nodes) => {
                self.correction = Some(nodes);
                None
            }
        }
    }

    /// One stereo frame captured at `t_s` (see the module doc).
    pub fn step(&mut self, left: &GrayImage, right: &GrayImage, t_s: f64) -> FrameResult {
        self.last_t_s = t_s;
        let Some(high) = self.high.as_mut() else {
            let local = self.low.step(left, right, t_s);
            self.count(&local);
            return FrameResult {
                local,
                high: None,
                placement: None,
                jobs: Vec::new(),
                fusion_ms: None,
                reset: None,
            };
        };
        if high.fusion.as_ref().is_some_and(|g| g.fix_due(t_s)) {
            self.low.request_handover();
        }
        let local = self.low.step(left, right, t_s);
        if let Some(c) = self.correction.take() {
            high.front.apply_correction(&c);
            self.stats.corrections += 1;
        }
        let mut frame = high.front.on_estimate(&local);
        let (mut fusion_ms, mut reset) = (None, None);
        if let Some(g) = high.fusion.as_mut() {
            let before = (g.stats.fused, g.stats.rejected, g.stats.aligning);
            let started = std::time::Instant::now();
            let fusion_step = g.on_estimate(&local, &high.front, &frame);
            reset = fusion_step.reset;
            fusion_step.apply(&local, &mut high.front, &mut frame);
            let took_ms = started.elapsed().as_secs_f64() * 1e3;
            if (g.stats.fused, g.stats.rejected, g.stats.aligning) != before {
                fusion_ms = Some(took_ms);
            }
            if g.config().refine_without_fixes {
                self.low
                    .set_track_refine(self.always_refine || !g.fused_recently(t_s));
            }
            self.stats.gps = g.stats;
        }
        let map_from_world = self
            .route
            .as_ref()
            .and(high.fusion.as_ref())
            .and_then(GpsFusion::enu_from_world);
        if let (Some(route), Some(_)) = (self.route.as_mut(), map_from_world) {
            if high.front.sift_every_m() != route.placed_sift_every_m {
                high.front.set_sift_every_m(route.placed_sift_every_m);
            }
        }
        if let (Some(route), Some(t)) = (self.route.as_mut(), map_from_world) {
            if route.passed_print(&t.compose(&frame.world_from_vehicle))
                && high.front.request_sift()
            {
                self.low.request_handover();
            }
        }
        let lost = self
            .route
            .as_ref()
            .is_some_and(|r| r.lost(high.front.travelled_m()));
        let query_near = map_from_world.filter(|_| !lost);
        let mut jobs = jobs(&frame.requests, left, right, query_near);
        if let Some(route) = self.route.as_mut() {
            for r in &frame.requests {
                if let GraphRequest::Node { travelled_m, .. } = r {
                    route.node_travelled_m.push(*travelled_m);
                }
            }
            jobs.append(&mut route.pending);
        }
        if frame.request_handover {
            self.low.request_handover();
        }
        let placement = self.place(&local, &frame);
        self.count(&local);
        FrameResult {
            local,
            high: Some(frame),
            placement,
            jobs,
            fusion_ms,
            reset,
        }
    }

    fn count(&mut self, local: &LocalEstimate) {
        self.stats.frames += 1;
        self.stats.lost_frames += u64::from(local.lost);
    }

    /// The vehicle on the tangent plane: `enu_from_vehicle = enu_from_world ∘ world_from_vehicle`,
    /// its σ (see [`GpsFusion::vehicle_sigma_enu_m`]).
    fn place(&self, local: &LocalEstimate, frame: &HighLevelFrame) -> Option<Placement> {
        let high = self.high.as_ref()?;
        let g = high.fusion.as_ref()?;
        let enu_from_vehicle = g.enu_from_vehicle(&frame.world_from_vehicle)?;
        let origin = self.origin.as_ref()?;
        let node_pose = high.front.world_from_node()[frame.node.index()];
        Some(Placement {
            enu_from_vehicle,
            wgs84: origin.wgs84_from_enu(Enu::new(enu_from_vehicle.x, enu_from_vehicle.z, 0.0)),
            sigma_en_m: g.vehicle_sigma_enu_m(&node_pose, local, high.front.odometry_scale()),
            gps_fused: g.fused_recently(local.t_s),
            map: self.route.as_ref().is_some_and(|r| {
                r.last_constraint_m
                    .is_some_and(|m| high.front.travelled_m() - m <= r.cfg.map_within_m)
            }),
        })
    }

    pub fn stats(&self) -> EstimatorStats {
        self.stats
    }

    pub fn low_level(&self) -> &LowLevel {
        &self.low
    }

    /// The high level's frame side, when it runs.
    pub fn high_level(&self) -> Option<&HighLevel> {
        self.high.as_ref().map(|h| &h.front)
    }

    /// The GPS fusion, when it runs.
    pub fn fusion(&self) -> Option<&GpsFusion> {
        self.high.as_ref().and_then(|h| h.fusion.as_ref())
    }

    /// Metres of world per metre of vision odometry (1 without the fusion's scale).
    pub fn odometry_scale(&self) -> f64 {
        self.high_level().map_or(1.0, HighLevel::odometry_scale)
    }
}

/// The graph's jobs for one frame's requests; a SIFT fingerprint takes a copy of the pair.
fn jobs(
    requests: &[GraphRequest],
    left: &GrayImage,
    right: &GrayImage,
    map_from_world: Option<Pose2>,
) -> Vec<GraphJob> {
    requests
        .iter()
        .map(|r| match *r {
            GraphRequest::Node {
                node,
                odometry,
                travelled_m,
            } => GraphJob::Node {
                node,
                odometry,
                travelled_m,
            },
            GraphRequest::Sift { node } => GraphJob::Sift {
                node,
                left: left.clone(),
                right: right.clone(),
                map_from_world,
            },
            GraphRequest::Anchor {
                node,
                world_from_node,
                covariance,
            } => GraphJob::Anchor {
                node,
                world_from_node,
                covariance,
            },
        })
        .collect()
}

/// The graph run inline, on the caller's thread: every job done at once and its news taken
/// back before the next frame (deterministic; the tests' and the benches' way).
pub fn run_inline(estimator: &mut Estimator, topo: &mut Topo, jobs: Vec<GraphJob>) {
    for job in jobs {
        if let Some(news) = topo.run_job(job) {
            estimator.on_graph_news(news);
        }
    }
    if let Some(news) = topo.idle_step() {
        estimator.on_graph_news(news);
    }
}

mod route;
use route::Route;
pub use route::{MatchEvent, MatchOutcome, RouteConfig, RouteStats};

#[cfg(test)]
mod tests;
