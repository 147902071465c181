//! The low level (thesis ch. 4): the EKF of one bounded sub-map, stepped once per frame. Pure:
//! no I/O, no threads.
//!
//! # Layout
//! - [`state`]: the vehicle state `Xv` (eq. 4.1-4.2), state offsets, quaternion algebra and its
//!   Jacobians.
//! - [`motion`]: planar constant-velocity motion model and process noise (eq. 4.9-4.19).
//! - [`measurement`]: `h = R(q)ᵀ·(Y − X)` and its stereo projection, with Jacobians
//!   (eq. 4.29-4.43, 4.88-4.93).
//! - [`ekf`]: the filter: prediction, landmark initialisation and removal (eq. 4.85-4.110);
//!   `ekf_update`: the stacked update (eq. 4.58-4.63); `constraint`: the no-side-slip
//!   pseudo-measurement.
//! - [`config`]: the low level's parameters (thesis values unless stated).
//! - [`init`]: a new landmark: Shi-Tomasi feature in a window, unique epipolar match,
//!   triangulation (§4.9).
//! - [`step`]: [`LowLevel::step`], one frame: predict, select, measure, update, prune,
//!   initialise, and the sub-map hand-over when due; `track` holds the per-landmark patches,
//!   selection and matching (eq. 4.27-4.28, 4.44-4.57).
//! - [`estimate`]: what the low level reports for each frame ([`estimate::LocalEstimate`]).
//! - [`overlay`]: the debug image of a frame, patches in the thesis's colours (§4.8).
//!
//! The hand-over's algebra (eq. 5.1-5.6) is the high level's
//! ([`crate::slam::highlevel::handover`]); the low level calls it when a sub-map ends.

pub mod config;
mod constraint;
pub mod ekf;
pub(super) mod ekf_update;
pub mod estimate;
pub mod init;
pub mod measurement;
pub mod motion;
pub mod overlay;
pub mod state;
pub mod step;
mod track;

#[cfg(test)]
mod nees_tests;
#[cfg(test)]
pub(crate) mod testutil;

pub use step::LowLevel;
