use super::*;
use crate::vision::patch::tests::{noise_image, texture_image};
use proptest::prelude::*;

proptest! {
    /// The ellipse search (integral-image sums + dot product) scores every candidate exactly as
    /// the one-pass matcher does, for every dot-product stride and at the image's end.
    #[test]
    fn ellipse_search_equals_brute_force_over_the_ellipse(
        seed in 0u64..1000,
        size in prop::sample::select(vec![3u32, 7, 11, 15, 21, 31, 33]),
        cx in 0.0f64..70.0,
        cy in 0.0f64..50.0,
        sigma in 0.5f64..6.0,
    ) {
        let img = noise_image(70, 50, seed);
        let template = Patch::extract(&texture_image(70, 50, (0.0, 0.0)), 35, 25, size)
            .expect("fits");
        let cov = Matrix2::new(sigma * sigma, 0.3 * sigma, 0.3 * sigma, 0.7 * sigma * sigma);
        let region = SearchRegion::new(Vector2::new(cx, cy), cov, 3.0).expect("spd");
        let mut brute: Option<(i32, i32, f32)> = None;
        for y in 0..50 {
            for x in 0..70 {
                if !region.contains(x, y) {
                    continue;
                }
                if let Some(s) = template.score_at(&img, x, y) {
                    if brute.is_none_or(|(_, _, b)| s < b) {
                        brute = Some((x, y, s));
                    }
                }
            }
        }
        match (search_ellipse(&img, &template, &region, 4.0), brute) {
            (SearchResult::Found(m), Some((x, y, s))) => {
                prop_assert_eq!(m.score, s);
                prop_assert!((m.px - Vector2::new(f64::from(x), f64::from(y))).abs().max() <= 0.5);
            }
            (SearchResult::Found(m), None) => {
                // Only the pixel nearest the centre, scored because no inside pixel fits.
                let (rx, ry) = (cx.round() as i32, cy.round() as i32);
                prop_assert_eq!(Some(m.score), template.score_at(&img, rx, ry));
            }
            (SearchResult::Empty, None) => {}
            (other, brute) => prop_assert!(false, "{:?} vs brute force {:?}", other, brute),
        }
    }

    /// The integer box and the inside test agree with `dᵀC⁻¹d < 9` for random covariances.
    #[test]
    fn ellipse_box_and_inside_test_match_mahalanobis(
        sx in 0.2f64..15.0,
        sy in 0.2f64..15.0,
        angle in 0.0f64..std::f64::consts::PI,
        cx in 50.0f64..300.0,
        cy in 50.0f64..200.0,
    ) {
        let (c, s) = (angle.cos(), angle.sin());
        let r = Matrix2::new(c, -s, s, c);
        let cov = r * Matrix2::new(sx * sx, 0.0, 0.0, sy * sy) * r.transpose();
        let cov = (cov + cov.transpose()) * 0.5;
        let region = SearchRegion::new(Vector2::new(cx, cy), cov, 3.0).expect("spd");
        let det = cov[(0, 0)] * cov[(1, 1)] - cov[(0, 1)] * cov[(0, 1)];
        let m2 = |x: f64, y: f64| {
            let (dx, dy) = (x - cx, y - cy);
            (cov[(1, 1)] * dx * dx - 2.0 * cov[(0, 1)] * dx * dy + cov[(0, 0)] * dy * dy) / det
        };
        let big = region.bounding_box(100_000, 100_000, 1).expect("inside");
        let mut inside = 0usize;
        for y in (cy - 50.0) as i32..(cy + 50.0) as i32 {
            for x in (cx - 50.0) as i32..(cx + 50.0) as i32 {
                let m = m2(f64::from(x), f64::from(y));
                if (m - 9.0).abs() < 1e-9 {
                    continue;
                }
                prop_assert_eq!(region.contains(x, y), m < 9.0, "({}, {})", x, y);
                if m < 9.0 {
                    inside += 1;
                    prop_assert!(x >= big.x0 && x <= big.x1 && y >= big.y0 && y <= big.y1);
                }
            }
        }
        // Tight: the ellipse's extreme points `±3·C·e_k/√C_kk` lie on it at the box's extent.
        let e = region.half_extent_px();
        for (k, extent) in [(0, e.x), (1, e.y)] {
            let d = cov.column(k) * (3.0 / cov[(k, k)].sqrt());
            prop_assert!((m2(cx + d.x, cy + d.y) - 9.0).abs() < 1e-9);
            prop_assert!((d[k] - extent).abs() < 1e-9 * extent);
        }
        prop_assert!((f64::from(big.x1) - (cx + e.x).floor()).abs() < 0.5);
        prop_assert!((f64::from(big.y0) - (cy - e.y).ceil()).abs() < 0.5);
        // The lattice count approaches the area for large ellipses.
        if sx.min(sy) > 3.0 {
            let area = region.area_px();
            prop_assert!((inside as f64 - area).abs() < 0.15 * area, "{} vs {}", inside, area);
        }
        // Clipping keeps whole patches inside a small image.
        if let Some(b) = region.bounding_box(160, 120, 11) {
            prop_assert!(b.x0 >= 5 && b.y0 >= 5 && b.x1 <= 154 && b.y1 <= 114);
        }
    }
}

