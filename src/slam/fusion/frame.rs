//! GPS fused into the hierarchical SLAM on the frame side (thesis §5.7).
//!
//! Each fix becomes a hand-over: the low level starts a new sub-map at the vehicle, whose node
//! is the fingerprint of that fix (fingerprints in step with the fixes), so the low-level
//! filter is re-referenced to the fused pose by construction. At that node:
//! - the vision prediction is the node's world pose with `P^G` by coupling summation from the
//!   last fused node, `P_n = J_a·P_{n−1}·J_aᵀ + J_b·P_odo·J_bᵀ` (eq. 5.1-5.3, 5.25);
//! - the fix, moved to the frame's time with the vehicle's velocity, is fused by the Kalman
//!   update of the planar pose with `H = [I₂ 0]` (eq. 5.27-5.29), gated by its NIS;
//! - the heading is the direction between consecutive fused positions (the thesis's rule) or
//!   the Kalman update's ([`HeadingRule`]);
//! - the fused pose replaces the node's world pose and goes to the graph as an anchor (an edge
//!   from the fixed node 0), so the high level's MLR balances fixes, odometry and loops, and a
//!   long outage's segment is corrected when the fixes return;
//! - a fix the gate refuses restarts the position only when the vision is what is wrong
//!   (`frame/refusal.rs`): a multipath jump is refused for as long as it lasts.
//!
//! Frames: the graph's `world` is the first camera's ground plane (`Pose2` `x`, `z`, `θ`);
//! `enu_from_world` places it in the local tangent plane (`x` east, `z` north) once the fixes
//! span `align_min_m`, by a rigid least-squares fit of the vision positions at the fix times
//! to the fixes. Until then the fixes only align.

use super::gps::{GpsConfig, GpsMeasurement, HeadingRule};
use super::window::TrackWindow;
use crate::slam::graph::{wrap_angle, Pose2};
use crate::slam::highlevel::frame::{scaled, scaled_covariance, HighLevel, HighLevelFrame};
use crate::slam::highlevel::handover::{compound_planar, planar_pose};
use crate::slam::lowlevel::estimate::LocalEstimate;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};
use std::f64::consts::FRAC_PI_2;

mod align;
mod bias;
mod doppler;
mod heading;
mod map;
mod refusal;
mod scale;
mod step;
mod white;
use bias::Bias;
use heading::heading_update;
use refusal::RefusedRun;
pub use refusal::{FusionReset, ResetCause};
use scale::DopplerScale;
pub use step::FusionStep;

/// Counters of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct GpsFusionStats {
    /// Fixes fused into a node.
    pub fused: usize,
    /// Fixes refused by the gate.
    pub rejected: usize,
    /// Fixes used for the alignment only.
    pub aligning: usize,
    /// Fixes overtaken by a later one before a frame could take them.
    pub superseded: usize,
    /// Predictions corrected by the receiver's velocity (`doppler_prediction`).
    pub doppler_predicted: usize,
    /// Times a run of more than `max_refused_in_row` refused fixes restarted the position from
    /// the fix.
    pub resets: usize,
    /// Dataset time the vision frame was placed in the tangent plane.
    pub aligned_at_s: Option<f64>,
}

/// Odometry σ of a node whose sub-map lost its track (metres, radians).
pub const LOST_SIGMA_M: f64 = 10.0;
pub const LOST_SIGMA_RAD: f64 = 0.5;

/// The odometry scale GPS may set (a fit outside says the window is wrong, not the vision).
pub const MIN_SCALE: f64 = 0.8;
pub const MAX_SCALE: f64 = 1.25;

