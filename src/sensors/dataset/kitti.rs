//! KITTI odometry sequences: `calib.txt`, `times.txt`, `image_0|image_l/NNNNNN.png` (left),
//! `image_1|image_r/NNNNNN.png` (right), optional `poses.txt` (ground truth).
//!
//! Ground truth: `poses.txt` row k is `[R|t]` (3x4, row-major) of left camera k in left camera 0
//! (x right, y down, z forward, metres). Mapped to our ground plane as `east = t_x`,
//! `north = t_z`, `up = −t_y` (right-handed: x × z = −y), and `yaw = atan2(R₂₂, R₀₂)`: the
//! heading of the camera's forward axis `R·(0,0,1)` on the ground, from east counter-clockwise
//! (frame 0 looks north: yaw = π/2). KITTI gives no geodetic origin here, so `lat`/`lon` are NaN
//! and the ground truth's origin is `None`.

use super::text::{data_lines, parse_row, parse_times, read_text};
use super::{load_frame, png_size, Dataset, DatasetError, DatasetLayout};
use crate::camera::{kitti_rig_from_calib, StereoRig};
use crate::drive::{GpsLog, GroundTruth, GroundTruthPose};
use crate::sensors::{FrameSource, StereoFrame};
use crate::time::Timestamp;
use std::path::{Path, PathBuf};

/// A KITTI odometry sequence folder, read one stereo pair at a time.
#[derive(Debug)]
pub struct KittiSource {
    left_dir: PathBuf,
    right_dir: PathBuf,
    times_s: Vec<f64>,
    rig: StereoRig,
    ground_truth: Option<GroundTruth>,
    next: usize,
}

/// The first of `names` that is a folder inside `dir`.
fn find_dir(dir: &Path, names: &[&str], what: &'static str) -> Result<PathBuf, DatasetError> {
    names
        .iter()
        .map(|n| dir.join(n))
        .find(|p| p.is_dir())
        .ok_or_else(|| DatasetError::Missing {
            path: dir.join(names.join("|")),
            what,
        })
}

fn image_name(k: usize) -> String {
    format!("{k:06}.png")
}

impl KittiSource {
    /// Opens the sequence at `dir`; reads the calibration, times and poses, and the size of the
    /// first left image (the images themselves are read by [`FrameSource::next_frame`]).
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let left_dir = find_dir(dir, &["image_0", "image_l"], "left image folder")?;
        let right_dir = find_dir(dir, &["image_1", "image_r"], "right image folder")?;
        let times_path = dir.join("times.txt");
        let times_s = parse_times(&times_path, &read_text(&times_path)?)?;
        if times_s.is_empty() {
            return Err(DatasetError::Inconsistent {
                path: times_path,
                detail: "no frame times".into(),
            });
        }
        let (width, height) = png_size(&left_dir.join(image_name(0)))?;
        let calib_path = dir.join("calib.txt");
        let rig = kitti_rig_from_calib(&read_text(&calib_path)?, width, height).map_err(|e| {
            DatasetError::Calib {
                path: calib_path.clone(),
                detail: e.to_string(),
            }
        })?;
        let poses_path = dir.join("poses.txt");
        let ground_truth = if poses_path.is_file() {
            Some(read_kitti_poses(&poses_path, &times_s)?)
        } else {
            None
        };
        Ok(Self {
            left_dir,
            right_dir,
            times_s,
            rig,
            ground_truth,
            next: 0,
        })
    }
}

/// `poses.txt` → ground truth on the frame times (one pose per frame; see the module docs).
pub fn read_kitti_poses(path: &Path, times_s: &[f64]) -> Result<GroundTruth, DatasetError> {
    let text = read_text(path)?;
    let mut poses = Vec::with_capacity(times_s.len());
    for (k, (line, l)) in data_lines(&text).enumerate() {
        let m = parse_row::<12>(path, line, "pose", l)?;
        let Some(&t_s) = times_s.get(k) else {
            return Err(DatasetError::Inconsistent {
                path: path.to_path_buf(),
                detail: format!(
                    "more poses than the {} frame times (line {line})",
                    times_s.len()
                ),
            });
        };
        // Row-major [R|t]: R_ij = m[4i + j], t_i = m[4i + 3].
        poses.push(GroundTruthPose {
            t_s,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            east_m: m[3],
            north_m: m[11],
            up_m: -m[7],
            yaw_rad: m[10].atan2(m[2]),
        });
    }
    if poses.len() != times_s.len() {
        return Err(DatasetError::Inconsistent {
            path: path.to_path_buf(),
            detail: format!("{} poses for {} frame times", poses.len(), times_s.len()),
        });
    }
    GroundTruth::new(poses, None).map_err(|e| DatasetError::Inconsistent {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

impl FrameSource for KittiSource {
    fn next_frame(&mut self) -> Option<Result<StereoFrame, DatasetError>> {
        let k = self.next;
        let t_s = *self.times_s.get(k)?;
        self.next += 1;
        let name = image_name(k);
        Some(load_frame(
            &self.rig,
            k,
            Timestamp::from_secs_f64(t_s),
            &self.left_dir.join(&name),
            &self.right_dir.join(&name),
        ))
    }

    fn rig(&self) -> &StereoRig {
        &self.rig
    }
}

impl Dataset for KittiSource {
    fn len(&self) -> Option<usize> {
        Some(self.times_s.len())
    }

    fn ground_truth(&self) -> Option<&GroundTruth> {
        self.ground_truth.as_ref()
    }

    fn gps_log(&self) -> Option<&GpsLog> {
        None
    }

    fn layout(&self) -> DatasetLayout {
        DatasetLayout::Kitti
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_rows_map_to_the_ground_plane() {
        let dir = std::env::temp_dir().join(format!("navgate-kitti-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let p = dir.join("poses.txt");
        // Frame 1: turned 90° to the right (forward = +x = east), 2 m right, 1 m up, 5 m ahead.
        std::fs::write(&p, "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 1 2 0 1 0 -1 -1 0 0 5\n").expect("write");
        let gt = read_kitti_poses(&p, &[0.0, 0.1]).expect("two poses");
        let q = gt.poses()[1];
        assert_eq!((q.east_m, q.north_m, q.up_m), (2.0, 5.0, 1.0));
        assert!((gt.poses()[0].yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(q.yaw_rad.abs() < 1e-12 && q.lat_deg.is_nan());
        let e = read_kitti_poses(&p, &[0.0]).expect_err("too many poses");
        assert!(e.to_string().contains("poses.txt"), "{e}");
    }
}