#[test]
fn search_finds_a_shifted_texture_to_sub_pixel() {
    let base = texture_image(80, 60, (0.0, 0.0));
    let template = Patch::extract(&base, 40, 30, 11).expect("fits");
    for shift in [
        (0.0, 0.0),
        (0.3, -0.2),
        (-0.45, 0.4),
        (2.25, -1.7),
        (-3.6, 2.1),
    ] {
        let img = texture_image(80, 60, shift);
        let cov = Matrix2::new(9.0, 2.0, 2.0, 6.0);
        let region = SearchRegion::new(Vector2::new(40.5, 29.6), cov, 3.0).expect("spd");
        let SearchResult::Found(m) = search_ellipse(&img, &template, &region, 0.3) else {
            panic!("not found at shift {shift:?}");
        };
        let err = m.px - Vector2::new(40.0 + shift.0, 30.0 + shift.1);
        assert!(err.norm() < 0.15, "shift {shift:?}: {m:?}");
        // An epipolar-like band: three rows around the true row.
        let (tx, ty) = (40.0 + shift.0, 30.0 + shift.1);
        let band: Vec<(i32, i32)> = (ty.round() as i32 - 1..=ty.round() as i32 + 1)
            .flat_map(|y| (30..=50).map(move |x| (x, y)))
            .collect();
        let SearchResult::Found(p) = search_points(&img, &template, &band, 0.3) else {
            panic!("band at shift {shift:?}");
        };
        assert!((p.px - Vector2::new(tx, ty)).norm() < 0.15, "{p:?}");
        assert_eq!(p.score, m.score);
    }
}

#[test]
fn search_outcomes_empty_rejected_and_tiny_ellipses() {
    let img = texture_image(80, 60, (0.0, 0.0));
    let template = Patch::extract(&img, 40, 30, 11).expect("fits");
    let far = SearchRegion::new(Vector2::new(-30.0, 30.0), Matrix2::identity(), 3.0).expect("spd");
    assert_eq!(
        search_ellipse(&img, &template, &far, 4.0),
        SearchResult::Empty
    );
    let edge = SearchRegion::new(Vector2::new(4.0, 30.0), Matrix2::identity(), 3.0).expect("spd");
    assert!(matches!(
        search_ellipse(&img, &template, &edge, 0.01),
        SearchResult::Rejected { .. }
    ));
    assert_eq!(
        search_points(&img, &template, &[(2, 2), (79, 3)], 4.0),
        SearchResult::Empty
    );
    // σ = 0.05 px between pixel centres: no lattice point inside, the nearest pixel is tried.
    let tiny = SearchRegion::new(Vector2::new(40.45, 30.3), Matrix2::identity() * 0.0025, 3.0)
        .expect("spd");
    assert_eq!(tiny.bounding_box(80, 60, 11), None);
    let SearchResult::Found(m) = search_ellipse(&img, &template, &tiny, 0.01) else {
        panic!("tiny ellipse");
    };
    assert!(m.score < 1e-4 && (m.px - Vector2::new(40.0, 30.0)).norm() < 0.05);
}

#[test]
fn region_rejects_bad_covariances() {
    let c = Vector2::new(10.0, 10.0);
    for cov in [
        Matrix2::new(1.0, 0.0, 0.0, -1.0),
        Matrix2::new(1.0, 2.0, 2.0, 1.0),
        Matrix2::new(1.0, 0.5, 0.0, 1.0),
        Matrix2::zeros(),
        Matrix2::new(f64::NAN, 0.0, 0.0, 1.0),
    ] {
        assert!(matches!(
            SearchRegion::new(c, cov, 3.0),
            Err(SearchError::NotPositiveDefinite { .. })
        ));
    }
    assert!(SearchRegion::new(c, Matrix2::identity(), 0.0).is_err());
    let r = SearchRegion::new(c, Matrix2::new(4.0, 0.0, 0.0, 1.0), 3.0).expect("spd");
    assert!((r.area_px() - std::f64::consts::PI * 9.0 * 2.0).abs() < 1e-12);
    assert_eq!(r.half_extent_px(), Vector2::new(6.0, 3.0));
}

#[test]
fn parabola_vertex_is_exact_for_quadratics_and_clamped() {
    for x0 in [-0.4, -0.1, 0.0, 0.25, 0.49] {
        let f = |x: f64| 2.0 * (x - x0) * (x - x0) + 1.0;
        assert!((parabola_offset(f(-1.0), f(0.0), f(1.0)) - x0).abs() < 1e-12);
    }
    assert_eq!(parabola_offset(1.0, 2.0, 9.0), -0.5);
    assert_eq!(parabola_offset(1.0, 1.0, 1.0), 0.0);
}
