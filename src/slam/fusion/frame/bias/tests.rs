use super::*;
use crate::rng::SplitMix64;

/// A vehicle whose motion is known exactly (perfect vision) sees fixes `p + b + v` with a bias
/// of τ = 90 s and 12 % white variance. Treated as independent, 600 fixes would claim
/// `σ² = R/600`; the joint filter's covariance stays honest: its position NEES over the run
/// averages near 2 (two axes), and its variance stays far above `R/600`.
#[test]
fn the_bias_state_keeps_the_covariance_honest_under_a_slow_bias() {
    let mut rng = SplitMix64::new(11, 2);
    let (tau, w, sigma) = (90.0, 0.12f64, 1.0f64);
    let r = Matrix2::identity() * sigma * sigma;
    let (sb, sw) = ((1.0 - w).sqrt() * sigma, w.sqrt() * sigma);
    let truth = |t: f64| Vector2::new(10.0 * t, 0.0);
    let (mut nees, mut n) = (0.0, 0.0);
    for run in 0..20 {
        let mut bias_true = Vector2::new(rng.normal(), rng.normal()) * sb;
        let fix = |t: f64, b: &Vector2<f64>, rng: &mut SplitMix64| {
            truth(t) + b + Vector2::new(rng.normal(), rng.normal()) * sw
        };
        let z0 = fix(0.0, &bias_true, &mut rng);
        let mut x = Vector3::new(z0.x, z0.y, 0.0);
        let mut p = Matrix3::from_diagonal(&Vector3::new(sigma * sigma, sigma * sigma, 1e-9));
        let mut bias = Bias::at_fix(&r, w, 0.0);
        let phi = (-1.0f64 / tau).exp();
        for k in 1..600 {
            let t = k as f64;
            let n_b = Vector2::new(rng.normal(), rng.normal());
            bias_true = bias_true * phi + n_b * sb * (1.0 - phi * phi).sqrt();
            let o = Vector3::new(10.0, 0.0, 0.0);
            bias.through_step(&x, &o);
            x += o;
            bias.decay(t, tau, w, &r);
            let z = fix(t, &bias_true, &mut rng);
            (x, p, bias) = bias.update(&x, &p, &z, &r, w, 0.0).expect("no gate");
            let e = x.xy() - truth(t);
            let p2 = p.fixed_view::<2, 2>(0, 0).into_owned();
            nees += e.dot(&(p2.try_inverse().expect("positive") * e));
            n += 1.0;
        }
        assert!(p[(0, 0)] > 50.0 * sigma * sigma / 600.0, "run {run}: {p:?}");
    }
    let nees = nees / n;
    assert!((0.5..5.0).contains(&nees), "mean NEES {nees}");
}

#[test]
fn decay_relaxes_towards_the_stationary_variance() {
    let r = Matrix2::identity() * 4.0;
    let mut b = Bias::at_fix(&r, 0.12, 0.0);
    b.b = Vector2::new(2.0, -1.0);
    b.p_bb = Matrix2::zeros();
    b.decay(90.0, 90.0, 0.12, &r);
    let phi = (-1.0f64).exp();
    assert!((b.b - Vector2::new(2.0, -1.0) * phi).norm() < 1e-12);
    let stationary = 4.0 * 0.88;
    assert!((b.p_bb[(0, 0)] - stationary * (1.0 - phi * phi)).abs() < 1e-12);
    b.decay(1e6, 90.0, 0.12, &r);
    assert!((b.p_bb[(1, 1)] - stationary).abs() < 1e-9);
}

#[test]
fn the_gate_refuses_through_the_joint_innovation() {
    let r = Matrix2::identity();
    let b = Bias::at_fix(&r, 0.12, 0.0);
    // Right after a restart at a fix: x̂ − p = b + v, so x̂ − b̂ is known to the white part
    // (S = R − 2(1 − w)R + (1 − w)R + wR = 2wR, 0.24 m² per axis).
    let x = Vector3::zeros();
    let p = Matrix3::identity();
    assert!(b
        .update(&x, &p, &Vector2::new(1.0, 0.0), &r, 0.12, 5.99)
        .is_some());
    assert!(b
        .update(&x, &p, &Vector2::new(30.0, 0.0), &r, 0.12, 5.99)
        .is_none());
}
