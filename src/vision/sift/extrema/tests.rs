use super::*;
use crate::vision::sift::pyramid::Plane;

/// An octave whose DoG levels sample `f(x, y, level)`.
fn octave_from(w: usize, h: usize, f: impl Fn(f32, f32, f32) -> f32) -> Octave {
    let dog = (0..5)
        .map(|l| Plane {
            w,
            h,
            data: (0..w * h)
                .map(|i| f((i % w) as f32, (i / w) as f32, l as f32))
                .collect(),
        })
        .collect();
    Octave {
        index: 0,
        gauss: Vec::new(),
        dog,
    }
}

const SPEC: ExtremaSpec = ExtremaSpec {
    scales_per_octave: 3,
    sigma: 1.6,
    contrast_threshold: 0.04,
    edge_threshold: 10.0,
};

#[test]
fn a_quadratic_peak_is_refined_to_its_exact_sub_sample_position() {
    let (x0, y0, l0) = (14.3f32, 11.8f32, 2.35f32);
    let oct = octave_from(30, 24, |x, y, l| {
        0.05 - 0.002 * ((x - x0).powi(2) + (y - y0).powi(2)) - 0.004 * (l - l0).powi(2)
    });
    let found = find(std::slice::from_ref(&oct), &SPEC);
    assert_eq!(found.len(), 1, "{found:?}");
    let e = found[0];
    assert!((e.x - x0).abs() < 1e-3 && (e.y - y0).abs() < 1e-3, "{e:?}");
    assert_eq!(e.layer, 2);
    let want_sigma = 1.6 * 2f32.powf(l0 / 3.0);
    assert!((e.sigma_octave - want_sigma).abs() < 1e-3, "{e:?}");
    assert!((e.response - 0.05).abs() < 1e-4, "{e:?}");
}

#[test]
fn a_sample_far_from_the_peak_moves_to_it() {
    // Peak 0.9 px from the nearest sample in x: the first step moves one pixel.
    let (x0, y0, l0) = (14.9f32, 11.2f32, 1.8f32);
    let oct = octave_from(30, 24, |x, y, l| {
        0.05 - 0.001 * ((x - x0).powi(2) + (y - y0).powi(2)) - 0.004 * (l - l0).powi(2)
    });
    let e = refine(&oct, 0, 2, 14, 11, &SPEC).expect("converges");
    assert!(
        (e.x - x0).abs() < 1e-3 && (e.y - y0).abs() < 1e-3 && e.layer == 2,
        "{e:?}"
    );
}

#[test]
fn edges_and_weak_extrema_are_rejected() {
    // Principal curvature ratio 20 > r = 10: an edge.
    let ridge = octave_from(30, 24, |x, y, l| {
        0.05 - 0.0002 * (x - 14.2).powi(2) - 0.004 * (y - 11.6).powi(2) - 0.004 * (l - 2.0).powi(2)
    });
    assert!(find(std::slice::from_ref(&ridge), &SPEC).is_empty());
    // Ratio 5 < 10 passes.
    let blob = octave_from(30, 24, |x, y, l| {
        0.05 - 0.0008 * (x - 14.2).powi(2) - 0.004 * (y - 11.6).powi(2) - 0.004 * (l - 2.0).powi(2)
    });
    assert_eq!(find(std::slice::from_ref(&blob), &SPEC).len(), 1);
    // |D(x̂)| = 0.012 < T/s = 0.0133: too weak.
    let weak = octave_from(30, 24, |x, y, l| {
        0.012 - 0.002 * ((x - 14.2).powi(2) + (y - 11.6).powi(2)) - 0.004 * (l - 2.0).powi(2)
    });
    assert!(find(std::slice::from_ref(&weak), &SPEC).is_empty());
}

#[test]
fn solve3_solves_and_refuses_singular_systems() {
    let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
    let x = [0.3, -1.2, 0.7];
    let g: [f64; 3] = std::array::from_fn(|r| (0..3).map(|c| m[r][c] * x[c]).sum());
    let got = solve3(&m, &g).expect("regular");
    assert!((0..3).all(|i| (got[i] - x[i]).abs() < 1e-12));
    let singular = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]];
    assert!(solve3(&singular, &g).is_none());
}
