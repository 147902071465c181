//! Parameters of the low level (thesis ch. 4), with the thesis's values as defaults unless a
//! comment says why not.

use serde::Deserialize;

/// How a matched landmark enters the update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum MeasurementModel {
    /// The thesis: the point triangulated from `(uL, vL, uR, vR)` with `R = J·σ²·Jᵀ`
    /// (eq. 4.96-4.108), compared with `h = Rᵀ(Y − X)`.
    Point,
    /// Thesis future work (c): the four pixel coordinates themselves, `R = σ²·I₄`.
    Pixels,
}

/// How a stored patch is brought into the current view before correlation (thesis §4.8.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PatchWarp {
    /// The patch as captured.
    None,
    /// The thesis: every pixel reprojected from the patch plane (fronto-parallel unless
    /// `patch_plane` says otherwise), holes filled.
    FrontoParallel,
    /// Thesis future work (b): the plane's local affine map, bilinear resampling.
    Affine,
}

/// The plane a new landmark's patches are assumed to lie on, for the patch transform.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PatchPlane {
    /// The thesis: facing the capturing camera (`Z = z₀`).
    FrontoParallel,
    /// Beyond the thesis: a landmark less than `ground_band_m` above the road lies on the road;
    /// one more than `side_wall_deg` off the optical axis lies on a wall along the direction of
    /// travel (city streets); any other faces the camera. See
    /// `slam::lowlevel::track::street_plane_normal`. Not the default: on `city-loop` (seeds 1-8) it
    /// drifts 3.44 % (median; mean 3.64 %) against 3.71 % (4.27 %), mean error 13.8 m against
    /// 19.5 m, but without the dashboard (seeds 1-8) 4.29 % against 3.80 % with one run lost, and
    /// on the first 2000 frames 3.6 % against 2.5 %; KITTI 06 frames 0-50 end 0.91 % against
    /// 1.20 %.
    Street,
}

/// Where a tracked landmark's right-image match comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum StereoMatch {
    /// The thesis: the right patch stored at initialisation, searched in the right image.
    Stored,
    /// The left image's current patch at the left match, searched in the right image: the
    /// disparity comes from two images taken at the same instant from nearly the same
    /// viewpoint, so it carries no bias from the stored patch's ageing appearance.
    Fresh,
}

/// Which covariances the landmarks moved into a new sub-map keep (see `slam::highlevel::handover`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum HandoverCoupling {
    /// The thesis (eq. 5.4-5.6): each landmark its own covariance relative to the vehicle, the
    /// landmarks treated as mutually uncorrelated.
    Thesis,
    /// Beyond the thesis: all of `G·P·Gᵀ`, the cross-covariances between the moved landmarks
    /// (and with the velocities) kept, so nothing the old sub-map knew about their relative
    /// positions is lost.
    Full,
}

