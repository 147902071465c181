//! What the low level reports for each frame.

use super::state::LandmarkId;
use nalgebra::{Isometry3, Matrix3, Vector2, Vector3};

/// What became of a landmark this frame (the thesis's display colours in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LandmarkStatus {
    /// Selected and matched in both images (red).
    Measured,
    /// Selected but not matched (blue).
    Failed,
    /// Not selected: outside an image, behind the dashboard, or seen from too far off (yellow).
    NotVisible,
}

/// A landmark in the frame's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkView {
    pub id: LandmarkId,
    pub p_submap_m: Vector3<f64>,
    pub status: LandmarkStatus,
    /// Predicted left pixel, when it projects into the left image.
    pub px_left: Option<Vector2<f64>>,
    /// Matched left pixel when measured.
    pub matched_left: Option<Vector2<f64>>,
}

/// Milliseconds per task (thesis table 6.2).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct TaskTimes {
    pub selection_ms: f64,
    pub measurement_ms: f64,
    pub update_ms: f64,
    pub initialisation_ms: f64,
    pub total_ms: f64,
}

/// The low level's output for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalEstimate {
    pub t_s: f64,
    pub frame: u64,
    /// Index of the current sub-map (0 until the first hand-over).
    pub submap: u32,
    /// The current sub-map's origin in the start frame (the first camera's), chained through
    /// the hand-overs (identity with one sub-map).
    pub start_from_submap: Isometry3<f64>,
    /// Covariance of the vehicle's planar `(x, z, ψ)` in the start frame: the sub-map chain's
    /// and this sub-map's, coupling-summed (eq. 5.1-5.3).
    pub start_pose_covariance_planar: Matrix3<f64>,
    /// The hand-over that started a new sub-map at this frame, if one did.
    pub handover: Option<crate::slam::highlevel::handover::Handover>,
    pub submap_from_vehicle: Isometry3<f64>,
    /// Covariance of `(x, z, yaw)` of the vehicle in the sub-map frame (m², m·rad, rad²).
    pub pose_covariance_planar: Matrix3<f64>,
    /// Yaw about the vertical axis, radians (see [`yaw_rad`](super::state::yaw_rad)).
    pub yaw_rad: f64,
    pub speed_mps: f64,
    pub landmarks: Vec<LandmarkView>,
    pub visible: usize,
    pub measured: usize,
    pub initialised: usize,
    /// Too few landmarks measured for `lost_after_frames` frames (or an unusable frame): the
    /// pose is the motion model's prediction.
    pub lost: bool,
    /// Why the frame was not used, if it was not.
    pub frame_problem: Option<FrameProblem>,
    pub times: TaskTimes,
    /// The frame's stacked update (its NIS is the filter's health: `nis/dof ≈ 1` when the
    /// assumed pixel noise is right); `None` if the update failed or the frame was not used.
    pub update: Option<crate::slam::UpdateReport>,
}

/// A frame the low level cannot use (the filter only predicts through it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameProblem {
    /// Left or right image size differs from the rig's calibration.
    SizeMismatch,
    /// The frame time does not advance.
    TimeNotAdvancing,
}

impl LocalEstimate {
    /// An estimate at `t_s` with the given pose and hand-over, nothing else (for tests and
    /// benchmarks of what consumes estimates).
    pub fn at_pose(
        t_s: f64,
        submap_from_vehicle: Isometry3<f64>,
        handover: Option<crate::slam::highlevel::handover::Handover>,
        landmarks: Vec<LandmarkView>,
    ) -> Self {
        Self {
            t_s,
            frame: 0,
            submap: 0,
            start_from_submap: Isometry3::identity(),
            start_pose_covariance_planar: Matrix3::zeros(),
            handover,
            submap_from_vehicle,
            pose_covariance_planar: Matrix3::zeros(),
            yaw_rad: super::state::yaw_rad(&submap_from_vehicle.rotation),
            speed_mps: 0.0,
            landmarks,
            visible: 0,
            measured: 0,
            initialised: 0,
            lost: false,
            frame_problem: None,
            times: TaskTimes::default(),
            update: None,
        }
    }
}