/// The frame side's GPS state.
#[derive(Debug, Clone)]
pub struct GpsFusion {
    cfg: GpsConfig,
    /// Usable fixes on dataset time, in order; `next` is the first not yet taken.
    fixes: Vec<(f64, GpsMeasurement)>,
    next: usize,
    enu_from_world: Option<Pose2>,
    /// Before the alignment: (vision position at the fix time, fix), world and ENU.
    pairs: Vec<(Vector2<f64>, Vector2<f64>)>,
    /// Covariance of the current node's world pose (zero until the alignment).
    node_cov: Matrix3<f64>,
    last_fused: Option<Vector2<f64>>,
    /// The vision's displacement since the last fused node by its odometry, `Σ R(ψ_{k−1})·o_k`
    /// (world frame): what the graph's corrections of the node poses do not move.
    moved_since_fused: Vector2<f64>,
    /// Covariance of `(moved_since_fused, ψ)` ([`GpsFusion::chain_since_fused`]).
    moved_cov: Matrix3<f64>,
    last_fused_t_s: Option<f64>,
    previous_world: Option<(f64, Vector2<f64>)>,
    velocity_world: Vector2<f64>,
    /// The run of fixes refused since the last fused one.
    refused: Option<RefusedRun>,
    /// The receivers' velocities integrated, world frame: (fix time, velocity, displacement).
    doppler: Option<(f64, Vector2<f64>, Vector2<f64>)>,
    /// The integrated displacement at the last fused node's frame time, while unbroken.
    doppler_at_fused: Option<Vector2<f64>>,
    /// The receiver's bias in the state (`bias_state`), from the alignment on.
    bias: Option<Bias>,
    /// The last fused fix (world frame, at its frame time) and its covariance.
    last_fix: Option<(Vector2<f64>, Matrix2<f64>)>,
    /// A frame since the last node was lost.
    lost_since_node: bool,
    /// The vision track against the fixes ([`HeadingRule::Window`], `scale_from_gps`).
    window: TrackWindow,
    /// The vision's path against the receiver's speed (`scale_from_doppler`).
    doppler_scale: DopplerScale,
    /// Courses refused in a row by `heading_gate_chi2`.
    course_refused: usize,
    /// The receiver's white noise from its fixes and velocities (`follow_bias`).
    white: white::WhiteNoise,
    pub stats: GpsFusionStats,
}

impl GpsFusion {
    /// `fixes`: the usable ones (see [`super::gps::measurement`]), with their dataset times.
    pub fn new(cfg: GpsConfig, mut fixes: Vec<(f64, GpsMeasurement)>) -> Self {
        fixes.sort_by(|a, b| a.0.total_cmp(&b.0));
        Self {
            cfg,
            fixes,
            next: 0,
            enu_from_world: None,
            pairs: Vec::new(),
            node_cov: Matrix3::zeros(),
            last_fused: None,
            moved_since_fused: Vector2::zeros(),
            moved_cov: Matrix3::zeros(),
            last_fused_t_s: None,
            previous_world: None,
            velocity_world: Vector2::zeros(),
            refused: None,
            doppler: None,
            doppler_at_fused: None,
            last_fix: None,
            bias: None,
            lost_since_node: false,
            window: TrackWindow::new(),
            doppler_scale: DopplerScale::default(),
            course_refused: 0,
            white: white::WhiteNoise::default(),
            stats: GpsFusionStats::default(),
        }
    }

    /// A fix that arrived live, at dataset time `t_s`: queued in time order (a fix older than
    /// one already taken is too late to fuse and is counted as superseded).
    pub fn push_fix(&mut self, t_s: f64, m: GpsMeasurement) {
        let taken_until = self.next.checked_sub(1).map(|k| self.fixes[k].0);
        if taken_until.is_some_and(|t| t_s < t) {
            self.stats.superseded += 1;
            return;
        }
        let at = self.next + self.fixes[self.next..].partition_point(|(t, _)| *t <= t_s);
        self.fixes.insert(at, (t_s, m));
    }

    /// Fixes queued and not yet taken by a frame.
    pub fn pending_fixes(&self) -> usize {
        self.fixes.len() - self.next
    }

    pub fn config(&self) -> &GpsConfig {
        &self.cfg
    }

    /// A fix at or before `t_s` waits: the frame at `t_s` should hand over.
    pub fn fix_due(&self, t_s: f64) -> bool {
        self.fixes.get(self.next).is_some_and(|(t, _)| *t <= t_s)
    }

    /// The tangent-plane pose of the graph's world frame, once aligned.
    pub fn enu_from_world(&self) -> Option<Pose2> {
        self.enu_from_world
    }

    /// `enu_from_vehicle = enu_from_world ∘ world_from_vehicle` (east = `x`, north = `z`).
    pub fn enu_from_vehicle(&self, world_from_vehicle: &Pose2) -> Option<Pose2> {
        Some(self.enu_from_world?.compose(world_from_vehicle))
    }

