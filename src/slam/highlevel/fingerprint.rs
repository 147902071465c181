//! Fingerprints of the high level (thesis §5.1-5.2): an ordinary one every
//! `ordinary_spacing_m` travelled, a SIFT one after each turn, and the stereo 3D positions of a
//! SIFT fingerprint's keypoints (eq. 5.7: `(uL, vL, x, y, z, δ[128])`).

use crate::camera::{triangulate, StereoRig};
use crate::slam::lowlevel::init::{epipolar_match, InitParams};
use crate::vision::patch::Patch;
use crate::vision::GrayImage;
use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

/// A fingerprint's stable name (its node in the graph).
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct FingerprintId(pub u32);

impl FingerprintId {
    /// The node's index in the graph.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The fingerprint of graph node `k`.
    pub fn from_index(k: usize) -> Self {
        Self(u32::try_from(k).expect("fewer than 2^32 fingerprints"))
    }
}

impl std::fmt::Display for FingerprintId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// One SIFT keypoint of a fingerprint (eq. 5.7): left pixel, 3D point in the vehicle (left
/// camera) frame at capture, descriptor.
#[derive(Debug, Clone, PartialEq)]
pub struct SiftKeypoint {
    pub px_left: Vector2<f64>,
    pub p_vehicle_m: Vector3<f64>,
    pub descriptor: [u8; 128],
}

/// When the high level takes fingerprints.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FingerprintConfig {
    /// An ordinary fingerprint (and a new sub-map) every this many metres (thesis: 10).
    pub ordinary_spacing_m: f64,
    /// A turn is a heading change of at least this within `turn_window_s`, degrees (`γmax`).
    pub turn_min_deg: f64,
    /// Time window of the heading change, seconds.
    pub turn_window_s: f64,
    /// After a turn, the SIFT fingerprint is taken once the turn rate is below this, degrees
    /// per second (`γmin`).
    pub settle_rate_dps: f64,
    /// Also a SIFT fingerprint once this far from the last one, metres (beyond the thesis,
    /// which takes them only at turns; 0 = only at turns): loops then also close along the
    /// straights.
    pub sift_every_m: f64,
}

impl Default for FingerprintConfig {
    /// `γmax = 45°` in 6 s and `γmin = 3°/s`: every corner of the simulator's grid (90°, 4-6 s
    /// at 5-8 m/s) fires once, lane changes and the heading noise of a straight (< 5°) never.
    fn default() -> Self {
        Self {
            ordinary_spacing_m: 10.0,
            turn_min_deg: 45.0,
            turn_window_s: 6.0,
            settle_rate_dps: 3.0,
            sift_every_m: 0.0,
        }
    }
}

/// The SIFT capture rule (thesis §5.2): a heading change `≥ γmax` within the window arms it;
/// it fires at the first frame after that whose turn rate is `≤ γmin`, then forgets the
/// headings before, so one turn gives one fingerprint.
#[derive(Debug, Clone)]
pub struct TurnDetector {
    cfg: FingerprintConfig,
    /// `(t_s, unwrapped heading rad)`, oldest first, at most `turn_window_s` old.
    history: Vec<(f64, f64)>,
    armed: bool,
}

impl TurnDetector {
    pub fn new(cfg: FingerprintConfig) -> Self {
        Self {
            cfg,
            history: Vec::new(),
            armed: false,
        }
    }

    /// Feeds the heading `yaw_rad` at `t_s`; true when a SIFT fingerprint is due now.
    pub fn update(&mut self, t_s: f64, yaw_rad: f64) -> bool {
        let yaw = match self.history.last() {
            Some(&(_, prev)) => prev + wrap_pi(yaw_rad - prev),
            None => yaw_rad,
        };
        let rate_dps = match self.history.last() {
            Some(&(t0, y0)) if t_s > t0 => (yaw - y0).to_degrees().abs() / (t_s - t0),
            _ => f64::INFINITY,
        };
        self.history.push((t_s, yaw));
        let horizon = t_s - self.cfg.turn_window_s;
        let first_kept = self.history.partition_point(|&(t, _)| t < horizon);
        self.history.drain(..first_kept);
        if !self.armed {
            let (lo, hi) = self
                .history
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, y)| {
                    (lo.min(y), hi.max(y))
                });
            self.armed = (hi - lo).to_degrees() >= self.cfg.turn_min_deg;
        }
        if self.armed && rate_dps <= self.cfg.settle_rate_dps {
            self.armed = false;
            self.history.clear();
            self.history.push((t_s, yaw));
            return true;
        }
        false
    }
}

/// `a` wrapped to `(−π, π]`.
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// The stereo 3D point of each left keypoint `(pixel, descriptor)`: its patch matched along
/// the epipolar curve (as for a new landmark, §4.9, with `p`'s depth range and uniqueness) and
/// triangulated (eq. 4.75-4.84). Keypoints without a unique match or outside the depth range
/// are dropped.
pub fn keypoints_in_3d(
    rig: &StereoRig,
    left: &GrayImage,
    right: &GrayImage,
    keypoints: impl IntoIterator<Item = (Vector2<f64>, [u8; 128])>,
    p: &InitParams,
) -> Vec<SiftKeypoint> {
    keypoints
        .into_iter()
        .filter_map(|(px, descriptor)| {
            let (x, y) = (px.x.round() as i32, px.y.round() as i32);
            let patch = Patch::extract(left, x, y, p.patch_size)?;
            let px_int = Vector2::new(f64::from(x), f64::from(y));
            let m = epipolar_match(rig, right, &patch, px_int, p).ok()?;
            // The match is of the integer pixel; the keypoint's sub-pixel offset carries over.
            let t = triangulate(rig, px, m.px + (px - px_int)).ok()?;
            let z = t.p_left.z;
            let ok = z >= p.depth_m[0] * 0.9
                && z <= p.depth_m[1] * 1.1
                && t.reprojection_rms_px <= p.max_reprojection_px;
            ok.then_some(SiftKeypoint {
                px_left: px,
                p_vehicle_m: t.p_left,
                descriptor,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests;
