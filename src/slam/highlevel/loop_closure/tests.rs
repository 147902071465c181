use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error};

const F_PX: f64 = 180.0;
const BASELINE_M: f64 = 0.4;

#[test]
fn the_residual_jacobian_matches_finite_differences() {
    let mut rng = SplitMix64::new(3, 0);
    for _ in 0..20 {
        let pose = Vector3::new(
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
            rng.range(-3.0, 3.0),
        );
        let a = Vector2::new(rng.range(-10.0, 10.0), rng.range(2.0, 40.0));
        let b = Vector2::new(rng.range(-10.0, 10.0), rng.range(2.0, 40.0));
        let (_, j) = planar_residual(&pose, &a, &b);
        let n = numeric_jacobian(|x: &Vector3<f64>| planar_residual(x, &a, &b).0, &pose, 1e-6);
        assert!(relative_error(&j, &n) < 1e-8);
    }
}

/// Stereo points of a street seen from `q`, and the same points seen from `c` with
/// `p_c = t + R(ψ)·p_q` (planar), both with stereo noise, plus `outliers` random pairs.
fn scene(
    rng: &mut SplitMix64,
    c_from_q: &Vector3<f64>,
    n: usize,
    outliers: usize,
) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let noisy = |rng: &mut SplitMix64, p: Vector3<f64>| {
        let cov = stereo_point_covariance_xz(&p, F_PX, BASELINE_M, 1.0);
        let l = cov.cholesky().expect("SPD").l();
        let e = l * Vector2::new(rng.normal(), rng.normal());
        Vector3::new(p.x + e.x, p.y + p.z / F_PX * rng.normal(), p.z + e.y)
    };
    let mut pairs = Vec::new();
    for _ in 0..n {
        let q = Vector3::new(
            rng.range(-8.0, 8.0),
            rng.range(-3.0, 1.0),
            rng.range(4.0, 14.0),
        );
        let c2 = Vector2::new(c_from_q.x, c_from_q.y) + rot(c_from_q.z) * Vector2::new(q.x, q.z);
        let c = Vector3::new(c2.x, q.y, c2.y);
        pairs.push((noisy(rng, c), noisy(rng, q)));
    }
    for _ in 0..outliers {
        let r = |rng: &mut SplitMix64| {
            Vector3::new(
                rng.range(-8.0, 8.0),
                rng.range(-3.0, 1.0),
                rng.range(4.0, 30.0),
            )
        };
        pairs.push((r(rng), r(rng)));
    }
    pairs
}

#[test]
fn the_relative_pose_is_recovered_through_outliers_within_its_covariance() {
    let mut rng = SplitMix64::new(4, 0);
    let cfg = LoopConfig::default();
    let mut chi2 = Vec::new();
    for k in 0..40 {
        let truth = Vector3::new(
            rng.range(-3.0, 3.0),
            rng.range(-4.0, 4.0),
            rng.range(-0.3, 0.3),
        );
        let pairs = scene(&mut rng, &truth, 60, 30);
        let fit = fit_planar_pose(&pairs, F_PX, BASELINE_M, &cfg, &mut rng).expect("a fit");
        let e = fit.c_from_q - truth;
        chi2.push((e.transpose() * fit.covariance.try_inverse().expect("SPD") * e)[0]);
        let outliers_in = fit.inliers.iter().filter(|&&i| i >= 60).count();
        // A far point's depth σ is metres: a wrong pair can fall inside its gate and do little harm.
        assert!(outliers_in <= 6, "case {k}: {outliers_in} outliers kept");
        assert!(
            fit.inliers.len() >= 30,
            "case {k}: {} inliers",
            fit.inliers.len()
        );
    }
    // Consistent covariance: the mean of a χ²₃ is 3.
    let mean = chi2.iter().sum::<f64>() / chi2.len() as f64;
    println!("mean NEES {mean:.2} over {} fits", chi2.len());
    assert!(mean > 1.5 && mean < 5.0, "mean NEES {mean}");
}

#[test]
fn pure_outliers_give_no_fit() {
    let mut rng = SplitMix64::new(5, 0);
    let cfg = LoopConfig::default();
    let pairs = scene(&mut rng, &Vector3::zeros(), 0, 60);
    assert!(fit_planar_pose(&pairs, F_PX, BASELINE_M, &cfg, &mut rng).is_none());
}

#[test]
fn consistent_lines_score_high_and_random_ones_low() {
    let mut rng = SplitMix64::new(6, 0);
    let cfg = LoopConfig::default();
    // The same view shifted 12 px left and 3 px down, 50 matches, 10 wrong ones.
    let mut matches: Vec<(Vector2<f64>, Vector2<f64>)> = (0..50)
        .map(|_| {
            let a = Vector2::new(rng.range(0.0, 320.0), rng.range(0.0, 240.0));
            (
                a,
                a + Vector2::new(-12.0 + rng.normal(), 3.0 + rng.normal()),
            )
        })
        .collect();
    for _ in 0..10 {
        let a = Vector2::new(rng.range(0.0, 320.0), rng.range(0.0, 240.0));
        matches.push((
            a,
            Vector2::new(rng.range(0.0, 320.0), rng.range(0.0, 240.0)),
        ));
    }
    let good = line_score(&matches, 320.0, &cfg, &mut rng);
    assert!(good.inliers.len() >= 48 && good.score > 0.9, "{good:?}");
    let random: Vec<_> = (0..60)
        .map(|_| {
            let a = Vector2::new(rng.range(0.0, 320.0), rng.range(0.0, 240.0));
            (
                a,
                Vector2::new(rng.range(0.0, 320.0), rng.range(0.0, 240.0)),
            )
        })
        .collect();
    let bad = line_score(&random, 320.0, &cfg, &mut rng);
    assert!(bad.score < good.score - 0.2, "{bad:?}");
    assert!(bad.inliers.len() < 12, "{bad:?}");
    assert_eq!(line_score(&[], 320.0, &cfg, &mut rng).score, 0.0);
}

#[test]
fn the_search_region_follows_the_covariance() {
    let cfg = LoopConfig::default();
    let c = Vector2::new(100.0, 50.0);
    let cov = Matrix2::new(400.0, 0.0, 0.0, 25.0); // σ 20 m east, 5 m north
    let at = |x: f64, z: f64| Vector2::new(x, z);
    assert!(in_search_region(&c, &cov, &at(155.0, 50.0), 0.0, &cfg));
    assert!(!in_search_region(&c, &cov, &at(165.0, 50.0), 0.0, &cfg));
    assert!(!in_search_region(&c, &cov, &at(100.0, 70.0), 0.0, &cfg));
    // Never smaller than the minimum radius, nor than the drift allowance of the path.
    assert!(in_search_region(
        &c,
        &Matrix2::zeros(),
        &at(110.0, 50.0),
        0.0,
        &cfg
    ));
    assert!(!in_search_region(&c, &cov, &at(100.0, 70.0), 200.0, &cfg));
    assert!(in_search_region(&c, &cov, &at(100.0, 70.0), 300.0, &cfg));
}