    /// Whether a fix was fused within `fused_within_s` before `t_s`.
    pub fn fused_recently(&self, t_s: f64) -> bool {
        self.last_fused_t_s
            .is_some_and(|t| t_s - t <= self.cfg.fused_within_s)
    }

    /// 1σ (east, north) of the vehicle at `e` in the current node at `node_pose`: the node's
    /// covariance and the sub-map's compounded (eq. 5.1-5.3), rotated into the tangent plane;
    /// NaN before the alignment.
    pub fn vehicle_sigma_enu_m(
        &self,
        node_pose: &Pose2,
        e: &LocalEstimate,
        odometry_scale: f64,
    ) -> (f64, f64) {
        let Some(enu) = self.enu_from_world else {
            return (f64::NAN, f64::NAN);
        };
        let local = scaled(
            Pose2::from_vector(&planar_pose(&e.submap_from_vehicle)),
            odometry_scale,
        );
        let (_, p) = compound_planar(
            &node_pose.to_vector(),
            &self.node_cov,
            &local.to_vector(),
            &scaled_covariance(&e.pose_covariance_planar, odometry_scale),
        );
        let r = enu.rotation();
        let p = r * p.fixed_view::<2, 2>(0, 0) * r.transpose();
        (p[(0, 0)].max(0.0).sqrt(), p[(1, 1)].max(0.0).sqrt())
    }

