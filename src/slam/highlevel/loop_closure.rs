//! Loop detection between SIFT fingerprints (thesis §5.5): the search region from the global
//! uncertainty, the line length/slope RANSAC score of the descriptor matches, and (beyond the
//! thesis) the geometric check that fits the planar relative pose to the matched keypoints'
//! stereo 3D points, which becomes the loop edge with its covariance.

use crate::rng::SplitMix64;
use nalgebra::{Matrix2, Matrix3, SMatrix, Vector2, Vector3};
use serde::Deserialize;

/// Loop detection parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    /// Candidates lie inside this Mahalanobis radius of the global uncertainty (thesis: 3σ).
    pub search_sigma: f64,
    /// ... or within this many metres (the region never shrinks below it).
    pub min_search_radius_m: f64,
    /// ... or within this fraction of the path travelled between the two fingerprints
    /// (beyond the thesis): the low level's covariance is over-confident (its heading
    /// especially), and on `city-loop` the 3σ region alone missed every revisit of the second
    /// lap; 8 % is twice the vision-only drift measured there. The path counted is the
    /// shorter of the path between the two and the two fingerprints' paths from their nearest
    /// anchored nodes (fused fixes, map constraints): an anchored graph has not drifted. On a
    /// 2.9 km `bus-line` lap the whole path's 8 % (230 m) let a look-alike facade 180-210 m
    /// down the same street close a false loop, with GPS and without.
    pub drift_radius_fraction: f64,
    /// Fingerprints taken in the last this many metres of travel are not candidates.
    pub exclude_recent_m: f64,
    /// Below this path between the two fingerprints, only the drift radius
    /// (`max(min_search_radius_m, drift_radius_fraction·s)`) bounds the region, not the 3σ
    /// of the global uncertainty: that is the absolute uncertainty from node 0, most of it
    /// common to both, while the chain between them is known to the drift. On `bus-line`
    /// without GPS a look-alike facade 80 m back along the chain closed a false loop inside
    /// the 3σ region of a node 1.3 km from the start.
    pub chain_trust_m: f64,
    /// An accepted loop's `c_from_q` agrees with the graph's within this plus the drift
    /// radius (`drift_radius_fraction` of the path from the anchors), or 3σ of the global
    /// uncertainty where the 3σ region applies, metres.
    pub consistency_floor_m: f64,
    /// Lowe's ratio test of the descriptor matches.
    pub match_ratio: f32,
    /// Score weights and saturation (thesis: `m1 = 2/3, m2 = 1/3, m3 = 40`).
    pub m1: f64,
    pub m2: f64,
    pub m3: f64,
    /// Go on to the geometric check when the score `P` reaches this. On `city-loop` true
    /// revisits had 23-26 matches, all on the line (`P = 2/3·23/40 + 1/3 = 0.72`), while any
    /// 40 matches reach `2/3` whatever their lines: the score alone cannot separate them, so
    /// it only orders the work and the geometric check (which needs `min_pose_inliers`
    /// consistent 3D pairs) refuses a false loop.
    pub min_score: f64,
    /// Line RANSAC: inlier tolerance on the length (pixels at 320 px width) and the slope
    /// (degrees), and iterations.
    pub line_length_tol_px: f64,
    pub line_slope_tol_deg: f64,
    pub ransac_iterations: usize,
    /// Geometric check: stereo pixel noise of the keypoints, pixels; inliers within the 99 %
    /// χ²₂ gate (9.21); at least this many inliers, and this fraction of the line inliers.
    /// 8 inliers: with 12 two of `bus-line`'s 16 morning-to-noon revisits (19 matches each)
    /// failed; with 8 all 16 pass on `bus-line` and `city-loop` and none is false.
    pub keypoint_sigma_px: f64,
    pub min_pose_inliers: usize,
    pub min_pose_inlier_fraction: f64,
    /// A pair's heights above/below the camera must agree within this, metres (both visits
    /// are on the same road: the camera's height and pitch repeat), besides `3σ` of their
    /// stereo noise.
    pub height_tol_m: f64,
    /// Pairs with a point deeper than this are left out, metres: at 320x240 a stereo depth
    /// beyond ~25 m is uncertain by metres and its covariance at the measured point is too
    /// far from the one at the truth to weigh it.
    pub max_depth_m: f64,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            search_sigma: 3.0,
            min_search_radius_m: 15.0,
            drift_radius_fraction: 0.08,
            exclude_recent_m: 60.0,
            chain_trust_m: 300.0,
            consistency_floor_m: 3.0,
            match_ratio: 0.8,
            m1: 2.0 / 3.0,
            m2: 1.0 / 3.0,
            m3: 40.0,
            min_score: 0.5,
            line_length_tol_px: 25.0,
            line_slope_tol_deg: 6.0,
            ransac_iterations: 200,
            keypoint_sigma_px: 1.0,
            min_pose_inliers: 8,
            min_pose_inlier_fraction: 0.3,
            height_tol_m: 0.3,
            max_depth_m: 25.0,
        }
    }
}

