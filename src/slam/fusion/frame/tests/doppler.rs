//! The receiver's velocity as odometry (`frame/doppler.rs`) and the bias-following fix model.

use super::*;

fn with_doppler(jump_s: (f64, f64)) -> Faults {
    Faults {
        gps_jump_s: jump_s,
        gps_jump_m: 60.0,
        vision_jump: None,
        doppler: true,
        course_offset: None,
    }
}

/// Mean tangent-plane error of the fused vehicle over the frames from `from_s` on.
fn mean_error_m(d: &Drive, from_s: f64) -> f64 {
    let enu = d.fusion.enu_from_world().expect("aligned");
    let errors: Vec<f64> = d
        .frames
        .iter()
        .filter(|f| f.0 >= from_s)
        .map(|(_, truth, est)| {
            (enu.compose(est).translation() - ENU_FROM_WORLD.compose(truth).translation()).norm()
        })
        .collect();
    errors.iter().sum::<f64>() / errors.len() as f64
}

#[test]
fn the_doppler_displacement_corrects_a_short_vision_between_fixes() {
    let cfg = |doppler_prediction| GpsConfig {
        doppler_prediction,
        scale_from_doppler: false,
        ..white_fixes()
    };
    let on = drive_in(60.0, with_doppler((f64::NAN, 0.0)), cfg(true));
    let off = drive_in(60.0, with_doppler((f64::NAN, 0.0)), cfg(false));
    assert!(on.fusion.stats.doppler_predicted >= on.fusion.stats.fused - 1);
    assert_eq!(off.fusion.stats.doppler_predicted, 0);
    // σ 3 m white fixes against a 3 % short vision: the exact velocities hold each node to
    // the previous one within decimetres, so the fused track averages many fixes.
    let (e_on, e_off) = (mean_error_m(&on, 10.0), mean_error_m(&off, 10.0));
    assert!(
        e_on < 0.8 * e_off,
        "with Doppler {e_on} m, without {e_off} m"
    );
    assert!(on.min_cov_eigenvalue >= 0.0, "{}", on.min_cov_eigenvalue);
}

#[test]
fn refused_fixes_do_not_count_the_doppler_displacement_twice() {
    // Five fixes 60 m off: each is refused after its Doppler prediction; the node covariance
    // must stay positive (it went indefinite when the refused fixes kept the correction).
    let d = drive_in(50.0, with_doppler((30.0, 5.0)), white_fixes());
    assert!(d.fusion.stats.rejected >= 5, "{:?}", d.fusion.stats);
    assert!(d.min_cov_eigenvalue >= 0.0, "{}", d.min_cov_eigenvalue);
    assert!(error_at_m(&d, 49.0) < 6.0, "{}", error_at_m(&d, 49.0));
}

#[test]
fn following_the_bias_fuses_with_the_white_share_and_still_gates_by_the_whole() {
    let cfg = GpsConfig {
        follow_bias: true,
        ..white_fixes()
    };
    let d = drive_in(50.0, with_doppler((30.0, 2.0)), cfg);
    // The multipath fixes are judged against the whole covariance: refused, no reset.
    assert!(d.fusion.stats.rejected >= 2, "{:?}", d.fusion.stats);
    assert!(d.resets.is_empty(), "{:?}", d.resets);
    assert!(d.min_cov_eigenvalue >= 0.0);
    assert!(error_at_m(&d, 49.0) < 6.0, "{}", error_at_m(&d, 49.0));
}
