use super::*;
use crate::rng::SplitMix64;
use crate::slam::highlevel::fingerprint::FingerprintConfig;
use crate::slam::highlevel::handover::Handover;
use crate::slam::highlevel::GraphRequest;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

mod doppler;

/// A level pose at `(x, z)` heading `θ` as the low level gives it.
fn iso(p: &Pose2) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.x, 0.0, p.z),
        UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), -p.theta),
    )
}

/// Where the vision frame truly lies in the tangent plane.
const ENU_FROM_WORLD: Pose2 = Pose2 {
    x: 100.0,
    z: -50.0,
    theta: 0.7,
};

struct Drive {
    /// Per frame: (t, true world pose, fused world pose of the vehicle).
    frames: Vec<(f64, Pose2, Pose2)>,
    anchors: usize,
    fusion: GpsFusion,
    resets: Vec<FusionReset>,
    /// The smallest eigenvalue of the node covariance over the drive.
    min_cov_eigenvalue: f64,
}

/// The drives' fixes are white (σ 3 m, independent), unlike a receiver's: the tests pin counts
/// of refusals, so they gate at 99.9 % (a 95 % gate refuses one good fix in twenty), with the
/// 5 % odometry floor they were written for.
fn base() -> GpsConfig {
    GpsConfig {
        gate_chi2: 13.82,
        odometry_sigma_fraction: 0.05,
        ..GpsConfig::default()
    }
}

/// What goes wrong on a [`drive_in`].
#[derive(Clone, Copy)]
struct Faults {
    /// Fixes 60 m off (multipath) from this time for this long, seconds.
    gps_jump_s: (f64, f64),
    gps_jump_m: f64,
    /// The vision's odometry jumps this far sideways at this time (a silent tracking error).
    vision_jump: Option<(f64, f64)>,
    /// The fixes carry the true velocity (RMC speed and course).
    doppler: bool,
    /// From this time for this long, seconds, the course is off by this many radians (a
    /// receiver holding a stale course).
    course_offset: Option<(f64, f64, f64)>,
}

/// [`drive_in`] with one multipath fix at `jump_s`, no velocities.
fn drive(seconds: f64, jump_s: f64, cfg: GpsConfig) -> Drive {
    let faults = Faults {
        gps_jump_s: (jump_s, 0.5),
        gps_jump_m: 60.0,
        vision_jump: None,
        doppler: false,
        course_offset: None,
    };
    drive_in(seconds, faults, cfg)
}

