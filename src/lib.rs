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
//! - [`slam`]: the low level ([`slam::lowlevel`]: the EKF of one sub-map), the high level
//!   ([`slam::highlevel`]: fingerprints, hand-overs, SIFT loops), the GPS fusion at both levels
//!   ([`slam::fusion`]), the pose graphs and MLR ([`slam::graph`]), and the [`slam::Estimator`]
//!   that owns them ([`slam::estimator`]).
//! - [`sim`]: the simulated city (scenarios, city builder, route, renderer, GPS error model;
//!   [`sim::world::SimWorld`] renders any frame of a drive).
//! - [`drive`]: the value types of a recorded or simulated drive that the core, the evaluation
//!   and the edge share: ground truth ([`drive::GroundTruth`]), the receiver's log
//!   ([`drive::GpsLog`], decoded from bytes), a run's trajectory rows ([`drive::TrajectoryRow`]).
//! - [`eval`]: scoring a run against ground truth (errors, ATE, drift, outages, report); takes
//!   the dataset as [`drive`] values (its own file part reads the run's CSVs and writes the
//!   report).
//! - [`maps`]: route maps for recurrent routes: the stored format (separate from the live
//!   filter state), its file encoding, validation, the conversion from the live high level;
//!   its [`maps::store`] (SQLite) is the one part that does I/O.
//!
//! Edge (I/O, threads):
//! - [`config`]: embedded commented defaults → file → `NAVGATE_*` env → CLI flags.
//! - [`sensors`]: GPS byte sources (serial, pty, FIFO, file) with reconnect; frame sources
//!   behind [`sensors::FrameSource`] (the live simulator camera, V4L2, and the dataset readers
//!   for KITTI, EuRoC and ours, which add their recordings as [`sensors::dataset::Dataset`]) and
//!   the camera capture thread; the simulator's dataset writer.
//! - [`serial`]: the serial-port helpers the GPS input and the navigator port share (allowed
//!   bauds, raw 8N1 termios).
//! - [`outputs`]: the navigator port: non-blocking writes that drop stale sentences.
//! - [`pipeline`]: the only place that wires sources → camera, SLAM and core threads → sinks.
//! - [`cli`]: the command-line contract (`navgate run|demo|nmea check|sim|replay|eval|posegraph|maps`).
//!
//! Dependencies point inward: no core module imports an edge module (`tests/run-all.sh` checks
//! it), `outputs` imports neither `sensors` nor `eval`, and `eval` does not import `sensors`.
#![warn(clippy::unwrap_used)]

pub mod camera;
pub mod cli;
pub mod config;
pub mod drive;
pub mod eval;
pub mod gateway;
pub mod geo;
pub mod maps;
pub mod nmea;
pub mod outputs;
pub mod pipeline;
pub mod rng;
pub mod sensors;
pub mod serial;
pub mod sim;
pub mod slam;
pub mod time;
pub mod vision;
