//! Per-landmark bookkeeping, selection (eq. 4.27-4.28) and measurement (eq. 4.44-4.57,
//! 4.96-4.108) of the low level.

use super::config::{LowLevelConfig, MeasurementModel, PatchPlane, PatchWarp, StereoMatch};
use super::ekf::Ekf;
use super::ekf_update::{PixelMeasurement, PointMeasurement, UpdateReport};
use super::init::{plane_stereo, NewLandmark};
use super::measurement::{
    d_h_d_landmark, d_h_d_pose, landmark_in_vehicle, triangulation_covariance_at,
    triangulation_covariance_from_at,
};
use super::state::{LandmarkId, VehicleState, POSE_DIM};
use crate::camera::undistort_map::UndistortMap;
use crate::camera::{triangulate, StereoRig};
use crate::vision::patch::{search_ellipse, Patch, SearchRegion, SearchResult};
use crate::vision::stereo_refine::{refine_stereo_match, RefineParams};
use crate::vision::track_refine::{refine_track_match, TrackRefineParams};
use crate::vision::warp::{warp_affine, warp_fronto_parallel, PatchSource};
use crate::vision::GrayImage;
use nalgebra::{
    Isometry3, Matrix2, Matrix3, Matrix4, Matrix4x3, SMatrix, Vector2, Vector3, Vector4,
};

/// A landmark's capture data: patches as captured (never refreshed, §4.8.4), where and from
/// where it was first seen, and its attempt counts.
#[derive(Debug, Clone)]
pub struct Track {
    pub id: LandmarkId,
    pub patch_left: Patch,
    pub patch_right: Patch,
    pub source_left: Option<PatchSource>,
    pub source_right: Option<PatchSource>,
    /// The vehicle (= left camera) pose at capture.
    pub submap_from_capture: Isometry3<f64>,
    /// `Y − X` at capture, sub-map frame (for the viewing-angle test, eq. 4.27).
    pub ray_capture_submap: Vector3<f64>,
    pub px_capture_left: Vector2<f64>,
    pub attempts: u32,
    pub failures: u32,
    /// Shape of the pixel noise of this landmark's matches (beyond the thesis): the inverse of
    /// the captured left patch's structure matrix scaled to mean 1 (see [`pixel_noise_shape`]).
    pub noise_shape: Matrix2<f64>,
}

/// Largest variance ratio [`pixel_noise_shape`] gives the weakest direction.
pub const MAX_NOISE_SHAPE: f64 = 25.0;

/// `C = (G / (tr G / 2))⁻¹` for the structure matrix `G = Σ ∇I·∇Iᵀ` over the patch interior
/// (central differences), eigenvalues capped at [`MAX_NOISE_SHAPE`]: `I` for a corner, long
/// along the line for an edge-like patch, whose match slides along the line (the aperture
/// problem). `I` for a flat patch.
pub fn pixel_noise_shape(patch: &Patch) -> Matrix2<f64> {
    let n = patch.size() as usize;
    let px = patch.pixels();
    let at = |x: usize, y: usize| f64::from(px[y * n + x]);
    let mut g = Matrix2::zeros();
    for y in 1..n - 1 {
        for x in 1..n - 1 {
            let d = Vector2::new(
                0.5 * (at(x + 1, y) - at(x - 1, y)),
                0.5 * (at(x, y + 1) - at(x, y - 1)),
            );
            g += d * d.transpose();
        }
    }
    let half_trace = 0.5 * g.trace();
    if half_trace.is_nan() || half_trace <= 1e-9 {
        return Matrix2::identity();
    }
    let eig = (g / half_trace).symmetric_eigen();
    let inv = eig
        .eigenvalues
        .map(|l| (1.0 / l.max(1e-12)).min(MAX_NOISE_SHAPE));
    eig.eigenvectors * Matrix2::from_diagonal(&inv) * eig.eigenvectors.transpose()
}

impl Track {
    pub fn new(
        id: LandmarkId,
        vehicle: &VehicleState,
        new: NewLandmark,
        left: &GrayImage,
        right: &GrayImage,
        rig: &StereoRig,
        cfg: &LowLevelConfig,
    ) -> Self {
        let patch_size = cfg.patch_size;
        let submap_from_capture = vehicle.submap_from_vehicle();
        let p_left = new.triangulated.p_left;
        let p_right = rig.right_from_left(&p_left);
        let capture = |img, cam, px, z| PatchSource::capture_subpixel(img, cam, px, patch_size, z);
        let mut source_left = capture(left, &rig.left, new.px_left, p_left.z).ok();
        let mut source_right = capture(right, &rig.right, new.px_right, p_right.z).ok();
        if let Some(n) = street_plane_normal(cfg, &p_left) {
            // A plane seen nearly edge-on is refused and the source stays fronto-parallel.
            if let Some(s) = source_left.as_mut() {
                s.set_plane_normal(&n);
            }
            if let Some(s) = source_right.as_mut() {
                s.set_plane_normal(&(rig.right_from_left_r * n));
            }
        }
        let noise_shape = if cfg.anisotropic_noise {
            pixel_noise_shape(&new.patch_left)
        } else {
            Matrix2::identity()
        };
        Self {
            id,
            noise_shape,
            patch_left: new.patch_left,
            patch_right: new.patch_right,
            source_left,
            source_right,
            submap_from_capture,
            ray_capture_submap: submap_from_capture.rotation * p_left,
            px_capture_left: new.px_left,
            attempts: 1,
            failures: 0,
        }
    }

