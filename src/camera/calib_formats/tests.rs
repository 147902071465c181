use super::*;
use crate::camera::testutil::{skewed_rig, thesis_rig};
use proptest::prelude::*;

const CONTRACT_EXAMPLE: &str = r#"
[left]
width = 320
height = 240
fx = 180.0
fy = 180.0
cx = 159.5
cy = 119.5
k1 = -0.31307
k2 = 0.09325
p1 = -0.0002
p2 = 0.0
[right]   # same keys
width = 320
height = 240
fx = 180.0
fy = 180.0
cx = 159.5
cy = 119.5
k1 = -0.31307
k2 = 0.09325
p1 = -0.0002
p2 = 0.0
[extrinsics]  # X_right = R·X_left + T
r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]   # row-major
t = [-0.40, 0.0, 0.0]                              # metres
"#;

#[test]
fn parses_the_contract_example() {
    let rig = rig_from_toml(CONTRACT_EXAMPLE).expect("parses");
    assert_eq!(rig.left, rig.right);
    assert_eq!(rig.left.width, 320);
    assert_eq!(rig.left.fx, 180.0);
    assert_eq!(rig.left.distortion.k1, -0.31307);
    assert_eq!(rig.left.distortion.p1, -0.0002);
    assert_eq!(rig.right_from_left_r, Matrix3::identity());
    assert_eq!(rig.right_from_left_t, Vector3::new(-0.40, 0.0, 0.0));
    assert!((rig.baseline_m() - 0.40).abs() < 1e-15);
}

#[test]
fn integers_are_accepted_for_real_numbers() {
    let text = CONTRACT_EXAMPLE.replace("fx = 180.0", "fx = 180");
    assert_eq!(rig_from_toml(&text).expect("parses").left.fx, 180.0);
}

#[test]
fn written_rigs_read_back_exactly() {
    for rig in [thesis_rig(320, 240), thesis_rig(640, 480), skewed_rig()] {
        let text = rig_to_toml(&rig);
        assert_eq!(rig_from_toml(&text).expect("reads back"), rig, "{text}");
    }
    let text = rig_to_toml(&thesis_rig(320, 240));
    assert!(text.contains("[extrinsics]  # X_right = R·X_left + T"));
    assert!(text.contains("t = [-0.4, 0.0, 0.0]  # metres"));
}

fn field_of(text: &str) -> (Option<String>, String) {
    let err = rig_from_toml(text).expect_err("must fail");
    (err.field_name().map(str::to_string), err.to_string())
}

#[test]
fn malformed_rig_toml_names_the_field() {
    let cases: Vec<(String, &str, &str)> = vec![
        (
            CONTRACT_EXAMPLE.replacen("fx = 180.0\n", "", 1),
            "left.fx",
            "missing",
        ),
        (
            CONTRACT_EXAMPLE.replacen("fy = 180.0", "fy = \"wide\"", 1),
            "left.fy",
            "expected a number, found string",
        ),
        (
            CONTRACT_EXAMPLE.replacen("fx = 180.0", "fx = -180.0", 1),
            "left.fx",
            "> 0",
        ),
        (
            CONTRACT_EXAMPLE.replacen("width = 320", "width = 0", 2),
            "left.width",
            "positive integer",
        ),
        (
            CONTRACT_EXAMPLE.replacen("height = 240", "height = 240.5", 1),
            "left.height",
            "positive integer",
        ),
        (
            CONTRACT_EXAMPLE.replacen("p2 = 0.0", "p2 = 0.0\np3 = 0.0", 1),
            "left.p3",
            "unknown key",
        ),
        (
            CONTRACT_EXAMPLE.replacen("cy = 119.5", "cy = nan", 2),
            "left.cy",
            "finite",
        ),
        (
            CONTRACT_EXAMPLE.replace("[right]   # same keys", "[rigth]"),
            "rigth",
            "unknown section",
        ),
        (
            CONTRACT_EXAMPLE.replacen("k2 = 0.09325", "k2 = inf", 2),
            "left.k2",
            "finite",
        ),
        (
            CONTRACT_EXAMPLE.replace(
                "r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]",
                "r = [1.0, 0.0]",
            ),
            "extrinsics.r",
            "expected 9 numbers, found 2",
        ),
        (
            CONTRACT_EXAMPLE.replace(
                "r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]",
                "r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0]",
            ),
            "extrinsics.r",
            "not a rotation",
        ),
        (
            CONTRACT_EXAMPLE.replace(
                "r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]",
                "r = [1.0, 0.0, 0.0, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0]",
            ),
            "extrinsics.r",
            "not a rotation",
        ),
        (
            CONTRACT_EXAMPLE.replace("t = [-0.40, 0.0, 0.0]", "t = [-400.0, 0.0, 0.0]"),
            "extrinsics.t",
            "millimetres",
        ),
        (
            CONTRACT_EXAMPLE.replace("t = [-0.40, 0.0, 0.0]", "t = [0.0, 0.0, 0.0]"),
            "extrinsics.t",
            "non-zero",
        ),
        (
            CONTRACT_EXAMPLE.replace("t = [-0.40, 0.0, 0.0]", "t = [-0.4, \"0\", 0.0]"),
            "extrinsics.t[1]",
            "expected a number",
        ),
        (
            CONTRACT_EXAMPLE.replace("t = [-0.40, 0.0, 0.0]", "t = -0.4"),
            "extrinsics.t",
            "array of 3",
        ),
        (
            CONTRACT_EXAMPLE.replace("t = [-0.40, 0.0, 0.0]", ""),
            "extrinsics.t",
            "missing",
        ),
        (
            format!(
                "extrinsics = 3\n{}",
                &CONTRACT_EXAMPLE[..CONTRACT_EXAMPLE.find("[extrinsics]").expect("ext")]
            ),
            "extrinsics",
            "must be a table",
        ),
    ];
    for (text, field, needle) in cases {
        let (got, message) = field_of(&text);
        assert_eq!(got.as_deref(), Some(field), "{message}");
        assert!(message.contains(needle), "{message}");
        assert!(message.starts_with("rig TOML: `"), "{message}");
    }
    let missing_right = CONTRACT_EXAMPLE[..CONTRACT_EXAMPLE.find("[right]").expect("right")]
        .to_string()
        + "[extrinsics]\nr = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\nt = [-0.4, 0.0, 0.0]\n";
    assert_eq!(field_of(&missing_right).0.as_deref(), Some("right"));
}

