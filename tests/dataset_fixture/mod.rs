//! Writes small datasets in our layout for the dataset and eval tests (no dependency on the sim).
#![allow(dead_code)]

pub mod run;

use chrono::{Duration, NaiveDate, NaiveDateTime};
use navgate::camera::{rig_to_toml, CameraIntrinsics, Distortion, StereoRig};
use navgate::drive::{GroundTruth, GroundTruthPose};
use navgate::geo::{Enu, LocalTangentPlane, Wgs84};
use navgate::nmea::{EmitConfig, FixKind, NmeaVersion, OutputFix, SentenceSet, Talker};
use navgate::sensors::dataset::{write_gray_png, DatasetInfo};
use navgate::vision::image::GrayImage;
use std::path::{Path, PathBuf};

pub const ORIGIN: Wgs84 = Wgs84::new(40.4168, -3.7038, 650.0);

/// A fresh, empty folder under the test target's temp dir.
pub fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("navgate-tests")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

pub fn utc_start() -> NaiveDateTime {
    NaiveDate::from_ymd_opt(2024, 5, 14)
        .and_then(|d| d.and_hms_opt(10, 0, 0))
        .expect("valid date")
}

pub fn ltp() -> LocalTangentPlane {
    LocalTangentPlane::new(ORIGIN).expect("valid origin")
}

/// A small rig with the thesis's distortion and a 0.40 m baseline.
pub fn rig(width: u32, height: u32) -> StereoRig {
    let cam = CameraIntrinsics {
        width,
        height,
        fx: 0.56 * f64::from(width),
        fy: 0.56 * f64::from(width),
        cx: (f64::from(width) - 1.0) / 2.0,
        cy: (f64::from(height) - 1.0) / 2.0,
        distortion: Distortion::THESIS,
    };
    StereoRig::parallel(cam, 0.40)
}

/// Ground truth on `times_s` from a path function `t ↦ (east, north)`; yaw from the direction
/// of travel; lat/lon from [`ORIGIN`].
pub fn ground_truth(times_s: &[f64], path: impl Fn(f64) -> [f64; 2]) -> GroundTruth {
    let l = ltp();
    let poses = times_s
        .iter()
        .map(|&t| {
            let p = path(t);
            let q = path(t + 1e-3);
            let g = l.wgs84_from_enu(Enu::new(p[0], p[1], 0.0));
            GroundTruthPose {
                t_s: t,
                lat_deg: g.lat_deg,
                lon_deg: g.lon_deg,
                east_m: p[0],
                north_m: p[1],
                up_m: 0.0,
                yaw_rad: (q[1] - p[1]).atan2(q[0] - p[0]),
            }
        })
        .collect();
    GroundTruth::new(poses, Some(ORIGIN)).expect("increasing times")
}

/// A grey test pattern that differs per frame and per camera.
pub fn pattern(width: u32, height: u32, k: u64, right: bool) -> GrayImage {
    let mut img = GrayImage::new(width, height, 0);
    for y in 0..height {
        for x in 0..width {
            let v =
                (u64::from(x) * 3 + u64::from(y) * 5 + k * 7 + if right { 100 } else { 0 }) % 256;
            img.set(x, y, v as u8);
        }
    }
    img
}

/// NMEA (RMC + GGA per epoch) at `epochs_s`, positions from `gt`; `valid(t)` picks the epochs
/// that have a fix.
pub fn gps_nmea(gt: &GroundTruth, epochs_s: &[f64], valid: impl Fn(f64) -> bool) -> String {
    let cfg = EmitConfig {
        talker: Talker::GP,
        version: NmeaVersion::V23,
        sentences: SentenceSet {
            gga: true,
            rmc: true,
            ..SentenceSet::default()
        },
        compat_estimated: false,
    };
    let l = ltp();
    let mut out = Vec::new();
    for &t in epochs_s {
        let p = gt.position_at(t).expect("epoch inside the ground truth");
        let g = l.wgs84_from_enu(Enu::new(p[0], p[1], 0.0));
        let fix = OutputFix {
            utc: Some(utc_start() + Duration::milliseconds((t * 1000.0).round() as i64)),
            kind: if valid(t) {
                FixKind::Gps
            } else {
                FixKind::None
            },
            differential: false,
            lat_deg: g.lat_deg,
            lon_deg: g.lon_deg,
            alt_msl_m: Some(ORIGIN.h_m - 50.0),
            geoid_sep_m: Some(50.0),
            sats_used: Some(9),
            hdop: Some(0.9),
            pdop: None,
            vdop: None,
            used_prns: vec![],
            speed_mps: None,
            course_deg: None,
            sigma: None,
        };
        cfg.emit_cycle(&fix, &[], &mut out);
    }
    out.concat()
}

/// Writes our layout into `dir`: `dataset.toml`, `rig.toml`, `times.txt`, `groundtruth.csv`,
/// `gps.nmea` when given, and the PNGs when `images` is set.
pub fn write_ours(
    dir: &Path,
    gt: &GroundTruth,
    gps: Option<&str>,
    width: u32,
    height: u32,
    images: bool,
) {
    let info = DatasetInfo {
        name: "fixture".into(),
        frames: gt.len(),
        fps: 10.0,
        width,
        height,
        utc_start: utc_start(),
        origin: ORIGIN,
        dashboard_rows: 0,
    };
    std::fs::write(dir.join("dataset.toml"), info.to_toml()).expect("dataset.toml");
    std::fs::write(dir.join("rig.toml"), rig_to_toml(&rig(width, height))).expect("rig.toml");
    let times: String = gt
        .poses()
        .iter()
        .map(|p| format!("{:e}\n", p.t_s))
        .collect();
    std::fs::write(dir.join("times.txt"), times).expect("times.txt");
    std::fs::write(dir.join("groundtruth.csv"), gt.to_csv()).expect("groundtruth.csv");
    if let Some(nmea) = gps {
        std::fs::write(dir.join("gps.nmea"), nmea).expect("gps.nmea");
    }
    if images {
        for side in ["left", "right"] {
            std::fs::create_dir_all(dir.join(side)).expect("image dir");
        }
        for k in 0..gt.len() as u64 {
            let name = format!("{k:06}.png");
            write_gray_png(
                &dir.join("left").join(&name),
                &pattern(width, height, k, false),
            )
            .expect("left png");
            write_gray_png(
                &dir.join("right").join(&name),
                &pattern(width, height, k, true),
            )
            .expect("right png");
        }
    }
}