    pub fn record(&mut self, measured: bool) {
        self.attempts = self.attempts.saturating_add(1);
        self.failures = self.failures.saturating_add(u32::from(!measured));
    }

    /// Failed in more than `max_ratio` of at least `min_attempts` attempts.
    pub fn failed_too_often(&self, min_attempts: u32, max_ratio: f64) -> bool {
        self.attempts >= min_attempts
            && f64::from(self.failures) > max_ratio * f64::from(self.attempts)
    }
}

/// The patch plane's normal for a landmark at `p_left` (left camera = vehicle frame: x right,
/// y down, z forward) under [`PatchPlane::Street`]: the road `(0, −1, 0)` when the point is less
/// than `ground_band_m` above it (`y > camera_height_m − ground_band_m`); a wall along the
/// direction of travel `(−sign x, 0, 0)` when its azimuth `|atan2(x, z)|` exceeds
/// `side_wall_deg`; `None` (fronto-parallel) otherwise and under [`PatchPlane::FrontoParallel`].
///
/// Why: a side facade seen obliquely does not expand uniformly as the vehicle approaches, so a
/// fronto-parallel template slides outwards on it, more on the nearer side of the street; on
/// `city-loop` that turned the heading by ~10° over the straights of three laps.
pub fn street_plane_normal(cfg: &LowLevelConfig, p_left: &Vector3<f64>) -> Option<Vector3<f64>> {
    if cfg.patch_plane != PatchPlane::Street {
        return None;
    }
    if p_left.y > cfg.camera_height_m - cfg.ground_band_m {
        return Some(Vector3::new(0.0, -1.0, 0.0));
    }
    (p_left.x.atan2(p_left.z).abs() > cfg.side_wall_deg.to_radians())
        .then(|| Vector3::new(-p_left.x.signum(), 0.0, 0.0))
}

/// A selected landmark: its track index, predicted pixels `(uL, vL, uR, vR)`,
/// `∂pixels/∂h` and `h`.
#[derive(Debug, Clone, Copy)]
pub struct Visible {
    pub track: usize,
    pub px: Vector4<f64>,
    pub d_px_d_h: Matrix4x3<f64>,
    pub h: Vector3<f64>,
}

/// Landmarks to measure: projecting into both images at least half a patch plus one pixel
/// from the border and above the dashboard; viewing angle changed by at most
/// `max_view_change_deg` (eq. 4.27) and distance ratio `|h|/|h_capture|` inside
/// `distance_ratio` (eq. 4.28).
pub fn select(
    rig: &StereoRig,
    cfg: &LowLevelConfig,
    dashboard_rows: u32,
    ekf: &Ekf,
    tracks: &[Track],
) -> Vec<Visible> {
    let vehicle = ekf.vehicle();
    let margin = f64::from(cfg.patch_size / 2 + 1);
    let bottom = |h: u32| f64::from(h.saturating_sub(dashboard_rows)) - margin;
    let cos_max = cfg.max_view_change_deg.to_radians().cos();
    let mut out = Vec::with_capacity(tracks.len());
    for (i, t) in tracks.iter().enumerate() {
        let Some(y) = ekf.landmark(t.id) else {
            continue;
        };
        let h = landmark_in_vehicle(&vehicle, &y);
        if h.z <= 0.1 {
            continue;
        }
        let ray_now = y - vehicle.p_submap_m;
        let (d_now, d_capture) = (ray_now.norm(), t.ray_capture_submap.norm());
        let ratio = d_now / d_capture.max(1e-9);
        if !(cfg.distance_ratio[0]..=cfg.distance_ratio[1]).contains(&ratio)
            || ray_now.dot(&t.ray_capture_submap) < cos_max * d_now * d_capture
        {
            continue;
        }
        let Some((px, d_px_d_h)) = rig.project_stereo_with_jacobian(&h) else {
            continue;
        };
        let inside = |u: f64, v: f64, w: u32, hgt: u32| {
            u >= margin && v >= margin && u <= f64::from(w) - 1.0 - margin && v <= bottom(hgt)
        };
        if inside(px[0], px[1], rig.left.width, rig.left.height)
            && inside(px[2], px[3], rig.right.width, rig.right.height)
        {
            out.push(Visible {
                track: i,
                px,
                d_px_d_h,
                h,
            });
        }
    }
    out
}

