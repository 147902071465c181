use super::*;
use crate::camera::testutil::thesis_rig;

#[test]
fn a_bad_parameter_names_its_key() {
    let cfg = LowLevelConfig {
        patch_size: 10,
        ..LowLevelConfig::default()
    };
    let e = cfg.validate().expect_err("even patch");
    assert_eq!(e.key, "patch_size");
    assert!(
        e.to_string().contains("slam.patch_size = 10: allowed: odd"),
        "{e}"
    );
    let cfg = LowLevelConfig {
        init_depth_m: [5.0, 2.0],
        ..LowLevelConfig::default()
    };
    assert_eq!(cfg.validate().expect_err("inverted").key, "init_depth_m");
    LowLevelConfig::default()
        .validate()
        .expect("the defaults are valid");
}

#[test]
fn unusable_frames_are_flagged_and_only_predicted_through() {
    let rig = thesis_rig(320, 240);
    let mut slam = LowLevel::new(rig, LowLevelConfig::default(), 24);
    let img = GrayImage::new(320, 240, 100);
    let small = GrayImage::new(160, 120, 100);
    let e = slam.step(&img, &img, 0.0);
    assert_eq!(e.frame_problem, None);
    let e = slam.step(&small, &img, 1.0 / 30.0);
    assert_eq!(e.frame_problem, Some(FrameProblem::SizeMismatch));
    assert!(e.lost && e.measured == 0);
    let e = slam.step(&img, &img, 1.0 / 30.0);
    assert_eq!(e.frame_problem, Some(FrameProblem::TimeNotAdvancing));
    let e = slam.step(&img, &img, f64::NAN);
    assert_eq!(e.frame_problem, Some(FrameProblem::TimeNotAdvancing));
    let x = slam.ekf().state_vector();
    assert!(x.iter().all(|v| v.is_finite()));
    let e = slam.step(&img, &img, 2.0 / 30.0);
    assert_eq!(e.frame_problem, None, "a good frame after bad ones is used");
}

#[test]
fn a_nan_first_time_does_not_poison_later_frames() {
    let rig = thesis_rig(320, 240);
    let mut slam = LowLevel::new(rig, LowLevelConfig::default(), 0);
    let img = GrayImage::new(320, 240, 100);
    let e = slam.step(&img, &img, f64::NAN);
    assert_eq!(e.frame_problem, Some(FrameProblem::TimeNotAdvancing));
    let e = slam.step(&img, &img, 5.0);
    assert_eq!(e.frame_problem, None);
    let e = slam.step(&img, &img, 4.0);
    assert_eq!(
        e.frame_problem,
        Some(FrameProblem::TimeNotAdvancing),
        "backwards"
    );
    let e = slam.step(&img, &img, 5.1);
    assert_eq!(e.frame_problem, None);
}
