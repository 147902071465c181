//! Patch transforms (thesis §4.8.4, and future work (b): affine warping).
//!
//! At capture a landmark's patch is assumed to lie on the plane `Z = z₀` of the capturing
//! camera (fronto-parallel, Fig. 4.29/4.43), `z₀` the landmark's depth along that camera's
//! optical axis. Each capture pixel `u` then has the 3D point
//! `P(u) = z₀·(x_n(u), 1)`, `x_n = undistort(K₂⁻¹(u − c))` (eq. 4.72-4.73), and the plane
//! induces the map to the current image `m(u) = π(R·P(u) + t)` with
//! `(R, t) = camera_now_from_camera_capture` and `π` the distorting projection (eq. 4.31-4.34).
//!
//! - [`warp_fronto_parallel`] (the thesis method): every source pixel is pushed through `m` and
//!   written to the output cell at its rounded offset from `m(u₀)`, the landmark's own
//!   current pixel (`u₀` its capture pixel, see [`PatchSource::capture_subpixel`]); a cell hit twice keeps the source pixel that
//!   lands nearest its centre; empty cells take the value of the nearest filled cell (the
//!   thesis's progressive search, Fig. 4.30).
//! - [`warp_affine`]: `m` linearised at the centre, `m(u) ≈ m(u₀) + A·(u − u₀)` with
//!   `A = ∂m/∂u = ∂π/∂q · R · z₀[I₂; 0] · (∂x_d/∂x_n)⁻¹ · K₂⁻¹`, and every output cell `d`
//!   sampled bilinearly at `u₀ + A⁻¹·d` in the source window.
//!
//! Beyond the thesis, [`PatchSource::set_plane_normal`] replaces the fronto-parallel plane by
//! any plane `m·P = 1` through the landmark: `P(u) = s·(x_n(u), 1)`, `s = 1/(m·(x_n, 1))`
//! (fronto-parallel is `m = (0, 0, 1/z₀)`), and `∂P/∂x_n = s·[I₂; 0] + (x_n, 1)·(∂s/∂x_n)ᵀ`
//! with `∂s/∂x_n = −s²·(m_x, m_y)` in `A`.
//!
//! The output patch is centred on `m(u₀)`, not on the caller's predicted pixel: a template
//! centred elsewhere would shift the measured position by the difference.

use super::patch::{round_to_i32, Patch, MAX_PATCH_SIZE};
use super::GrayImage;
use crate::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Matrix2, Matrix3, Matrix3x2, Point3, Vector2, Vector3};

/// A warp fails (`None`) if fewer than this fraction of the output cells receive a source
/// pixel (before hole filling), e.g. beyond a ×2 magnification for [`warp_fronto_parallel`].
pub const MIN_FILLED_FRACTION: f64 = 0.25;

/// Capture failures.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WarpError {
    #[error("patch size {size} is not odd in [1, {MAX_PATCH_SIZE}]")]
    InvalidSize { size: u32 },
    #[error("the {window}x{window} source window centred on ({x}, {y}) leaves the image")]
    WindowOutside { window: u32, x: i32, y: i32 },
    #[error("capture depth {depth_m} m is not positive and finite")]
    InvalidDepth { depth_m: f64 },
    #[error("source pixel ({u}, {v}) cannot be undistorted")]
    Undistort { u: f64, v: f64 },
}

/// What one camera saw of a landmark at capture: a `(2·size + 1)²` source window centred on the
/// capture pixel (enough to resample the patch for distance ratios from 5/7 to 7/5 and beyond),
/// the capture depth `z₀` and the undistorted normalised coordinates `x_n` of every window pixel
/// (the thesis's stored 3D position of every patch pixel, `P = z₀·(x_n, 1)`, §4.9.2 step 4).
#[derive(Debug, Clone, PartialEq)]
pub struct PatchSource {
    patch: Patch,
    window_size: u32,
    window: Vec<f32>,
    centre_px: (i32, i32),
    depth_m: f64,
    xn: Vec<Vector2<f64>>,
    /// `u₀` (the window centre, or the sub-pixel landmark within half a pixel of it) and `x_n(u₀)`.
    landmark_px: Vector2<f64>,
    landmark_xn: Vector2<f64>,
    /// The patch plane `m·P = 1`, capture camera frame, 1/metres: `(0, 0, 1/z₀)` (fronto-parallel)
    /// unless [`PatchSource::set_plane_normal`] gave a measured one.
    plane_m: Vector3<f64>,
}