/// Matches of one frame, ready for the update.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Per visible landmark: the matched left pixel, if measured.
    pub matched: Vec<Option<Vector2<f64>>>,
    points: Vec<PointMeasurement>,
    pixels: Vec<PixelMeasurement>,
}

impl Outcome {
    /// Applies the stacked update: its report, `None` (and the filter unchanged) if it failed.
    pub fn apply(&self, ekf: &mut Ekf, model: MeasurementModel) -> Option<UpdateReport> {
        let result = match model {
            MeasurementModel::Point => ekf.update(&self.points),
            MeasurementModel::Pixels => ekf.update_pixels(&self.pixels),
        };
        result.ok()
    }
}

/// The current camera from the capturing one (left or right camera of the rig).
fn camera_now_from_capture(
    rig: &StereoRig,
    track: &Track,
    vehicle_now: &Isometry3<f64>,
    right: bool,
) -> Isometry3<f64> {
    let left_now_from_capture = vehicle_now.inverse() * track.submap_from_capture;
    if right {
        let r = nalgebra::Rotation3::from_matrix_unchecked(rig.right_from_left_r);
        let right_from_left = Isometry3::from_parts(
            nalgebra::Translation3::from(rig.right_from_left_t),
            nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        );
        right_from_left * left_now_from_capture * right_from_left.inverse()
    } else {
        left_now_from_capture
    }
}

/// The stored patch of `track` as it should look from the current pose (§4.8.4).
fn template(
    cfg: &LowLevelConfig,
    rig: &StereoRig,
    track: &Track,
    vehicle_now: &Isometry3<f64>,
    right: bool,
) -> Option<Patch> {
    let (stored, source, cam) = if right {
        (&track.patch_right, track.source_right.as_ref(), &rig.right)
    } else {
        (&track.patch_left, track.source_left.as_ref(), &rig.left)
    };
    let Some(source) = source else {
        return Some(stored.clone());
    };
    let now_from_capture = camera_now_from_capture(rig, track, vehicle_now, right);
    match cfg.warp {
        PatchWarp::None => Some(stored.clone()),
        PatchWarp::FrontoParallel => {
            warp_fronto_parallel(source, cam, &now_from_capture, cfg.patch_size)
        }
        PatchWarp::Affine => warp_affine(source, cam, &now_from_capture, cfg.patch_size),
    }
}

