//! The hierarchical SLAM: the low level (thesis ch. 4, the EKF of one bounded sub-map), the
//! high level (ch. 5.1-5.6, fingerprints, SIFT loops, MLR) and the GPS fusion at both levels
//! (§5.7). Pure: no I/O, no threads.
//!
//! # Layout
//! - [`lowlevel`]: the EKF of one sub-map (ch. 4): the vehicle state and quaternion algebra,
//!   the motion and measurement models, the filter and its stacked update, the no-side-slip
//!   constraint, the parameters ([`LowLevelConfig`]), landmark initialisation, the per-landmark
//!   tracks, [`LowLevel::step`], the frame's [`LocalEstimate`] and the debug overlay.
//! - [`highlevel`]: fingerprints, the sub-map hand-over and the coupling summation
//!   (eq. 5.1-5.6), the frame-side [`highlevel::HighLevel`], loop detection and the graph side
//!   on its worker ([`highlevel::topo::Topo`], §5.5-5.6).
//! - [`fusion`]: GPS at both levels (§5.7): the fix model and its Kalman fusion
//!   ([`fusion::gps`]), the frame side ([`fusion::GpsFusion`]), the sliding window of the
//!   track against the fixes ([`fusion::window`]).
//! - [`graph`]: 2D pose graphs of the high level: MLR, Gauss-Newton, linear correction,
//!   rotation-first initialisation, g2o/TORO/iSAM formats (§5.6).
//! - [`relocal`]: relocalisation in a stored route map (SIFT fingerprints near a position or
//!   over the whole route by descriptor sketches), for the estimator's map constraints.
//! - [`estimator`]: the one object that owns the levels and the fusion ([`Estimator`]): frames
//!   and fixes in, estimates and graph jobs out.

pub mod estimator;
pub mod fusion;
pub mod graph;
pub mod highlevel;
pub mod lowlevel;
pub mod relocal;

pub use estimator::{
    Estimator, EstimatorConfig, EstimatorError, EstimatorStats, FrameResult, Placement,
};
pub use fusion::frame::{FusionReset, ResetCause};
pub use lowlevel::config::{
    ConfigError, HandoverCoupling, LowLevelConfig, MeasurementModel, PatchPlane, PatchWarp,
    StereoMatch,
};
pub use lowlevel::ekf::{Ekf, EkfError};
pub use lowlevel::ekf_update::{PixelMeasurement, PointMeasurement, UpdateReport};
pub use lowlevel::estimate::{
    FrameProblem, LandmarkStatus, LandmarkView, LocalEstimate, TaskTimes,
};
pub use lowlevel::motion::MotionNoise;
pub use lowlevel::state::{LandmarkId, VehicleState};
pub use lowlevel::LowLevel;