/// 10 Hz frames over `seconds` at 10 m/s, turning left at 0.1 rad/s between 20 s and 35 s.
/// The vision odometry is 3 % short (a biased low level); fixes at every whole second with
/// σ = 3 m noise, and the `faults`. Each fix hands over.
fn drive_in(seconds: f64, faults: Faults, cfg: GpsConfig) -> Drive {
    let dt = 0.1;
    let mut rng = SplitMix64::new(7, 3);
    let steps = (seconds / dt) as usize;
    let truth_step = |k: usize| {
        let t = k as f64 * dt;
        let omega = if (20.0..35.0).contains(&t) { 0.1 } else { 0.0 };
        Pose2::new(0.0, 10.0 * dt, omega * dt)
    };
    let sigma = 3.0;
    let fixes: Vec<(f64, GpsMeasurement)> = {
        let mut truth = Pose2::IDENTITY;
        let mut out = Vec::new();
        for k in 0..=steps {
            if k > 0 {
                truth = truth.compose(&truth_step(k));
            }
            if k % 10 == 0 && k > 0 {
                let t = k as f64 * dt;
                let enu = ENU_FROM_WORLD.compose(&truth).translation();
                let (j0, jd) = faults.gps_jump_s;
                let jump = if t >= j0 - 1e-9 && t < j0 + jd {
                    faults.gps_jump_m
                } else {
                    0.0
                };
                let forward = ENU_FROM_WORLD.compose(&truth).rotation() * Vector2::new(0.0, 10.0);
                let forward = match faults.course_offset {
                    Some((c0, cd, off)) if t >= c0 - 1e-9 && t < c0 + cd => {
                        crate::slam::graph::pose2::rotation(off) * forward
                    }
                    _ => forward,
                };
                let noise = Vector2::new(rng.normal(), rng.normal()) * sigma;
                out.push((
                    t,
                    GpsMeasurement {
                        en_m: enu + noise + Vector2::new(jump, 0.0),
                        cov_m2: Matrix2::identity() * sigma * sigma,
                        from_gst: false,
                        velocity_en_mps: faults.doppler.then_some(forward),
                    },
                ));
            }
        }
        out
    };
    let mut fusion = GpsFusion::new(cfg, fixes);
    let mut front = HighLevel::new(FingerprintConfig::default());
    let (mut truth, mut local) = (Pose2::IDENTITY, Pose2::IDENTITY);
    let mut frames = Vec::new();
    let mut anchors = 0;
    let mut resets = Vec::new();
    let mut min_cov_eigenvalue = f64::INFINITY;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let step = truth_step(k);
        truth = truth.compose(&step);
        // The vision's step: 3 % short.
        local = local.compose(&Pose2::new(0.0, step.z * 0.97, step.theta));
        if let Some((at, m)) = faults.vision_jump {
            if (t - at).abs() < dt * 0.5 {
                local = local.compose(&Pose2::new(m, 0.0, 0.0));
            }
        }
        let handover = fusion.fix_due(t + 1e-9).then(|| {
            let h = Handover {
                submap: 0,
                previous_from_new: iso(&local),
                pose_covariance_planar: Matrix3::from_diagonal(&nalgebra::Vector3::new(
                    0.01, 0.04, 1e-5,
                )),
                moved: 0,
                previous_landmarks_m: Vec::new(),
            };
            local = Pose2::IDENTITY;
            h
        });
        let e = LocalEstimate::at_pose(t + 1e-9, iso(&local), handover, Vec::new());
        let mut frame = front.on_estimate(&e);
        let fusion_step = fusion.on_estimate(&e, &front, &frame);
        resets.extend(fusion_step.reset);
        fusion_step.apply(&e, &mut front, &mut frame);
        anchors += frame
            .requests
            .iter()
            .filter(|r| matches!(r, GraphRequest::Anchor { .. }))
            .count();
        frames.push((t, truth, frame.world_from_vehicle));
        let eig = fusion.node_cov.symmetric_eigenvalues().min();
        min_cov_eigenvalue = min_cov_eigenvalue.min(eig);
    }
    Drive {
        frames,
        anchors,
        fusion,
        resets,
        min_cov_eigenvalue,
    }
}

/// Error of the fused estimate in the tangent plane at the last frame, and the vision-only
/// error there (the odometry chained, 3 % short, through the fitted alignment).
fn final_error_m(d: &Drive) -> f64 {
    let (_, truth, est) = d.frames.last().expect("frames");
    let t = ENU_FROM_WORLD.compose(truth).translation();
    let e = d.fusion.enu_from_vehicle(est).expect("aligned");
    (e.translation() - t).norm()
}

#[test]
fn fixes_align_the_vision_frame_then_hold_a_biased_odometry_to_the_road() {
    let d = drive(60.0, f64::NAN, base());
    let enu = d.fusion.enu_from_world().expect("aligned");
    // Four fixes of σ 3 m over 30 m fix the frame's rotation to σ ≈ 0.1 rad; the fused
    // nodes' headings absorb the rest.
    assert!((enu.theta - ENU_FROM_WORLD.theta).abs() < 0.3, "{enu:?}");
    let aligned_at = d.fusion.stats.aligned_at_s.expect("aligned");
    // The fixes from 1 s on span 30 m (10 m/s) after 3-4 s, give or take their noise.
    assert!(aligned_at <= 6.0 + 1e-6, "aligned at {aligned_at} s");
    let s = d.fusion.stats;
    assert_eq!(s.aligning, aligned_at.round() as usize);
    assert_eq!(
        s.aligning + s.fused + s.rejected + s.superseded,
        60,
        "{s:?}"
    );
    assert!(s.rejected <= 1, "{s:?}");
    // Every fused fix anchors its node, and so does the alignment's (placed at its fix).
    assert_eq!(d.anchors, d.fusion.stats.fused + 1);
    // 600 m driven: the 3 % short odometry alone would be ~18 m off; fused, within a few σ.
    let err = final_error_m(&d);
    assert!(err < 6.0, "fused error {err} m");
    assert!(d.fusion.fused_recently(60.0));
    assert!(!d.fusion.fused_recently(63.0));
}

