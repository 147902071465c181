use super::*;
use nalgebra::Vector4;

/// EuRoC MAV `cam0/sensor.yaml` (VI-Sensor, MT9M034).
const CAM0_YAML: &str = "%YAML:1.0
# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
";

/// EuRoC MAV `cam1/sensor.yaml`.
const CAM1_YAML: &str = "%YAML:1.0
sensor_type: camera
comment: VI-Sensor cam1 (MT9M034)
T_BS:
  cols: 4
  rows: 4
  data: [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
         0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,
        -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [457.587, 456.134, 379.999, 255.238] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28368365,  0.07451284, -0.00010473, -3.55590700e-05]
";

fn t_bs(text: &str) -> Matrix4<f64> {
    let start = text.find("data: [").expect("data") + 7;
    let end = start + text[start..].find(']').expect("]");
    let values: Vec<f64> = text[start..end]
        .split(',')
        .map(|s| s.trim().parse().expect("number"))
        .collect();
    Matrix4::from_row_slice(&values)
}

#[test]
fn parses_the_euroc_stereo_pair() {
    let rig = euroc_rig_from_sensor_yaml(CAM0_YAML, CAM1_YAML).expect("parses");
    assert_eq!((rig.left.width, rig.left.height), (752, 480));
    assert_eq!(
        (rig.left.fx, rig.left.fy, rig.left.cx, rig.left.cy),
        (458.654, 457.296, 367.215, 248.375)
    );
    assert_eq!(rig.right.fx, 457.587);
    assert_eq!(rig.left.distortion.k1, -0.28340811);
    assert_eq!(rig.right.distortion.p2, -3.55590700e-05);
    // The EuRoC stereo baseline is about 11 cm, the cameras nearly parallel.
    assert!(
        (rig.baseline_m() - 0.1101).abs() < 1e-3,
        "{}",
        rig.baseline_m()
    );
    let angle_deg = nalgebra::Rotation3::from_matrix(&rig.right_from_left_r)
        .angle()
        .to_degrees();
    assert!(angle_deg < 1.0, "relative rotation {angle_deg}°");
    assert!(
        rig.right_from_left_t.x < -0.109,
        "right camera to the right: {:?}",
        rig.right_from_left_t
    );
    // X_1 = R·X_0 + T for a body point seen from both sensors.
    let (b0, b1) = (t_bs(CAM0_YAML), t_bs(CAM1_YAML));
    let x_body = Vector4::new(0.3, -0.7, 4.0, 1.0);
    let x0 = b0.try_inverse().expect("invertible") * x_body;
    let x1 = b1.try_inverse().expect("invertible") * x_body;
    let predicted = rig.right_from_left(&x0.xyz());
    assert!(
        (predicted - x1.xyz()).norm() < 1e-9,
        "{predicted:?} vs {x1:?}"
    );
}

#[test]
fn kalibr_radtan_is_accepted_and_camera_model_is_optional() {
    let cam1 = CAM1_YAML
        .replace("radial-tangential", "radtan")
        .replace("camera_model: pinhole\n", "");
    assert!(euroc_rig_from_sensor_yaml(CAM0_YAML, &cam1).is_ok());
}

#[test]
fn malformed_sensor_yaml_names_the_field() {
    let cases: Vec<(String, &str, &str)> = vec![
        (
            CAM1_YAML.replace("radial-tangential", "equidistant"),
            "distortion_model",
            "`equidistant` is not supported",
        ),
        (
            CAM1_YAML.replace("camera_model: pinhole", "camera_model: omni"),
            "camera_model",
            "pinhole only",
        ),
        (
            CAM1_YAML.replace("distortion_model: radial-tangential\n", ""),
            "distortion_model",
            "missing",
        ),
        (
            CAM1_YAML.replace(
                "[457.587, 456.134, 379.999, 255.238]",
                "[457.587, 456.134, 379.999]",
            ),
            "intrinsics",
            "expected 4 numbers, found 3",
        ),
        (
            CAM1_YAML.replace("457.587", "-457.587"),
            "intrinsics/distortion_coefficients.fx",
            "> 0",
        ),
        (
            CAM1_YAML.replace("-0.28368365,", "-0.28368365, 0.0,"),
            "distortion_coefficients",
            "expected 4 numbers, found 5",
        ),
        (
            CAM1_YAML.replace("[752, 480]", "[752.5, 480]"),
            "resolution[0]",
            "pixel count",
        ),
        (
            CAM1_YAML.replace("[752, 480]", "752x480"),
            "resolution",
            "expected a sequence",
        ),
        (
            CAM1_YAML.replace("  rows: 4", "  rows: 3"),
            "T_BS.rows",
            "expected 4",
        ),
        (CAM1_YAML.replace("  cols: 4\n", ""), "T_BS.cols", "missing"),
        (
            CAM1_YAML.replace("0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 0.1, 1.0]"),
            "T_BS.data[12..16]",
            "0 0 0 1",
        ),
        (
            CAM1_YAML.replace("0.0125552670891, -0.999755099723", "0.5, -0.999755099723"),
            "T_BS",
            "not a rotation",
        ),
        (
            CAM1_YAML.replace("0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 1.0]"),
            "T_BS.data",
            "expected 16 numbers, found 15",
        ),
        (CAM0_YAML.replace("cam0", "cam1"), "T_BS", "non-zero"),
    ];
    for (cam1, field, needle) in cases {
        let err = euroc_rig_from_sensor_yaml(CAM0_YAML, &cam1).expect_err("must fail");
        assert_eq!(err.field_name(), Some(field), "{err}");
        assert!(err.to_string().contains(needle), "{err}");
        assert!(
            err.to_string().starts_with("EuRoC sensor.yaml (cam1): `"),
            "{err}"
        );
    }
    let err = euroc_rig_from_sensor_yaml(&CAM0_YAML.replace("T_BS:", "T_BS: 1\nX:"), CAM1_YAML)
        .expect_err("bad cam0");
    assert!(
        err.to_string()
            .starts_with("EuRoC sensor.yaml (cam0): `T_BS`"),
        "{err}"
    );
}
