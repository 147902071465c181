//! Per-pixel camera rays, precomputed once per camera through the Brown-Conrady model
//! (undistortion, eq. 4.72-4.73), with each pixel's angular footprint, vignetting gain and
//! 16 × 16-pixel tile cones for culling moving boxes.

use crate::camera::CameraIntrinsics;
use nalgebra::{Vector2, Vector3};

/// Rotated-grid supersampling offsets (pixels) for 4 samples per pixel: the four samples sit
/// on distinct rows and columns at ±1/8, ±3/8, so near-vertical and near-horizontal edges get
/// four coverage levels.
pub const RGSS_OFFSETS: [[f64; 2]; 4] = [
    [0.125, -0.375],
    [0.375, 0.125],
    [-0.125, 0.375],
    [-0.375, -0.125],
];

/// Side of the culling tiles, pixels.
pub const TILE_PX: u32 = 16;

/// Undistortion tolerance for the precomputed rays, pixels.
const RAY_TOL_PX: f64 = 1e-3;

/// A cone containing every sample ray of one tile (camera frame).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TileCone {
    pub(crate) axis: [f32; 3],
    /// Half-angle, radians.
    pub(crate) half: f32,
}

/// The precomputed rays of one camera.
#[derive(Debug, Clone)]
pub(crate) struct CameraRays {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) spp: usize,
    /// Unit directions in the camera frame, `(y·width + x)·spp + s`; zero where undistortion
    /// failed (rendered black).
    pub(crate) dirs: Vec<[f32; 3]>,
    /// Unit ray through each pixel centre (zero where undistortion failed).
    pub(crate) centres: Vec<[f32; 3]>,
    /// Angular size of one sample, radians: `√(Δθ_x·Δθ_y / spp)` between neighbouring
    /// pixel-centre rays.
    pub(crate) footprint: Vec<f32>,
    /// Vignetting × `1/spp` per pixel.
    pub(crate) gain: Vec<f32>,
    /// With 4 samples: each pixel's packet centre (unit mean of its valid samples) and the
    /// largest angle from it to a sample, radians (plus 10 µrad for f32 rotation rounding).
    pub(crate) packet_centre: Vec<[f32; 3]>,
    pub(crate) packet_theta: Vec<f32>,
    pub(crate) tiles_x: u32,
    pub(crate) tiles: Vec<TileCone>,
}

fn ray(cam: &CameraIntrinsics, u: f64, v: f64) -> [f32; 3] {
    match cam.undistort_pixel(Vector2::new(u, v), RAY_TOL_PX) {
        Some(xn) => {
            let d = Vector3::new(xn.x, xn.y, 1.0).normalize();
            [d.x as f32, d.y as f32, d.z as f32]
        }
        None => [0.0; 3],
    }
}

fn angle(a: [f32; 3], b: [f32; 3]) -> f32 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    dot.clamp(-1.0, 1.0).acos()
}

impl CameraRays {
    /// Rays of `cam` with `spp` samples per pixel (1: the centre; 4: [`RGSS_OFFSETS`]).
    /// Vignetting, when on, is `cos θ` of the centre ray's angle to the optical axis: a mild
    /// falloff (≈ −0.8 stop in the 100°-FOV corners) typical of retrofocus wide-angle lenses,
    /// rather than the thin-lens `cos⁴ θ` law, which would darken those corners by 3.4 stops.
    pub(crate) fn new(cam: &CameraIntrinsics, spp: usize, vignetting: bool) -> Self {
        let (w, h) = (cam.width, cam.height);
        let n = w as usize * h as usize;
        let offsets: &[[f64; 2]] = if spp == 4 {
            &RGSS_OFFSETS
        } else {
            &[[0.0, 0.0]]
        };
        let mut centres = Vec::with_capacity(n);
        for y in 0..h {
            for x in 0..w {
                centres.push(ray(cam, f64::from(x), f64::from(y)));
            }
        }
        let mut dirs = Vec::with_capacity(n * offsets.len());
        for y in 0..h {
            for x in 0..w {
                for o in offsets {
                    if offsets.len() == 1 {
                        dirs.push(centres[(y * w + x) as usize]);
                    } else {
                        dirs.push(ray(cam, f64::from(x) + o[0], f64::from(y) + o[1]));
                    }
                }
            }
        }
        let mut footprint = Vec::with_capacity(n);
        let mut gain = Vec::with_capacity(n);
        let at = |x: u32, y: u32| centres[(y * w + x) as usize];
        for y in 0..h {
            for x in 0..w {
                let c = at(x, y);
                let nx = if x + 1 < w {
                    at(x + 1, y)
                } else {
                    at(x.saturating_sub(1), y)
                };
                let ny = if y + 1 < h {
                    at(x, y + 1)
                } else {
                    at(x, y.saturating_sub(1))
                };
                let (ax, ay) = (angle(c, nx), angle(c, ny));
                let fallback = 1.0 / cam.fx.abs().max(1.0) as f32;
                let fp = (ax.max(1e-6) * ay.max(1e-6) / offsets.len() as f32).sqrt();
                footprint.push(if fp.is_finite() && fp > 0.0 {
                    fp
                } else {
                    fallback
                });
                let v = if vignetting { c[2].max(0.0) } else { 1.0 };
                gain.push(v / offsets.len() as f32);
            }
        }
        let (mut packet_centre, mut packet_theta) = (Vec::new(), Vec::new());
        if offsets.len() == 4 {
            for samples in dirs.chunks_exact(4) {
                let mut sum = [0.0f32; 3];
                for d in samples {
                    (0..3).for_each(|i| sum[i] += d[i]);
                }
                let norm = (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]).sqrt();
                let centre = if norm > 0.0 {
                    sum.map(|v| v / norm)
                } else {
                    [0.0, 0.0, 1.0]
                };
                let theta = samples
                    .iter()
                    .filter(|d| **d != [0.0; 3])
                    .map(|d| angle(centre, *d))
                    .fold(0.0f32, f32::max);
                packet_centre.push(centre);
                packet_theta.push(theta + 1e-5);
            }
        }
        let tiles_x = w.div_ceil(TILE_PX);
        let tiles_y = h.div_ceil(TILE_PX);
        let mut tiles = Vec::with_capacity((tiles_x * tiles_y) as usize);
        for ty in 0..tiles_y {
            for tx in 0..tiles_x {
                tiles.push(tile_cone(&dirs, w, h, offsets.len(), tx, ty));
            }
        }
        Self {
            width: w,
            height: h,
            spp: offsets.len(),
            dirs,
            centres,
            footprint,
            gain,
            packet_centre,
            packet_theta,
            tiles_x,
            tiles,
        }
    }

    /// Tile index of pixel `(x, y)`.
    #[inline]
    pub(crate) fn tile_of(&self, x: u32, y: u32) -> usize {
        ((y / TILE_PX) * self.tiles_x + x / TILE_PX) as usize
    }
}