    /// Follows one frame after [`HighLevel::on_estimate`]: at a hand-over with a fix due, fuses
    /// it into the new node (see the module doc). What the high level must change is returned
    /// ([`FusionStep::apply`]): the fusion reads the high level and never writes it.
    pub fn on_estimate(
        &mut self,
        e: &LocalEstimate,
        front: &HighLevel,
        frame: &HighLevelFrame,
    ) -> FusionStep {
        let mut step = FusionStep::default();
        let p = frame.world_from_vehicle.translation();
        if let Some((t0, p0)) = self.previous_world {
            if e.t_s > t0 && !e.lost {
                self.velocity_world = (p - p0) / (e.t_s - t0);
            }
        }
        self.previous_world = Some((e.t_s, p));
        self.lost_since_node |= e.lost;
        let Some(h) = &e.handover else {
            return step;
        };
        let lost = std::mem::take(&mut self.lost_since_node);
        let node = frame.node;
        let previous = front.world_from_node()[node.index() - 1].to_vector();
        let raw_odometry = Pose2::from_vector(&planar_pose(&h.previous_from_new));
        let scale = front.odometry_scale();
        let odometry = scaled(raw_odometry, scale).to_vector();
        let d = odometry.xy().norm();
        let (f, f_psi) = (
            self.cfg.odometry_sigma_fraction * d,
            self.cfg.odometry_yaw_sigma_rad_per_m * d,
        );
        // A node whose sub-map lost its track is not odometry: its pose says little.
        let (f, f_psi) = if lost {
            (f.max(LOST_SIGMA_M), f_psi.max(LOST_SIGMA_RAD))
        } else {
            (f, f_psi)
        };
        let floor = Matrix3::from_diagonal(&Vector3::new(f * f, f * f, f_psi * f_psi));
        // The graph's odometry edge gets the same floor, or MLR would trust the chain over the
        // anchors and pull the nodes back along it.
        step.odometry_floor = Some(floor);
        let odometry_cov = scaled_covariance(&h.pose_covariance_planar, scale) + floor;
        let (_, predicted_cov) =
            compound_planar(&previous, &self.node_cov, &odometry, &odometry_cov);
        self.node_cov = predicted_cov;
        self.chain_since_fused(previous.z, &odometry, &odometry_cov);
        if let Some(b) = &mut self.bias {
            b.through_step(&previous, &odometry);
        }
        if lost {
            self.window.break_chain();
        }
        self.doppler_scale
            .on_node(raw_odometry.translation().norm(), lost);
        let Some((t_fix, fix)) = self.take_due(e.t_s) else {
            self.window
                .push(e.t_s, &raw_odometry, None, self.cfg.window_s);
            return step;
        };
        if self.cfg.scale_from_doppler {
            let speed = fix.velocity_en_mps.map(|v| v.norm());
            let c = &self.cfg;
            let (tau, gap, min_m) = (c.scale_tau_s, c.fused_within_s, c.scale_min_m);
            if let Some(s) = self.doppler_scale.on_fix(t_fix, speed, tau, gap, min_m) {
                step.odometry_scale = Some(s.clamp(MIN_SCALE, MAX_SCALE));
            }
        }
        let mut x_pred = front.world_from_node()[node.index()].to_vector();
        let lag_s = e.t_s - t_fix;
        let Some(enu_from_world) = self.enu_from_world else {
            let at_fix = x_pred.xy() - self.velocity_world * lag_s;
            step.anchor = self.align(at_fix, &x_pred, (t_fix, fix), e.t_s);
            let fix_world = step
                .anchor
                .and(self.last_fix.map(|f| (f.0, f.1.trace() * 0.5)));
            self.window
                .push(e.t_s, &raw_odometry, fix_world, self.cfg.window_s);
            return step;
        };
        let world_from_enu = enu_from_world.inverse();
        let r = world_from_enu.rotation();
        let z = r * fix.en_m + world_from_enu.translation() + self.velocity_world * lag_s;
        let cov_z = r * fix.cov_m2 * r.transpose();
        let doppler_now = self.integrate_doppler(t_fix, fix.velocity_en_mps.map(|v| r * v), lag_s);
        let gap_s = self.cfg.fused_within_s;
        self.white.on_fix(e.t_s, z, doppler_now, gap_s);
        let predicted_cov = self.node_cov;
        if self.cfg.doppler_prediction {
            self.predict_by_doppler(&mut x_pred, e.t_s, doppler_now);
        }
        let (w, tau) = (self.cfg.white_fraction, self.cfg.bias_tau_s);
        if let Some(b) = &mut self.bias {
            b.decay(e.t_s, tau, w, &cov_z);
        }
        let mut bias_after = self.bias;
        let update = match self.bias {
            Some(b) => b
                .update(&x_pred, &self.node_cov, &z, &cov_z, w, self.cfg.gate_chi2)
                .map(|(x, p, b)| {
                    bias_after = Some(b);
                    (x, p)
                }),
            None if self.cfg.follow_bias => self.follow_bias(&x_pred, &z, &cov_z, e.t_s),
            None => self.kalman(&x_pred, &z, &cov_z, self.cfg.gate_chi2),
        };
        let fused = match update {
            Some(f) => Some(f),
            None => match self.vision_is_wrong(e.t_s, &x_pred, &z, &cov_z, doppler_now) {
                Some(reset) => {
                    if self.bias.is_some() {
                        bias_after = Some(Bias::at_fix(&cov_z, w, e.t_s));
                    }
                    Some(self.restart_from_fix(reset, &x_pred, &z, &cov_z, &mut step))
                }
                None => None,
            },
        };
        let Some((mut x, mut cov)) = fused else {
            self.stats.rejected += 1;
            self.node_cov = predicted_cov;
            self.window
                .push(e.t_s, &raw_odometry, None, self.cfg.window_s);
            return step;
        };
        let heading_before = x.z;
        self.refused = None;
        self.doppler_at_fused = doppler_now;
        self.last_fix = Some((z, cov_z));
        let fix_var = cov_z.trace() * 0.5;
        self.window
            .push(e.t_s, &raw_odometry, Some((z, fix_var)), self.cfg.window_s);
        let fit = self
            .window
            .fit(self.cfg.window_min_m, self.cfg.odometry_yaw_sigma_rad_per_m);
        let consecutive = self
            .last_fused_t_s
            .is_some_and(|t| e.t_s - t <= self.cfg.fused_within_s);
        let window_heading = match fit {
            Some(f) if self.cfg.heading == HeadingRule::Window => {
                x.z = f.heading_rad;
                cov.fixed_view_mut::<1, 2>(2, 0).fill(0.0);
                cov.fixed_view_mut::<2, 1>(0, 2).fill(0.0);
                cov[(2, 2)] = f.heading_var_rad2;
                true
            }
            _ => false,
        };
        let window_scale = self.cfg.scale_from_gps && !self.cfg.scale_from_doppler;
        if let Some(f) = fit.filter(|f| window_scale && f.path_m >= self.cfg.scale_min_m) {
            step.odometry_scale = Some(f.scale.clamp(MIN_SCALE, MAX_SCALE));
        }
        let course = fix
            .velocity_en_mps
            .map(|v| r * v)
            .filter(|_| self.cfg.heading == HeadingRule::Course)
            .filter(|v| v.norm() >= self.cfg.course_min_speed_mps);
        let mut course_heading = false;
        if let Some(v) = course {
            let psi = v.y.atan2(v.x) - FRAC_PI_2;
            let sigma = self.cfg.doppler_sigma_mps / v.norm();
            // One course the vision contradicts is refused; a second in a row says the
            // vision's heading (whose σ is over-confident) is what is wrong.
            let gate = if self.course_refused > 0 {
                0.0
            } else {
                self.cfg.heading_gate_chi2
            };
            course_heading = heading_update(&mut x, &mut cov, psi, sigma * sigma, gate);
            self.course_refused = if course_heading {
                0
            } else {
                self.course_refused + 1
            };
        }
        let vector_rule = matches!(
            self.cfg.heading,
            HeadingRule::FusedVector | HeadingRule::Window | HeadingRule::Course
        );
        if vector_rule && !window_heading && !course_heading && consecutive {
            if let Some(prev) = self.last_fused {
                let d = x.xy() - prev;
                if d.norm() >= self.cfg.heading_min_baseline_m {
                    let psi = d.y.atan2(d.x) - FRAC_PI_2;
                    // σψ² ≈ (σ²_now + σ²_prev) / d², across the baseline.
                    let var = (cov.fixed_view::<2, 2>(0, 0).trace() + 1e-6) / d.norm_squared();
                    if self.cfg.heading == HeadingRule::FusedVector {
                        // The thesis: the vector replaces the heading.
                        x.z = psi;
                        cov.fixed_view_mut::<1, 2>(2, 0).fill(0.0);
                        cov.fixed_view_mut::<2, 1>(0, 2).fill(0.0);
                        cov[(2, 2)] = var;
                    } else {
                        // A measurement of the heading, weighed against the vision's.
                        heading_update(&mut x, &mut cov, psi, var, self.cfg.heading_gate_chi2);
                    }
                }
            }
        }
        if x.z != heading_before {
            if let Some(b) = &mut bias_after {
                b.forget_heading();
            }
        }
        self.bias = bias_after;
        x.z = wrap_angle(x.z);
        step.anchor = Some((Pose2::from_vector(&x), cov));
        self.node_cov = cov;
        self.last_fused = Some(x.xy());
        self.restart_chain(&cov);
        self.last_fused_t_s = Some(e.t_s);
        self.stats.fused += 1;
        step
    }

