//! The vision odometry's scale from the receiver's Doppler speed (beyond the thesis;
//! `scale_from_doppler`).
//!
//! Between consecutive fixes `k−1`, `k` the receiver drove `Δs_k = (v_{k−1} + v_k)/2 · Δt_k`
//! (its speed over ground, from the carrier's Doppler shift: untouched by the position's
//! multipath and bias), while the vision's nodes over the same span add up to `Δo_k`. With
//! both sums forgotten at `e^{−Δt/τ}`, the scale is `s = Σ Δs / Σ Δo` once `Σ Δo` covers
//! `min_path_m`. A low level is short on rendered and sparse roads (1-5 %, the far features'
//! depth), which the position fixes alone cannot separate from their own error: the fused
//! estimate then trails the fixes by the scale error over the Kalman gain, and an outage
//! carries it as along-track error.

/// The forgotten sums and the span since the last fix.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct DopplerScale {
    vision_m: f64,
    doppler_m: f64,
    /// Vision path since the last fix, metres; broken by a lost sub-map.
    since_fix_m: f64,
    broken: bool,
    /// The last fix's time and speed.
    last: Option<(f64, f64)>,
}

impl DopplerScale {
    /// A node's raw odometry length; `lost` when its sub-map lost the track.
    pub fn on_node(&mut self, length_m: f64, lost: bool) {
        self.since_fix_m += length_m;
        self.broken |= lost;
    }

    /// A fix at `t_fix` with the receiver's speed (m/s, when it sent one): the span since the
    /// previous fix enters the sums when both have a speed, it is under `max_gap_s` and no
    /// node in it was lost. The scale when the sums cover `min_path_m`.
    pub fn on_fix(
        &mut self,
        t_fix: f64,
        speed_mps: Option<f64>,
        tau_s: f64,
        max_gap_s: f64,
        min_path_m: f64,
    ) -> Option<f64> {
        if let (Some((t0, v0)), Some(v1)) = (self.last, speed_mps) {
            let dt = t_fix - t0;
            if dt > 0.0 && dt <= max_gap_s && !self.broken {
                let keep = (-dt / tau_s).exp();
                self.vision_m = self.vision_m * keep + self.since_fix_m;
                self.doppler_m = self.doppler_m * keep + (v0 + v1) * 0.5 * dt;
            }
        }
        self.last = speed_mps.map(|v| (t_fix, v));
        self.since_fix_m = 0.0;
        self.broken = false;
        (self.vision_m >= min_path_m).then(|| self.doppler_m / self.vision_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_odometry_gives_the_speed_ratio_once_the_path_is_long_enough() {
        let mut s = DopplerScale::default();
        let mut out = None;
        // 10 m/s for 20 s, the vision 4 % short, one node per fix.
        for k in 0..=20 {
            s.on_node(if k == 0 { 0.0 } else { 9.6 }, false);
            out = s.on_fix(f64::from(k), Some(10.0), 30.0, 2.5, 100.0);
            if k < 11 {
                assert!(out.is_none(), "{k}: {out:?}");
            }
        }
        let scale = out.expect("scale");
        assert!((scale - 10.0 / 9.6).abs() < 1e-9, "{scale}");
    }

    #[test]
    fn gaps_lost_nodes_and_missing_speeds_leave_the_sums_alone() {
        let mut s = DopplerScale::default();
        for k in 0..=15 {
            s.on_node(10.0, false);
            s.on_fix(f64::from(k), Some(10.0), 30.0, 2.5, 100.0);
        }
        let before = (s.vision_m, s.doppler_m);
        // An outage (a 20 s gap), a lost node, a fix without a speed: nothing enters.
        s.on_node(250.0, false);
        s.on_fix(35.0, Some(10.0), 30.0, 2.5, 100.0);
        s.on_node(3.0, true);
        s.on_fix(36.0, Some(10.0), 30.0, 2.5, 100.0);
        s.on_node(10.0, false);
        s.on_fix(37.0, None, 30.0, 2.5, 100.0);
        s.on_node(10.0, false);
        assert_eq!((s.vision_m, s.doppler_m), before);
        let scale = s.on_fix(38.0, Some(10.0), 30.0, 2.5, 100.0).expect("scale");
        assert!((scale - 1.0).abs() < 1e-9);
    }
}