impl PatchSource {
    /// Captures the `patch_size` patch at `(centre_x, centre_y)` of `img`, taken by `cam`, of a
    /// landmark at depth `depth_m` along `cam`'s optical axis. The window needs a margin of
    /// `patch_size` pixels to the image border.
    pub fn capture(
        img: &GrayImage,
        cam: &CameraIntrinsics,
        centre_x: i32,
        centre_y: i32,
        patch_size: u32,
        depth_m: f64,
    ) -> Result<Self, WarpError> {
        if patch_size % 2 == 0 || patch_size > MAX_PATCH_SIZE {
            return Err(WarpError::InvalidSize { size: patch_size });
        }
        if !(depth_m > 0.0 && depth_m.is_finite()) {
            return Err(WarpError::InvalidDepth { depth_m });
        }
        let window_size = 2 * patch_size + 1;
        let half = patch_size as i32;
        let fits = centre_x >= half
            && centre_y >= half
            && i64::from(centre_x) + i64::from(half) < i64::from(img.width)
            && i64::from(centre_y) + i64::from(half) < i64::from(img.height);
        let patch = Patch::extract(img, centre_x, centre_y, patch_size).filter(|_| fits);
        let patch = patch.ok_or(WarpError::WindowOutside {
            window: window_size,
            x: centre_x,
            y: centre_y,
        })?;
        let n = (window_size * window_size) as usize;
        let (mut window, mut xn) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for v in centre_y - half..=centre_y + half {
            for u in centre_x - half..=centre_x + half {
                window.push(f32::from(
                    img.data[v as usize * img.width as usize + u as usize],
                ));
                let px = Vector2::new(f64::from(u), f64::from(v));
                let undistort = WarpError::Undistort { u: px.x, v: px.y };
                xn.push(cam.undistort_pixel(px, 1e-6).ok_or(undistort)?);
            }
        }
        let landmark_xn = xn[n / 2];
        Ok(Self {
            patch,
            window_size,
            window,
            centre_px: (centre_x, centre_y),
            depth_m,
            xn,
            landmark_px: Vector2::new(f64::from(centre_x), f64::from(centre_y)),
            landmark_xn,
            plane_m: Vector3::new(0.0, 0.0, 1.0 / depth_m),
        })
    }

    /// As [`PatchSource::capture`] around the pixel nearest `landmark_px`, but with the warps
    /// centred on the sub-pixel `landmark_px` itself (e.g. a sub-pixel stereo match), so warped
    /// templates put the landmark, not the rounded pixel, at their centre. [`PatchSource::patch`]
    /// stays the patch of the rounded pixel.
    pub fn capture_subpixel(
        img: &GrayImage,
        cam: &CameraIntrinsics,
        landmark_px: Vector2<f64>,
        patch_size: u32,
        depth_m: f64,
    ) -> Result<Self, WarpError> {
        let outside = WarpError::WindowOutside {
            window: 2 * patch_size + 1,
            x: i32::MIN,
            y: i32::MIN,
        };
        if !(landmark_px.x.abs() < 1e9 && landmark_px.y.abs() < 1e9) {
            return Err(outside);
        }
        let (x, y) = (round_to_i32(landmark_px.x), round_to_i32(landmark_px.y));
        let mut src = Self::capture(img, cam, x, y, patch_size, depth_m)?;
        let undistort = WarpError::Undistort {
            u: landmark_px.x,
            v: landmark_px.y,
        };
        src.landmark_xn = cam.undistort_pixel(landmark_px, 1e-6).ok_or(undistort)?;
        src.landmark_px = landmark_px;
        Ok(src)
    }