fn tile_cone(dirs: &[[f32; 3]], w: u32, h: u32, spp: usize, tx: u32, ty: u32) -> TileCone {
    let (x0, y0) = (tx * TILE_PX, ty * TILE_PX);
    let (x1, y1) = ((x0 + TILE_PX).min(w), (y0 + TILE_PX).min(h));
    let samples = || {
        (y0..y1).flat_map(move |y| {
            (x0..x1).flat_map(move |x| (0..spp).map(move |s| dirs[(y * w + x) as usize * spp + s]))
        })
    };
    let mut sum = [0.0f64; 3];
    for d in samples() {
        (0..3).for_each(|i| sum[i] += f64::from(d[i]));
    }
    let norm = (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2])
        .sqrt()
        .max(1e-12);
    let axis = [
        (sum[0] / norm) as f32,
        (sum[1] / norm) as f32,
        (sum[2] / norm) as f32,
    ];
    let mut max_angle = 0.0f32;
    for d in samples() {
        if d != [0.0; 3] {
            max_angle = max_angle.max(angle(axis, d));
        }
    }
    // A little slack for f32 rounding.
    let half = (max_angle + 1e-3).min(std::f32::consts::PI);
    TileCone { axis, half }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    fn cam() -> CameraIntrinsics {
        CameraIntrinsics {
            width: 64,
            height: 48,
            fx: 36.0,
            fy: 36.0,
            cx: 31.5,
            cy: 23.5,
            distortion: Distortion::THESIS,
        }
    }

    #[test]
    fn sample_rays_project_back_onto_their_sample_positions() {
        let c = cam();
        let rays = CameraRays::new(&c, 4, true);
        for (y, x) in [(0u32, 0u32), (23, 31), (47, 63), (10, 50)] {
            for (s, o) in RGSS_OFFSETS.iter().enumerate() {
                let d = rays.dirs[(y * c.width + x) as usize * 4 + s];
                let p = Vector3::new(f64::from(d[0]), f64::from(d[1]), f64::from(d[2]));
                let px = c.project(&p).expect("in front");
                let (eu, ev) = (px.x - (f64::from(x) + o[0]), px.y - (f64::from(y) + o[1]));
                assert!(
                    eu.abs() < 2e-3 && ev.abs() < 2e-3,
                    "pixel ({x},{y}) sample {s}: error ({eu}, {ev})"
                );
            }
        }
        assert!(rays.gain[(23 * 64 + 31) as usize] > 0.249);
        assert!(rays.gain[0] < 0.16, "corner vignetting {}", rays.gain[0]);
    }

    #[test]
    fn tile_cones_contain_their_rays() {
        let rays = CameraRays::new(&cam(), 4, false);
        for y in 0..48 {
            for x in 0..64 {
                let t = rays.tiles[rays.tile_of(x, y)];
                for s in 0..4 {
                    let d = rays.dirs[(y * 64 + x) as usize * 4 + s];
                    let dot = t.axis[0] * d[0] + t.axis[1] * d[1] + t.axis[2] * d[2];
                    assert!(
                        dot >= t.half.cos() - 1e-6,
                        "({x},{y}) outside its tile cone"
                    );
                }
            }
        }
        // Footprint ≈ 1/(2f) at the centre with 4 samples.
        let fp = rays.footprint[(23 * 64 + 31) as usize];
        assert!((fp - 1.0 / 72.0).abs() < 1e-3, "centre footprint {fp}");
    }
}