#[test]
fn the_gate_refuses_a_multipath_jump_that_the_thesis_rule_takes() {
    let gated = drive(40.0, 30.0, base());
    assert_eq!(gated.fusion.stats.rejected, 1, "{:?}", gated.fusion.stats);
    let thesis = drive(
        40.0,
        30.0,
        GpsConfig {
            gate_chi2: 0.0,
            ..base()
        },
    );
    assert_eq!(thesis.fusion.stats.rejected, 0);
    // Right after the jump the ungated estimate is pulled tens of metres off, the gated not.
    let at = |d: &Drive| {
        let enu = d.fusion.enu_from_world().expect("aligned");
        let (_, truth, est) = d.frames.iter().find(|f| f.0 >= 30.05).expect("frame");
        (enu.compose(est).translation() - ENU_FROM_WORLD.compose(truth).translation()).norm()
    };
    // The gated one stays within the fixes' few σ (3 m noise, the 3 % short odometry).
    assert!(at(&gated) < 8.0, "gated {}", at(&gated));
    assert!(
        at(&thesis) > 2.0 * at(&gated).max(4.0),
        "ungated {}",
        at(&thesis)
    );
}

#[test]
fn both_heading_rules_keep_the_course_through_the_turn() {
    for heading in [HeadingRule::FusedVector, HeadingRule::Kalman] {
        let d = drive(50.0, f64::NAN, GpsConfig { heading, ..base() });
        let enu = d.fusion.enu_from_world().expect("aligned");
        let (_, truth, est) = d.frames.last().expect("frames");
        let dpsi = wrap_angle(enu.compose(est).theta - ENU_FROM_WORLD.compose(truth).theta);
        assert!(dpsi.abs() < 0.15, "{heading:?}: heading off by {dpsi} rad");
        assert!(final_error_m(&d) < 6.0, "{heading:?}");
    }
}

/// Error of the fused estimate at the first frame at or after `t_s`, metres.
fn error_at_m(d: &Drive, t_s: f64) -> f64 {
    let enu = d.fusion.enu_from_world().expect("aligned");
    let (_, truth, est) = d.frames.iter().find(|f| f.0 >= t_s).expect("frame");
    (enu.compose(est).translation() - ENU_FROM_WORLD.compose(truth).translation()).norm()
}

/// The fixes here are independent (σ 3 m white), not a receiver's bias; with such fixes 10 m
/// apart the thesis's two-fix heading is ±0.4 rad, so the window's heading carries the
/// vision through the refusals.
fn white_fixes() -> GpsConfig {
    GpsConfig {
        white_fraction: 1.0,
        heading: HeadingRule::Window,
        ..base()
    }
}

