//! The low level (thesis ch. 4): one stereo EKF sub-map, stepped once per frame.
//!
//! Per frame ([`LowLevel::step`]): prediction (eq. 4.17-4.19); selection of the landmarks to
//! measure (in both images inside the patch margin and above the dashboard, viewing-angle
//! change ≤ 45° (4.27), distance ratio in [5/7, 7/5] (4.28)); measurement by normalised-SSD
//! correlation inside the 3σ search ellipses of both images (4.44-4.57) of the stored patch
//! brought into the current view (§4.8.4); the stacked update (4.58-4.63); deletion of
//! landmarks that failed in more than half of their attempts; initialisation of new landmarks
//! in random windows while too few are visible or measured (§4.9).
//!
//! The map is bounded at `max_landmarks`: when it is full, landmarks not visible now are
//! dropped (oldest first) to make room. With `submap_length_m > 0` a new sub-map starts every
//! that many metres travelled ([`crate::slam::highlevel::handover`], eq. 5.4-5.6): the landmarks
//! visible now move into it, the others are dropped, and the estimate carries the chain of
//! sub-maps from the start (the first camera's frame) with its coupling-summed covariance
//! (eq. 5.1-5.3).

use super::config::LowLevelConfig;
use super::ekf::Ekf;
use super::estimate::{FrameProblem, LandmarkStatus, LandmarkView, LocalEstimate, TaskTimes};
use super::init::{find_new_landmark, InitParams};
use super::motion::MotionNoise;
use super::state::{yaw_rad, VehicleState, VEHICLE_DIM};
use super::track::{measure_visible, select, Track, Visible};
use crate::camera::undistort_map::UndistortMap;
use crate::camera::StereoRig;
use crate::rng::SplitMix64;
use crate::slam::highlevel::handover::{compound_planar, planar_pose, Handover};
use crate::vision::GrayImage;
use nalgebra::{Isometry3, Matrix3, SMatrix, Vector2, Vector3};
use std::time::Instant;

/// The low-level SLAM: one sub-map's EKF and the landmarks' patches.
pub struct LowLevel {
    rig: StereoRig,
    cfg: LowLevelConfig,
    noise: MotionNoise,
    dashboard_rows: u32,
    ekf: Ekf,
    tracks: Vec<Track>,
    t_prev_s: Option<f64>,
    /// This frame's stacked update report (reset each step; only a usable frame updates).
    last_update: Option<crate::slam::UpdateReport>,
    rng: SplitMix64,
    frame: u64,
    frames_short: u32,
    ever_initialised: bool,
    /// `x_n` of every left pixel, for the stereo plane fit.
    xn_left: UndistortMap,
    /// The sub-map chain: index of the current sub-map, its origin in the start frame and
    /// that origin's planar covariance (coupling summation, eq. 5.1-5.3).
    submap: u32,
    start_from_submap: Isometry3<f64>,
    start_covariance_planar: Matrix3<f64>,
    /// Path length travelled in the current sub-map, metres, and the last position in it.
    travelled_m: f64,
    last_position_m: Vector3<f64>,
    /// A hand-over asked for by the high level (a SIFT fingerprint is due).
    handover_requested: bool,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl LowLevel {
    /// A sub-map at the first camera pose with zero covariance, moving forward at
    /// `cfg.initial_speed_mps`; `dashboard_rows` bottom rows are masked.
    pub fn new(rig: StereoRig, cfg: LowLevelConfig, dashboard_rows: u32) -> Self {
        let vehicle = VehicleState::at_origin(
            Vector3::new(0.0, 0.0, cfg.initial_speed_mps),
            Vector3::zeros(),
        );
        let noise = MotionNoise {
            sigma_accel_mps2: cfg.sigma_accel_mps2,
            sigma_yaw_accel_radps2: cfg.sigma_yaw_accel_radps2,
        };
        let mut ekf = Ekf::new(vehicle, SMatrix::<f64, VEHICLE_DIM, VEHICLE_DIM>::zeros());
        ekf.set_velocity_turns_with_heading(cfg.velocity_turns_with_heading);
        ekf.set_first_estimate_jacobians(cfg.first_estimate_jacobians);
        Self {
            xn_left: UndistortMap::new(&rig.left),
            rig,
            noise,
            dashboard_rows,
            ekf,
            tracks: Vec::new(),
            t_prev_s: None,
            last_update: None,
            rng: SplitMix64::new(cfg.seed, 0x51a4),
            frame: 0,
            frames_short: 0,
            ever_initialised: false,
            cfg,
            submap: 0,
            start_from_submap: Isometry3::identity(),
            start_covariance_planar: Matrix3::zeros(),
            travelled_m: 0.0,
            last_position_m: Vector3::zeros(),
            handover_requested: false,
        }
    }

    /// The stereo matching of new landmarks (also used for the SIFT keypoints' 3D points).
    pub fn init_params(&self) -> InitParams {
        let cfg = &self.cfg;
        InitParams {
            patch_size: cfg.patch_size,
            min_eigenvalue_sum: cfg.min_eigenvalue * (cfg.patch_size * cfg.patch_size) as f32,
            depth_m: cfg.init_depth_m,
            band_px: cfg.epipolar_band_px,
            max_nssd: cfg.max_nssd,
            max_reprojection_px: 1.5 * cfg.pixel_sigma,
            uniqueness: cfg.stereo_uniqueness,
            stereo_refine: cfg.stereo_refine,
            camera_height_m: cfg.camera_height_m,
            ground_band_m: cfg.ground_band_m,
        }
    }

    /// Starts a new sub-map at the end of the next usable frame, whatever the distance
    /// travelled (the high level's SIFT fingerprints start one).
    pub fn request_handover(&mut self) {
        self.handover_requested = true;
    }

    pub fn config(&self) -> &LowLevelConfig {
        &self.cfg
    }

    /// Turns [`LowLevelConfig::track_refine`] on or off from the next frame (the pipeline
    /// refines while no GPS fix is fused, see `GpsConfig::refine_without_fixes`).
    pub fn set_track_refine(&mut self, on: bool) {
        self.cfg.track_refine = on;
    }

    pub fn rig(&self) -> &StereoRig {
        &self.rig
    }

    /// The filter (for diagnostics and the high level).
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }

