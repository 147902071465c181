//! GPS for the SLAM (thesis §5.7): a receiver fix as a horizontal position with its covariance
//! in the local tangent plane (eq. 5.22-5.23), its Kalman fusion with the vision estimate
//! (eq. 5.27-5.29), a Mahalanobis gate against the vision prediction (beyond the thesis), and the
//! heading from consecutive fused positions.
//!
//! Frames: `en_m` = (east, north) metres in the dataset's local tangent plane; covariances in
//! m². Altitude from GPS is not used (the thesis fuses 2D only).

use crate::geo::{LocalTangentPlane, Wgs84};
use crate::nmea::GpsFix;
use nalgebra::{Matrix2, Vector2};

/// How fixes are turned into measurements and fused.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpsConfig {
    /// User equivalent range error (95 %), metres (thesis table 5.1: 7.22 m for its receiver):
    /// `√(σx² + σy²) = HDOP · UERE`, `σx = σy` (eq. 5.22-5.23).
    pub uere_95_m: f64,
    /// Prefer the receiver's GST 1σ (east = longitude, north = latitude) over `HDOP · UERE`
    /// when the epoch carries one: the receiver's own error estimate follows its tracking
    /// conditions, which HDOP (geometry only) cannot.
    pub use_gst: bool,
    /// Reject a fix whose innovation `νᵀ(P_P + P_GPS)⁻¹ν` against the vision prediction exceeds
    /// this χ²(2) value (5.99 = 95 %); 0 fuses every fix, as the thesis does. With
    /// `odometry_sigma_fraction = 0.1`, mean error (`city-loop` / `canyon` / `open-road`):
    /// 1.37 / 3.11 / 1.19 m at 5.99, 1.37 / 4.66 / 1.11 m at 13.82.
    pub gate_chi2: f64,
    /// Shortest distance between consecutive fused positions that gives a heading, metres
    /// (below it, e.g. at a standstill, the vector is GPS noise).
    pub heading_min_baseline_m: f64,
    /// After this many fixes in a row refused by the gate, the next refused one restarts the
    /// position from the fix: a gate that only ever compares with a wrong estimate would never
    /// let GPS back in.
    pub max_refused_in_row: usize,
    /// ... and only while the refused fixes' disagreement with the vision changes (a
    /// multipath jump holds one offset for a few seconds, 2-8 s in the simulator's `canyon`);
    /// after this many seconds of refusals the reset comes whatever they look like.
    pub max_refused_s: f64,
    /// With the receiver's velocity the Doppler evidence decides (`frame/refusal.rs`: a long
    /// canyon street's chained multipath jumps are refused for as long as it says so); after
    /// this many seconds of refusals the reset comes anyway.
    pub max_refused_doppler_s: f64,
    /// 1σ of the receiver's velocity per axis, m/s, when its displacement since the last fused
    /// fix checks the vision's at a refused fix.
    pub doppler_sigma_mps: f64,
    /// Slowest speed whose course [`HeadingRule::Course`] takes, m/s.
    pub course_min_speed_mps: f64,
    /// A heading measurement (the course, or the vector between fused positions under
    /// `course` and `window`) is refused when `ν²/(P_ψψ + r)` exceeds this χ²(1) value
    /// (6.63 = 99 %); 0 takes every one. A second refusal in a row is taken: the vision's heading
    /// σ is over-confident where its heading is wrong (`canyon`: 1.92 m mean with a plain
    /// gate, 1.58 m with this rule, 1.52 m without a gate).
    pub heading_gate_chi2: f64,
    /// The receiver's error as a first-order Gauss-Markov bias with this time constant,
    /// seconds, plus a white share `white_fraction` of the variance: what consecutive fixes
    /// do not have in common. Defaults from the GSDC 2021 Pixel 4 drive against its SPAN truth
    /// (autocorrelation 0.88 at 1 s, τ ≈ 90 s; see `sim::gps_model`).
    pub bias_tau_s: f64,
    pub white_fraction: f64,
    /// Carry that bias in the fusion's state instead of treating fixes as independent
    /// (`slam::fusion::frame::bias`).
    pub bias_state: bool,
    /// Run the low level's photometric track refinement (`track_refine`) only while no fix is
    /// fused (outages, refused runs, before the alignment): its cost goes where the vision
    /// carries the vehicle alone.
    pub refine_without_fixes: bool,
    /// How a fix changes the heading.
    pub heading: HeadingRule,
    /// The vision frame is placed in the local tangent plane once the fixes seen span this
    /// many metres (a rigid fit of the vision positions at the fix times to the fixes).
    pub align_min_m: f64,
    /// The vision odometry's error grows with the distance driven: each node's odometry
    /// covariance gets `(f·d)²` in position and `(f_ψ·d)²` in heading (`d` the node's length)
    /// on top of the low level's own, which is over-confident (its NEES on the street runs, and
    /// the ~2 % short scale of rendered drives that its covariance does not cover). Without it
    /// the fused estimate trails the fixes by the scale error over the small Kalman gain. Mean
    /// error (`navgate replay --gps on`, χ² gate 13.82, `city-loop` / `canyon` / `open-road`):
    /// 1.53 / 3.01 / 1.45 m with 0.05, 1.37 / 4.66 / 1.11 m with 0.1, 2.57 / 4.57 / 1.05 m
    /// with 0.2; on `city-loop`'s first 2000 frames 2.7 m without any floor.
    pub odometry_sigma_fraction: f64,
    pub odometry_yaw_sigma_rad_per_m: f64,
    /// [`HeadingRule::Window`] and `scale_from_gps`: the window's length, seconds, and the
    /// vision path its fixes must span before it gives a heading, metres
    /// ([`super::window`]).
    pub window_s: f64,
    pub window_min_m: f64,
    /// Scale the vision odometry by the window's fit once its fixes span `scale_min_m`.
    pub scale_from_gps: bool,
    pub scale_min_m: f64,
    /// Scale the vision odometry by the receiver's Doppler path over its own
    /// (`frame/scale.rs`), both forgotten with `scale_tau_s`, once the vision's covers
    /// `scale_min_m`; takes the place of `scale_from_gps`.
    pub scale_from_doppler: bool,
    pub scale_tau_s: f64,
    /// Correct the vision's prediction of a fix's node by the receiver's velocity integrated
    /// since the last fused node (`frame/doppler.rs`), before the fix is fused.
    pub doppler_prediction: bool,
    /// Fuse a fix with its white share of the covariance (`white_fraction`) and let the node
    /// follow the receiver's bias as it changes (`bias_tau_s`), instead of treating each fix's
    /// whole error as independent of the last.
    pub follow_bias: bool,
    /// A row counts as fused (NMEA `gps` kind) this long after the last fused fix, seconds;
    /// after that vision carries it alone (`estimated`).
    pub fused_within_s: f64,
}