/// `(xy − c)ᵀ·Σ⁻¹·(xy − c) ≤ k²` (thesis §5.5), or `|xy − c| ≤ max(r_min, f·s)` with `s` the
/// path travelled between them: whether a fingerprint at `xy` is a loop candidate of the
/// current position `c` with planar covariance `Σ`.
pub fn in_search_region(
    c: &Vector2<f64>,
    cov_xy: &Matrix2<f64>,
    xy: &Vector2<f64>,
    path_between_m: f64,
    cfg: &LoopConfig,
) -> bool {
    let d = xy - c;
    let radius = cfg
        .min_search_radius_m
        .max(cfg.drift_radius_fraction * path_between_m);
    if d.norm() <= radius {
        return true;
    }
    cov_xy
        .try_inverse()
        .is_some_and(|inv| (d.transpose() * inv * d)[0] <= cfg.search_sigma.powi(2))
}

/// The line RANSAC's result.
#[derive(Debug, Clone, PartialEq)]
pub struct LineScore {
    /// `P = m1·min(1, n/m3) + m2·(n_inliers/n)` (thesis §5.5).
    pub score: f64,
    /// Indices of the matches consistent with the best (length, slope) model.
    pub inliers: Vec<usize>,
}

/// With the two images side by side (`b` shifted right by `width_px`), each match
/// `(a_i, b_i)` is a line of length `L_i` and slope `S_i`; RANSAC finds the (mean length, mean
/// slope) model with the most matches within the tolerances (scaled by `width_px / 320`).
pub fn line_score(
    matches: &[(Vector2<f64>, Vector2<f64>)],
    width_px: f64,
    cfg: &LoopConfig,
    rng: &mut SplitMix64,
) -> LineScore {
    let n = matches.len();
    if n == 0 {
        return LineScore {
            score: 0.0,
            inliers: Vec::new(),
        };
    }
    let lines: Vec<(f64, f64)> = matches
        .iter()
        .map(|(a, b)| {
            let (dx, dy) = (b.x + width_px - a.x, b.y - a.y);
            (dx.hypot(dy), dy.atan2(dx))
        })
        .collect();
    let tol_l = cfg.line_length_tol_px * width_px / 320.0;
    let tol_s = cfg.line_slope_tol_deg.to_radians();
    let inliers_of = |(l, s): (f64, f64)| -> Vec<usize> {
        (0..n)
            .filter(|&i| (lines[i].0 - l).abs() <= tol_l && (lines[i].1 - s).abs() <= tol_s)
            .collect()
    };
    let mean = |idx: &[usize]| {
        let k = idx.len().max(1) as f64;
        let (l, s) = idx
            .iter()
            .fold((0.0, 0.0), |(l, s), &i| (l + lines[i].0, s + lines[i].1));
        (l / k, s / k)
    };
    let mut best: Vec<usize> = Vec::new();
    for _ in 0..cfg.ransac_iterations.min(n * n) {
        let i = ((rng.uniform() * n as f64) as usize).min(n - 1);
        let j = ((rng.uniform() * n as f64) as usize).min(n - 1);
        let inl = inliers_of(mean(&[i, j]));
        if inl.len() > best.len() {
            best = inl;
        }
    }
    // One refit on the inliers' mean.
    let refit = inliers_of(mean(&best));
    if refit.len() >= best.len() {
        best = refit;
    }
    let score = cfg.m1 * (n as f64 / cfg.m3).min(1.0) + cfg.m2 * best.len() as f64 / n as f64;
    LineScore {
        score,
        inliers: best,
    }
}

