//! Recorded stereo datasets as frame sources: KITTI odometry, EuRoC ASL and our own layout.
//!
//! [`open_dataset`] detects the layout of a folder and returns a [`Dataset`]: a [`FrameSource`]
//! that loads one stereo pair per [`FrameSource::next_frame`] call (nothing is decoded ahead),
//! with the recordings only a dataset has. Ground truth and the GPS log (values of
//! [`crate::drive`]), where the layout has them, are read when the dataset is opened.
//!
//! Time: every layout is reported in dataset time, seconds since the dataset's start (KITTI and
//! ours: `times.txt`; EuRoC: nanoseconds since the first stereo pair).

pub mod euroc;
pub mod gps_log;
pub mod ground_truth;
pub mod kitti;
pub mod ours;
pub mod png_io;
mod text;

pub use euroc::EurocSource;
pub use gps_log::read_gps_log;
pub use ground_truth::read_groundtruth_csv;
pub use kitti::KittiSource;
pub use ours::{DatasetInfo, OursSource};
pub use png_io::{png_size, read_gray_png, write_gray_png, write_rgb_png};

use super::frame_source::{FrameSource, StereoFrame};
use crate::camera::StereoRig;
use crate::drive::{GpsLog, GroundTruth};
use crate::time::Timestamp;
use crate::vision::image::GrayImage;
use std::path::{Path, PathBuf};

/// A recorded dataset on disk: its frames ([`FrameSource`]) and what was recorded with them.
/// Only the on-disk readers implement it; live sources are [`FrameSource`]s alone.
pub trait Dataset: FrameSource {
    /// Number of frames, when known up front.
    fn len(&self) -> Option<usize>;
    /// Whether the source is known to hold no frame.
    fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
    /// Ground-truth trajectory, if the dataset has one.
    fn ground_truth(&self) -> Option<&GroundTruth>;
    /// The GPS receiver's log, if the dataset has one.
    fn gps_log(&self) -> Option<&GpsLog>;
    /// Which layout was read.
    fn layout(&self) -> DatasetLayout;
}

/// The on-disk layouts [`open_dataset`] recognises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DatasetLayout {
    /// `dataset.toml`, `rig.toml`, `times.txt`, `left/`, `right/`, `gps.nmea`, `groundtruth.csv`.
    Ours,
    /// KITTI odometry: `calib.txt`, `times.txt`, `image_0|image_l`, `image_1|image_r`, `poses.txt`.
    Kitti,
    /// EuRoC ASL: `mav0/cam0/data.csv`, `mav0/cam1/data.csv`, `sensor.yaml`s.
    Euroc,
}

/// Errors of the dataset readers; each names the file and, where it applies, the line and field.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file or folder could not be read.
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        /// Not exposed as `source()`: the message already carries it.
        cause: std::io::Error,
    },
    /// A file the layout requires is absent.
    #[error("{path}: missing ({what})")]
    Missing { path: PathBuf, what: &'static str },
    /// A line or field that does not parse.
    #[error("{path}:{line}: field `{field}`: {detail}")]
    Parse {
        path: PathBuf,
        /// 1-based line number (0: the file as a whole).
        line: usize,
        field: String,
        detail: String,
    },
    /// Timestamps that do not strictly increase.
    #[error("{path}:{line}: time {t_s} s is not after the previous {prev_s} s")]
    NonMonotonic {
        path: PathBuf,
        line: usize,
        t_s: f64,
        prev_s: f64,
    },
    /// A PNG that cannot be decoded or has a pixel format we do not convert.
    #[error("{path}: PNG: {detail}")]
    Png { path: PathBuf, detail: String },
    /// An image whose size differs from the calibration's.
    #[error("{path}: image is {width}x{height}, the calibration says {expected_width}x{expected_height}")]
    ImageSize {
        path: PathBuf,
        width: u32,
        height: u32,
        expected_width: u32,
        expected_height: u32,
    },
    /// A calibration file that does not parse.
    #[error("{path}: calibration: {detail}")]
    Calib { path: PathBuf, detail: String },
    /// Files that disagree with each other (counts, sizes).
    #[error("{path}: {detail}")]
    Inconsistent { path: PathBuf, detail: String },
    /// A folder that matches no known layout.
    #[error("{path}: not a dataset: expected dataset.toml (ours), calib.txt + times.txt (KITTI) or mav0/cam0/data.csv (EuRoC)")]
    UnknownLayout { path: PathBuf },
}

/// Detects the layout of `path` and opens it: `dataset.toml` → ours; `calib.txt` + `times.txt`
/// → KITTI; `mav0/cam0/data.csv` (or `cam0/data.csv` when `path` is the `mav0` folder) → EuRoC.
pub fn open_dataset(path: &Path) -> Result<Box<dyn Dataset>, DatasetError> {
    Ok(match detect_layout(path)? {
        DatasetLayout::Ours => Box::new(OursSource::open(path)?),
        DatasetLayout::Kitti => Box::new(KittiSource::open(path)?),
        DatasetLayout::Euroc => Box::new(EurocSource::open(path)?),
    })
}

/// The layout of `path`, by the files it holds (see [`open_dataset`]).
pub fn detect_layout(path: &Path) -> Result<DatasetLayout, DatasetError> {
    if !path.is_dir() {
        return Err(DatasetError::Missing {
            path: path.to_path_buf(),
            what: "dataset folder",
        });
    }
    if path.join("dataset.toml").is_file() {
        Ok(DatasetLayout::Ours)
    } else if path.join("calib.txt").is_file() && path.join("times.txt").is_file() {
        Ok(DatasetLayout::Kitti)
    } else if path.join("mav0/cam0/data.csv").is_file() || path.join("cam0/data.csv").is_file() {
        Ok(DatasetLayout::Euroc)
    } else {
        Err(DatasetError::UnknownLayout {
            path: path.to_path_buf(),
        })
    }
}

/// Frame `index` at `t`: reads its left/right PNG pair and checks both against the rig's image
/// sizes.
pub(crate) fn load_frame(
    rig: &StereoRig,
    index: usize,
    t: Timestamp,
    left_path: &Path,
    right_path: &Path,
) -> Result<StereoFrame, DatasetError> {
    let left = read_gray_png(left_path)?;
    check_size(left_path, &left, rig.left.width, rig.left.height)?;
    let right = read_gray_png(right_path)?;
    check_size(right_path, &right, rig.right.width, rig.right.height)?;
    Ok(StereoFrame {
        index: index as u64,
        t,
        left,
        right,
    })
}

fn check_size(path: &Path, img: &GrayImage, width: u32, height: u32) -> Result<(), DatasetError> {
    if img.width == width && img.height == height {
        Ok(())
    } else {
        Err(DatasetError::ImageSize {
            path: path.to_path_buf(),
            width: img.width,
            height: img.height,
            expected_width: width,
            expected_height: height,
        })
    }
}
