use super::*;

/// As `cv::FileStorage` writes the output of `cv::stereoCalibrate` (5-coefficient `D`, `k3 = 0`
/// from `CALIB_FIX_K3`).
const STEREO: &str = "%YAML:1.0
---
image_width: 640
image_height: 480
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 3.6012345678901e+02, 0., 3.1950000000000000e+02, 0.,
       3.6098765432109e+02, 2.3950000000000000e+02, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -3.1307000000000000e-01, 9.3250000000000000e-02,
       -2.0000000000000000e-04, 0., 0. ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 3.5987654321098765e+02, 0., 3.2110000000000000e+02, 0.,
       3.6021098765432101e+02, 2.4080000000000000e+02, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -3.0911000000000000e-01, 9.0110000000000000e-02,
       1.1000000000000000e-04, -3.0000000000000000e-05, 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.9990990138610492e-01, -8.1404516910664774e-04,
       -1.3398747721061633e-02, 7.8590560201442848e-04,
       9.9999747503884473e-01, -2.1052953046377873e-03,
       1.3400427695216391e-02, 2.0945754695550368e-03,
       9.9990801641510385e-01 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -3.9871234567890123e-01, 1.2345678901234567e-03,
       -2.3456789012345678e-03 ]
E: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 0., 0., 0., 0., 0., 0., 0., 0., 0. ]
";

#[test]
fn parses_a_stereo_calibrate_yaml() {
    let rig = opencv_rig_from_yaml(STEREO).expect("parses");
    assert_eq!((rig.left.width, rig.left.height), (640, 480));
    assert_eq!((rig.right.width, rig.right.height), (640, 480));
    assert_eq!(rig.left.fx, 3.6012345678901e+02);
    assert_eq!(rig.left.fy, 3.6098765432109e+02);
    assert_eq!((rig.left.cx, rig.left.cy), (319.5, 239.5));
    assert_eq!(rig.right.cx, 321.1);
    assert_eq!(
        rig.left.distortion,
        Distortion {
            k1: -0.31307,
            k2: 0.09325,
            p1: -0.0002,
            p2: 0.0
        }
    );
    assert_eq!(rig.right.distortion.p2, -3e-5);
    assert_eq!(rig.right_from_left_r[(0, 2)], -1.3398747721061633e-02);
    assert_eq!(rig.right_from_left_r[(2, 0)], 1.3400427695216391e-02);
    assert_eq!(rig.right_from_left_t.x, -3.9871234567890123e-01);
    assert!((rig.baseline_m() - 0.39872).abs() < 1e-4);
}

#[test]
fn accepts_image_size_m_names_row_vectors_and_4_or_8_coefficients() {
    let text = STEREO
        .replace(
            "image_width: 640\nimage_height: 480\n",
            "imageSize: [ 640, 480 ]\n",
        )
        .replace("K1:", "M1:")
        .replace("K2:", "M2:")
        .replacen("rows: 3\n   cols: 1", "rows: 1\n   cols: 3", 1)
        .replacen("cols: 5", "cols: 4", 1)
        .replacen(
            "-2.0000000000000000e-04, 0., 0. ]",
            "-2.0000000000000000e-04, 0. ]",
            1,
        )
        .replacen("cols: 5", "cols: 8", 1)
        .replacen(
            "-3.0000000000000000e-05, 0. ]",
            "-3.0000000000000000e-05, 0., 0., 0., 0. ]",
            1,
        );
    assert_eq!(
        opencv_rig_from_yaml(&text).expect("parses"),
        opencv_rig_from_yaml(STEREO).expect("parses")
    );
    let both = STEREO.replace(
        "image_height: 480\n",
        "image_height: 480\nimageSize: [ 640, 480 ]\n",
    );
    assert!(opencv_rig_from_yaml(&both).is_ok());
}

#[test]
fn malformed_opencv_yaml_names_the_field() {
    let r_data = "9.9990990138610492e-01, -8.1404516910664774e-04";
    let cases: Vec<(String, &str, &str)> = vec![
        (
            STEREO.replacen("0., 0. ]", "0., 1.5e-02 ]", 1),
            "D1.data[4]",
            "k3 = 0.015 is not supported",
        ),
        (
            STEREO.replacen("cols: 5", "cols: 3", 1).replacen(
                "-2.0000000000000000e-04, 0., 0. ]",
                "0. ]",
                1,
            ),
            "D1",
            "N = 4, 5, 8, 12 or 14",
        ),
        (
            STEREO.replacen("0., 0., 1. ]", "0., 1. ]", 1),
            "K1.data",
            "expected 9 numbers, found 8",
        ),
        (
            STEREO.replacen("3.6012345678901e+02, 0.,", "3.6012345678901e+02, 0.5,", 1),
            "K1.data[1]",
            "skew",
        ),
        (
            STEREO.replacen("0., 0., 1. ]", "0., 0., 2. ]", 1),
            "K1.data[8]",
            "camera matrix",
        ),
        (
            STEREO.replacen("3.6012345678901e+02", "-3.6e+02", 1),
            "K1/D1.fx",
            "> 0",
        ),
        (
            STEREO.replacen("3.6012345678901e+02", "abc", 1),
            "K1.data[0]",
            "`abc` is not a number",
        ),
        (STEREO.replacen("K2:", "Q:", 1), "K2 or M2", "missing"),
        (
            STEREO.replacen("dt: d", "dt: x", 1),
            "K1.dt",
            "element type",
        ),
        (STEREO.replacen("   rows: 3\n", "", 1), "K1.rows", "missing"),
        (
            STEREO.replacen("!!opencv-matrix", "!!opencv-nd-matrix", 1),
            "K1",
            "!!opencv-matrix",
        ),
        (
            STEREO.replacen(r_data, "9.0e-01, -8.1404516910664774e-04", 1),
            "R",
            "not a rotation",
        ),
        (
            STEREO.replacen("-3.9871234567890123e-01", "-3.9871234567890123e+02", 1),
            "T",
            "millimetres",
        ),
        (
            STEREO.replacen("rows: 3\n   cols: 1", "rows: 3\n   cols: 3", 1),
            "T.data",
            "expected 9 numbers",
        ),
        (
            STEREO.replacen("image_height: 480\n", "", 1),
            "image_height",
            "missing",
        ),
        (
            STEREO.replacen("image_width: 640\nimage_height: 480\n", "", 1),
            "image_width/image_height or imageSize",
            "missing",
        ),
        (
            STEREO.replacen(
                "image_height: 480\n",
                "image_height: 480\nimageSize: [ 640, 240 ]\n",
                1,
            ),
            "imageSize",
            "disagrees",
        ),
        (
            STEREO.replacen("image_width: 640", "image_width: -640", 1),
            "image_width",
            "positive integer",
        ),
        (
            STEREO.replacen("R: !!opencv-matrix", "R: 3\nR_old: !!opencv-matrix", 1),
            "R",
            "expected an !!opencv-matrix",
        ),
    ];
    for (text, field, needle) in cases {
        let err = opencv_rig_from_yaml(&text).expect_err("must fail");
        assert_eq!(err.field_name(), Some(field), "{err}");
        assert!(err.to_string().contains(needle), "{err}");
        assert!(err.to_string().starts_with("OpenCV YAML: `"), "{err}");
    }
    let broken = STEREO.replacen("   rows: 3\n   cols: 3", "   rows: 3\n cols: 3", 1);
    assert!(matches!(
        opencv_rig_from_yaml(&broken),
        Err(CalibError::Syntax { line: 7, .. })
    ));
}