    /// The latest fix at or before `t_s`; earlier ones not taken are superseded.
    fn take_due(&mut self, t_s: f64) -> Option<(f64, GpsMeasurement)> {
        let mut taken = None;
        while let Some(&(t, m)) = self.fixes.get(self.next) {
            if t > t_s {
                break;
            }
            if taken.is_some() {
                self.stats.superseded += 1;
            }
            taken = Some((t, m));
            self.next += 1;
        }
        taken
    }

    /// `x⁺ = x + K·ν`, `K = P·Hᵀ·S⁻¹`, `S = H·P·Hᵀ + R`, `P⁺ = (I − K·H)·P·(I − K·H)ᵀ + K·R·Kᵀ`
    /// with `H = [I₂ 0]`; `None` when the NIS `νᵀS⁻¹ν` fails the gate (`gate_chi2` > 0).
    pub(super) fn kalman(
        &self,
        x: &Vector3<f64>,
        z: &Vector2<f64>,
        r: &Matrix2<f64>,
        gate_chi2: f64,
    ) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let p = self.node_cov;
        let s = h * p * h.transpose() + r;
        let s_inv = s.try_inverse()?;
        let nu = z - x.xy();
        let nis = nu.dot(&(s_inv * nu));
        if gate_chi2 > 0.0 && nis > gate_chi2 {
            return None;
        }
        let k: Matrix3x2<f64> = p * h.transpose() * s_inv;
        let i_kh = Matrix3::identity() - k * h;
        let cov = i_kh * p * i_kh.transpose() + k * r * k.transpose();
        Some((x + k * nu, (cov + cov.transpose()) * 0.5))
    }
}

#[cfg(test)]
mod tests;
