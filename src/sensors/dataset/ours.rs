//! Our dataset layout, as `navgate sim --out DIR` writes it:
//!
//! ```text
//! DIR/dataset.toml      [dataset] name, frames, fps, width, height, utc_start (RFC 3339),
//!                       origin_lat_deg, origin_lon_deg, origin_h_m, dashboard_rows (default 0)
//! DIR/rig.toml          the rig TOML (camera::calib_formats)
//! DIR/times.txt         seconds since start, one line per frame
//! DIR/left/000000.png   8-bit grey; DIR/right/000000.png likewise
//! DIR/gps.nmea          raw NMEA 0183 (optional here); dataset time t = UTC − utc_start
//! DIR/groundtruth.csv   t,lat,lon,east,north,up,yaw — one row per frame (optional here)
//! ```
//! `east`/`north`/`up` are in the ENU frame at the origin; `yaw` from east, counter-clockwise.

use super::gps_log::read_gps_log;
use super::ground_truth::read_groundtruth_csv;
use super::text::{parse_times, read_text};
use super::{load_frame, Dataset, DatasetError, DatasetLayout};
use crate::camera::{rig_from_toml, StereoRig};
use crate::drive::{GpsLog, GroundTruth};
use crate::geo::Wgs84;
use crate::sensors::{FrameSource, StereoFrame};
use crate::time::Timestamp;
use chrono::NaiveDateTime;
use std::path::{Path, PathBuf};

/// The `[dataset]` table of `dataset.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetInfo {
    pub name: String,
    pub frames: usize,
    pub fps: f64,
    pub width: u32,
    pub height: u32,
    /// UTC of dataset time 0.
    pub utc_start: NaiveDateTime,
    /// Origin of the ENU frame of the ground truth.
    pub origin: Wgs84,
    /// Bottom image rows showing the car's dashboard (masked by the SLAM); 0 when absent.
    pub dashboard_rows: u32,
}

#[derive(Debug, serde::Deserialize)]
struct DatasetToml {
    dataset: DatasetTable,
}

#[derive(Debug, serde::Deserialize)]
struct DatasetTable {
    name: String,
    frames: usize,
    fps: f64,
    width: u32,
    height: u32,
    utc_start: String,
    origin_lat_deg: f64,
    origin_lon_deg: f64,
    origin_h_m: f64,
    #[serde(default)]
    dashboard_rows: u32,
}

/// 1-based line of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

impl DatasetInfo {
    /// Parses `dataset.toml` (its path is only used in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Self, DatasetError> {
        let parsed: DatasetToml = toml::from_str(text).map_err(|e| DatasetError::Parse {
            path: path.to_path_buf(),
            line: e.span().map_or(0, |s| line_of(text, s.start)),
            field: "dataset".into(),
            detail: e.message().to_string(),
        })?;
        let d = parsed.dataset;
        let field_err = |field: &str, detail: String| DatasetError::Parse {
            path: path.to_path_buf(),
            line: text.find(field).map_or(0, |offset| line_of(text, offset)),
            field: format!("dataset.{field}"),
            detail,
        };
        let utc_start = chrono::DateTime::parse_from_rfc3339(&d.utc_start)
            .map_err(|e| {
                field_err(
                    "utc_start",
                    format!("`{}` is not RFC 3339: {e}", d.utc_start),
                )
            })?
            .naive_utc();
        let origin = Wgs84::new(d.origin_lat_deg, d.origin_lon_deg, d.origin_h_m)
            .validate()
            .map_err(|e| field_err("origin_lat_deg", e.to_string()))?;
        if !(d.fps.is_finite() && d.fps > 0.0) {
            return Err(field_err(
                "fps",
                format!("{} is not a positive rate", d.fps),
            ));
        }
        Ok(Self {
            name: d.name,
            frames: d.frames,
            fps: d.fps,
            width: d.width,
            height: d.height,
            utc_start,
            origin,
            dashboard_rows: d.dashboard_rows,
        })
    }

    /// `dataset.toml` text for this table.
    pub fn to_toml(&self) -> String {
        format!(
            "[dataset]\nname = {:?}\nframes = {}\nfps = {:?}\nwidth = {}\nheight = {}\nutc_start = \"{}\"\norigin_lat_deg = {:?}\norigin_lon_deg = {:?}\norigin_h_m = {:?}\ndashboard_rows = {}\n",
            self.name,
            self.frames,
            self.fps,
            self.width,
            self.height,
            self.utc_start.and_utc().to_rfc3339_opts(chrono::SecondsFormat::AutoSi, true),
            self.origin.lat_deg,
            self.origin.lon_deg,
            self.origin.h_m,
            self.dashboard_rows
        )
    }
}

/// A dataset in our layout, read one stereo pair at a time.
#[derive(Debug)]
pub struct OursSource {
    dir: PathBuf,
    info: DatasetInfo,
    times_s: Vec<f64>,
    rig: StereoRig,
    ground_truth: Option<GroundTruth>,
    gps_log: Option<GpsLog>,
    next: usize,
}