/// Low-level SLAM parameters.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LowLevelConfig {
    /// Patch side, pixels (odd; the thesis used about 10).
    pub patch_size: u32,
    /// Landmarks kept in the map at most (thesis: ~60 per sub-map).
    pub max_landmarks: usize,
    /// Initialise while fewer landmarks than this are visible. The thesis kept 5; on the
    /// first 2000 frames of `city-loop` (vision only) 5 drifts 3.6 %, 30 drifts 2.5 %.
    pub min_visible: usize,
    /// Initialise while fewer landmarks than this were measured (thesis: 4).
    pub min_measured: usize,
    /// Random windows tried per frame (thesis: 10).
    pub init_tries_per_frame: usize,
    /// Landmarks initialised per frame at most.
    pub init_per_frame: usize,
    /// Search window for a new landmark, `[width, height]` pixels at 320x240 (thesis: 50x100),
    /// scaled by the smaller of the width and height ratios.
    pub init_window_px: [u32; 2],
    /// Smallest accepted `λ_min` of the structure matrix (eq. 4.64), per pixel of the patch,
    /// grey levels².
    pub min_eigenvalue: f32,
    /// Depth range of new landmarks, metres: sets the epipolar segment searched (thesis: from 3 m).
    pub init_depth_m: [f64; 2],
    /// Half-width of the band around the epipolar curve, pixels.
    pub epipolar_band_px: i32,
    /// Largest normalised SSD accepted as a match (eq. 4.57; 0 = identical, 4 = inverted).
    pub max_nssd: f32,
    /// A new landmark's stereo match must score below this fraction of the best score more
    /// than 2 px away on the epipolar curve (beyond the thesis: repeated facade texture
    /// otherwise gives landmarks whose left and right patches are different points).
    pub stereo_uniqueness: f32,
    /// Largest change of viewing angle since initialisation, degrees (eq. 4.27; thesis 45).
    pub max_view_change_deg: f64,
    /// Accepted `|h|/|h_init|` (eq. 4.28; thesis [5/7, 7/5]).
    pub distance_ratio: [f64; 2],
    /// Delete a landmark whose measurements failed in more than this fraction of attempts
    /// (thesis: one half), once it has been attempted `min_attempts` times.
    pub max_fail_ratio: f64,
    pub min_attempts: u32,
    /// Search ellipses: Mahalanobis radius (thesis: 3σ).
    pub search_sigma: f64,
    /// A search region larger than this (pixels² at 320x240, scaled with the image width², per
    /// image) is not searched: the landmark is too uncertain to match reliably.
    pub max_search_area_px: f64,
    /// Pixel noise of a match, pixels (thesis: 1; the rendered images match to ~0.2 px, and
    /// 0.5 halves the drift of 1 on `city-loop` while keeping the gates wide enough).
    pub pixel_sigma: f64,
    /// Forward acceleration impulse σ, m/s² (planar model, eq. 4.10-4.19).
    pub sigma_accel_mps2: f64,
    /// Yaw acceleration impulse σ, rad/s².
    pub sigma_yaw_accel_radps2: f64,
    /// Initial forward speed, m/s (the thesis starts with a small non-zero velocity).
    pub initial_speed_mps: f64,
    /// Frames with fewer than `min_measured` measured landmarks before tracking counts as lost.
    pub lost_after_frames: u32,
    pub measurement: MeasurementModel,
    pub warp: PatchWarp,
    pub stereo: StereoMatch,
    /// Refine each stereo match (new landmarks and `stereo = fresh` tracks) for the surface's
    /// slant, dropping matches that do not fit (beyond the thesis, see
    /// `vision::stereo_refine`). Off by default: against ray-cast truth on the first 6000
    /// frames of `city-loop` it brings the median depth error of the measurements from −1.2 %
    /// to −0.1 % (mean −3.5 % to −1.3 %), and the estimate's path-length ratio from 0.972 to
    /// 0.981, but the drift does not fall (whole loop, median of seeds 1-4: 4.5 % against
    /// 3.7 %) and the replay's median frame takes 0.4-0.9 ms more.
    pub stereo_refine: bool,
    /// Fit each stereo match (new landmarks and `stereo = fresh` tracks) through a plane
    /// between the left and right images (beyond the thesis, see `vision::stereo_plane`); a new
    /// landmark whose fit fails is dropped, a track's keeps the rigid match. Off by default:
    /// against ray-cast truth on the first 3000 frames of `city-loop` the mean disparity error
    /// falls from +0.12 to +0.035 px (road landmarks +0.63 to +0.30 px), but the whole loop
    /// drifts more (seeds 1-8 median 4.71 % against 3.71 %) and the replay's median frame takes
    /// 3.1 ms against 0.8 ms.
    pub stereo_plane: bool,
    /// Pixel noise of a tracked landmark's matches shaped by its captured left patch, long
    /// along an edge-like patch's line, in `R` of the triangulated measurement (beyond the
    /// thesis, see `slam::lowlevel::track::pixel_noise_shape`). Off by default: on `city-loop`
    /// (seeds 1-8) it drifts 3.48 % (median; worst 4.03 %) against 3.71 % (worst 7.27 %), mean
    /// error 15.6 m against 19.4 m, without the dashboard 3.36 % against 3.80 %; but KITTI 06's
    /// 51 frames end 2.5 % off against 1.2 %, outside that must-show's 2 %.
    pub anisotropic_noise: bool,
    /// Refine each left match by fitting the patch as captured through its plane, the plane
    /// fitted too (beyond the thesis, see `vision::track_refine`); a fit that fails or moves the
    /// match more than 0.5 px keeps the search's match. Off by default: against ray-cast truth
    /// on the first 3000 frames of `city-loop` the left matches' median error falls from 0.31
    /// to 0.11 px, but the whole loop does not drift less (seeds 1-8 median 4.08 % against
    /// 3.71 %; mean error 17.4 m against 19.5 m) and the median frame takes 2.3 ms against 0.8.
    pub track_refine: bool,
    /// The plane of new landmarks' patches (see [`PatchPlane`]).
    pub patch_plane: PatchPlane,
    /// Height of the left camera above the road, metres (for `patch_plane = street`).
    pub camera_height_m: f64,
    /// Landmarks less than this above the road are on the road, metres (`patch_plane = street`).
    pub ground_band_m: f64,
    /// Landmarks further than this off the optical axis (azimuth) are on a side wall, degrees
    /// (`patch_plane = street`).
    pub side_wall_deg: f64,
    /// σ of the no-side-slip pseudo-measurement on the vehicle-frame lateral velocity, m/s
    /// (beyond the thesis, see `slam::lowlevel::constraint`); 0 turns it off.
    pub side_slip_sigma_mps: f64,
    /// Rotate the velocity with the heading in the prediction (beyond the thesis, see
    /// `slam::lowlevel::motion`): the velocity keeps its direction in the vehicle frame through a
    /// turn.
    pub velocity_turns_with_heading: bool,
    /// Evaluate `∂h/∂pose` at each landmark's first estimate (beyond the thesis; see
    /// `Ekf::set_first_estimate_jacobians`). Off by default: it makes the filter consistent on
    /// simulated measurements (`slam::lowlevel::nees_tests`), but on rendered drives it does not
    /// drift less (whole `city-loop` without the dashboard: 7.2 % against 2.8 %; see README).
    pub first_estimate_jacobians: bool,
    /// Treat the first landmark as exactly known (the thesis, §4.9). With `P = 0` at the start
    /// the gauge is already fixed, so this only adds the first triangulation's error as a
    /// certainty.
    pub first_landmark_known: bool,
    /// A triangulated point whose innovation `ηᵀ·S⁻¹·η` exceeds this is a mismatch, not a
    /// measurement (χ²₃ at 99.9 % = 16.27).
    pub point_gate_chi2: f64,
    /// Start a new sub-map every this many metres travelled (thesis: 10 m, §5.1); 0 keeps one
    /// sub-map for the whole run. 0 for the low level alone: on `city-loop` (vision only, seeds
    /// 1-4) 10 m sub-maps drift 6.2 % (median) with the thesis's coupling and 5.4 % with the
    /// full one, against 3.7 % with one sub-map; the high level chains sub-maps.
    pub submap_length_m: f64,
    /// Covariances the landmarks moved at a hand-over keep (see [`HandoverCoupling`]).
    pub handover_coupling: HandoverCoupling,
    /// Seed of the random initialisation windows.
    pub seed: u64,
}