#[test]
fn a_held_multipath_offset_is_refused_while_the_vision_keeps_to_the_doppler_velocity() {
    let faults = Faults {
        gps_jump_s: (40.0, 6.0),
        gps_jump_m: 25.0,
        vision_jump: None,
        doppler: true,
        course_offset: None,
    };
    let d = drive_in(60.0, faults, white_fixes());
    let s = d.fusion.stats;
    assert_eq!((s.rejected, s.resets), (6, 0), "{s:?}");
    assert!(error_at_m(&d, 45.5) < 8.0, "{}", error_at_m(&d, 45.5));
    // Without velocities the offset that holds is refused too (it does not change) ...
    let no_doppler = drive_in(
        60.0,
        Faults {
            doppler: false,
            course_offset: None,
            ..faults
        },
        white_fixes(),
    );
    assert_eq!(
        no_doppler.fusion.stats.resets, 0,
        "{:?}",
        no_doppler.fusion.stats
    );
    // ... while the count rule alone would restart on the fourth refused fix.
    let count_only = drive_in(
        60.0,
        Faults {
            doppler: false,
            course_offset: None,
            ..faults
        },
        GpsConfig {
            max_refused_s: 3.5,
            ..white_fixes()
        },
    );
    assert!(count_only.fusion.stats.resets >= 1);
    assert!(
        count_only
            .resets
            .iter()
            .all(|r| r.cause == ResetCause::RefusedTooLong && r.refused_s >= 3.5),
        "{:?}",
        count_only.resets
    );
    let (held, restarted) = (error_at_m(&d, 45.5), error_at_m(&count_only, 45.5));
    assert!(
        restarted > 10.0 && restarted > 2.0 * held,
        "{restarted} against {held}"
    );
}

#[test]
fn a_silent_vision_jump_resets_at_the_first_refused_fix_when_the_doppler_disagrees() {
    let faults = Faults {
        gps_jump_s: (f64::NAN, 0.0),
        gps_jump_m: 0.0,
        vision_jump: Some((40.45, 30.0)),
        doppler: true,
        course_offset: None,
    };
    let d = drive_in(60.0, faults, white_fixes());
    let s = d.fusion.stats;
    assert_eq!((s.rejected, s.resets), (0, 1), "{s:?}");
    // Logged with its cause: the vision moved 30 m sideways, the Doppler did not.
    let r = d.resets[0];
    assert_eq!(r.cause, ResetCause::VisionAgainstDoppler, "{r:?}");
    assert!((r.t_s - 41.0).abs() < 0.2 && r.refused == 1, "{r:?}");
    assert!(r.innovation_m > 20.0, "{r:?}");
    assert!(error_at_m(&d, 41.05) < 8.0, "{}", error_at_m(&d, 41.05));
    // Without velocities a constant offset looks like multipath until `max_refused_s`.
    let blind = drive_in(
        60.0,
        Faults {
            doppler: false,
            course_offset: None,
            ..faults
        },
        white_fixes(),
    );
    assert!(blind.fusion.stats.rejected >= 5, "{:?}", blind.fusion.stats);
    assert!(
        error_at_m(&blind, 44.05) > 20.0,
        "{}",
        error_at_m(&blind, 44.05)
    );
    assert!(
        error_at_m(&blind, 55.05) < 8.0,
        "{}",
        error_at_m(&blind, 55.05)
    );
    assert_eq!(blind.resets.len(), blind.fusion.stats.resets);
    assert!(blind.resets.iter().all(|r| matches!(
        r.cause,
        ResetCause::DisagreementChanging | ResetCause::RefusedTooLong
    )));
}