    /// One stereo frame at dataset time `t_s`.
    pub fn step(&mut self, left: &GrayImage, right: &GrayImage, t_s: f64) -> LocalEstimate {
        let start = Instant::now();
        let mut times = TaskTimes::default();
        let frame = self.frame;
        self.frame += 1;
        self.last_update = None;
        let advancing = t_s.is_finite() && self.t_prev_s.is_none_or(|t0| t_s > t0);
        let mut problem = if !advancing {
            Some(FrameProblem::TimeNotAdvancing)
        } else if !self.sizes_match(left, right) {
            Some(FrameProblem::SizeMismatch)
        } else {
            None
        };
        if advancing {
            // Predict even through an unusable image: time goes on.
            let predicted = self
                .t_prev_s
                .is_none_or(|t0| self.ekf.predict(t_s - t0, &self.noise).is_ok());
            if predicted {
                self.t_prev_s = Some(t_s);
            } else {
                problem = Some(FrameProblem::TimeNotAdvancing);
            }
        }
        let mut statuses = vec![LandmarkStatus::NotVisible; self.tracks.len()];
        let mut matched: Vec<Option<Vector2<f64>>> = vec![None; self.tracks.len()];
        let mut measured = 0;
        let mut initialised = 0;
        if problem.is_none() {
            let t = Instant::now();
            let visible: Vec<Visible> = select(
                &self.rig,
                &self.cfg,
                self.dashboard_rows,
                &self.ekf,
                &self.tracks,
            );
            times.selection_ms = ms_since(t);

            let t = Instant::now();
            let outcome = measure_visible(
                &self.rig,
                &self.xn_left,
                &self.cfg,
                &self.ekf,
                &self.tracks,
                &visible,
                left,
                right,
            );
            times.measurement_ms = ms_since(t);

            let t = Instant::now();
            self.last_update = outcome.apply(&mut self.ekf, self.cfg.measurement);
            let applied = self.last_update.is_some();
            if self.cfg.side_slip_sigma_mps > 0.0 {
                // Cannot fail for a finite state; an error leaves the filter unchanged.
                let _ = self.ekf.update_no_side_slip(self.cfg.side_slip_sigma_mps);
            }
            times.update_ms = ms_since(t);
            for (k, v) in visible.iter().enumerate() {
                let ok = applied && outcome.matched[k].is_some();
                statuses[v.track] = if ok {
                    LandmarkStatus::Measured
                } else {
                    LandmarkStatus::Failed
                };
                matched[v.track] = outcome.matched[k];
                self.tracks[v.track].record(ok);
                measured += usize::from(ok);
            }

            let t = Instant::now();
            let keep = self.prune(&statuses);
            statuses = keep.iter().map(|&i| statuses[i]).collect();
            matched = keep.iter().map(|&i| matched[i]).collect();
            let n_visible = statuses
                .iter()
                .filter(|s| **s != LandmarkStatus::NotVisible)
                .count();
            if n_visible < self.cfg.min_visible || measured < self.cfg.min_measured {
                let occupied: Vec<Vector2<f64>> = matched.iter().flatten().copied().collect();
                let new = self.initialise(left, right, &occupied, n_visible, measured);
                initialised = new;
                statuses.extend(std::iter::repeat_n(LandmarkStatus::Measured, new));
                let added = &self.tracks[self.tracks.len() - new..];
                matched.extend(added.iter().map(|tr| Some(tr.px_capture_left)));
            }
            times.initialisation_ms = ms_since(t);
        }
        if problem.is_some() || measured < self.cfg.min_measured.clamp(1, 3) {
            self.frames_short = self.frames_short.saturating_add(1);
        } else {
            self.frames_short = 0;
        }
        let lost = problem.is_some()
            || (self.ever_initialised && self.frames_short >= self.cfg.lost_after_frames);
        let handover = if lost {
            None
        } else {
            self.hand_over_when_due(&mut statuses, &mut matched)
        };
        times.total_ms = ms_since(start);
        self.estimate(
            t_s,
            frame,
            &statuses,
            &matched,
            measured,
            initialised,
            lost,
            problem,
            times,
            handover,
        )
    }