/// How a fix changes the heading of the fused pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeadingRule {
    /// The thesis (§5.7): the direction from the previous fused position to this one, once
    /// they are `heading_min_baseline_m` apart; the vision heading otherwise.
    FusedVector,
    /// Beyond the thesis: the Kalman update of the whole planar pose, the position fix moving
    /// the heading through their cross-covariance (which the vision's coupling summation
    /// builds as the vehicle drives).
    Kalman,
    /// Beyond the thesis: the heading of a similarity fit of the vision track to the fixes over
    /// the last `window_s` ([`super::window`]); the thesis's vector until the window
    /// spans `window_min_m`.
    Window,
    /// Beyond the thesis: the Kalman update of the pose by the receiver's course over ground
    /// (Doppler; a car does not slip sideways), `σψ = doppler_sigma_mps / speed`, above
    /// `course_min_speed_mps`; the thesis's vector otherwise.
    Course,
}

impl Default for GpsConfig {
    fn default() -> Self {
        Self {
            uere_95_m: 7.22,
            use_gst: true,
            gate_chi2: 5.99,
            heading_min_baseline_m: 5.0,
            max_refused_in_row: 3,
            max_refused_s: 10.0,
            max_refused_doppler_s: 30.0,
            doppler_sigma_mps: 0.3,
            course_min_speed_mps: 3.0,
            heading_gate_chi2: 6.63,
            bias_tau_s: 90.0,
            white_fraction: 0.12,
            bias_state: false,
            refine_without_fixes: false,
            heading: HeadingRule::Course,
            align_min_m: 30.0,
            odometry_sigma_fraction: 0.1,
            odometry_yaw_sigma_rad_per_m: 0.002,
            fused_within_s: 2.5,
            window_s: 30.0,
            window_min_m: 100.0,
            scale_from_gps: false,
            scale_min_m: 200.0,
            scale_from_doppler: true,
            scale_tau_s: 30.0,
            doppler_prediction: true,
            follow_bias: false,
        }
    }
}

