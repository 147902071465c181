//! Where stereo frames come from: [`FrameSource`], implemented by the dataset readers
//! ([`super::dataset`], which add their recordings through [`super::dataset::Dataset`]), the
//! live simulator camera ([`super::sim_camera`]) and V4L2 ([`super::v4l2`]).

use super::dataset::DatasetError;
use crate::camera::StereoRig;
use crate::time::Timestamp;
use crate::vision::image::GrayImage;

/// One stereo pair: both images taken at dataset time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoFrame {
    /// 0-based frame number within the dataset.
    pub index: u64,
    /// Dataset time (since the dataset's start).
    pub t: Timestamp,
    pub left: GrayImage,
    pub right: GrayImage,
}

/// A source of stereo frames with its rig calibration.
pub trait FrameSource: Send {
    /// The next frame, `None` at the end. An `Err` concerns that frame only: the next call moves on.
    fn next_frame(&mut self) -> Option<Result<StereoFrame, DatasetError>>;
    /// The stereo calibration of the images.
    fn rig(&self) -> &StereoRig;
    /// Bottom image rows that show the car's dashboard and must be masked (0: none).
    fn dashboard_rows(&self) -> u32 {
        0
    }
}
