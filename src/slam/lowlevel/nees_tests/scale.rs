//! The street run's travelled scale (see `nees_tests`).

use super::*;

/// Travelled scale: with the match noise, landmarks out to the low level's 60 m and its
/// relinearised Jacobians, the point model's path length stays within 1 % of the truth
/// (measured 1.001 over 20 runs), so a rendered drive whose estimate is short by more comes
/// from biased matches, not from the filter. The pixel model is biased short by the
/// nonlinearity of far landmarks (measured 0.985; 0.951 at 0.5 px), which this also pins.
#[test]
fn street_runs_keep_the_travelled_scale() {
    let ratio = |model| {
        let setup = Setup {
            sigma_px: MATCH_SIGMA_PX,
            max_depth_m: 60.0,
            first_estimate_jacobians: false,
            model,
        };
        (0..RUNS)
            .map(|seed| street_run(1000 + seed, setup).path_ratio)
            .sum::<f64>()
            / RUNS as f64
    };
    let point = ratio(MeasurementModel::Point);
    let pixels = ratio(MeasurementModel::Pixels);
    eprintln!("mean path-length ratio: point {point:.4}, pixels {pixels:.4}");
    assert!((point - 1.0).abs() < 0.01, "point model's scale {point:.4}");
    assert!(pixels < point, "pixel model {pixels:.4}, point {point:.4}");
}