    /// Replaces the fronto-parallel plane by the plane with normal `normal` (capture camera
    /// frame) through the landmark `P₀ = z₀·(x_n(u₀), 1)`: `m = n / (n·P₀)` (beyond the
    /// thesis: the normal measured by stereo, see `vision::stereo_refine`). Refused (`false`,
    /// plane unchanged) when the plane is seen within ~12° of edge-on, `|n̂·P̂₀| < 0.2`.
    pub fn set_plane_normal(&mut self, normal: &Vector3<f64>) -> bool {
        let p0 = Vector3::new(self.landmark_xn.x, self.landmark_xn.y, 1.0) * self.depth_m;
        let n_dot = normal.dot(&p0);
        if !(n_dot.abs() >= 0.2 * normal.norm() * p0.norm() && n_dot.is_finite()) {
            return false;
        }
        self.plane_m = normal / n_dot;
        true
    }

    /// `P(x_n) = s·(x_n, 1)`, `s = 1 / (m·(x_n, 1))`, on the patch plane; `None` behind the
    /// camera or beyond ten times the landmark's depth.
    fn point_on_plane(&self, xn: Vector2<f64>) -> Option<(Vector3<f64>, f64)> {
        let ray = Vector3::new(xn.x, xn.y, 1.0);
        let s = 1.0 / self.plane_m.dot(&ray);
        (s > 0.0 && s < 10.0 * self.depth_m).then_some((ray * s, s))
    }

    /// The captured (unwarped) patch.
    pub fn patch(&self) -> &Patch {
        &self.patch
    }

    /// The window centre pixel.
    pub fn centre_px(&self) -> (i32, i32) {
        self.centre_px
    }

    /// `u₀`, the landmark's capture pixel, on which the warps centre their output.
    pub fn landmark_px(&self) -> Vector2<f64> {
        self.landmark_px
    }

    /// Capture depth `z₀`, metres along the capturing camera's optical axis.
    pub fn depth_m(&self) -> f64 {
        self.depth_m
    }

    /// Side of the source window, `2·size + 1`.
    pub fn window_size(&self) -> u32 {
        self.window_size
    }

    /// Undistorted normalised coordinates `x_n` of source window pixel `(col, row)`.
    pub fn window_xn(&self, col: u32, row: u32) -> Option<Vector2<f64>> {
        (col < self.window_size && row < self.window_size)
            .then(|| self.xn[(row * self.window_size + col) as usize])
    }

    /// The patch plane `m` (`m·P = 1`, capture camera frame, 1/metres) and `x_n(u₀)`.
    pub fn plane(&self) -> (Vector3<f64>, Vector2<f64>) {
        (self.plane_m, self.landmark_xn)
    }

    /// Grey level of source window pixel `(col, row)` (capture image pixel
    /// `centre_px − window_size/2 + (col, row)`).
    pub fn window_value(&self, col: u32, row: u32) -> Option<f32> {
        (col < self.window_size && row < self.window_size)
            .then(|| self.window[(row * self.window_size + col) as usize])
    }

    /// `P = z₀·(x_n, 1)` of window pixel `(col, row)`, capture camera frame, metres.
    pub fn point_capture_m(&self, col: u32, row: u32) -> Option<Vector3<f64>> {
        if col >= self.window_size || row >= self.window_size {
            return None;
        }
        let xn = self.xn[(row * self.window_size + col) as usize];
        self.point_on_plane(xn).map(|(p, _)| p)
    }
}

/// The plane-induced map `m(u) = π(R·z₀(x_n(u), 1) + t)` of any capture pixel `u` to the
/// current image; `None` if `u` does not undistort or lands behind the current camera.
pub fn map_to_now(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    camera_now_from_camera_capture: &Isometry3<f64>,
    px_capture: Vector2<f64>,
) -> Option<Vector2<f64>> {
    let xn = cam.undistort_pixel(px_capture, 1e-6)?;
    let (p, _) = src.point_on_plane(xn)?;
    cam.project(&(camera_now_from_camera_capture * Point3::from(p)).coords)
}

/// `m(u)` and `A = ∂m/∂u = ∂π/∂q · R · z₀[I₂; 0] · (∂x_d/∂x_n)⁻¹ · K₂⁻¹` (2x2), the affine map of
/// [`warp_affine`] (eq. 4.36-4.41 chained with the inverse of the eq. 4.36 distortion Jacobian).
pub fn d_now_d_capture(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    camera_now_from_camera_capture: &Isometry3<f64>,
    px_capture: Vector2<f64>,
) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let xn = cam.undistort_pixel(px_capture, 1e-6)?;
    let r = camera_now_from_camera_capture.rotation.to_rotation_matrix();
    let t = camera_now_from_camera_capture.translation.vector;
    jacobian_at(src, cam, r.matrix(), &t, xn)
}

