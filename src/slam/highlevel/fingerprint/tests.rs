use super::*;
use crate::camera::testutil::thesis_rig;
use crate::slam::lowlevel::init::tests::{blobs, params, plane_pair};

/// Feeds `heading(t)` at 30 Hz for `seconds`; the times the detector fired.
fn fire_times(seconds: f64, heading: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut d = TurnDetector::new(FingerprintConfig::default());
    let mut fired = Vec::new();
    for k in 0..(seconds * 30.0) as usize {
        let t = k as f64 / 30.0;
        if d.update(t, wrap_pi(heading(t))) {
            fired.push(t);
        }
    }
    fired
}

/// A turn of `deg` between `t0` and `t0 + dur` (smooth), plus a slow wobble of ±1°.
fn turn(t: f64, t0: f64, dur: f64, deg: f64) -> f64 {
    let s = ((t - t0) / dur).clamp(0.0, 1.0);
    let smooth = s * s * (3.0 - 2.0 * s);
    (deg * smooth).to_radians() + (t * 0.7).sin().to_radians()
}

#[test]
fn one_sift_fingerprint_per_turn_after_it_settles() {
    // A straight, then a left turn over 5 s, then a straight: one capture once it settles.
    let fired = fire_times(30.0, |t| turn(t, 10.0, 5.0, 90.0));
    assert_eq!(fired.len(), 1, "{fired:?}");
    assert!(fired[0] > 12.0 && fired[0] < 16.0, "{fired:?}");
    // Two right turns, the heading crossing ±180°: two captures.
    let fired = fire_times(40.0, |t| {
        std::f64::consts::PI - 0.1 + turn(t, 5.0, 5.0, -90.0) + turn(t, 25.0, 5.0, -90.0)
    });
    assert_eq!(fired.len(), 2, "{fired:?}");
    // A lane change (10° out and back) and a straight: none.
    let fired = fire_times(30.0, |t| turn(t, 5.0, 2.0, 10.0) - turn(t, 7.0, 2.0, 10.0));
    assert!(fired.is_empty(), "{fired:?}");
    // A slow 40° bend: below γmax, none.
    assert!(fire_times(30.0, |t| turn(t, 5.0, 10.0, 40.0)).is_empty());
}

#[test]
fn keypoints_get_their_stereo_depth() {
    let rig = thesis_rig(320, 240);
    let depth = 8.0;
    let (left, right) = plane_pair(&rig, depth, blobs);
    let p = params();
    // The best corner of each 40x40 window as a "keypoint" (a detector's output).
    let grid: Vec<(Vector2<f64>, [u8; 128])> = (10..190)
        .step_by(40)
        .flat_map(|v| (10..270).step_by(40).map(move |u| (u, v)))
        .filter_map(|(u, v)| {
            crate::slam::lowlevel::init::best_feature(
                &left,
                [u, v, u + 40, v + 40],
                5,
                p.min_eigenvalue_sum,
            )
        })
        .map(|(u, v)| {
            (
                Vector2::new(f64::from(u) + 0.3, f64::from(v) - 0.2),
                [7u8; 128],
            )
        })
        .collect();
    let kps = keypoints_in_3d(&rig, &left, &right, grid.clone(), &p);
    assert!(
        kps.len() >= grid.len() / 2,
        "{} of {}",
        kps.len(),
        grid.len()
    );
    assert!(grid.len() >= 10, "{} corners", grid.len());
    let one_px = depth * depth / (rig.left.fx * rig.baseline_m());
    for k in &kps {
        assert!(
            (k.p_vehicle_m.z - depth).abs() < 0.5 * one_px,
            "{:?}",
            k.p_vehicle_m
        );
        // The point projects back onto the keypoint.
        let px = rig.left.project(&k.p_vehicle_m).expect("in front");
        assert!((px - k.px_left).norm() < 0.3, "{px:?} vs {:?}", k.px_left);
        assert_eq!(k.descriptor, [7u8; 128]);
    }
}

#[test]
fn wrapping_keeps_angles_in_the_half_open_interval() {
    use std::f64::consts::PI;
    for a in [-7.0, -PI, -1.0, 0.0, 1.0, PI, 3.5, 10.0] {
        let w = wrap_pi(a);
        assert!(w > -PI && w <= PI, "{a} -> {w}");
        assert!(((a - w) / std::f64::consts::TAU).fract().abs() < 1e-12);
    }
}