impl OursSource {
    /// Opens `dir`: parses `dataset.toml`, `rig.toml`, `times.txt`, and `groundtruth.csv` and
    /// `gps.nmea` when present; checks that their counts and sizes agree.
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let info_path = dir.join("dataset.toml");
        let info = DatasetInfo::parse(&info_path, &read_text(&info_path)?)?;
        let rig_path = dir.join("rig.toml");
        let rig = rig_from_toml(&read_text(&rig_path)?).map_err(|e| DatasetError::Calib {
            path: rig_path.clone(),
            detail: e.to_string(),
        })?;
        for (cam, c) in [("left", rig.left), ("right", rig.right)] {
            if (c.width, c.height) != (info.width, info.height) {
                return Err(DatasetError::Inconsistent {
                    path: rig_path,
                    detail: format!(
                        "[{cam}] is {}x{} but dataset.toml says {}x{}",
                        c.width, c.height, info.width, info.height
                    ),
                });
            }
        }
        let times_path = dir.join("times.txt");
        let times_s = parse_times(&times_path, &read_text(&times_path)?)?;
        if times_s.len() != info.frames {
            return Err(DatasetError::Inconsistent {
                path: times_path,
                detail: format!(
                    "{} times but dataset.toml says frames = {}",
                    times_s.len(),
                    info.frames
                ),
            });
        }
        let gt_path = dir.join("groundtruth.csv");
        let ground_truth = if gt_path.is_file() {
            let gt = read_groundtruth_csv(&gt_path, Some(info.origin))?;
            if gt.len() != info.frames {
                return Err(DatasetError::Inconsistent {
                    path: gt_path,
                    detail: format!(
                        "{} rows but dataset.toml says frames = {}",
                        gt.len(),
                        info.frames
                    ),
                });
            }
            Some(gt)
        } else {
            None
        };
        let gps_path = dir.join("gps.nmea");
        let gps_log = if gps_path.is_file() {
            Some(read_gps_log(&gps_path, info.utc_start)?)
        } else {
            None
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            info,
            times_s,
            rig,
            ground_truth,
            gps_log,
            next: 0,
        })
    }

    /// The parsed `dataset.toml`.
    pub fn info(&self) -> &DatasetInfo {
        &self.info
    }

    /// Frame times, seconds since start.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }
}

impl FrameSource for OursSource {
    fn next_frame(&mut self) -> Option<Result<StereoFrame, DatasetError>> {
        let k = self.next;
        let t_s = *self.times_s.get(k)?;
        self.next += 1;
        let name = format!("{k:06}.png");
        Some(load_frame(
            &self.rig,
            k,
            Timestamp::from_secs_f64(t_s),
            &self.dir.join("left").join(&name),
            &self.dir.join("right").join(&name),
        ))
    }

    fn rig(&self) -> &StereoRig {
        &self.rig
    }

    fn dashboard_rows(&self) -> u32 {
        self.info.dashboard_rows
    }
}

impl Dataset for OursSource {
    fn len(&self) -> Option<usize> {
        Some(self.times_s.len())
    }

    fn ground_truth(&self) -> Option<&GroundTruth> {
        self.ground_truth.as_ref()
    }

    fn gps_log(&self) -> Option<&GpsLog> {
        self.gps_log.as_ref()
    }

    fn layout(&self) -> DatasetLayout {
        DatasetLayout::Ours
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOML: &str = "[dataset]\nname = \"t\"\nframes = 2\nfps = 10.0\nwidth = 32\nheight = 24\nutc_start = \"2024-05-14T10:00:00Z\"\norigin_lat_deg = 40.5\norigin_lon_deg = -3.3\norigin_h_m = 600.0\n";

    #[test]
    fn dataset_toml_round_trips() {
        let p = Path::new("dataset.toml");
        let info = DatasetInfo::parse(p, TOML).expect("valid");
        assert_eq!(info.utc_start.to_string(), "2024-05-14 10:00:00");
        assert_eq!(
            DatasetInfo::parse(p, &info.to_toml()).expect("round trip"),
            info
        );
    }

    #[test]
    fn bad_fields_are_named_with_their_line() {
        let p = Path::new("dataset.toml");
        let bad = TOML.replace("2024-05-14T10:00:00Z", "yesterday");
        let e = DatasetInfo::parse(p, &bad)
            .expect_err("bad time")
            .to_string();
        assert!(
            e.contains("dataset.toml:7") && e.contains("utc_start"),
            "{e}"
        );
        let bad = TOML.replace("frames = 2", "frames = \"two\"");
        let e = DatasetInfo::parse(p, &bad)
            .expect_err("bad type")
            .to_string();
        assert!(e.contains("dataset.toml:3"), "{e}");
        let bad = TOML.replace("origin_lat_deg = 40.5", "origin_lat_deg = 95.0");
        let e = DatasetInfo::parse(p, &bad)
            .expect_err("bad lat")
            .to_string();
        assert!(e.contains("origin_lat_deg"), "{e}");
    }
}