/// Why a fix gives no measurement, or a configuration is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpsError {
    #[error("the receiver marks the fix invalid")]
    Invalid,
    #[error("the fix is not measured from satellites ({0})")]
    NotMeasured(&'static str),
    #[error("the fix has no latitude/longitude")]
    NoPosition,
    #[error("the fix has neither HDOP nor a GST σ")]
    NoUncertainty,
    #[error("the fix's uncertainty is not positive and finite (HDOP {hdop:?})")]
    BadUncertainty { hdop: Option<f64> },
    #[error("fusion.{key} = {value}: allowed: {allowed}")]
    Config {
        key: &'static str,
        value: String,
        allowed: &'static str,
    },
}

impl GpsConfig {
    /// Names the first key outside what the fusion accepts.
    pub fn validate(&self) -> Result<(), GpsError> {
        let bad = |key, value: f64, allowed| {
            Err(GpsError::Config {
                key,
                value: value.to_string(),
                allowed,
            })
        };
        if !(self.uere_95_m.is_finite() && self.uere_95_m > 0.0) {
            return bad("uere_95_m", self.uere_95_m, "a positive number of metres");
        }
        if !(self.heading_gate_chi2.is_finite() && self.heading_gate_chi2 >= 0.0) {
            return bad(
                "heading_gate_chi2",
                self.heading_gate_chi2,
                "0 (off) or a positive χ²(1) value",
            );
        }
        if !(self.gate_chi2.is_finite() && self.gate_chi2 >= 0.0) {
            return bad(
                "gate_chi2",
                self.gate_chi2,
                "0 (off) or a positive χ²(2) value",
            );
        }
        if !(self.heading_min_baseline_m.is_finite() && self.heading_min_baseline_m > 0.0) {
            return bad(
                "heading_min_baseline_m",
                self.heading_min_baseline_m,
                "a positive number of metres",
            );
        }
        if !(self.align_min_m.is_finite() && self.align_min_m > 0.0) {
            return bad(
                "align_min_m",
                self.align_min_m,
                "a positive number of metres",
            );
        }
        for (key, v) in [
            ("window_s", self.window_s),
            ("max_refused_s", self.max_refused_s),
            ("max_refused_doppler_s", self.max_refused_doppler_s),
            ("doppler_sigma_mps", self.doppler_sigma_mps),
            ("course_min_speed_mps", self.course_min_speed_mps),
            ("bias_tau_s", self.bias_tau_s),
            ("window_min_m", self.window_min_m),
            ("scale_min_m", self.scale_min_m),
            ("scale_tau_s", self.scale_tau_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v, "a positive number");
            }
        }
        for (key, v) in [
            ("odometry_sigma_fraction", self.odometry_sigma_fraction),
            (
                "odometry_yaw_sigma_rad_per_m",
                self.odometry_yaw_sigma_rad_per_m,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, v, "0 or a positive number");
            }
        }
        if !(self.white_fraction.is_finite() && (0.0..=1.0).contains(&self.white_fraction)) {
            return bad(
                "white_fraction",
                self.white_fraction,
                "a share between 0 and 1",
            );
        }
        if !(self.fused_within_s.is_finite() && self.fused_within_s > 0.0) {
            return bad(
                "fused_within_s",
                self.fused_within_s,
                "a positive number of seconds",
            );
        }
        Ok(())
    }
}

/// A fix as a horizontal position measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsMeasurement {
    /// (east, north) in the local tangent plane, metres.
    pub en_m: Vector2<f64>,
    /// Its covariance, m².
    pub cov_m2: Matrix2<f64>,
    /// Whether the covariance came from the receiver's GST (else from HDOP).
    pub from_gst: bool,
    /// The receiver's velocity over ground (RMC speed and course, from the carrier's Doppler
    /// shift on a real receiver, so untouched by the position's multipath), (east, north) m/s.
    pub velocity_en_mps: Option<Vector2<f64>>,
}