impl Default for LowLevelConfig {
    fn default() -> Self {
        Self {
            patch_size: 11,
            max_landmarks: 60,
            min_visible: 30,
            min_measured: 4,
            init_tries_per_frame: 10,
            init_per_frame: 10,
            init_window_px: [50, 100],
            min_eigenvalue: 40.0,
            init_depth_m: [3.0, 60.0],
            epipolar_band_px: 1,
            max_nssd: 0.5,
            stereo_uniqueness: 0.6,
            max_view_change_deg: 45.0,
            distance_ratio: [5.0 / 7.0, 7.0 / 5.0],
            max_fail_ratio: 0.5,
            min_attempts: 4,
            search_sigma: 3.0,
            max_search_area_px: 4000.0,
            pixel_sigma: 0.5,
            sigma_accel_mps2: 2.0,
            sigma_yaw_accel_radps2: 1.0,
            initial_speed_mps: 0.0,
            lost_after_frames: 5,
            measurement: MeasurementModel::Point,
            warp: PatchWarp::FrontoParallel,
            stereo: StereoMatch::Fresh,
            stereo_refine: false,
            stereo_plane: false,
            anisotropic_noise: false,
            track_refine: false,
            patch_plane: PatchPlane::FrontoParallel,
            camera_height_m: 1.4,
            ground_band_m: 0.3,
            side_wall_deg: 15.0,
            side_slip_sigma_mps: 0.05,
            velocity_turns_with_heading: true,
            first_estimate_jacobians: false,
            first_landmark_known: true,
            point_gate_chi2: 16.27,
            submap_length_m: 0.0,
            handover_coupling: HandoverCoupling::Thesis,
            seed: 1,
        }
    }
}

