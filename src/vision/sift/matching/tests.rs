use super::*;
use nalgebra::Vector2;

fn feature(descriptor: [u8; 128]) -> SiftFeature {
    SiftFeature {
        px: Vector2::zeros(),
        scale_px: 2.0,
        orientation_rad: 0.0,
        response: 0.1,
        octave: 0,
        descriptor,
    }
}

fn desc(seed: u32) -> [u8; 128] {
    std::array::from_fn(|k| ((k as u32 * 37 + seed * 101) % 97) as u8)
}

#[test]
fn squared_distance_is_the_integer_sum_of_squares() {
    let (a, b) = (desc(1), desc(2));
    let naive: u32 = a
        .iter()
        .zip(&b)
        .map(|(&x, &y)| (i32::from(x) - i32::from(y)).pow(2) as u32)
        .sum();
    assert_eq!(squared_distance(&a, &b), naive);
    assert_eq!(squared_distance(&a, &a), 0);
    assert_eq!(squared_distance(&[255; 128], &[0; 128]), 128 * 255 * 255);
}

#[test]
fn ratio_test_keeps_distinct_and_drops_ambiguous_matches() {
    let mut near = desc(1);
    near[0] = near[0].wrapping_add(3);
    let a = vec![feature(desc(1)), feature(desc(5))];
    // b[0] is a near copy of a[0]; a[1] has two equally distant candidates.
    let mut twin1 = desc(5);
    twin1[10] = twin1[10].wrapping_add(20);
    let mut twin2 = desc(5);
    twin2[20] = twin2[20].wrapping_add(20);
    let b = vec![feature(near), feature(twin1), feature(twin2)];
    let m = match_descriptors(&a, &b, 0.8);
    assert_eq!(m.len(), 1);
    assert_eq!((m[0].0, m[0].1), (0, 0));
    assert!((m[0].2 - 3.0).abs() < 1e-6);
    let all = match_descriptors(&a, &b, 1.0);
    assert_eq!(all.len(), 2);
    assert_eq!(all[1].0, 1);
    assert!((all[1].2 - 20.0).abs() < 1e-6);
    assert!(match_descriptors(&a, &[], 0.8).is_empty());
    assert_eq!(match_descriptors(&a[..1], &b[..1], 0.8).len(), 1);
}