#[test]
fn toml_syntax_errors_give_the_line() {
    let text = CONTRACT_EXAMPLE.replacen("fx = 180.0", "fx = = 180.0", 1);
    match rig_from_toml(&text) {
        Err(CalibError::Syntax { line, .. }) => assert_eq!(line, 5),
        other => panic!("{other:?}"),
    }
}

prop_compose! {
    fn any_camera()(
        width in 1u32..5000, height in 1u32..5000,
        fx in 1.0f64..5000.0, fy in 1.0f64..5000.0,
        cx in -100.0f64..5000.0, cy in -100.0f64..5000.0,
        k1 in -1.0f64..1.0, k2 in -1.0f64..1.0, p1 in -0.01f64..0.01, p2 in -0.01f64..0.01,
    ) -> CameraIntrinsics {
        CameraIntrinsics { width, height, fx, fy, cx, cy, distortion: Distortion { k1, k2, p1, p2 } }
    }
}

proptest! {
    #[test]
    fn any_rig_round_trips_through_toml(
        left in any_camera(), right in any_camera(),
        roll in -3.0f64..3.0, pitch in -1.5f64..1.5, yaw in -3.0f64..3.0,
        tx in -2.0f64..2.0, ty in -0.5f64..0.5, tz in -0.5f64..0.5,
    ) {
        let rig = StereoRig {
            left,
            right,
            right_from_left_r: *nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw).matrix(),
            right_from_left_t: Vector3::new(tx, ty, tz + 1e-3),
        };
        prop_assert_eq!(rig_from_toml(&rig_to_toml(&rig)).expect("reads back"), rig);
    }
}

#[test]
fn the_shipped_thesis_rigs_are_stereo_rig_thesis() {
    for (text, (w, h)) in [
        (
            include_str!("../../../config/rigs/thesis-320x240.toml"),
            (320, 240),
        ),
        (
            include_str!("../../../config/rigs/thesis-640x480.toml"),
            (640, 480),
        ),
    ] {
        let shipped = rig_from_toml(text).expect("shipped rig parses");
        let built = StereoRig::thesis(w, h);
        for (a, b) in [(shipped.left, built.left), (shipped.right, built.right)] {
            assert_eq!((a.width, a.height), (b.width, b.height));
            for (x, y) in [(a.fx, b.fx), (a.fy, b.fy), (a.cx, b.cx), (a.cy, b.cy)] {
                assert!((x - y).abs() < 1e-5, "{w}x{h}: {x} against {y}");
            }
            assert_eq!(a.distortion, b.distortion);
        }
        assert!((shipped.right_from_left_t - built.right_from_left_t).norm() < 1e-9);
        assert!((shipped.right_from_left_r - built.right_from_left_r).norm() < 1e-9);
    }
}