/// [`d_now_d_capture`] at the undistorted normalised capture coordinates `xn`.
fn jacobian_at(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    xn: Vector2<f64>,
) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let (p, s) = src.point_on_plane(xn)?;
    let q = r * p + t;
    let (px_now, d_px_d_q) = cam.d_pixel_d_point(&q)?;
    // ∂P/∂x_n = s·[I₂; 0] + (x_n, 1)·(∂s/∂x_n)ᵀ, ∂s/∂x_n = −s²·(m_x, m_y).
    let ds = Vector2::new(src.plane_m.x, src.plane_m.y) * (-s * s);
    let d_p_d_xn = Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0) * s
        + Vector3::new(xn.x, xn.y, 1.0) * ds.transpose();
    let k2_inv = Matrix2::from_diagonal(&Vector2::new(1.0 / cam.fx, 1.0 / cam.fy));
    let d_xn_d_px = cam.distortion.d_distorted_d_normalised(xn).try_inverse()? * k2_inv;
    Some((px_now, d_px_d_q * r * d_p_d_xn * d_xn_d_px))
}

/// The thesis's patch transform (§4.8.4), from the source's plane (fronto-parallel unless
/// [`PatchSource::set_plane_normal`] set another): forward-maps the source pixels (those whose affine
/// image can reach the `size × size` output, plus 2.5 px) and fills holes with the nearest filled
/// cell. Every output value is a copy of a source pixel. `None` if the centre does not project,
/// `A` is singular, or fewer than [`MIN_FILLED_FRACTION`] of the cells are hit.
pub fn warp_fronto_parallel(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    camera_now_from_camera_capture: &Isometry3<f64>,
    size: u32,
) -> Option<Patch> {
    let (r, t) = rotation_translation(camera_now_from_camera_capture);
    let (centre_now, a_inv) = centre_and_inverse(src, cam, &r, &t, size)?;
    let (ws, hw) = (src.window_size as i32, src.window_size as i32 / 2);
    let (s, h) = (size as usize, f64::from(size / 2));
    let reach = |row: usize| {
        let e = (h + 2.0) * (a_inv[(row, 0)].abs() + a_inv[(row, 1)].abs()) + 0.5;
        e.ceil().min(f64::from(hw)) as i32
    };
    let (reach_x, reach_y) = (reach(0), reach(1));
    let mut values = vec![0.0f32; s * s];
    let mut residual = vec![f64::INFINITY; s * s];
    for dy in -reach_y..=reach_y {
        for dx in -reach_x..=reach_x {
            let k = ((dy + hw) * ws + dx + hw) as usize;
            let xn = src.xn[k];
            let Some(u) = src
                .point_on_plane(xn)
                .and_then(|(p, _)| cam.project(&(r * p + t)))
            else {
                continue;
            };
            let d = u - centre_now;
            if !(d.x.abs() < h + 0.5 && d.y.abs() < h + 0.5) {
                continue;
            }
            let (cx, cy) = (f64::from(round_to_i32(d.x)), f64::from(round_to_i32(d.y)));
            let cell = (cy + h) as usize * s + (cx + h) as usize;
            let e = (d.x - cx).powi(2) + (d.y - cy).powi(2);
            if e < residual[cell] {
                residual[cell] = e;
                values[cell] = src.window[k];
            }
        }
    }
    let filled: Vec<bool> = residual.iter().map(|r| r.is_finite()).collect();
    finish(size, values, &filled)
}

