//! Camera model against real calibration files: the KITTI clip's `calib.txt`, the KITTI 00
//! calibration and stereo factors from the GTSAM-derived set, a real Kalibr/EuRoC-style
//! `sensor.yaml` pair, and the rig TOML files shipped in `config/rigs/`.

use nalgebra::Vector2;
use navgate::camera::projection::focal_px_for_hfov;
use navgate::camera::{
    euroc_rig_from_sensor_yaml, kitti_rig_from_calib, rig_from_toml, triangulate, StereoRig,
};
use std::path::{Path, PathBuf};

fn data(rel: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    if path.exists() {
        Some(path)
    } else {
        println!("SKIPPED: {} not present", path.display());
        None
    }
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn shipped_rig(name: &str) -> StereoRig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/rigs")
        .join(name);
    rig_from_toml(&read(&path)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn kitti_clip_calibration_gives_fx_and_baseline() {
    let Some(dir) = data("kitti_odometry/seq06_frames000-050") else {
        return;
    };
    let file = std::fs::File::open(dir.join("image_l/000000.png")).expect("first image");
    let reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("PNG header");
    let (width, height) = (reader.info().width, reader.info().height);
    assert_eq!((width, height), (1226, 370));
    let rig = kitti_rig_from_calib(&read(&dir.join("calib.txt")), width, height).expect("parses");
    assert_eq!(rig.left.fx, 707.0912);
    assert_eq!(rig.left.fy, 707.0912);
    assert_eq!((rig.left.cx, rig.left.cy), (601.8873, 183.1104));
    assert!(
        (rig.baseline_m() - 0.537151).abs() < 1e-6,
        "{}",
        rig.baseline_m()
    );
    assert!(rig.right_from_left_t.x < 0.0, "right camera to the right");
    assert_eq!(rig.left.distortion, Default::default());
}

#[test]
fn shipped_thesis_rigs_have_the_thesis_geometry() {
    for (name, half_width) in [
        ("thesis-320x240.toml", 159.5),
        ("thesis-640x480.toml", 319.5),
    ] {
        let rig = shipped_rig(name);
        assert_eq!(rig.left, rig.right, "{name}: identical cameras");
        assert_eq!(rig.right_from_left_r, nalgebra::Matrix3::identity());
        assert_eq!(rig.baseline_m(), 0.40);
        let derived = focal_px_for_hfov(&rig.left.distortion, half_width, 100f64.to_radians())
            .expect("100° is inside the lens");
        assert!(
            (rig.left.fx - derived).abs() < 1e-5,
            "{name}: fx {} vs {derived}",
            rig.left.fx
        );
        let hfov_deg = rig
            .left
            .horizontal_fov_rad()
            .expect("edge rays")
            .to_degrees();
        assert!((hfov_deg - 100.0).abs() < 0.01, "{name}: {hfov_deg}°");
        assert_eq!(rig.left.distortion.k1, -0.31307);
    }
}

#[test]
fn shipped_kitti_00_rig_matches_the_gtsam_calibration() {
    let rig = shipped_rig("kitti-00.toml");
    let Some(path) = data("kitti_gtsam_derived/VO_calibration00s.txt") else {
        return;
    };
    let v: Vec<f64> = read(&path)
        .split_whitespace()
        .map(|s| s.parse().expect("number"))
        .collect();
    // GTSAM Cal3_S2Stereo: fx fy skew cx cy baseline.
    assert_eq!(v.len(), 6);
    assert_eq!(
        (rig.left.fx, rig.left.fy, rig.left.cx, rig.left.cy),
        (v[0], v[1], v[3], v[4])
    );
    assert_eq!(v[2], 0.0);
    assert_eq!(rig.baseline_m(), v[5]);
}

/// Pose 0 is the origin, so its stereo factors' landmark estimates are left-camera points:
/// triangulating `(uL, v, uR, v)` with the shipped rig must give them back.
#[test]
fn kitti_00_stereo_factors_triangulate_to_their_landmarks() {
    let rig = shipped_rig("kitti-00.toml");
    let Some(path) = data("kitti_gtsam_derived/VO_stereo_factors00s.txt") else {
        return;
    };
    let mut checked = 0;
    for line in read(&path).lines() {
        let f: Vec<f64> = line
            .split_whitespace()
            .map(|s| s.parse().expect("number"))
            .collect();
        if f.len() != 8 || f[0] != 0.0 {
            continue;
        }
        let (u_l, u_r, v) = (f[2], f[3], f[4]);
        let expected = nalgebra::Vector3::new(f[5], f[6], f[7]);
        let tri =
            triangulate(&rig, Vector2::new(u_l, v), Vector2::new(u_r, v)).expect("triangulates");
        // The file prints pixels to 1e-3 px and points to 6 significant digits.
        let err = (tri.p_left - expected).norm();
        let allowed = 1e-3 * tri.d_point_d_pixels.norm() + 1e-5 * expected.norm();
        assert!(
            err < allowed,
            "{line}: {:?} ({err:e} m > {allowed:e} m)",
            tri.p_left
        );
        let z = tri.p_left.z;
        let one_px = z * z / (rig.left.fx * rig.baseline_m());
        let ratio = -tri.d_point_d_pixels[(2, 0)] / one_px;
        assert!(
            (ratio - 1.0).abs() < 1e-9,
            "rectified rig: ∂Z/∂uL = Z²/(f·b) exactly, got {ratio}"
        );
        checked += 1;
    }
    assert!(checked > 500, "{checked} factors of pose 0");
}

/// A real Kalibr-format pair (MYNT EYE S, JPL): the parser reads it and rejects its
/// `equidistant` (fisheye) model by name, since the lens model here is Brown-Conrady only.
#[test]
fn real_sensor_yaml_pair_is_parsed_and_its_fisheye_model_rejected() {
    let Some(dir) = data("stereo_pairs_misc/kimera_myntEyeS_fisheye") else {
        return;
    };
    let cam0 = read(&dir.join("left_sensor_fisheye.yaml"));
    let cam1 = read(&dir.join("right_sensor_fisheye.yaml"));
    let err = euroc_rig_from_sensor_yaml(&cam0, &cam1).expect_err("equidistant");
    assert_eq!(err.field_name(), Some("distortion_model"), "{err}");
    assert!(err.to_string().contains("equidistant"), "{err}");
    // Everything else in the files is in the supported dialect.
    let radtan = |s: &str| s.replace("distortion_model: equidistant", "distortion_model: radtan");
    let rig = euroc_rig_from_sensor_yaml(&radtan(&cam0), &radtan(&cam1)).expect("parses");
    assert_eq!((rig.left.width, rig.left.height), (752, 480));
    assert_eq!(rig.left.fx, 366.163);
    assert!(
        (rig.baseline_m() - 0.1203).abs() < 1e-3,
        "{}",
        rig.baseline_m()
    );
}
