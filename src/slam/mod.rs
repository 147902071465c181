//! Low-level SLAM (thesis chapter 4): the EKF of one bounded sub-map. Pure: no I/O, no threads.
//!
//! # Layout
//! - [`state`]: the vehicle state `Xv` (eq. 4.1-4.2), state offsets, quaternion algebra and its
//!   Jacobians.
//! - [`motion`]: planar constant-velocity motion model and process noise (eq. 4.9-4.19).
//! - [`measurement`]: `h = R(q)ᵀ·(Y − X)` and its stereo projection, with Jacobians
//!   (eq. 4.29-4.43, 4.88-4.93).
//! - [`ekf`]: the filter: prediction, stacked update (eq. 4.58-4.63), landmark initialisation
//!   and removal (eq. 4.85-4.110); `constraint`: the no-side-slip pseudo-measurement.
//! - [`config`]: the low level's parameters (thesis values unless stated).
//! - [`init`]: a new landmark: Shi-Tomasi feature in a window, unique epipolar match,
//!   triangulation (§4.9).
//! - [`lowlevel`]: [`LowLevel::step`], one frame: predict, select, measure, update, prune,
//!   initialise; `track` holds the per-landmark patches, selection and matching.
//! - [`fingerprint`]: fingerprints of the high level, the SIFT capture rule at turns, the
//!   keypoints' stereo 3D points (§5.1-5.2, eq. 5.7).
//! - [`handover`]: starting a new sub-map at the vehicle (eq. 5.4-5.6) and the coupling
//!   summation of planar poses (eq. 5.1-5.3).
//! - [`loop_closure`]: loop detection between SIFT fingerprints: search region, line
//!   RANSAC score, planar relative pose from the keypoints' 3D points (§5.5).
//! - [`highlevel`]: the frame-side high level: hand-overs become fingerprint nodes, turns
//!   SIFT fingerprints, the vehicle placed in the world through its node.
//! - [`topo`]: the fingerprint graph on its worker: SIFT fingerprints, loop detection, the
//!   loop edge, MLR, the global uncertainty along the shortest path (§5.1-5.6).
//! - [`overlay`]: the debug image, patches in the thesis's colours.
//! - [`graph`]: 2D pose graphs of the high level: MLR, Gauss-Newton, linear correction,
//!   rotation-first initialisation, g2o/TORO/iSAM formats (§5.6).

pub mod ekf;
mod ekf_update;
pub mod measurement;
pub mod motion;
pub mod state;

pub use ekf::{Ekf, EkfError};
pub use ekf_update::{PixelMeasurement, PointMeasurement, UpdateReport};
pub use motion::MotionNoise;
pub use state::{LandmarkId, VehicleState};

#[cfg(test)]
mod nees_tests;
#[cfg(test)]
pub(crate) mod testutil;

pub mod config;
mod constraint;
pub mod estimate;
pub mod estimator;
pub mod fingerprint;
pub mod gps;
pub mod gps_fusion;
pub mod gps_window;
pub mod graph;
pub mod handover;
pub mod highlevel;
pub mod init;
pub mod loop_closure;
pub mod lowlevel;
pub mod overlay;
pub mod topo;
mod track;

pub use config::{
    ConfigError, HandoverCoupling, LowLevelConfig, MeasurementModel, PatchPlane, PatchWarp,
    StereoMatch,
};
pub use estimator::{
    Estimator, EstimatorConfig, EstimatorError, EstimatorStats, FrameResult, Placement,
};
pub use lowlevel::{
    FrameProblem, LandmarkStatus, LandmarkView, LocalEstimate, LowLevel, TaskTimes,
};