/// A planar relative pose fitted to 3D point pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarFit {
    /// `(x, z, ψ)` of `c_from_q`: `p_c = t + R(ψ)·p_q` on the `(x, z)` plane.
    pub c_from_q: Vector3<f64>,
    /// Its covariance `s²·(Σ Jᵀ·W·J)⁻¹`, `s² ≥ 1` the variance factor (m², m·rad, rad²).
    pub covariance: Matrix3<f64>,
    pub inliers: Vec<usize>,
}

/// Planar covariance of a stereo point `p` (vehicle frame): `σ_lat = z·σ/f` across the ray,
/// `σ_z = z²·σ/(f·b)` along the depth (eq. 4.96-4.108 to first order), rotated to the ray.
pub fn stereo_point_covariance_xz(
    p: &Vector3<f64>,
    f_px: f64,
    baseline_m: f64,
    sigma_px: f64,
) -> Matrix2<f64> {
    let z = p.z.max(0.1);
    let (s_lat, s_z) = (z * sigma_px / f_px, z * z * sigma_px / (f_px * baseline_m));
    let dir = Vector2::new(p.x, p.z).normalize();
    let perp = Vector2::new(-dir.y, dir.x);
    dir * dir.transpose() * s_z * s_z + perp * perp.transpose() * s_lat * s_lat
}

