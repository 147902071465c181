//! Finding a new landmark (thesis §4.9): the best Shi-Tomasi feature in a window of the left
//! image (eq. 4.64, running column sums), its match in the right image along the epipolar
//! curve restricted to the depths of interest (eq. 4.65-4.70), and the triangulated point
//! (eq. 4.75-4.84).

use crate::camera::undistort_map::UndistortMap;
use crate::camera::{triangulate, StereoRig, Triangulated};
use crate::vision::corners::min_eigenvalue_map;
use crate::vision::patch::{search_points, Patch, SearchResult};
use crate::vision::stereo_plane::{fit_stereo_plane, StereoPlaneParams};
use crate::vision::stereo_refine::{refine_stereo_match, RefineParams};
use crate::vision::GrayImage;
use nalgebra::{Vector2, Vector3};

/// A landmark candidate seen in both images.
#[derive(Debug, Clone)]
pub struct NewLandmark {
    /// Left pixel (the feature's integer position).
    pub px_left: Vector2<f64>,
    /// Right pixel (sub-pixel match).
    pub px_right: Vector2<f64>,
    pub patch_left: Patch,
    pub patch_right: Patch,
    pub triangulated: Triangulated,
    /// NSSD of the stereo match.
    pub score: f32,
}

/// Why a window gave no landmark (counted for the diagnostics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitFailure {
    /// No pixel's `λ_min` reached the threshold.
    NoFeature,
    /// The epipolar search found nothing within the depth range, or only poor matches.
    NoStereoMatch,
    /// Another place along the epipolar curve matches almost as well.
    Ambiguous,
    /// Triangulation failed or put the point outside the depth range.
    BadTriangulation,
}

/// What [`find_new_landmark`] needs besides the images.
#[derive(Debug, Clone, Copy)]
pub struct InitParams {
    pub patch_size: u32,
    /// `λ_min` threshold summed over the patch window (grey levels²).
    pub min_eigenvalue_sum: f32,
    pub depth_m: [f64; 2],
    pub band_px: i32,
    pub max_nssd: f32,
    /// Largest RMS reprojection residual of the triangulated point, pixels.
    pub max_reprojection_px: f64,
    /// The best NSSD must be below this fraction of the best one more than
    /// [`UNIQUE_RADIUS_PX`] away (facades repeat: windows, bricks, railings).
    pub uniqueness: f32,
    /// Refine the stereo match for the surface's slant
    /// ([`crate::vision::stereo_refine`]); a match that does not fit is dropped.
    pub stereo_refine: bool,
    /// Height of the left camera above the road and the band above it taken as road, metres
    /// (a stereo plane fit starts on the road there, fronto-parallel elsewhere).
    pub camera_height_m: f64,
    pub ground_band_m: f64,
}

/// The right pixel of the left pixel `px_left` from the plane fitted around its nearest integer
/// pixel `centre`, whose rigid match is `rigid_right`: the fit starts at the rigid match's
/// depth, on the road when the point is within `ground_band_m` of it (a road patch is too steep
/// for a fronto-parallel start), facing the camera otherwise.
#[allow(clippy::too_many_arguments)]
pub fn plane_stereo(
    rig: &StereoRig,
    xn_left: &UndistortMap,
    left: &GrayImage,
    right: &GrayImage,
    centre: (i32, i32),
    rigid_right: Vector2<f64>,
    px_left: Vector2<f64>,
    camera_height_m: f64,
    ground_band_m: f64,
) -> Option<Vector2<f64>> {
    let c = Vector2::new(f64::from(centre.0), f64::from(centre.1));
    let p = triangulate(rig, c, rigid_right).ok()?.p_left;
    let n = if p.y > camera_height_m - ground_band_m {
        Vector3::new(0.0, -1.0, 0.0)
    } else {
        Vector3::z()
    };
    let m0 = n / n.dot(&p);
    let fit = fit_stereo_plane(
        rig,
        left,
        right,
        centre,
        |x, y| xn_left.at(x, y),
        m0,
        &StereoPlaneParams::default(),
    )?;
    let xn = rig.left.undistort_pixel(px_left, 1e-6)?;
    fit.right_of(rig, xn)
}

/// Candidates this close to the best (pixels, either axis) are its own correlation peak.
pub const UNIQUE_RADIUS_PX: i32 = 2;

/// The best candidate if its NSSD is at most `max_nssd` and `uniqueness` times the best
/// NSSD beyond [`UNIQUE_RADIUS_PX`], refined to sub-pixel by [`search_points`] on its
/// 3×3 neighbourhood.
fn unique_match(
    img: &GrayImage,
    template: &Patch,
    candidates: &[(i32, i32)],
    max_nssd: f32,
    uniqueness: f32,
) -> Result<crate::vision::patch::Match, InitFailure> {
    let scored: Vec<(i32, i32, f32)> = candidates
        .iter()
        .filter_map(|&(x, y)| template.score_at(img, x, y).map(|s| (x, y, s)))
        .collect();
    let &(bx, by, best) = scored
        .iter()
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .ok_or(InitFailure::NoStereoMatch)?;
    if best > max_nssd {
        return Err(InitFailure::NoStereoMatch);
    }
    let rival = scored
        .iter()
        .filter(|c| (c.0 - bx).abs() > UNIQUE_RADIUS_PX || (c.1 - by).abs() > UNIQUE_RADIUS_PX)
        .map(|c| c.2)
        .fold(f32::INFINITY, f32::min);
    if best > uniqueness * rival {
        return Err(InitFailure::Ambiguous);
    }
    let around: Vec<(i32, i32)> = (-1..=1)
        .flat_map(|dy| (-1..=1).map(move |dx| (bx + dx, by + dy)))
        .collect();
    match search_points(img, template, &around, max_nssd) {
        SearchResult::Found(m) => Ok(m),
        _ => Err(InitFailure::NoStereoMatch),
    }
}