/// The affine patch transform: output cell at offset `d` from `m(u₀)` takes the bilinear sample
/// of the source window at `u₀ + A⁻¹·d`; cells whose sample leaves the window are filled as in
/// [`warp_fronto_parallel`]. `None` if the centre does not project, `A` is singular, or fewer
/// than [`MIN_FILLED_FRACTION`] of the cells sample inside the window.
pub fn warp_affine(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    camera_now_from_camera_capture: &Isometry3<f64>,
    size: u32,
) -> Option<Patch> {
    let (r, t) = rotation_translation(camera_now_from_camera_capture);
    let (_, a_inv) = centre_and_inverse(src, cam, &r, &t, size)?;
    let (s, h) = (size as usize, (size / 2) as i32);
    let (hw, (cx, cy)) = (f64::from(src.window_size / 2), src.centre_px);
    let centre =
        src.landmark_px - Vector2::new(f64::from(cx), f64::from(cy)) + Vector2::new(hw, hw);
    let mut values = vec![0.0f32; s * s];
    let mut filled = vec![false; s * s];
    for row in 0..s {
        for col in 0..s {
            let d = Vector2::new(f64::from(col as i32 - h), f64::from(row as i32 - h));
            let at = a_inv * d + centre;
            if let Some(v) = sample_window(src, at.x, at.y) {
                values[row * s + col] = v;
                filled[row * s + col] = true;
            }
        }
    }
    finish(size, values, &filled)
}

/// `(R, t)` of an isometry as a matrix and a vector.
fn rotation_translation(iso: &Isometry3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (
        *iso.rotation.to_rotation_matrix().matrix(),
        iso.translation.vector,
    )
}

/// `m(u₀)` and `A⁻¹` at the capture centre, if `size` is valid and `A` invertible.
fn centre_and_inverse(
    src: &PatchSource,
    cam: &CameraIntrinsics,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    size: u32,
) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    if size % 2 == 0 || size > MAX_PATCH_SIZE {
        return None;
    }
    let (centre_now, a) = jacobian_at(src, cam, r, t, src.landmark_xn)?;
    let a_inv = a.try_inverse()?;
    a_inv
        .iter()
        .all(|v| v.is_finite())
        .then_some((centre_now, a_inv))
}

/// Bilinear sample of the source window at window coordinates `(x, y)`; `None` outside.
fn sample_window(src: &PatchSource, x: f64, y: f64) -> Option<f32> {
    let last = f64::from(src.window_size - 1);
    if !(x >= 0.0 && y >= 0.0 && x <= last && y <= last) {
        return None;
    }
    let ws = src.window_size as usize;
    let (x0, y0) = (x as usize, y as usize); // x, y ≥ 0: truncation is floor
    let (x1, y1) = ((x0 + 1).min(ws - 1), (y0 + 1).min(ws - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let p = |x: usize, y: usize| f64::from(src.window[y * ws + x]);
    let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
    let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
    Some((top * (1.0 - fy) + bottom * fy) as f32)
}

/// Checks the filled fraction, fills holes, builds the patch.
fn finish(size: u32, mut values: Vec<f32>, filled: &[bool]) -> Option<Patch> {
    let hits = filled.iter().filter(|&&f| f).count();
    if (hits as f64) < MIN_FILLED_FRACTION * filled.len() as f64 {
        return None;
    }
    fill_nearest(&mut values, size as usize, filled);
    Patch::from_pixels(size, values).ok()
}

/// Every unfilled cell takes the value of the nearest filled cell (Euclidean, in cells; ties go to
/// the first found), searched ring by ring outwards (thesis Fig. 4.30) until no nearer cell can
/// exist (a cell on Chebyshev ring `r` is at least `r` away).
pub(crate) fn fill_nearest(values: &mut [f32], size: usize, filled: &[bool]) {
    let n = size as i64;
    for cell in 0..size * size {
        if filled[cell] {
            continue;
        }
        let (x, y) = ((cell % size) as i64, (cell / size) as i64);
        let mut best: Option<(i64, usize)> = None;
        for r in 1..n {
            if best.is_some_and(|(d2, _)| r * r > d2) {
                break;
            }
            for dy in -r..=r {
                let step = if dy.abs() == r { 1 } else { 2 * r };
                for dx in (-r..=r).step_by(step as usize) {
                    let (u, v) = (x + dx, y + dy);
                    if u < 0 || v < 0 || u >= n || v >= n {
                        continue;
                    }
                    let k = (v * n + u) as usize;
                    let d2 = dx * dx + dy * dy;
                    if filled[k] && best.is_none_or(|(b, _)| d2 < b) {
                        best = Some((d2, k));
                    }
                }
            }
        }
        if let Some((_, k)) = best {
            values[cell] = values[k];
        }
    }
}

#[cfg(test)]
mod tests;
