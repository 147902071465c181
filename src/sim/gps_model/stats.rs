//! Statistics of a horizontal error series at 1 Hz: mean, median, 95th percentile, per-axis σ
//! and the autocorrelation time (used to calibrate the model against a real drive).

/// Summary of horizontal errors `(east, north)`, metres.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorStats {
    pub count: usize,
    pub mean_m: f64,
    pub median_m: f64,
    pub p95_m: f64,
    pub max_m: f64,
    pub sigma_east_m: f64,
    pub sigma_north_m: f64,
    /// Normalised autocorrelation (mean of both axes) at a lag of one sample.
    pub acf_1: f64,
    /// First lag (samples, linearly interpolated) where the normalised autocorrelation, mean
    /// of both axes, falls below `1/e`; `None` if it never does within the series' quarter.
    pub autocorr_time_s: Option<f64>,
}

fn acf(x: &[f64], lag: usize) -> f64 {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    let var: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    if var <= 0.0 || lag >= n {
        return 0.0;
    }
    (0..n - lag)
        .map(|i| (x[i] - m) * (x[i + lag] - m))
        .sum::<f64>()
        / var
}

/// `q`-quantile of sorted values, nearest rank.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

impl ErrorStats {
    /// Statistics of consecutive 1 Hz errors; `None` for fewer than 10 samples.
    pub fn from_errors(errors: &[[f64; 2]]) -> Option<Self> {
        let n = errors.len();
        if n < 10 {
            return None;
        }
        let mut h: Vec<f64> = errors.iter().map(|e| e[0].hypot(e[1])).collect();
        h.sort_by(f64::total_cmp);
        let e: Vec<f64> = errors.iter().map(|v| v[0]).collect();
        let nn: Vec<f64> = errors.iter().map(|v| v[1]).collect();
        let sd = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
        };
        let rho = |lag: usize| 0.5 * (acf(&e, lag) + acf(&nn, lag));
        let threshold = (-1.0f64).exp();
        let mut tau = None;
        let mut prev = 1.0;
        for lag in 1..n / 4 {
            let r = rho(lag);
            if r < threshold {
                tau = Some(lag as f64 - 1.0 + (prev - threshold) / (prev - r));
                break;
            }
            prev = r;
        }
        Some(Self {
            count: n,
            mean_m: h.iter().sum::<f64>() / n as f64,
            median_m: quantile(&h, 0.5),
            p95_m: quantile(&h, 0.95),
            max_m: h[n - 1],
            sigma_east_m: sd(&e),
            sigma_north_m: sd(&nn),
            acf_1: rho(1),
            autocorr_time_s: tau,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn ar1_series_has_its_correlation_time_and_rayleigh_quantiles() {
        let tau = 40.0;
        let phi = (-1.0f64 / tau).exp();
        let mut rng = SplitMix64::new(1, 1);
        let (mut a, mut b) = (0.0, 0.0);
        let mut v = Vec::new();
        for _ in 0..200_000 {
            a = phi * a + (1.0 - phi * phi).sqrt() * rng.normal();
            b = phi * b + (1.0 - phi * phi).sqrt() * rng.normal();
            v.push([a, b]);
        }
        let s = ErrorStats::from_errors(&v).expect("long series");
        let t = s.autocorr_time_s.expect("decorrelates");
        assert!((t - tau).abs() < 0.1 * tau, "tau {t}");
        // Rayleigh with σ = 1: mean √(π/2), median √(2 ln 2), 95 % √(2 ln 20).
        assert!((s.mean_m - 1.2533).abs() < 0.05, "{}", s.mean_m);
        assert!((s.median_m - 1.1774).abs() < 0.05, "{}", s.median_m);
        assert!((s.p95_m - 2.4477).abs() < 0.1, "{}", s.p95_m);
        assert!((s.acf_1 - phi).abs() < 0.01);
        let white: Vec<[f64; 2]> = (0..5000).map(|_| [rng.normal(), rng.normal()]).collect();
        let w = ErrorStats::from_errors(&white).expect("series");
        assert!(w.acf_1.abs() < 0.05 && w.autocorr_time_s.expect("white") < 1.0);
    }
}
