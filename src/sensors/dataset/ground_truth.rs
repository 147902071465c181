//! Reads our `groundtruth.csv` into a [`GroundTruth`] (the values and their convention:
//! [`crate::drive::ground_truth`]).

use super::text::{csv_fields, parse_f64, parse_finite, read_text, CsvHeader};
use super::DatasetError;
use crate::drive::{GroundTruth, GroundTruthPose};
use crate::geo::Wgs84;
use std::path::Path;

/// Reads our `groundtruth.csv` (columns found by header name; `lat`/`lon` may be empty → NaN).
pub fn read_groundtruth_csv(
    path: &Path,
    origin: Option<Wgs84>,
) -> Result<GroundTruth, DatasetError> {
    let text = read_text(path)?;
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let header = match lines.next() {
        Some((_, h)) if !h.is_empty() => CsvHeader::parse(h),
        _ => {
            return Err(DatasetError::Parse {
                path: path.to_path_buf(),
                line: 1,
                field: "header".into(),
                detail: "empty file: expected header t,lat,lon,east,north,up,yaw".into(),
            })
        }
    };
    let names = ["t", "lat", "lon", "east", "north", "up", "yaw"];
    let mut cols = [0usize; 7];
    for (c, n) in cols.iter_mut().zip(names) {
        *c = header.require(path, n)?;
    }
    let mut poses: Vec<GroundTruthPose> = Vec::new();
    for (line, l) in lines.filter(|(_, l)| !l.is_empty()) {
        let fields = csv_fields(path, line, l, header.len())?;
        let get = |i: usize| -> Result<f64, DatasetError> {
            let (name, s) = (names[i], fields[cols[i]]);
            match i {
                1 | 2 if s.is_empty() => Ok(f64::NAN),
                1 | 2 => parse_f64(path, line, name, s),
                _ => parse_finite(path, line, name, s),
            }
        };
        let t_s = get(0)?;
        if let Some(prev) = poses.last() {
            if t_s <= prev.t_s {
                return Err(DatasetError::NonMonotonic {
                    path: path.to_path_buf(),
                    line,
                    t_s,
                    prev_s: prev.t_s,
                });
            }
        }
        poses.push(GroundTruthPose {
            t_s,
            lat_deg: get(1)?,
            lon_deg: get(2)?,
            east_m: get(3)?,
            north_m: get(4)?,
            up_m: get(5)?,
            yaw_rad: get(6)?,
        });
    }
    GroundTruth::new(poses, origin).map_err(|e| DatasetError::Inconsistent {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}
