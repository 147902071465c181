use super::*;

const F_PX: f64 = 200.0;
const BASELINE_M: f64 = 0.3;

/// A street's points (node frame of the stored place: `x` right, `y` down, `z` forward).
fn street(rng: &mut SplitMix64, n: usize) -> Street {
    (0..n)
        .map(|_| {
            let side = if rng.chance(0.5) { -1.0 } else { 1.0 };
            let p = Vector3::new(
                side * rng.range(4.0, 9.0),
                rng.range(-4.0, 1.0),
                rng.range(6.0, 22.0),
            );
            let mut d = [0u8; 128];
            for v in &mut d {
                *v = (rng.uniform() * 110.0) as u8;
            }
            (p, d)
        })
        .collect()
}

/// The fingerprint of `points` seen from `c_from_view` (planar `(x, z, ψ)`), descriptors
/// perturbed by `noise` per component.
fn seen(
    points: &[(Vector3<f64>, [u8; 128])],
    c_from_view: &Pose2,
    noise: i32,
    rng: &mut SplitMix64,
) -> (Vec<SiftFeature>, Vec<Vector3<f64>>) {
    let view_from_c = c_from_view.inverse();
    let (s, co) = view_from_c.theta.sin_cos();
    let mut features = Vec::new();
    let mut points_m = Vec::new();
    for (p, d) in points {
        // Planar rotation about the vertical axis (x, z plane), as Pose2 composes.
        let x = view_from_c.x + co * p.x - s * p.z;
        let z = view_from_c.z + s * p.x + co * p.z;
        if z < 2.0 {
            continue;
        }
        let q = Vector3::new(x, p.y, z);
        let px = Vector2::new(160.0 + F_PX * q.x / q.z, 120.0 + F_PX * q.y / q.z);
        if !(0.0..320.0).contains(&px.x) || !(0.0..240.0).contains(&px.y) {
            continue;
        }
        let mut descriptor = *d;
        for v in &mut descriptor {
            let n = (rng.uniform() * f64::from(2 * noise + 1)) as i32 - noise;
            *v = (i32::from(*v) + n).clamp(0, 255) as u8;
        }
        features.push(SiftFeature {
            px,
            scale_px: 2.0,
            orientation_rad: 0.0,
            response: 0.05,
            octave: 0,
            descriptor,
        });
        points_m.push(q);
    }
    (features, points_m)
}

/// A street's points with their descriptors.
type Street = Vec<(Vector3<f64>, [u8; 128])>;

fn setup() -> (Localiser, Vec<Street>, SplitMix64) {
    let mut rng = SplitMix64::new(11, 3);
    let streets: Vec<_> = (0..30).map(|_| street(&mut rng, 90)).collect();
    let mut places = Vec::new();
    let mut prints = Vec::new();
    for (k, pts) in streets.iter().enumerate() {
        places.push(MapPlace {
            node: 100 + k as u32,
            map_from_node: Pose2::new(20.0 * k as f64, 5.0, 0.1),
            covariance: Matrix3::from_diagonal(&Vector3::new(0.25, 0.25, 1e-4)),
            travelled_m: 20.0 * k as f64,
        });
        let (features, points_m) = seen(pts, &Pose2::IDENTITY, 0, &mut rng);
        prints.push(MapPrint {
            place: k,
            experience: 0,
            features,
            points_m,
        });
    }
    (
        Localiser::new(places, prints, RelocConfig::default()),
        streets,
        rng,
    )
}

#[test]
fn a_live_fingerprint_is_placed_near_a_prior_and_without_one() {
    let (mut loc, streets, mut rng) = setup();
    let loops = LoopConfig::default();
    // Live node 3 m ahead, 0.5 m right and turned 4° from stored place 12.
    let c_from_q = Pose2::new(0.5, 3.0, 0.07);
    let (features, points_m) = seen(&streets[12], &c_from_q, 6, &mut rng);
    let truth = loc.places()[12].map_from_node.compose(&c_from_q);
    let prior = (
        truth.translation() + Vector2::new(8.0, -5.0),
        Matrix2::identity() * 25.0,
    );
    for prior in [Some(prior), None] {
        let (m, q) = loc.query(&features, &points_m, prior, &loops, 320.0, F_PX, BASELINE_M);
        let m = *m.first().unwrap_or_else(|| panic!("no match: {q:?}"));
        assert_eq!(m.node, 112);
        assert_eq!(m.global, prior.is_none());
        assert!(
            (m.map_from_live.translation() - truth.translation()).norm() < 0.05,
            "{m:?} vs {truth:?}"
        );
        assert!((m.map_from_live.theta - truth.theta).abs() < 0.005);
        // The stored node's covariance is in it, and the fit's floor.
        assert!(
            m.covariance[(0, 0)] >= 0.25 && m.covariance[(0, 0)] < 0.4,
            "{m:?}"
        );
    }
}

#[test]
fn a_place_not_in_the_map_is_not_matched() {
    let (mut loc, _, mut rng) = setup();
    let loops = LoopConfig::default();
    let elsewhere = street(&mut rng, 90);
    let (features, points_m) = seen(&elsewhere, &Pose2::IDENTITY, 0, &mut rng);
    let prior = Some((Vector2::new(240.0, 5.0), Matrix2::identity() * 4.0));
    for prior in [prior, None] {
        let (m, q) = loc.query(&features, &points_m, prior, &loops, 320.0, F_PX, BASELINE_M);
        assert!(m.is_empty(), "{m:?} {q:?}");
    }
}

#[test]
fn the_prior_limits_the_candidates_to_its_region() {
    let (mut loc, streets, mut rng) = setup();
    let loops = LoopConfig::default();
    let (features, points_m) = seen(&streets[12], &Pose2::IDENTITY, 4, &mut rng);
    // A prior 200 m away (σ 2 m): place 12 is not a candidate.
    let prior = Some((Vector2::new(40.0, 5.0), Matrix2::identity() * 4.0));
    let (m, q) = loc.query(&features, &points_m, prior, &loops, 320.0, F_PX, BASELINE_M);
    assert!(m.is_empty(), "{m:?}");
    assert!(q.candidates <= RelocConfig::default().near_candidates);
}