fn rot(psi: f64) -> Matrix2<f64> {
    let (s, c) = psi.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// `r = b − (t + R(ψ)·a)` and `∂r/∂(t_x, t_z, ψ)`.
pub fn planar_residual(
    pose: &Vector3<f64>,
    a: &Vector2<f64>,
    b: &Vector2<f64>,
) -> (Vector2<f64>, SMatrix<f64, 2, 3>) {
    let (s, c) = pose.z.sin_cos();
    let r = b - (Vector2::new(pose.x, pose.y) + rot(pose.z) * a);
    let d_rot = Matrix2::new(-s, -c, c, -s) * a;
    let j = SMatrix::<f64, 2, 3>::new(-1.0, 0.0, -d_rot.x, 0.0, -1.0, -d_rot.y);
    (r, j)
}

/// The pose of two pairs: `ψ` from the directions `a2 − a1`, `b2 − b1`, `t` from the midpoints.
fn pose_of_two(a: [&Vector2<f64>; 2], b: [&Vector2<f64>; 2]) -> Option<Vector3<f64>> {
    let (da, db) = (a[1] - a[0], b[1] - b[0]);
    if da.norm() < 0.5 || db.norm() < 0.5 {
        return None;
    }
    let psi = db.y.atan2(db.x) - da.y.atan2(da.x);
    let t = (b[0] + b[1]) * 0.5 - rot(psi) * ((a[0] + a[1]) * 0.5);
    Some(Vector3::new(t.x, t.y, psi))
}

/// Fits `c_from_q` to pairs `(p_c, p_q)` of stereo points (vehicle frames of the two
/// fingerprints), pairs whose heights disagree dropped first: 2-point RANSAC with the 99 % χ²₂ gate on `r` under
/// `W = (Σ_c + R·Σ_q·Rᵀ)⁻¹`, then Gauss-Newton on the inliers. `None` when too few inliers.
pub fn fit_planar_pose(
    pairs: &[(Vector3<f64>, Vector3<f64>)],
    f_px: f64,
    baseline_m: f64,
    cfg: &LoopConfig,
    rng: &mut SplitMix64,
) -> Option<PlanarFit> {
    let xz = |p: &Vector3<f64>| Vector2::new(p.x, p.z);
    let sigma_y = |p: &Vector3<f64>| p.z.max(0.1) * cfg.keypoint_sigma_px / f_px;
    // (index into `pairs`, a = q's (x, z), b = c's, Σ_a, Σ_b).
    // (index into `pairs`, a = q's (x, z), b = c's).
    let pts: Vec<(usize, Vector2<f64>, Vector2<f64>)> = pairs
        .iter()
        .enumerate()
        .filter(|(_, (c, q))| {
            let tol = cfg.height_tol_m + 3.0 * sigma_y(c).hypot(sigma_y(q));
            (c.y - q.y).abs() <= tol && c.z.max(q.z) <= cfg.max_depth_m
        })
        .map(|(k, (c, q))| (k, xz(q), xz(c)))
        .collect();
    let n = pts.len();
    if n < cfg.min_pose_inliers.max(2) {
        return None;
    }
    // W = (Σ_c + R·Σ_q·Rᵀ)⁻¹ with both stereo covariances at the fitted point (midway between
    // b and t + R·a): at the measured points a point that came out too near would weigh too
    // much.
    let weight = |pose: &Vector3<f64>, i: usize| -> Option<Matrix2<f64>> {
        let (_, a, b) = &pts[i];
        let (t, rr) = (Vector2::new(pose.x, pose.y), rot(pose.z));
        let fitted_c = (b + t + rr * a) * 0.5;
        let fitted_q = rr.transpose() * (fitted_c - t);
        let cov = |p: Vector2<f64>| {
            let p3 = Vector3::new(p.x, 0.0, p.y);
            stereo_point_covariance_xz(&p3, f_px, baseline_m, cfg.keypoint_sigma_px)
        };
        (cov(fitted_c) + rr * cov(fitted_q) * rr.transpose()).try_inverse()
    };
    let chi2 = |pose: &Vector3<f64>, i: usize| {
        let (_, a, b) = &pts[i];
        let (r, _) = planar_residual(pose, a, b);
        let w = weight(pose, i)?;
        Some((r.transpose() * w * r)[0])
    };
    let inliers_of = |pose: &Vector3<f64>| -> Vec<usize> {
        (0..n)
            .filter(|&i| chi2(pose, i).is_some_and(|c| c <= 9.21))
            .collect()
    };
    let mut best: Vec<usize> = Vec::new();
    let mut pose = Vector3::zeros();
    for _ in 0..cfg.ransac_iterations {
        let i = ((rng.uniform() * n as f64) as usize).min(n - 1);
        let j = ((rng.uniform() * n as f64) as usize).min(n - 1);
        if i == j {
            continue;
        }
        let Some(candidate) = pose_of_two([&pts[i].1, &pts[j].1], [&pts[i].2, &pts[j].2]) else {
            continue;
        };
        let inl = inliers_of(&candidate);
        if inl.len() > best.len() {
            best = inl;
            pose = candidate;
        }
    }
    if best.len() < 2 {
        return None;
    }
    let mut info = Matrix3::zeros();
    for _ in 0..3 {
        for _ in 0..5 {
            let (mut h, mut g) = (Matrix3::zeros(), Vector3::zeros());
            for &i in &best {
                let (_, a, b) = &pts[i];
                let (r, j) = planar_residual(&pose, a, b);
                let Some(w) = weight(&pose, i) else {
                    continue;
                };
                h += j.transpose() * w * j;
                g += j.transpose() * w * r;
            }
            let step = h.cholesky()?.solve(&(-g));
            pose += step;
            info = h;
            if step.norm() < 1e-9 {
                break;
            }
        }
        let again = inliers_of(&pose);
        if again == best {
            break;
        }
        if again.len() < 2 {
            return None;
        }
        best = again;
    }
    let enough = best.len() >= cfg.min_pose_inliers
        && best.len() as f64 >= cfg.min_pose_inlier_fraction * pairs.len() as f64;
    pose.z = super::fingerprint::wrap_pi(pose.z);
    // The a-posteriori variance factor `s² = Σ rᵀ·W·r / (2m − 3)` scales the covariance up
    // when the residuals say the pixel noise was larger than assumed (never down).
    let dof = (2 * best.len()).saturating_sub(3).max(1) as f64;
    let s2 = best.iter().filter_map(|&i| chi2(&pose, i)).sum::<f64>() / dof;
    Some(PlanarFit {
        c_from_q: pose,
        covariance: info.try_inverse()? * s2.max(1.0),
        inliers: best.iter().map(|&i| pts[i].0).collect(),
    })
    .filter(|_| enough)
}

#[cfg(test)]
mod tests;
