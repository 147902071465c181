use super::*;

/// KITTI odometry sequence 00 `calib.txt` (grey, colour and velodyne lines).
const SEQ00: &str = "P0: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00
P1: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.861448000000e+02 0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00
P2: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 4.538225000000e+01 0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 -1.130887000000e-01 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 3.779761000000e-03
P3: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.372877000000e+02 0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 2.369057000000e+00 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 4.915215000000e-03
Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 -7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01
";

fn line(label: &str) -> &'static str {
    SEQ00
        .lines()
        .find(|l| l.starts_with(label))
        .expect("line present")
}

#[test]
fn parses_labelled_kitti_calibration() {
    let rig = kitti_rig_from_calib(SEQ00, 1241, 376).expect("parses");
    assert_eq!((rig.left.width, rig.left.height), (1241, 376));
    assert_eq!(rig.left, rig.right);
    assert_eq!((rig.left.fx, rig.left.fy), (718.856, 718.856));
    assert_eq!((rig.left.cx, rig.left.cy), (607.1928, 185.2157));
    assert_eq!(rig.left.distortion, Distortion::default());
    assert_eq!(rig.right_from_left_r, Matrix3::identity());
    let t = rig.right_from_left_t;
    assert!(
        (t.x + 386.1448 / 718.856).abs() < 1e-15 && t.y == 0.0 && t.z == 0.0,
        "{t:?}"
    );
    assert!((rig.baseline_m() - 0.537_165_7).abs() < 1e-7);
}

#[test]
fn parses_unlabelled_lines_as_p0_p1() {
    let bare: String = [line("P0:"), line("P1:")]
        .iter()
        .map(|l| l[3..].trim().to_string() + "\n")
        .collect();
    let rig = kitti_rig_from_calib(bare.trim_end(), 1241, 376).expect("parses");
    assert_eq!(rig, kitti_rig_from_calib(SEQ00, 1241, 376).expect("parses"));
}

#[test]
fn general_translation_uses_the_inverse_intrinsics() {
    // The colour pair has t_z ≠ 0: t = K⁻¹·P[:, 3].
    let text = format!("P0:{}\nP1:{}", &line("P2:")[3..], &line("P3:")[3..]);
    let rig = kitti_rig_from_calib(&text, 1241, 376).expect("parses");
    let (f, cx, cy) = (718.856, 607.1928, 185.2157);
    let t = |p03: f64, p13: f64, p23: f64| {
        Vector3::new((p03 - cx * p23) / f, (p13 - cy * p23) / f, p23)
    };
    let expected = t(-337.2877, 2.369057, 4.915215e-3) - t(45.38225, -0.1130887, 3.779761e-3);
    assert!((rig.right_from_left_t - expected).norm() < 1e-15);
    assert!(
        (rig.baseline_m() - 0.5333).abs() < 1e-3,
        "{}",
        rig.baseline_m()
    );
}

#[test]
fn malformed_kitti_calibration_names_the_field() {
    let p0 = line("P0:");
    let p1 = line("P1:");
    let drop_last = |l: &str| l[..l.rfind(' ').expect("space")].to_string();
    let cases: Vec<(String, u32, &str, &str)> = vec![
        (
            format!("{p0}\n{}", drop_last(p1)),
            1241,
            "P1",
            "expected 12 numbers, found 11",
        ),
        (
            format!("{}\n{p1}", p0.replacen("0.000000000000e+00", "zero", 1)),
            1241,
            "P0[1]",
            "`zero` is not a finite number",
        ),
        (
            format!("{}\n{p1}", p0.replacen("0.000000000000e+00", "2.0", 1)),
            1241,
            "P0[1]",
            "rectified",
        ),
        (
            format!("{}\n{p1}", p0.replacen("1.000000000000e+00", "2.0", 1)),
            1241,
            "P0[10]",
            "rectified",
        ),
        (
            format!(
                "{}\n{p1}",
                p0.replacen("7.188560000000e+02", "-7.188560000000e+02", 1)
            ),
            1241,
            "P0.fx",
            "> 0",
        ),
        (
            format!("{}\n{p1}", p0.replacen("6.071928000000e+02", "nan", 1)),
            1241,
            "P0[2]",
            "finite",
        ),
        (p0.to_string(), 1241, "P1", "missing"),
        (p1.to_string(), 1241, "P0", "missing"),
        (format!("{p0}\n{p1}\n{p1}"), 1241, "P1", "given twice"),
        (format!("{p0}\nP1:{}", &p0[3..]), 1241, "P1[3]", "non-zero"),
        (format!("{p0}\n{p1}"), 0, "width", "positive"),
    ];
    for (text, width, field, needle) in cases {
        let err = kitti_rig_from_calib(&text, width, 376).expect_err("must fail");
        assert_eq!(err.field_name(), Some(field), "{err}");
        assert!(err.to_string().contains(needle), "{err}");
        assert!(err.to_string().starts_with("KITTI calib.txt: `"), "{err}");
    }
}