#[test]
fn one_wrong_course_is_refused_and_a_second_in_a_row_is_taken() {
    // At 40 s the receiver reports a course 1.5 rad off (a stale or bad Doppler epoch);
    // from 44 s for 4 s the vision's heading is what disagrees (the course is off from then
    // on, as a wrong vision heading would look).
    let faults = |secs| Faults {
        gps_jump_s: (f64::NAN, 0.0),
        gps_jump_m: 0.0,
        vision_jump: None,
        doppler: true,
        course_offset: Some((40.0, secs, -1.5)),
    };
    let heading_error_at = |d: &Drive, t_s: f64| {
        let enu = d.fusion.enu_from_world().expect("aligned");
        let (_, truth, est) = d.frames.iter().find(|f| f.0 >= t_s).expect("frame");
        wrap_angle(enu.compose(est).theta - ENU_FROM_WORLD.compose(truth).theta).abs()
    };
    let cfg = GpsConfig {
        heading: HeadingRule::Course,
        ..base()
    };
    let ungated = GpsConfig {
        heading_gate_chi2: 0.0,
        ..cfg
    };
    // One bad course: refused by the gate, taken without it.
    let (g, u) = (
        heading_error_at(&drive_in(50.0, faults(0.5), cfg), 40.55),
        heading_error_at(&drive_in(50.0, faults(0.5), ungated), 40.55),
    );
    assert!(g < 0.05, "gated heading off by {g} rad");
    assert!(u > 0.5, "ungated heading off by {u} rad");
    // A course that keeps disagreeing is taken at the second fix.
    let held = drive_in(50.0, faults(8.0), cfg);
    assert!(heading_error_at(&held, 40.55) < 0.05);
    let second = heading_error_at(&held, 41.55);
    assert!(
        second > 0.5,
        "second course left the heading off by {second} rad"
    );
}

#[test]
fn the_window_heading_keeps_the_course_through_the_turn() {
    let d = drive(
        60.0,
        f64::NAN,
        GpsConfig {
            heading: HeadingRule::Window,
            ..base()
        },
    );
    let enu = d.fusion.enu_from_world().expect("aligned");
    let (_, truth, est) = d.frames.last().expect("frames");
    let dpsi = wrap_angle(enu.compose(est).theta - ENU_FROM_WORLD.compose(truth).theta);
    assert!(dpsi.abs() < 0.05, "heading off by {dpsi} rad");
    assert!(final_error_m(&d) < 6.0);
}

#[test]
fn the_course_heading_takes_the_doppler_course_through_the_turn() {
    let faults = Faults {
        gps_jump_s: (f64::NAN, 0.0),
        gps_jump_m: 0.0,
        vision_jump: None,
        doppler: true,
        course_offset: None,
    };
    let heading_error = |heading| {
        let d = drive_in(50.0, faults, GpsConfig { heading, ..base() });
        let enu = d.fusion.enu_from_world().expect("aligned");
        let (_, truth, est) = d.frames.last().expect("frames");
        assert!(final_error_m(&d) < 6.0, "{heading:?}");
        wrap_angle(enu.compose(est).theta - ENU_FROM_WORLD.compose(truth).theta).abs()
    };
    // The course is exact here (σ 0.3 m/s at 10 m/s: 0.03 rad assumed), the two-fix vector
    // has ±0.4 rad of noise from the σ 3 m fixes 10 m apart.
    let (course, vector) = (
        heading_error(HeadingRule::Course),
        heading_error(HeadingRule::FusedVector),
    );
    assert!(course < 0.02, "course rule off by {course} rad");
    assert!(course < vector, "{course} against {vector}");
}

#[test]
fn live_fixes_queue_in_time_order_and_a_late_one_is_superseded() {
    let m = |e: f64| GpsMeasurement {
        en_m: Vector2::new(e, 0.0),
        cov_m2: Matrix2::identity(),
        from_gst: false,
        velocity_en_mps: None,
    };
    let mut g = GpsFusion::new(base(), Vec::new());
    assert!(!g.fix_due(100.0));
    g.push_fix(2.0, m(2.0));
    g.push_fix(1.0, m(1.0));
    assert_eq!(g.pending_fixes(), 2);
    assert!(g.fix_due(1.0) && !g.fix_due(0.5));
    // A frame at 1.5 s takes the 1 s fix; one older than it, arriving now, is too late.
    assert_eq!(
        g.take_due(1.5).map(|(t, f)| (t, f.en_m.x)),
        Some((1.0, 1.0))
    );
    g.push_fix(0.8, m(0.8));
    assert_eq!(g.stats.superseded, 1);
    assert_eq!(g.pending_fixes(), 1);
    assert_eq!(g.take_due(5.0).map(|(t, _)| t), Some(2.0));
}