/// `fix` in `ltp` with its covariance: GST `diag(σ_lon², σ_lat²)` when present and
/// `cfg.use_gst`, else `σx = σy = HDOP · UERE / √2` (eq. 5.22-5.23).
pub fn measurement(
    fix: &GpsFix,
    ltp: &LocalTangentPlane,
    cfg: &GpsConfig,
) -> Result<GpsMeasurement, GpsError> {
    if !fix.valid {
        return Err(GpsError::Invalid);
    }
    if !fix.quality.is_measured() {
        return Err(GpsError::NotMeasured(quality_name(fix)));
    }
    let (Some(lat), Some(lon)) = (fix.lat_deg, fix.lon_deg) else {
        return Err(GpsError::NoPosition);
    };
    let enu = ltp.enu_from_wgs84(Wgs84::new(lat, lon, ltp.origin().h_m));
    let en_m = Vector2::new(enu.e_m, enu.n_m);
    let velocity_en_mps = match (fix.speed_mps, fix.course_deg) {
        (Some(v), Some(c)) if v.is_finite() && c.is_finite() && v >= 0.0 => {
            let c = c.to_radians();
            Some(Vector2::new(v * c.sin(), v * c.cos()))
        }
        _ => None,
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if cfg.use_gst {
        if let Some(s) = fix.sigma.filter(|s| positive(s.lat_m) && positive(s.lon_m)) {
            return Ok(GpsMeasurement {
                en_m,
                cov_m2: Matrix2::new(s.lon_m * s.lon_m, 0.0, 0.0, s.lat_m * s.lat_m),
                from_gst: true,
                velocity_en_mps,
            });
        }
    }
    let hdop = fix.hdop.ok_or(GpsError::NoUncertainty)?;
    let sigma_m = hdop * cfg.uere_95_m / std::f64::consts::SQRT_2;
    if !positive(sigma_m) {
        return Err(GpsError::BadUncertainty { hdop: Some(hdop) });
    }
    Ok(GpsMeasurement {
        en_m,
        cov_m2: Matrix2::identity() * sigma_m * sigma_m,
        from_gst: false,
        velocity_en_mps,
    })
}

fn quality_name(fix: &GpsFix) -> &'static str {
    use crate::nmea::FixQuality as Q;
    match fix.quality {
        Q::Estimated => "estimated (dead reckoning)",
        Q::Manual => "manual input",
        Q::Simulation => "simulation",
        _ => "invalid",
    }
}

/// The outcome of fusing one fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fusion {
    /// The fused position and covariance (eq. 5.27-5.29) and the innovation's NIS.
    Fused {
        en_m: Vector2<f64>,
        cov_m2: Matrix2<f64>,
        nis: f64,
    },
    /// The innovation failed the gate: the prediction stands.
    Rejected { nis: f64 },
}

/// Kalman fusion of the vision prediction `(x_p, P_p)` with a fix (eq. 5.27-5.29):
/// `S = P_p + P_gps`, `K = P_p·S⁻¹`, `x_f = x_p + K·(x_gps − x_p)`,
/// `P_f = (I − K)·P_p·(I − K)ᵀ + K·P_gps·Kᵀ` (Joseph form of `P_p − P_p·S⁻¹·P_p`, equal in exact
/// arithmetic and kept symmetric positive semi-definite in floating point). Gated by
/// `νᵀS⁻¹ν ≤ gate_chi2` when `gate_chi2 > 0`. A singular `S` (both exact) keeps the prediction
/// if it agrees, else takes the fix.
pub fn fuse(
    x_p: &Vector2<f64>,
    p_p: &Matrix2<f64>,
    gps: &GpsMeasurement,
    gate_chi2: f64,
) -> Fusion {
    let nu = gps.en_m - x_p;
    let s = p_p + gps.cov_m2;
    let Some(s_inv) = s.try_inverse() else {
        let en_m = if nu.norm() == 0.0 { *x_p } else { gps.en_m };
        return Fusion::Fused {
            en_m,
            cov_m2: Matrix2::zeros(),
            nis: 0.0,
        };
    };
    let nis = nu.dot(&(s_inv * nu));
    if gate_chi2 > 0.0 && nis > gate_chi2 {
        return Fusion::Rejected { nis };
    }
    let k = p_p * s_inv;
    let i_k = Matrix2::identity() - k;
    let cov = i_k * p_p * i_k.transpose() + k * gps.cov_m2 * k.transpose();
    Fusion::Fused {
        en_m: x_p + k * nu,
        cov_m2: (cov + cov.transpose()) * 0.5,
        nis,
    }
}

/// Heading of travel from the previous to the current fused position, radians counter-clockwise
/// from east (thesis §5.7), or `None` when they are closer than `min_baseline_m`.
pub fn heading_from_fused(
    previous_en_m: &Vector2<f64>,
    current_en_m: &Vector2<f64>,
    min_baseline_m: f64,
) -> Option<f64> {
    let d = current_en_m - previous_en_m;
    (d.norm() >= min_baseline_m).then(|| d.y.atan2(d.x))
}

#[cfg(test)]
mod tests;
