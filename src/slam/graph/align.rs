//! Absolute errors of an estimate against a ground truth after the least-squares rigid
//! alignment `T = argmin Σ ‖t_truth,k − (R·t_k + p)‖²` (2D Kabsch/Umeyama without scale).

use super::pose2::{rotation, wrap_angle, Pose2};
use nalgebra::Vector2;

/// Errors after alignment: positions in metres, headings in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignedErrors {
    pub rms_position_m: f64,
    pub max_position_m: f64,
    pub rms_heading_rad: f64,
    /// The rotation of the alignment.
    pub rotation_rad: f64,
}

/// Aligns `estimate` onto `truth` (same length, index for index) and measures the errors.
pub fn aligned_errors(estimate: &[Pose2], truth: &[Pose2]) -> Option<AlignedErrors> {
    let n = estimate.len();
    if n == 0 || truth.len() != n {
        return None;
    }
    let mean = |p: &[Pose2]| p.iter().map(|q| q.translation()).sum::<Vector2<f64>>() / n as f64;
    let (me, mt) = (mean(estimate), mean(truth));
    let (mut sc, mut ss) = (0.0, 0.0);
    for (e, t) in estimate.iter().zip(truth) {
        let a = e.translation() - me;
        let b = t.translation() - mt;
        sc += a.dot(&b);
        ss += a.x * b.y - a.y * b.x;
    }
    let phi = ss.atan2(sc);
    let r = rotation(phi);
    let (mut sum2, mut max, mut head2) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (e, t) in estimate.iter().zip(truth) {
        let d = (r * (e.translation() - me) + mt - t.translation()).norm();
        sum2 += d * d;
        max = max.max(d);
        let h = wrap_angle(e.theta + phi - t.theta);
        head2 += h * h;
    }
    Some(AlignedErrors {
        rms_position_m: (sum2 / n as f64).sqrt(),
        max_position_m: max,
        rms_heading_rad: (head2 / n as f64).sqrt(),
        rotation_rad: phi,
    })
}
