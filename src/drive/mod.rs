//! The value types of a recorded or simulated drive that the core, the evaluation and the I/O
//! edge share: the ground truth ([`GroundTruth`] of [`GroundTruthPose`]s), the GPS receiver's
//! log ([`GpsLog`] of [`TimedFix`]es, decoded from its bytes) and a run's trajectory
//! ([`TrajectoryRow`]s with their [`Source`]).
//!
//! Pure: values in, values out, and the text of their files; reading and writing the files is
//! the edge's (`sensors::dataset` reads a dataset's, the simulator's writer writes them) or
//! [`crate::eval`]'s for a run's `trajectory.csv`.

pub mod gps_log;
pub mod ground_truth;
pub mod trajectory;

pub use gps_log::{GpsLog, TimedFix, OUTAGE_GAP_FACTOR};
pub use ground_truth::{GroundTruth, GroundTruthPose, NotIncreasing};
pub use trajectory::{trajectory_csv, Source, TrajectoryRow, TRAJECTORY_HEADER};
