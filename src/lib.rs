//! navgate: a gateway between a low-cost GPS receiver and an unmodified car navigator.
//!
//! # Layout
//! Pure core (no tokio, no files, no sockets; values in, values out):
//! - [`nmea`]: byte framer, sentence parser (→ [`nmea::GpsFix`]), emitter of corrected sentences.
//! - [`geo`]: WGS84 ↔ ECEF ↔ local ENU tangent plane.
//! - [`time`]: monotonic [`time::Timestamp`] (ns) and the advancing output UTC clock.
//! - [`rng`]: seeded SplitMix64 random numbers (the simulator's scenes and noise, the low level's
//!   initialisation windows), so every run reproduces bit for bit.
//! - [`gateway`]: the output policy: which fix kind, which sentences, when (pass-through today,
//!   fused estimates from the SLAM steps later).
//! - [`camera`]: stereo rig model (Brown-Conrady distortion, analytic Jacobians, triangulation,
//!   epipolar geometry) and calibration file formats (ours, OpenCV, KITTI, EuRoC).
//! - [`vision`]: grey images and feature detection.
//! - [`slam`]: the low level: EKF of one sub-map (state, motion, measurement, update, landmarks).
//! - [`sim`]: the simulated city (scenarios, city builder, route, renderer, GPS error model).
//! - [`eval`]: scoring a run against ground truth (errors, ATE, drift, outages, report).
//!
//! Edge (I/O, threads):
//! - [`config`]: embedded commented defaults → file → `NAVGATE_*` env → CLI flags.
//! - [`sensors`]: GPS byte sources (serial, pty, FIFO, file) with reconnect; dataset readers
//!   (KITTI, EuRoC, ours) behind `FrameSource`; the simulator's dataset writer.
//! - [`outputs`]: the navigator port: non-blocking writes that drop stale sentences.
//! - [`pipeline`]: the only place that wires sources → core loop thread → sinks.
//! - [`cli`]: the command-line contract (`navgate run|demo|nmea check|sim|eval`).
#![warn(clippy::unwrap_used)]

pub mod camera;
pub mod cli;
pub mod config;
pub mod eval;
pub mod gateway;
pub mod geo;
pub mod nmea;
pub mod outputs;
pub mod pipeline;
pub mod rng;
pub mod sensors;
pub mod sim;
/// Stereo visual SLAM (thesis ch. 4): the per-sub-map EKF.
pub mod slam;
pub mod time;
pub mod vision;