    fn sizes_match(&self, left: &GrayImage, right: &GrayImage) -> bool {
        (left.width, left.height) == (self.rig.left.width, self.rig.left.height)
            && (right.width, right.height) == (self.rig.right.width, self.rig.right.height)
            && !left.data.is_empty()
    }

    /// Deletes landmarks that failed too often (§4.8) and, when the map is full, not-visible
    /// ones (oldest first) so `init_per_frame` new ones fit. Returns the
    /// old indices of the tracks kept, in order.
    fn prune(&mut self, statuses: &[LandmarkStatus]) -> Vec<usize> {
        let cfg = &self.cfg;
        let mut drop: Vec<bool> = self
            .tracks
            .iter()
            .map(|t| t.failed_too_often(cfg.min_attempts, cfg.max_fail_ratio))
            .collect();
        let kept = drop.iter().filter(|d| !**d).count();
        let room = cfg
            .max_landmarks
            .saturating_sub(cfg.init_per_frame.min(cfg.max_landmarks / 4));
        let mut excess = kept.saturating_sub(room);
        for (i, s) in statuses.iter().enumerate() {
            if excess == 0 {
                break;
            }
            if !drop[i] && *s == LandmarkStatus::NotVisible {
                drop[i] = true;
                excess -= 1;
            }
        }
        let mut keep = Vec::with_capacity(self.tracks.len());
        let tracks = std::mem::take(&mut self.tracks);
        for (i, (t, d)) in tracks.into_iter().zip(drop).enumerate() {
            if d {
                self.ekf.remove_landmark(t.id);
            } else {
                keep.push(i);
                self.tracks.push(t);
            }
        }
        keep
    }

