use super::*;
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;

/// A smooth texture (wavelengths 5-13 px) sampled with its origin moved to `shift`.
pub(crate) fn texture_image(width: u32, height: u32, shift: (f64, f64)) -> GrayImage {
    let mut img = GrayImage::new(width, height, 0);
    for y in 0..height {
        for x in 0..width {
            let (u, v) = (f64::from(x) - shift.0, f64::from(y) - shift.1);
            let g = 128.0
                + 45.0 * (0.61 * u + 0.27 * v).sin()
                + 35.0 * (-0.19 * u + 0.83 * v + 1.3).sin()
                + 25.0 * (0.47 * u - 0.52 * v + 0.4).cos() * (0.9 + 0.1 * (0.05 * u).sin());
            img.set(x, y, g.round().clamp(0.0, 255.0) as u8);
        }
    }
    img
}

pub(crate) fn noise_image(width: u32, height: u32, seed: u64) -> GrayImage {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let data = (0..width * height)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect();
    GrayImage::from_vec(width, height, data).expect("sized")
}

fn patch_of(size: u32, f: impl Fn(u32, u32) -> f32) -> Patch {
    let pixels = (0..size * size).map(|k| f(k % size, k / size)).collect();
    Patch::from_pixels(size, pixels).expect("valid patch")
}

#[test]
fn nssd_is_zero_up_to_gain_and_offset_four_when_inverted_and_two_one_minus_rho() {
    let a = patch_of(11, |x, y| ((x * 7 + y * 13) % 17) as f32 * 9.0);
    let gain_offset = patch_of(11, |x, y| a.get(x, y).expect("in") * 0.5 + 40.0);
    let inverted = patch_of(11, |x, y| 255.0 - a.get(x, y).expect("in"));
    assert!(nssd(&a, &a) < 1e-6);
    assert!(nssd(&a, &gain_offset) < 1e-6);
    assert!((nssd(&a, &inverted) - 4.0).abs() < 1e-5);
    // Any pair: C = 2(1 − ρ).
    let cols = patch_of(3, |x, _| [0.0, 1.0, 0.0][x as usize]);
    let mixed = patch_of(3, |x, y| if (x + y) % 2 == 0 { 5.0 } else { 0.0 });
    let rho = 1.0 - f64::from(nssd(&cols, &mixed)) / 2.0;
    let (ma, mb) = (1.0 / 3.0, 25.0 / 9.0);
    let sxy: f64 = (0..9)
        .map(|k| {
            let (x, y) = (k % 3, k / 3);
            ([0.0, 1.0, 0.0][x] - ma) * (if (x + y) % 2 == 0 { 5.0 } else { 0.0 } - mb)
        })
        .sum();
    let (sa, sb) = (cols.std_dev() as f64, mixed.std_dev() as f64);
    assert!((rho - sxy / (9.0 * sa * sb)).abs() < 1e-6);
}

#[test]
fn flat_patches_score_worst_and_never_match() {
    let flat = patch_of(11, |_, _| 90.0);
    let textured = patch_of(11, |x, y| (x * y) as f32);
    assert!(!flat.is_textured(0.0));
    assert!(textured.is_textured(5.0) && !textured.is_textured(1e4));
    assert_eq!(nssd(&flat, &textured), NSSD_WORST);
    assert_eq!(nssd(&textured, &flat), NSSD_WORST);
    let flat_img = GrayImage::new(40, 30, 77);
    assert_eq!(textured.score_at(&flat_img, 20, 15), Some(NSSD_WORST));
    let region =
        SearchRegion::new(Vector2::new(20.0, 15.0), Matrix2::identity() * 4.0, 3.0).expect("spd");
    let noisy = noise_image(40, 30, 3);
    assert_eq!(
        search_ellipse(&noisy, &flat, &region, 3.99),
        SearchResult::Rejected { best_score: 4.0 }
    );
}

#[test]
fn construction_validates_size_and_pixels() {
    assert_eq!(
        Patch::from_pixels(10, vec![0.0; 100]),
        Err(PatchError::InvalidSize { size: 10 })
    );
    assert!(matches!(
        Patch::from_pixels(5, vec![0.0; 24]),
        Err(PatchError::PixelCount { expected: 25, .. })
    ));
    let mut nan = vec![1.0; 9];
    nan[4] = f32::NAN;
    assert_eq!(
        Patch::from_pixels(3, nan),
        Err(PatchError::NonFinite { index: 4 })
    );
    let img = noise_image(20, 16, 1);
    assert!(Patch::extract(&img, 5, 5, 11).is_some());
    assert!(Patch::extract(&img, 4, 5, 11).is_none());
    assert!(Patch::extract(&img, 14, 10, 11).is_some());
    assert!(Patch::extract(&img, 15, 10, 11).is_none());
    assert!(Patch::extract(&img, 14, 11, 11).is_none());
    assert!(Patch::extract(&img, 8, 8, 6).is_none());
    let p = Patch::extract(&img, 5, 6, 3).expect("fits");
    assert_eq!(p.get(0, 0), img.get(4, 5).map(f32::from));
    assert_eq!(p.get(2, 1), img.get(6, 6).map(f32::from));
}

proptest! {
    /// The integer one-pass matcher equals eq. 4.57 evaluated directly, including windows at the
    /// bottom-right end of the image (the exact-width fallback path).
    #[test]
    fn matcher_equals_direct_nssd(
        seed in 0u64..1000,
        size in prop::sample::select(vec![1u32, 3, 7, 11, 15, 17, 33]),
        fx in 0.0f64..1.0,
        fy in 0.0f64..1.0,
    ) {
        let (img, tmpl_img) = (noise_image(48, 40, seed), texture_image(48, 40, (0.3, 0.1)));
        let h = (size / 2) as i32;
        let template = Patch::extract(&tmpl_img, 20, 19, size).expect("fits");
        let span = |n: u32, f: f64| h + (f * f64::from(n as i32 - 2 * h - 1)).round() as i32;
        for (x, y) in [(span(48, fx), span(40, fy)), (47 - h, 39 - h), (47 - h, 20), (h, 39 - h)] {
            let direct = nssd(&template, &Patch::extract(&img, x, y, size).expect("fits"));
            let fast = template.score_at(&img, x, y).expect("fits");
            prop_assert!((fast - direct).abs() < 2e-4, "({x},{y}) size {size}: {fast} vs {direct}");
        }
        prop_assert_eq!(template.score_at(&img, 48 - h, 20), None);
    }

}
