use super::*;
use crate::maps::codec::encode;

#[test]
fn a_synthetic_map_is_valid_reproducible_and_has_what_it_says() {
    let p = SynthParams::default();
    let m = route_map(&p);
    m.validate().expect("valid by construction");
    let s = m.summary();
    assert_eq!(s.nodes, 101);
    assert_eq!(s.fingerprints, 5, "a turn every 200 m of 1 km");
    assert_eq!(s.keypoints, 5 * p.keypoints);
    assert_eq!(s.landmarks, 101 * p.landmarks_per_submap);
    assert_eq!(s.length_m, 1000.0);
    assert!(m
        .submaps
        .iter()
        .flat_map(|s| &s.landmarks)
        .all(|l| l.patches.len() == 2));
    assert_eq!(
        encode(&m).ok(),
        encode(&route_map(&p)).ok(),
        "same seed, same bytes"
    );
    let other = route_map(&SynthParams { seed: 2, ..p });
    assert_ne!(other.version_id, m.version_id);
}

#[test]
fn synthetic_descriptors_look_like_sift() {
    let mut rng = SplitMix64::new(5, 0);
    let d = descriptor(&mut rng);
    // Clipped at 0.2 of the unit vector and renormalised: no bin above ~0.3·512.
    assert!(d.iter().all(|&v| v <= 160), "{d:?}");
    let norm = d.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>().sqrt();
    assert!((norm - 512.0).abs() < 20.0, "|d| = {norm}");
}
