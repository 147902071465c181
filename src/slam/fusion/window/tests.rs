use super::*;
use crate::rng::SplitMix64;
use proptest::prelude::*;

/// 1 s nodes at 14 m/s with a turn of `turn_rad` per node between nodes 10 and 20; the vision
/// odometry is `vision_scale` times the true length. Returns (true world poses, odometry into
/// each, the identity into the first).
fn drive(nodes: usize, turn_rad: f64, vision_scale: f64) -> (Vec<Pose2>, Vec<Pose2>) {
    let start = Pose2::new(30.0, -12.0, 0.4);
    let mut truth = vec![start];
    let mut odometry = vec![Pose2::IDENTITY];
    for k in 1..nodes {
        let w = if (10..20).contains(&k) { turn_rad } else { 0.0 };
        let step = Pose2::new(0.0, 14.0, w);
        truth.push(truth[k - 1].compose(&step));
        odometry.push(Pose2::new(0.0, 14.0 * vision_scale, w));
    }
    (truth, odometry)
}

fn window_of(
    truth: &[Pose2],
    odometry: &[Pose2],
    noise: impl Fn(usize) -> Vector2<f64>,
) -> TrackWindow {
    let mut w = TrackWindow::new();
    for (k, p) in truth.iter().enumerate() {
        w.push(
            k as f64,
            &odometry[k],
            Some((p.translation() + noise(k), 0.36)),
            1e9,
        );
    }
    w
}

#[test]
fn recovers_heading_and_scale_with_a_common_bias() {
    let (truth, odometry) = drive(30, 0.05, 0.977);
    let mut rng = SplitMix64::new(3, 1);
    let white: Vec<Vector2<f64>> = (0..truth.len())
        .map(|_| Vector2::new(rng.normal(), rng.normal()) * 0.3)
        .collect();
    let bias = Vector2::new(1.5, -0.8);
    let w = window_of(&truth, &odometry, |k| bias + white[k]);
    let fit = w.fit(50.0, 0.0).expect("a fit over 400 m");
    let last = truth.last().expect("present");
    assert!(
        wrap_angle(fit.heading_rad - last.theta).abs() < 0.2f64.to_radians(),
        "heading {} against {}",
        fit.heading_rad,
        last.theta
    );
    assert!(
        (fit.scale - 1.0 / 0.977).abs() < 0.003,
        "scale {}",
        fit.scale
    );
    assert_eq!(fit.fixes, 30);
    // The two-fix rule's heading error with the same fixes is an order larger.
    let d = (truth[29].translation() + white[29]) - (truth[28].translation() + white[28]);
    let two_fix = d.y.atan2(d.x) - std::f64::consts::FRAC_PI_2;
    assert!(
        wrap_angle(two_fix - last.theta).abs()
            > 5.0 * wrap_angle(fit.heading_rad - last.theta).abs()
    );
    // The bias stays in the fitted position: it is not observable.
    let p = w.fitted_newest(&fit).expect("present");
    assert!((p - last.translation() - bias).norm() < 0.3, "{p:?}");
    // Its σ covers the error and is far below the two-fix rule's 0.6/14 rad.
    assert!(
        fit.heading_var_rad2.sqrt() < 0.01,
        "{}",
        fit.heading_var_rad2
    );
}

#[test]
fn needs_three_fixes_over_the_minimum_path() {
    let (truth, odometry) = drive(5, 0.0, 1.0);
    let w = window_of(&truth, &odometry, |_| Vector2::zeros());
    assert!(w.fit(57.0, 0.0).is_none(), "56 m of path is short of 57 m");
    assert!(w.fit(50.0, 0.0).is_some());
    let mut w = TrackWindow::new();
    w.push(0.0, &Pose2::IDENTITY, Some((Vector2::zeros(), 1.0)), 30.0);
    w.push(1.0, &Pose2::new(0.0, 100.0, 0.0), None, 30.0);
    w.push(
        2.0,
        &Pose2::new(0.0, 100.0, 0.0),
        Some((Vector2::new(0.0, 200.0), 1.0)),
        30.0,
    );
    assert!(
        w.fit(10.0, 0.0).is_none(),
        "two fixes do not fit a similarity"
    );
}

#[test]
fn forgets_old_nodes_and_broken_chains() {
    let (truth, odometry) = drive(40, 0.05, 1.0);
    let run = |window_s: f64| {
        let mut w = TrackWindow::new();
        for (k, p) in truth.iter().enumerate() {
            // Fixes 50 m off before the break: only the chain after it may count.
            let off = if k <= 24 {
                Vector2::new(50.0 * k as f64, 0.0)
            } else {
                Vector2::zeros()
            };
            w.push(
                k as f64,
                &odometry[k],
                Some((p.translation() + off, 0.01)),
                window_s,
            );
            if k == 24 {
                w.break_chain();
            }
        }
        w
    };
    let w = run(100.0);
    let fit = w.fit(50.0, 0.0).expect("present");
    assert_eq!(fit.fixes, 15, "nodes 25..=39 follow the break");
    assert!(wrap_angle(fit.heading_rad - truth[39].theta).abs() < 1e-9);
    assert!((fit.scale - 1.0).abs() < 1e-9);
    assert_eq!(
        run(10.0).fit(50.0, 0.0).expect("present").fixes,
        11,
        "nodes 29..=39 are within 10 s"
    );
    let mut w = w;
    w.break_chain();
    assert!(w.fit(0.0, 0.0).is_none());
}

proptest! {
    /// Any similarity from the chain to the world frame is recovered exactly from exact fixes.
    #[test]
    fn similarity_round_trip(phi in -3.1f64..3.1, s in 0.8f64..1.25, tx in -500.0f64..500.0,
                             tz in -500.0f64..500.0, turn in -0.1f64..0.1) {
        let (chain, odometry) = drive(20, turn, 1.0);
        let world_from_chain = Pose2::new(tx, tz, phi);
        let mut w = TrackWindow::new();
        for (k, c) in chain.iter().enumerate() {
            let z = world_from_chain.translation() + rotation(phi) * c.translation() * s;
            w.push(k as f64, &odometry[k], Some((z, 1.0)), 1e9);
        }
        let fit = w.fit(1.0, 0.0).expect("present");
        prop_assert!((fit.scale - s).abs() < 1e-9);
        prop_assert!(wrap_angle(fit.heading_rad - (phi + chain[19].theta)).abs() < 1e-9);
    }
}
