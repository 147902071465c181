//! Dataset readers end to end: the real KITTI clip, a generated EuRoC sequence, our own layout,
//! and malformed inputs.

mod dataset_fixture;

use dataset_fixture::{fresh_dir, gps_nmea, ground_truth, pattern, write_ours};
use navgate::sensors::dataset::{
    open_dataset, write_gray_png, Dataset, DatasetError, DatasetLayout, EurocSource,
};
use std::path::Path;

#[test]
fn kitti_clip_reads_51_rectified_frames_with_ground_truth() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/kitti_odometry/seq06_frames000-050");
    if !dir.is_dir() {
        println!("SKIPPED: {} not present", dir.display());
        return;
    }
    let mut src = open_dataset(&dir).expect("KITTI clip opens");
    assert_eq!(src.layout(), DatasetLayout::Kitti);
    assert_eq!(src.len(), Some(51));
    let rig = *src.rig();
    assert_eq!((rig.left.width, rig.left.height), (1226, 370));
    assert!((rig.left.fx - 707.0912).abs() < 1e-9, "fx {}", rig.left.fx);
    assert!(
        (rig.baseline_m() - 0.5372).abs() < 1e-4,
        "baseline {}",
        rig.baseline_m()
    );
    assert!(
        rig.right_from_left_t.x < 0.0,
        "right camera is to the right: X_right = X_left − b"
    );
    let gt = src.ground_truth().expect("poses.txt").clone();
    assert_eq!(gt.len(), 51);
    assert!(gt.origin().is_none() && gt.poses()[0].lat_deg.is_nan());
    // Seq 06 starts driving forward (camera z → north in our convention), about 1.2 m per frame.
    let p1 = gt.poses()[1];
    assert!(p1.north_m > 1.0 && p1.east_m.abs() < 0.1, "{p1:?}");
    assert!((gt.poses()[0].yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    let mut last_t = None;
    let mut n = 0;
    while let Some(frame) = src.next_frame() {
        let f = frame.expect("frame decodes");
        assert_eq!(f.index, n);
        assert_eq!(
            (f.left.width, f.left.height, f.right.width),
            (1226, 370, 1226)
        );
        assert!(last_t.is_none_or(|t| f.t > t), "times increase");
        assert!((f.t.as_secs_f64() - gt.poses()[n as usize].t_s).abs() < 1e-9);
        last_t = Some(f.t);
        n += 1;
    }
    assert_eq!(n, 51);
    assert!(src.next_frame().is_none());
}

const EUROC_T0_NS: i64 = 1_403_636_579_763_555_584;

fn sensor_yaml(t_bs: &str, intrinsics: &str, distortion: &str) -> String {
    format!(
        "# General sensor definitions.\nsensor_type: camera\ncomment: VI-Sensor (MT9M034)\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n  data: [{t_bs}]\n\n# Camera specific definitions.\nrate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\nintrinsics: [{intrinsics}] #fu, fv, cu, cv\ndistortion_model: radial-tangential\ndistortion_coefficients: [{distortion}]\n"
    )
}

/// A EuRoC-layout sequence: `frames` stereo pairs at 20 Hz (cam0 has one more, unpaired), the
/// real V1_01 calibration, and 200 Hz ground truth moving east at 1 m/s with yaw `psi`.
fn write_euroc(dir: &Path, frames: u64, psi: f64) {
    let cam0 = sensor_yaml(
        "0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\n         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\n        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\n         0.0, 0.0, 0.0, 1.0",
        "458.654, 457.296, 367.215, 248.375",
        "-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05",
    );
    let cam1 = sensor_yaml(
        "0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,\n         0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,\n        -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,\n         0.0, 0.0, 0.0, 1.0",
        "457.587, 456.134, 379.999, 255.238",
        "-0.28368365,  0.07451284, -0.00010473, -3.55590700e-05",
    );
    let mav = dir.join("mav0");
    for (cam, yaml) in [("cam0", &cam0), ("cam1", &cam1)] {
        let d = mav.join(cam);
        std::fs::create_dir_all(d.join("data")).expect("cam dir");
        std::fs::write(d.join("sensor.yaml"), yaml).expect("sensor.yaml");
        let rows = if cam == "cam0" { frames + 1 } else { frames };
        let mut csv = String::from("#timestamp [ns],filename\r\n");
        for k in 0..rows {
            // cam0's extra row sits between two cam1 stamps: it has no partner within 1 ms.
            let t = if k == frames {
                EUROC_T0_NS + 50_000_000 * k as i64 + 25_000_000
            } else {
                EUROC_T0_NS + 50_000_000 * k as i64
            };
            csv.push_str(&format!("{t},{t}.png\r\n"));
            let img = pattern(752, 480, k, cam == "cam1");
            write_gray_png(&d.join("data").join(format!("{t}.png")), &img).expect("png");
        }
        std::fs::write(d.join("data.csv"), csv).expect("data.csv");
    }
    // q = R_z(ψ)·R_y(−90°): body x up, body z (≈ cam0's optical axis) pointing west, turned by ψ.
    let (h, c) = (
        (-std::f64::consts::FRAC_PI_4).sin(),
        (-std::f64::consts::FRAC_PI_4).cos(),
    );
    let (hz, cz) = ((psi / 2.0).sin(), (psi / 2.0).cos());
    // (cz + hz k)(c + h j) = cz c + cz h j + hz c k + hz h (k j = −i).
    let q = [cz * c, -hz * h, cz * h, hz * c];
    let gt_dir = mav.join("state_groundtruth_estimate0");
    std::fs::create_dir_all(&gt_dir).expect("gt dir");
    let mut csv = String::from("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1]\n");
    for k in -20..(frames as i64 * 10 + 20) {
        let t_ns = EUROC_T0_NS + 5_000_000 * k;
        let x = k as f64 * 0.005;
        csv.push_str(&format!(
            "{t_ns},{x},2.0,1.5,{},{},{},{},1,0,0\n",
            q[0], q[1], q[2], q[3]
        ));
    }
    std::fs::write(gt_dir.join("data.csv"), csv).expect("gt csv");
}

#[test]
fn euroc_layout_pairs_by_stamp_and_reads_ground_truth() {
    let dir = fresh_dir("euroc");
    write_euroc(&dir, 4, 0.5);
    let mut src = open_dataset(&dir).expect("EuRoC opens");
    assert_eq!(src.layout(), DatasetLayout::Euroc);
    assert_eq!(src.len(), Some(4), "the unpaired cam0 row is skipped");
    assert_eq!(
        EurocSource::open(&dir.join("mav0"))
            .expect("mav0 itself")
            .unpaired(),
        1
    );
    let rig = *src.rig();
    assert_eq!((rig.left.width, rig.left.height), (752, 480));
    assert!((rig.left.fx - 458.654).abs() < 1e-12);
    assert!(
        (rig.baseline_m() - 0.110).abs() < 2e-3,
        "EuRoC baseline ≈ 11 cm: {}",
        rig.baseline_m()
    );
    let gt = src.ground_truth().expect("ground truth").clone();
    assert_eq!(
        gt.poses()[0].t_s,
        -0.1,
        "ground truth on the cameras' clock"
    );
    let p = gt.pose_at(0.1).expect("inside");
    assert!(
        (p.east_m - 0.1).abs() < 1e-9 && p.north_m == 2.0 && p.up_m == 1.5,
        "{p:?}"
    );
    // cam0 looks west, turned by ψ = 0.5: yaw ≈ π + 0.5 (cam0's axis is ~1.5° off body z).
    let want = 0.5 - std::f64::consts::PI;
    assert!(
        (p.yaw_rad - want).abs() < 0.05,
        "yaw {} want {want}",
        p.yaw_rad
    );
    for k in 0..4u64 {
        let f = src.next_frame().expect("frame").expect("decodes");
        assert_eq!(f.index, k);
        assert_eq!(f.t.as_ns(), 50_000_000 * k as i64);
        assert_eq!(f.left, pattern(752, 480, k, false));
        assert_eq!(f.right, pattern(752, 480, k, true));
    }
    assert!(src.next_frame().is_none());
}

#[test]
fn our_layout_reads_frames_ground_truth_and_gps() {
    let dir = fresh_dir("ours");
    let times: Vec<f64> = (0..20).map(|k| f64::from(k) * 0.1).collect();
    let gt = ground_truth(&times, |t| [2.0 * t, 0.5 * t * t]);
    let epochs = [0.0, 0.5, 1.0, 1.5];
    let nmea = gps_nmea(&gt, &epochs, |t| t != 1.0);
    write_ours(&dir, &gt, Some(&nmea), 64, 48, true);
    let mut src = open_dataset(&dir).expect("our layout opens");
    assert_eq!(src.layout(), DatasetLayout::Ours);
    assert_eq!(src.len(), Some(20));
    assert_eq!(src.rig().left.width, 64);
    assert!((src.rig().baseline_m() - 0.40).abs() < 1e-12);
    assert_eq!(
        src.ground_truth().expect("groundtruth.csv"),
        &gt,
        "bit-exact round trip"
    );
    let log = src.gps_log().expect("gps.nmea");
    let t: Vec<f64> = log.fixes.iter().map(|f| f.t_s).collect();
    assert_eq!(t, epochs);
    assert_eq!(log.fixes.iter().filter(|f| f.fix.valid).count(), 3);
    assert_eq!(log.outages_s(), vec![(0.5, 1.5)]);
    let fix = &log.fixes[3].fix;
    let want = gt.pose_at(1.5).expect("inside");
    let (lat, lon) = (fix.lat_deg.expect("lat"), fix.lon_deg.expect("lon"));
    assert!((lat - want.lat_deg).abs() < 1e-6 && (lon - want.lon_deg).abs() < 1e-6);
    for k in 0..20u64 {
        let f = src.next_frame().expect("frame").expect("decodes");
        assert_eq!(f.index, k);
        assert!((f.t.as_secs_f64() - times[k as usize]).abs() < 1e-9);
        assert_eq!(f.left, pattern(64, 48, k, false));
        assert_eq!(f.right, pattern(64, 48, k, true));
    }
    assert!(src.next_frame().is_none());
}

fn open_err(dir: &Path) -> String {
    match open_dataset(dir) {
        Ok(_) => panic!("{} opened but is malformed", dir.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_inputs_give_errors_naming_file_line_and_field() {
    let times: Vec<f64> = (0..3).map(|k| f64::from(k) * 0.1).collect();
    let gt = ground_truth(&times, |t| [t, 0.0]);
    let fresh = |name: &str| {
        let dir = fresh_dir(name);
        write_ours(&dir, &gt, None, 32, 24, true);
        dir
    };
    // Missing file.
    let dir = fresh("missing");
    std::fs::remove_file(dir.join("times.txt")).expect("rm");
    let e = open_err(&dir);
    assert!(e.contains("times.txt") && e.contains("missing"), "{e}");
    // Missing image: reported by the frame that needs it; the next frame still loads.
    let dir = fresh("missing_png");
    std::fs::remove_file(dir.join("right/000001.png")).expect("rm");
    let mut src = open_dataset(&dir).expect("opens: images are read lazily");
    assert!(src.next_frame().expect("frame 0").is_ok());
    let e = src
        .next_frame()
        .expect("frame 1")
        .expect_err("no right image");
    assert!(
        matches!(e, DatasetError::Missing { .. }) && e.to_string().contains("right/000001.png"),
        "{e}"
    );
    assert!(src.next_frame().expect("frame 2").is_ok());
    // Bad CSV line.
    let dir = fresh("bad_csv");
    let csv = std::fs::read_to_string(dir.join("groundtruth.csv")).expect("read");
    let bad: Vec<String> = csv
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<&str> = l.split(',').collect();
            if i == 2 {
                f[3] = "12..5";
            }
            f.join(",")
        })
        .collect();
    std::fs::write(dir.join("groundtruth.csv"), bad.join("\n")).expect("write");
    let e = open_err(&dir);
    assert!(e.contains("groundtruth.csv:3: field `east`"), "{e}");
    // Wrong image size.
    let dir = fresh("wrong_size");
    write_gray_png(&dir.join("left/000002.png"), &pattern(31, 24, 2, false)).expect("png");
    let mut src = open_dataset(&dir).expect("opens");
    let e = src.nth_error(2);
    assert!(
        e.contains("left/000002.png") && e.contains("31x24") && e.contains("32x24"),
        "{e}"
    );
    // Non-monotonic times.
    let dir = fresh("non_monotonic");
    std::fs::write(dir.join("times.txt"), "0.0\n0.2\n0.1\n").expect("write");
    let e = open_err(&dir);
    assert!(e.contains("times.txt:3") && e.contains("not after"), "{e}");
    // Counts that disagree.
    let dir = fresh("counts");
    std::fs::write(dir.join("times.txt"), "0.0\n0.1\n").expect("write");
    let e = open_err(&dir);
    assert!(e.contains("frames = 3"), "{e}");
    // Not a dataset at all.
    let e = open_err(&fresh_dir("empty"));
    assert!(e.contains("not a dataset"), "{e}");
    // EuRoC: a bad stamp names data.csv and the line.
    let dir = fresh_dir("euroc_bad");
    write_euroc(&dir, 2, 0.0);
    let p = dir.join("mav0/cam1/data.csv");
    let csv = std::fs::read_to_string(&p)
        .expect("read")
        .replace(&format!("{EUROC_T0_NS},"), "14036365797635x5584,");
    std::fs::write(&p, csv).expect("write");
    let e = open_err(&dir);
    assert!(e.contains("cam1/data.csv:2: field `timestamp`"), "{e}");
}

/// Frame `n`'s error message (frames before it must load).
trait NthError {
    fn nth_error(&mut self, n: usize) -> String;
}

impl NthError for Box<dyn Dataset> {
    fn nth_error(&mut self, n: usize) -> String {
        for _ in 0..n {
            self.next_frame().expect("frame").expect("loads");
        }
        self.next_frame()
            .expect("frame")
            .expect_err("malformed")
            .to_string()
    }
}

#[test]
fn rgb_and_16_bit_frames_are_converted_to_grey() {
    let times = [0.0];
    let gt = ground_truth(&times, |t| [t, 0.0]);
    let dir = fresh_dir("rgb");
    write_ours(&dir, &gt, None, 4, 2, true);
    let file = std::fs::File::create(dir.join("left/000000.png")).expect("create");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), 4, 2);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Sixteen);
    let mut w = enc.write_header().expect("header");
    // Pure green at full scale everywhere: Y = round(0.587 · 255) = 150.
    let px: Vec<u8> = (0..8).flat_map(|_| [0, 0, 0xff, 0xff, 0, 0]).collect();
    w.write_image_data(&px).expect("data");
    w.finish().expect("finish");
    let mut src = open_dataset(&dir).expect("opens");
    let f = src.next_frame().expect("frame").expect("converted");
    assert_eq!(f.left.data, vec![150; 8]);
}