    /// Up to `init_tries_per_frame` random windows; stops when enough landmarks are visible
    /// and measured or `init_per_frame` were added. Returns how many were added.
    fn initialise(
        &mut self,
        left: &GrayImage,
        right: &GrayImage,
        occupied: &[Vector2<f64>],
        mut visible: usize,
        mut measured: usize,
    ) -> usize {
        let cfg = &self.cfg;
        let (w, h) = (left.width, left.height);
        // Windows are given at 320x240; other sizes scale by the smaller ratio, so a wide
        // image (KITTI's 1226x370) does not get windows taller than itself.
        let scale = (f64::from(w) / 320.0).min(f64::from(h) / 240.0);
        let win_w = ((f64::from(cfg.init_window_px[0]) * scale) as u32).max(cfg.patch_size);
        let win_h = ((f64::from(cfg.init_window_px[1]) * scale) as u32).max(cfg.patch_size);
        let margin = cfg.patch_size / 2 + 2;
        let bottom = h.saturating_sub(self.dashboard_rows).saturating_sub(margin);
        if bottom <= margin + 1 || w <= 2 * margin + 1 {
            return 0;
        }
        let (x_max, y_max) = (w - margin, bottom);
        let params = self.init_params();
        let xn_left = cfg.stereo_plane.then_some(&self.xn_left);
        let mut added = 0;
        let mut taken: Vec<Vector2<f64>> = occupied.to_vec();
        for _ in 0..cfg.init_tries_per_frame {
            if (visible >= cfg.min_visible && measured >= cfg.min_measured)
                || added >= cfg.init_per_frame
                || self.tracks.len() >= cfg.max_landmarks
            {
                break;
            }
            let span_x = (x_max - margin).saturating_sub(win_w).max(1);
            let span_y = (y_max - margin).saturating_sub(win_h).max(1);
            let x0 = margin + (self.rng.uniform() * f64::from(span_x)) as u32;
            let y0 = margin + (self.rng.uniform() * f64::from(span_y)) as u32;
            let window = [x0, y0, (x0 + win_w).min(x_max), (y0 + win_h).min(y_max)];
            let holds = |p: &Vector2<f64>| {
                p.x >= f64::from(window[0])
                    && p.x < f64::from(window[2])
                    && p.y >= f64::from(window[1])
                    && p.y < f64::from(window[3])
            };
            if taken.iter().any(holds) {
                continue;
            }
            let Ok(new) = find_new_landmark(&self.rig, left, right, window, &params, xn_left)
            else {
                continue;
            };
            let r = new.triangulated.covariance(cfg.pixel_sigma);
            let known = self.cfg.first_landmark_known && !self.ever_initialised;
            let Ok(id) = self.ekf.add_landmark(&new.triangulated.p_left, &r, known) else {
                continue;
            };
            self.ever_initialised = true;
            taken.push(new.px_left);
            self.tracks.push(Track::new(
                id,
                &self.ekf.vehicle(),
                new,
                left,
                right,
                &self.rig,
                cfg,
            ));
            added += 1;
            visible += 1;
            measured += 1;
        }
        added
    }

    #[allow(clippy::too_many_arguments)]
    fn estimate(
        &self,
        t_s: f64,
        frame: u64,
        statuses: &[LandmarkStatus],
        matched: &[Option<Vector2<f64>>],
        measured: usize,
        initialised: usize,
        lost: bool,
        frame_problem: Option<FrameProblem>,
        times: TaskTimes,
        handover: Option<Handover>,
    ) -> LocalEstimate {
        let vehicle = self.ekf.vehicle();
        let landmarks: Vec<LandmarkView> = self
            .tracks
            .iter()
            .zip(statuses.iter().zip(matched))
            .filter_map(|(t, (s, m))| {
                let p = self.ekf.landmark(t.id)?;
                let h = super::measurement::landmark_in_vehicle(&vehicle, &p);
                let px_left = self
                    .rig
                    .left
                    .project(&h)
                    .filter(|px| h.z > 0.0 && self.rig.left.contains(*px, 0.0));
                Some(LandmarkView {
                    id: t.id,
                    p_submap_m: p,
                    status: *s,
                    px_left,
                    matched_left: *m,
                })
            })
            .collect();
        let visible = statuses
            .iter()
            .filter(|s| **s != LandmarkStatus::NotVisible)
            .count();
        let submap_from_vehicle = vehicle.submap_from_vehicle();
        let pose_covariance_planar = self.ekf.vehicle_pose_covariance_planar();
        let (_, start_pose_covariance_planar) = compound_planar(
            &planar_pose(&self.start_from_submap),
            &self.start_covariance_planar,
            &planar_pose(&submap_from_vehicle),
            &pose_covariance_planar,
        );
        LocalEstimate {
            t_s,
            frame,
            submap: self.submap,
            start_from_submap: self.start_from_submap,
            start_pose_covariance_planar,
            handover,
            submap_from_vehicle,
            pose_covariance_planar,
            yaw_rad: yaw_rad(&vehicle.q_submap_from_vehicle),
            speed_mps: vehicle.v_submap_mps.norm(),
            landmarks,
            visible,
            measured,
            initialised,
            lost,
            frame_problem,
            times,
            update: self.last_update,
        }
    }
}

mod handover;

#[cfg(test)]
mod tests;