/// `window = [x0, y0, x1, y1)` in the left image (already clipped by the caller to the
/// patch margin and the dashboard mask). With `xn_left` (the left camera's [`UndistortMap`])
/// the stereo match is fitted through a plane ([`plane_stereo`]) and a failed fit drops the
/// candidate.
pub fn find_new_landmark(
    rig: &StereoRig,
    left: &GrayImage,
    right: &GrayImage,
    window: [u32; 4],
    p: &InitParams,
    xn_left: Option<&UndistortMap>,
) -> Result<NewLandmark, InitFailure> {
    let (x, y) = best_feature(left, window, p.patch_size / 2, p.min_eigenvalue_sum)
        .ok_or(InitFailure::NoFeature)?;
    let patch_left = Patch::extract(left, x, y, p.patch_size).ok_or(InitFailure::NoFeature)?;
    let px_left = Vector2::new(f64::from(x), f64::from(y));
    let mut m = epipolar_match(rig, right, &patch_left, px_left, p)?;
    if p.stereo_refine {
        let refined = refine_stereo_match(left, right, (x, y), m.px, &RefineParams::default())
            .ok_or(InitFailure::NoStereoMatch)?;
        m.px = refined.px_right;
    }
    if let Some(xn_left) = xn_left {
        m.px = plane_stereo(
            rig,
            xn_left,
            left,
            right,
            (x, y),
            m.px,
            px_left,
            p.camera_height_m,
            p.ground_band_m,
        )
        .ok_or(InitFailure::NoStereoMatch)?;
    }
    let triangulated =
        triangulate(rig, px_left, m.px).map_err(|_| InitFailure::BadTriangulation)?;
    let z = triangulated.p_left.z;
    let depth_ok = z >= p.depth_m[0] * 0.9 && z <= p.depth_m[1] * 1.1;
    if !depth_ok || triangulated.reprojection_rms_px > p.max_reprojection_px {
        return Err(InitFailure::BadTriangulation);
    }
    let patch_right = Patch::extract(
        right,
        m.px.x.round() as i32,
        m.px.y.round() as i32,
        p.patch_size,
    )
    .ok_or(InitFailure::NoStereoMatch)?;
    Ok(NewLandmark {
        px_left,
        px_right: m.px,
        patch_left,
        patch_right,
        triangulated,
        score: m.score,
    })
}

/// The unique match of `patch_left` (taken at the integer pixel `px_left`) in the right image
/// along the epipolar curve of `px_left` between `p.depth_m` (eq. 4.65-4.70), `p.band_px`
/// around it, refined to sub-pixel.
pub fn epipolar_match(
    rig: &StereoRig,
    right: &GrayImage,
    patch_left: &Patch,
    px_left: Vector2<f64>,
    p: &InitParams,
) -> Result<crate::vision::patch::Match, InitFailure> {
    let half = (p.patch_size / 2) as i32;
    let segment = rig
        .epipolar_search(px_left, p.depth_m[0], p.depth_m[1])
        .map_err(|_| InitFailure::NoStereoMatch)?;
    let (w, h) = (right.width as i32, right.height as i32);
    let mut candidates: Vec<(i32, i32)> = Vec::with_capacity(segment.samples_px.len() * 3);
    for s in &segment.samples_px {
        let (cx, cy) = (s.x.round() as i32, s.y.round() as i32);
        for dy in -p.band_px..=p.band_px {
            let c = (cx, cy + dy);
            let inside = c.0 >= half && c.1 >= half && c.0 < w - half && c.1 < h - half;
            if inside && !candidates.contains(&c) {
                candidates.push(c);
            }
        }
    }
    unique_match(right, patch_left, &candidates, p.max_nssd, p.uniqueness)
}

/// The pixel of `window` with the largest `λ_min` over a `(2·radius + 1)²` window, if above
/// `threshold`: the map is computed on the window's crop only (plus the border it needs).
pub fn best_feature(
    img: &GrayImage,
    window: [u32; 4],
    radius: u32,
    threshold: f32,
) -> Option<(i32, i32)> {
    let [x0, y0, x1, y1] = window;
    let pad = radius + 1;
    let (cx0, cy0) = (x0.checked_sub(pad)?, y0.checked_sub(pad)?);
    let (cx1, cy1) = ((x1 + pad).min(img.width), (y1 + pad).min(img.height));
    if cx1 <= cx0 + 2 * pad || cy1 <= cy0 + 2 * pad {
        return None;
    }
    let (cw, ch) = (cx1 - cx0, cy1 - cy0);
    let mut data = Vec::with_capacity((cw * ch) as usize);
    for y in cy0..cy1 {
        data.extend_from_slice(&img.row(y)[cx0 as usize..cx1 as usize]);
    }
    let crop = GrayImage::from_vec(cw, ch, data)?;
    let map = min_eigenvalue_map(&crop, radius);
    let mut best: Option<(u32, u32, f32)> = None;
    for y in (y0 - cy0)..(y1.min(cy1) - cy0) {
        for x in (x0 - cx0)..(x1.min(cx1) - cx0) {
            let s = map[(y * cw + x) as usize];
            if s > threshold && best.is_none_or(|b| s > b.2) {
                best = Some((x, y, s));
            }
        }
    }
    best.map(|(x, y, _)| ((x + cx0) as i32, (y + cy0) as i32))
}

#[cfg(test)]
pub(crate) mod tests;
