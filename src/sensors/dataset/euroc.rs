//! EuRoC ASL layout: `mav0/cam0/{data.csv, data/*.png, sensor.yaml}`, the same for `cam1`,
//! and optionally `mav0/state_groundtruth_estimate0/data.csv`.
//!
//! Stereo pairs: each cam0 row is paired with the cam1 row of nearest timestamp when they are
//! within [`PAIR_TOLERANCE_NS`] (EuRoC's cameras are hardware-triggered, so their stamps are
//! equal); unpaired rows are skipped and counted ([`EurocSource::unpaired`]). Dataset time is
//! nanoseconds since the first paired cam0 stamp.
//!
//! Ground truth: rows `timestamp, p_RS_R_{x,y,z}, q_RS_{w,x,y,z}, …` (body = IMU in the
//! gravity-aligned world frame R, z up). Mapped as `east = x`, `north = y`, `up = z`; `yaw` is the
//! heading of cam0's optical axis `R_RS · R_BS(cam0) · (0,0,1)` on the ground,
//! `atan2(f_y, f_x)` (the IMU's own axes do not point forward: on the EuRoC MAV body x is up).
//! No geodetic origin: `lat`/`lon` are NaN.

use super::text::{csv_fields, data_lines, parse_finite, read_text};
use super::{load_frame, Dataset, DatasetError, DatasetLayout};
use crate::camera::{euroc_rig_from_sensor_yaml, StereoRig};
use crate::drive::{GpsLog, GroundTruth, GroundTruthPose};
use crate::sensors::{FrameSource, StereoFrame};
use crate::time::Timestamp;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

/// Largest cam0/cam1 timestamp difference accepted as one stereo pair, nanoseconds.
pub const PAIR_TOLERANCE_NS: i64 = 1_000_000;

/// A EuRoC ASL sequence, read one stereo pair at a time.
#[derive(Debug)]
pub struct EurocSource {
    cam0_dir: PathBuf,
    cam1_dir: PathBuf,
    /// `(cam0 stamp, cam0 file, cam1 file)` per stereo pair.
    pairs: Vec<(i64, String, String)>,
    unpaired: usize,
    rig: StereoRig,
    ground_truth: Option<GroundTruth>,
    next: usize,
}

/// `camN/data.csv`: `(stamp_ns, file name)` rows, stamps strictly increasing.
fn read_cam_csv(path: &Path) -> Result<Vec<(i64, String)>, DatasetError> {
    let text = read_text(path)?;
    let mut rows: Vec<(i64, String)> = Vec::new();
    for (line, l) in data_lines(&text) {
        let f = csv_fields(path, line, l, 2)?;
        let t_ns = parse_stamp(path, line, f[0])?;
        if let Some(&(prev, _)) = rows.last() {
            if t_ns <= prev {
                return Err(DatasetError::NonMonotonic {
                    path: path.to_path_buf(),
                    line,
                    t_s: t_ns as f64 / 1e9,
                    prev_s: prev as f64 / 1e9,
                });
            }
        }
        if f[1].is_empty() {
            return Err(DatasetError::Parse {
                path: path.to_path_buf(),
                line,
                field: "filename".into(),
                detail: "empty".into(),
            });
        }
        rows.push((t_ns, f[1].to_string()));
    }
    Ok(rows)
}

fn parse_stamp(path: &Path, line: usize, s: &str) -> Result<i64, DatasetError> {
    s.parse::<i64>().map_err(|_| DatasetError::Parse {
        path: path.to_path_buf(),
        line,
        field: "timestamp".into(),
        detail: format!("`{s}` is not an integer nanosecond stamp"),
    })
}

