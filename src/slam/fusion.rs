//! GPS in the SLAM at both levels (thesis §5.7): each fix fused into its own fingerprint node
//! on the frame side and sent to the graph as an anchor. Pure: no I/O, no threads.
//!
//! # Layout
//! - [`gps`]: a receiver fix as a planar measurement with its covariance (eq. 5.22-5.23), its
//!   Kalman fusion with the vision prediction (eq. 5.27-5.29), the gate and the heading rule
//!   ([`gps::GpsConfig`]).
//! - [`frame`]: the fusion on the frame side ([`GpsFusion`]): the fix's hand-over and node, the
//!   prediction by coupling summation (eq. 5.1-5.3, 5.25), the anchor to the graph, the
//!   alignment of the world to the tangent plane; its children the receiver bias and the
//!   refusal of a fix the gate rejects.
//! - [`window`]: the vision track against the fused fixes over a sliding window (beyond the
//!   thesis): heading and scale of the odometry.

pub mod frame;
pub mod gps;
pub mod window;

pub use frame::GpsFusion;