/// Searches every visible landmark in both images inside its `search_sigma` ellipse
/// (`P_U = J·(H·P·Hᵀ)·Jᵀ + σ²·I` per image, eq. 4.44-4.49), triangulates matches
/// (eq. 4.96-4.108) and prepares the measurement of the configured model.
#[allow(clippy::too_many_arguments)]
pub fn measure_visible(
    rig: &StereoRig,
    xn_left: &UndistortMap,
    cfg: &LowLevelConfig,
    ekf: &Ekf,
    tracks: &[Track],
    visible: &[Visible],
    left: &GrayImage,
    right: &GrayImage,
) -> Outcome {
    let vehicle = ekf.vehicle();
    let pose_now = vehicle.submap_from_vehicle();
    let sigma2 = cfg.pixel_sigma * cfg.pixel_sigma;
    // `max_search_area_px` is given at 320x240.
    let area_scale = (f64::from(rig.left.width) / 320.0).powi(2);
    let mut out = Outcome {
        matched: Vec::with_capacity(visible.len()),
        ..Outcome::default()
    };
    for v in visible {
        let track = &tracks[v.track];
        let matched = (|| {
            let hph = ekf.innovation_covariance(track.id, &Matrix3::zeros())?;
            let s_px = v.d_px_d_h * hph * v.d_px_d_h.transpose() + Matrix4::identity() * sigma2;
            let mut found = [Vector2::zeros(); 2];
            // Left: the stored patch inside the left ellipse.
            let s_ll: Matrix2<f64> = s_px.fixed_view::<2, 2>(0, 0).into();
            let s_rl: Matrix2<f64> = s_px.fixed_view::<2, 2>(2, 0).into();
            let s_rr: Matrix2<f64> = s_px.fixed_view::<2, 2>(2, 2).into();
            let pred_l = Vector2::new(v.px[0], v.px[1]);
            let region = SearchRegion::new(pred_l, s_ll, cfg.search_sigma).ok()?;
            if region.area_px() > cfg.max_search_area_px * area_scale {
                return None;
            }
            let tpl = template(cfg, rig, track, &pose_now, false)?;
            let SearchResult::Found(mut m_l) = search_ellipse(left, &tpl, &region, cfg.max_nssd)
            else {
                return None;
            };
            if let (true, Some(src)) = (cfg.track_refine, track.source_left.as_ref()) {
                let now_from_capture = camera_now_from_capture(rig, track, &pose_now, false);
                let params = TrackRefineParams::default();
                if let Some(r) =
                    refine_track_match(src, &rig.left, &now_from_capture, left, m_l.px, &params)
                {
                    m_l.px = r.px;
                }
            }
            found[0] = m_l.px;
            // Right: the ellipse conditioned on the left match,
            // `û_R + S_RL·S_LL⁻¹·(u_L − û_L)`, `S_RR − S_RL·S_LL⁻¹·S_LR` (mostly the depth
            // uncertainty along the epipolar line), plus the pixel noise of the match itself.
            let gain = s_rl * s_ll.try_inverse()?;
            let centre_r = Vector2::new(v.px[2], v.px[3]) + gain * (m_l.px - pred_l);
            let cov_r = s_rr - gain * s_rl.transpose() + Matrix2::identity() * sigma2;
            let cov_r = (cov_r + cov_r.transpose()) * 0.5;
            let region = SearchRegion::new(centre_r, cov_r, cfg.search_sigma).ok()?;
            let (tpl, shift) = match cfg.stereo {
                StereoMatch::Stored => (
                    template(cfg, rig, track, &pose_now, true)?,
                    Vector2::zeros(),
                ),
                StereoMatch::Fresh => {
                    let (x, y) = (m_l.px.x.round(), m_l.px.y.round());
                    let fresh = Patch::extract(left, x as i32, y as i32, cfg.patch_size)?;
                    (fresh, m_l.px - Vector2::new(x, y))
                }
            };
            let SearchResult::Found(m_r) = search_ellipse(right, &tpl, &region, cfg.max_nssd)
            else {
                return None;
            };
            found[1] = m_r.px + shift;
            if cfg.stereo_plane && cfg.stereo == StereoMatch::Fresh {
                let centre = (m_l.px.x.round() as i32, m_l.px.y.round() as i32);
                // A fit that fails keeps the rigid match.
                if let Some(px) = plane_stereo(
                    rig,
                    xn_left,
                    left,
                    right,
                    centre,
                    m_r.px,
                    m_l.px,
                    cfg.camera_height_m,
                    cfg.ground_band_m,
                ) {
                    found[1] = px;
                }
            }
            if cfg.stereo_refine && cfg.stereo == StereoMatch::Fresh {
                let centre = (m_l.px.x.round() as i32, m_l.px.y.round() as i32);
                let refined =
                    refine_stereo_match(left, right, centre, m_r.px, &RefineParams::default())?;
                found[1] = refined.right_of(shift);
            }
            let tri = triangulate(rig, found[0], found[1]).ok()?;
            if tri.reprojection_rms_px > 1.5 * cfg.pixel_sigma {
                return None;
            }
            // R at the prediction, not at the match: see `triangulation_covariance_at`.
            let r = if cfg.anisotropic_noise {
                let c = track.noise_shape * sigma2;
                let mut pixels = Matrix4::zeros();
                pixels.fixed_view_mut::<2, 2>(0, 0).copy_from(&c);
                pixels.fixed_view_mut::<2, 2>(2, 2).copy_from(&c);
                triangulation_covariance_from_at(rig, &v.h, &pixels)?
            } else {
                triangulation_covariance_at(rig, &v.h, cfg.pixel_sigma)?
            };
            let eta = tri.p_left - v.h;
            let s = hph + r;
            let gate = s.try_inverse().map(|si| eta.dot(&(si * eta)))?;
            if gate.is_nan() || gate > cfg.point_gate_chi2 {
                return None;
            }
            Some((found, tri.p_left, r))
        })();
        match matched {
            Some((found, z, r)) => {
                let y = ekf.linearisation_point(track.id).unwrap_or_default();
                match cfg.measurement {
                    MeasurementModel::Point => out.points.push(PointMeasurement {
                        id: track.id,
                        z_vehicle_m: z,
                        r,
                    }),
                    MeasurementModel::Pixels => {
                        let d_pose: SMatrix<f64, 4, POSE_DIM> =
                            v.d_px_d_h * d_h_d_pose(&vehicle, &y);
                        let d_landmark: SMatrix<f64, 4, 3> = v.d_px_d_h * d_h_d_landmark(&vehicle);
                        out.pixels.push(PixelMeasurement {
                            id: track.id,
                            z_px: Vector4::new(found[0].x, found[0].y, found[1].x, found[1].y),
                            predicted_px: v.px,
                            d_pose,
                            d_landmark,
                            r: Matrix4::identity() * sigma2,
                        });
                    }
                }
                out.matched.push(Some(found[0]));
            }
            None => out.matched.push(None),
        }
    }
    out
}

#[cfg(test)]
mod tests;