/// A parameter outside what the low level accepts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("slam.{key} = {value}: allowed: {allowed}")]
pub struct ConfigError {
    pub key: &'static str,
    pub value: String,
    pub allowed: &'static str,
}

impl LowLevelConfig {
    /// The low level beneath the high level (thesis §5.1): a sub-map every `spacing_m`, each
    /// the origin of a fingerprint node, handed over with full coupling, and `stereo_refine`
    /// on. Loop closures bound the heading drift but cannot observe the scale, so under the
    /// high level the option that makes the stereo depths less biased wins even though it
    /// drifts more on its own: corrected `city-loop` mean error 4.95 m against 5.87 m (path
    /// length ratio 0.982 against 0.977), `bus-line` 4.58 m against 8.13 m, every revisit
    /// still found and no false loop (README "High level").
    pub fn under_high_level(self, spacing_m: f64) -> Self {
        Self {
            submap_length_m: spacing_m,
            handover_coupling: HandoverCoupling::Full,
            stereo_refine: true,
            ..self
        }
    }

    /// Checks every parameter; the error names the key and what is allowed.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key, value: String, allowed| {
            Err(ConfigError {
                key,
                value,
                allowed,
            })
        };
        if self.patch_size % 2 == 0 || !(5..=31).contains(&self.patch_size) {
            return bad("patch_size", self.patch_size.to_string(), "odd, 5-31");
        }
        if !(4..=400).contains(&self.max_landmarks) {
            return bad("max_landmarks", self.max_landmarks.to_string(), "4-400");
        }
        if self.min_visible > self.max_landmarks || self.min_measured > self.min_visible.max(1) {
            return bad(
                "min_visible",
                format!("{} (min_measured {})", self.min_visible, self.min_measured),
                "min_measured <= min_visible <= max_landmarks",
            );
        }
        let [z0, z1] = self.init_depth_m;
        if !(z0 > 0.1 && z1 > z0 && z1.is_finite()) {
            return bad("init_depth_m", format!("{z0}, {z1}"), "0.1 < near < far");
        }
        let [r0, r1] = self.distance_ratio;
        if !(r0 > 0.0 && r0 < 1.0 && r1 > 1.0 && r1.is_finite()) {
            return bad(
                "distance_ratio",
                format!("{r0}, {r1}"),
                "0 < low < 1 < high",
            );
        }
        if !(self.max_nssd > 0.0 && self.max_nssd <= 4.0) {
            return bad("max_nssd", self.max_nssd.to_string(), "0 < x <= 4");
        }
        let positive = [
            ("pixel_sigma", self.pixel_sigma),
            ("search_sigma", self.search_sigma),
            ("sigma_accel_mps2", self.sigma_accel_mps2),
            ("sigma_yaw_accel_radps2", self.sigma_yaw_accel_radps2),
            ("max_search_area_px", self.max_search_area_px),
            ("max_view_change_deg", self.max_view_change_deg),
            ("camera_height_m", self.camera_height_m),
        ];
        for (key, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return bad(key, v.to_string(), "a positive number");
            }
        }
        if !(0.0..self.camera_height_m).contains(&self.ground_band_m) {
            return bad(
                "ground_band_m",
                self.ground_band_m.to_string(),
                "0 <= x < camera_height_m",
            );
        }
        if !(0.0..90.0).contains(&self.side_wall_deg) {
            return bad("side_wall_deg", self.side_wall_deg.to_string(), "0-90");
        }
        if !(self.submap_length_m >= 0.0 && self.submap_length_m.is_finite()) {
            return bad(
                "submap_length_m",
                self.submap_length_m.to_string(),
                "0 (one sub-map) or a positive number of metres",
            );
        }
        if !(0.0..=1.0).contains(&self.max_fail_ratio) {
            return bad("max_fail_ratio", self.max_fail_ratio.to_string(), "0-1");
        }
        Ok(())
    }
}