/// Rotation of `T_BS` (body from sensor) in a `sensor.yaml`: the first 3x3 of its 16 `data`.
pub fn sensor_rotation(path: &Path, text: &str) -> Result<Matrix3<f64>, DatasetError> {
    let err = |detail: &str| DatasetError::Calib {
        path: path.to_path_buf(),
        detail: format!("T_BS: {detail}"),
    };
    let after = text
        .find("T_BS:")
        .map(|i| &text[i..])
        .ok_or_else(|| err("key missing"))?;
    let data = after
        .find("data:")
        .map(|i| &after[i + 5..])
        .ok_or_else(|| err("no `data:`"))?;
    let open = data.find('[').ok_or_else(|| err("no `[`"))?;
    let close = data.find(']').ok_or_else(|| err("no `]`"))?;
    let values: Vec<f64> = data[open + 1..close]
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| err(&format!("not a number: {e}")))?;
    if values.len() != 16 {
        return Err(err(&format!("expected 16 numbers, found {}", values.len())));
    }
    Ok(Matrix3::new(
        values[0], values[1], values[2], values[4], values[5], values[6], values[8], values[9],
        values[10],
    ))
}

/// `state_groundtruth_estimate0/data.csv` → ground truth on dataset time `(stamp − t0_ns)`.
pub fn read_euroc_groundtruth(
    path: &Path,
    t0_ns: i64,
    body_from_cam0: &Matrix3<f64>,
) -> Result<GroundTruth, DatasetError> {
    let text = read_text(path)?;
    let mut poses: Vec<GroundTruthPose> = Vec::new();
    let mut prev_ns: Option<i64> = None;
    for (line, l) in data_lines(&text) {
        let f = csv_fields(path, line, l, 8)?;
        let t_ns = parse_stamp(path, line, f[0])?;
        if let Some(prev) = prev_ns.filter(|&p| t_ns <= p) {
            return Err(DatasetError::NonMonotonic {
                path: path.to_path_buf(),
                line,
                t_s: (t_ns - t0_ns) as f64 / 1e9,
                prev_s: (prev - t0_ns) as f64 / 1e9,
            });
        }
        prev_ns = Some(t_ns);
        let names = ["p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z"];
        let mut v = [0.0; 7];
        for (i, (o, name)) in v.iter_mut().zip(names).enumerate() {
            *o = parse_finite(path, line, name, f[i + 1])?;
        }
        let q = Quaternion::new(v[3], v[4], v[5], v[6]);
        if q.norm() < 1e-6 {
            return Err(DatasetError::Parse {
                path: path.to_path_buf(),
                line,
                field: "q_RS".into(),
                detail: "zero quaternion".into(),
            });
        }
        let world_from_body = UnitQuaternion::from_quaternion(q);
        let forward = world_from_body * (body_from_cam0 * Vector3::z());
        poses.push(GroundTruthPose {
            t_s: (t_ns - t0_ns) as f64 / 1e9,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            east_m: v[0],
            north_m: v[1],
            up_m: v[2],
            yaw_rad: forward.y.atan2(forward.x),
        });
    }
    GroundTruth::new(poses, None).map_err(|e| DatasetError::Inconsistent {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

/// Pairs cam0 rows with the nearest cam1 row within [`PAIR_TOLERANCE_NS`]; also the number of
/// cam0 rows left unpaired. Both inputs are sorted by stamp.
fn pair_by_stamp(
    cam0: &[(i64, String)],
    cam1: &[(i64, String)],
) -> (Vec<(i64, String, String)>, usize) {
    let mut pairs = Vec::new();
    let mut used_until = 0usize;
    for (t0, f0) in cam0 {
        let k = cam1.partition_point(|(t, _)| t < t0);
        let best = [k.checked_sub(1), Some(k)]
            .into_iter()
            .flatten()
            .filter(|&j| j < cam1.len() && j >= used_until)
            .min_by_key(|&j| (cam1[j].0 - t0).abs());
        match best {
            Some(j) if (cam1[j].0 - t0).abs() <= PAIR_TOLERANCE_NS => {
                pairs.push((*t0, f0.clone(), cam1[j].1.clone()));
                used_until = j + 1;
            }
            _ => {}
        }
    }
    let unpaired = cam0.len() - pairs.len();
    (pairs, unpaired)
}

impl EurocSource {
    /// Opens `dir` (the folder holding `mav0`, or `mav0` itself).
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let root = if dir.join("mav0").is_dir() {
            dir.join("mav0")
        } else {
            dir.to_path_buf()
        };
        let (cam0_root, cam1_root) = (root.join("cam0"), root.join("cam1"));
        let cam0 = read_cam_csv(&cam0_root.join("data.csv"))?;
        let cam1 = read_cam_csv(&cam1_root.join("data.csv"))?;
        let (y0_path, y1_path) = (cam0_root.join("sensor.yaml"), cam1_root.join("sensor.yaml"));
        let (y0, y1) = (read_text(&y0_path)?, read_text(&y1_path)?);
        let rig = euroc_rig_from_sensor_yaml(&y0, &y1).map_err(|e| DatasetError::Calib {
            path: y0_path.clone(),
            detail: format!("{e} (with {})", y1_path.display()),
        })?;
        let (pairs, unpaired) = pair_by_stamp(&cam0, &cam1);
        let Some(&(t0_ns, _, _)) = pairs.first() else {
            return Err(DatasetError::Inconsistent {
                path: cam0_root.join("data.csv"),
                detail: format!(
                    "no cam0 stamp has a cam1 stamp within {} ms",
                    PAIR_TOLERANCE_NS as f64 * 1e-6
                ),
            });
        };
        let gt_path = root.join("state_groundtruth_estimate0/data.csv");
        let ground_truth = if gt_path.is_file() {
            let body_from_cam0 = sensor_rotation(&y0_path, &y0)?;
            Some(read_euroc_groundtruth(&gt_path, t0_ns, &body_from_cam0)?)
        } else {
            None
        };
        Ok(Self {
            cam0_dir: cam0_root.join("data"),
            cam1_dir: cam1_root.join("data"),
            pairs,
            unpaired,
            rig,
            ground_truth,
            next: 0,
        })
    }

    /// cam0 rows without a cam1 row within [`PAIR_TOLERANCE_NS`] (skipped).
    pub fn unpaired(&self) -> usize {
        self.unpaired
    }
}

impl FrameSource for EurocSource {
    fn next_frame(&mut self) -> Option<Result<StereoFrame, DatasetError>> {
        let k = self.next;
        let (t_ns, f0, f1) = self.pairs.get(k)?;
        self.next += 1;
        let t = Timestamp::from_ns(t_ns - self.pairs[0].0);
        Some(load_frame(
            &self.rig,
            k,
            t,
            &self.cam0_dir.join(f0),
            &self.cam1_dir.join(f1),
        ))
    }

    fn rig(&self) -> &StereoRig {
        &self.rig
    }
}

impl Dataset for EurocSource {
    fn len(&self) -> Option<usize> {
        Some(self.pairs.len())
    }

    fn ground_truth(&self) -> Option<&GroundTruth> {
        self.ground_truth.as_ref()
    }

    fn gps_log(&self) -> Option<&GpsLog> {
        None
    }

    fn layout(&self) -> DatasetLayout {
        DatasetLayout::Euroc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(stamps: &[i64]) -> Vec<(i64, String)> {
        stamps.iter().map(|t| (*t, format!("{t}.png"))).collect()
    }

    #[test]
    fn pairs_nearest_stamps_within_tolerance_once_each() {
        let cam0 = rows(&[0, 50_000_000, 100_000_000, 150_000_000]);
        let cam1 = rows(&[400_000, 50_000_000, 103_000_000, 149_999_000]);
        let (pairs, unpaired) = pair_by_stamp(&cam0, &cam1);
        let got: Vec<(i64, &str)> = pairs.iter().map(|p| (p.0, p.2.as_str())).collect();
        assert_eq!(
            got,
            vec![
                (0, "400000.png"),
                (50_000_000, "50000000.png"),
                (150_000_000, "149999000.png")
            ]
        );
        assert_eq!(unpaired, 1);
    }

    #[test]
    fn t_bs_rotation_is_read_across_lines() {
        let yaml = "T_BS:\n  cols: 4\n  rows: 4\n  data: [0.0, -1.0, 0.0, 0.1,\n         1.0, 0.0, 0.0, 0.2,\n         0.0, 0.0, 1.0, 0.3,\n         0.0, 0.0, 0.0, 1.0]\n";
        let r = sensor_rotation(Path::new("sensor.yaml"), yaml).expect("valid");
        assert_eq!(r * Vector3::x(), Vector3::y());
        let e = sensor_rotation(Path::new("sensor.yaml"), "T_BS:\n  data: [1, 2]\n")
            .expect_err("short");
        assert!(e.to_string().contains("16"), "{e}");
    }
}
