//! navgate: a gateway between a low-cost GPS receiver and an unmodified car navigator.
//!
//! # Layout
//! Pure core (no tokio, no files, no sockets; values in, values out):
//! - [`nmea`]: byte framer, sentence parser (→ [`nmea::GpsFix`]), emitter of corrected sentences.
//! - [`geo`]: WGS84 ↔ ECEF ↔ local ENU tangent plane.
//! - [`time`]: monotonic [`time::Timestamp`] (ns) and the output UTC clock
//!   ([`time::OutputClock`]: each epoch's cycle carries the receiver's own time, jumps held until
//!   confirmed).
//! - [`rng`]: seeded SplitMix64 random numbers (the simulator's scenes and noise, the low level's
//!   initialisation windows), so every run reproduces bit for bit.
//! - [`gateway`]: the output policy: which fix kind, which sentences, when; the SLAM's estimate
//!   moved on to each cycle ([`gateway::estimate`]) and which sources carry the output
//!   ([`gateway::degrade`]).
//! - [`camera`]: stereo rig model (Brown-Conrady distortion, analytic Jacobians, triangulation,
//!   epipolar geometry), calibration file formats (ours, OpenCV, KITTI, EuRoC), and live stereo
//!   capture's pure side ([`camera::stereo_capture`]: pairing by timestamp, side-by-side, YUYV).
//! - [`vision`]: grey images and feature detection.
//! - [`slam`]: the low level (EKF of one sub-map), the high level (fingerprints, SIFT loops, MLR)
//!   and the GPS fusion at both levels.
//! - [`sim`]: the simulated city (scenarios, city builder, route, renderer, GPS error model;
//!   [`sim::world::SimWorld`] renders any frame of a drive).
//! - [`eval`]: scoring a run against ground truth (errors, ATE, drift, outages, report).
//!
//! Edge (I/O, threads):
//! - [`config`]: embedded commented defaults → file → `NAVGATE_*` env → CLI flags.
//! - [`sensors`]: GPS byte sources (serial, pty, FIFO, file) with reconnect; frame sources
//!   behind `FrameSource` (dataset readers for KITTI, EuRoC and ours, the live simulator camera,
//!   V4L2) and the camera capture thread; the simulator's dataset writer.
//! - [`outputs`]: the navigator port: non-blocking writes that drop stale sentences.
//! - [`pipeline`]: the only place that wires sources → camera, SLAM and core threads → sinks.
//! - [`cli`]: the command-line contract (`navgate run|demo|nmea check|sim|replay|eval|posegraph`).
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
pub mod slam;
pub mod time;
pub mod vision;
