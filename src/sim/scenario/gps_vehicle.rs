//! The `[gps]` and `[[vehicle]]` sections of a scenario.

use super::Node;
use serde::{Deserialize, Serialize};

/// The receiver. Defaults are calibrated against a real phone chipset drive (GSDC 2021,
/// 2020-05-14-US-MTV-1; see `gps_model`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpsSection {
    /// Per-axis σ of the first-order Gauss-Markov bias, metres.
    pub bias_sigma_m: f64,
    /// Its correlation time, seconds.
    pub bias_tau_s: f64,
    /// Horizontal σ (`√(σ_e² + σ_n²)`) of the white noise at HDOP 1, metres: per axis
    /// `white_sigma_m · HDOP / √2` (vertically `white_sigma_m · VDOP`).
    pub white_sigma_m: f64,
    /// Vertical σ over horizontal σ.
    pub vertical_factor: f64,
    /// Satellites above 5° in open sky.
    pub satellites: u32,
    /// Multipath jumps per minute where every satellite is masked (scaled by the masked fraction).
    pub multipath_per_min: f64,
    pub multipath_jump_m: [f64; 2],
    pub multipath_duration_s: [f64; 2],
    /// Delay from leaving an outage to the first fix, seconds (uniform in the range).
    pub reacquisition_s: [f64; 2],
    /// Fixes after reacquisition with extra noise (decaying linearly to none).
    pub degraded_fixes: u32,
    /// White-noise multiplier of the first degraded fix.
    pub degraded_factor: f64,
    /// σ of the reported speed, m/s.
    pub speed_sigma_mps: f64,
}

impl Default for GpsSection {
    fn default() -> Self {
        Self {
            bias_sigma_m: 0.72,
            bias_tau_s: 90.0,
            white_sigma_m: 0.30,
            vertical_factor: 1.7,
            satellites: 10,
            multipath_per_min: 0.0,
            multipath_jump_m: [10.0, 30.0],
            multipath_duration_s: [2.0, 6.0],
            reacquisition_s: [2.0, 10.0],
            degraded_fixes: 5,
            degraded_factor: 3.0,
            speed_sigma_mps: 0.1,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehicleKind {
    Bus,
    Car,
}

/// A moving box (bus, overtaking car) driving its own waypoints at constant speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSection {
    pub kind: VehicleKind,
    pub waypoints: Vec<Node>,
    pub speed_kmh: f64,
    /// Dataset time at which it leaves its first waypoint (it is absent before and after).
    pub start_t_s: f64,
    /// Right of the centre line, metres (negative: left); default a quarter of the street width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lane_offset_m: Option<f64>,
}
