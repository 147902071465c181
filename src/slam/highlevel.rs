//! The high level (thesis ch. 5.1-5.6): fingerprints of the sub-maps' origins, SIFT loops and
//! the graph that MLR corrects. Pure: no I/O, no threads (the graph is meant for a worker).
//!
//! # Layout
//! - [`fingerprint`]: the fingerprints, the SIFT capture rule at turns, the keypoints' stereo
//!   3D points (§5.1-5.2, eq. 5.7).
//! - [`handover`]: starting a new sub-map at the vehicle (eq. 5.4-5.6) and the coupling
//!   summation of planar poses (eq. 5.1-5.3), which both levels and the GPS fusion use.
//! - [`frame`]: the frame-side high level ([`HighLevel`]): hand-overs become fingerprint nodes,
//!   turns SIFT fingerprints, the vehicle placed in the world through its node.
//! - [`loop_closure`]: loop detection between SIFT fingerprints: search region, line RANSAC
//!   score, planar relative pose from the keypoints' 3D points (§5.5).
//! - [`topo`]: the graph side on its worker: SIFT fingerprints, loop detection, the loop edge,
//!   MLR, the global uncertainty along the shortest path (§5.1-5.6).
//!
//! The pose graphs and their solvers are [`crate::slam::graph`] (§5.6).

pub mod fingerprint;
pub mod frame;
pub mod handover;
pub mod loop_closure;
pub mod topo;

pub use frame::{GraphRequest, HighLevel, HighLevelFrame};
