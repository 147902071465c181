use super::*;
use crate::camera::testutil::thesis_rig;
use nalgebra::Vector3;

/// Left and right images of a plane `Z = depth` (left frame) carrying `texture(x, y)` (metres
/// on the plane), 3×3 samples per pixel.
pub(crate) fn plane_pair(
    rig: &StereoRig,
    depth_m: f64,
    texture: impl Fn(f64, f64) -> f64,
) -> (GrayImage, GrayImage) {
    let render = |right: bool| {
        let cam = if right { &rig.right } else { &rig.left };
        let mut img = GrayImage::new(cam.width, cam.height, 0);
        for v in 0..cam.height {
            for u in 0..cam.width {
                let mut sum = 0.0;
                for (dx, dy) in (0..9).map(|k| {
                    (
                        (k % 3) as f64 / 3.0 - 1.0 / 3.0,
                        (k / 3) as f64 / 3.0 - 1.0 / 3.0,
                    )
                }) {
                    let Some(ray) = cam.ray(Vector2::new(f64::from(u) + dx, f64::from(v) + dy))
                    else {
                        continue;
                    };
                    // Ray in the left frame: the right camera sits at -Rᵀ·T.
                    let (origin, dir) = if right {
                        let rt = rig.right_from_left_r.transpose();
                        (-(rt * rig.right_from_left_t), rt * ray)
                    } else {
                        (Vector3::zeros(), ray)
                    };
                    let s = (depth_m - origin.z) / dir.z;
                    let p = origin + dir * s;
                    sum += texture(p.x, p.y);
                }
                img.set(u, v, (sum / 9.0).clamp(0.0, 255.0) as u8);
            }
        }
        img
    };
    (render(false), render(true))
}

pub(crate) fn params() -> InitParams {
    InitParams {
        patch_size: 11,
        min_eigenvalue_sum: 40.0 * 121.0,
        depth_m: [3.0, 60.0],
        band_px: 1,
        max_nssd: 0.5,
        max_reprojection_px: 1.0,
        uniqueness: 0.6,
        stereo_refine: false,
        camera_height_m: 1.4,
        ground_band_m: 0.3,
    }
}

/// Blobs at irregular places: every window holds a distinctive feature.
pub(crate) fn blobs(x: f64, y: f64) -> f64 {
    let mut v = 110.0;
    for k in 0..40 {
        let (cx, cy) = ((k as f64 * 2.39).sin() * 6.0, (k as f64 * 1.71).cos() * 4.0);
        let r2 = (x - cx).powi(2) + (y - cy).powi(2);
        v += 120.0 * (-r2 / 0.08).exp() * if k % 2 == 0 { 1.0 } else { -0.8 };
    }
    v
}

/// With and without the slant refinement and the stereo plane fit (a fronto-parallel plane:
/// they must not disturb it).
#[test]
fn a_feature_on_a_plane_triangulates_to_its_depth() {
    let rig = thesis_rig(320, 240);
    let xn_left = crate::camera::undistort_map::UndistortMap::new(&rig.left);
    let depth = 8.0;
    let (left, right) = plane_pair(&rig, depth, blobs);
    for (stereo_refine, stereo_plane) in [(false, false), (true, false), (false, true)] {
        let p = InitParams {
            stereo_refine,
            ..params()
        };
        let xn = stereo_plane.then_some(&xn_left);
        let case = format!("refine {stereo_refine}, plane {stereo_plane}");
        let mut found = 0;
        for (x0, y0) in [(40, 30), (140, 60), (200, 110), (60, 120)] {
            let window = [x0, y0, x0 + 50, y0 + 100];
            if let Ok(n) = find_new_landmark(&rig, &left, &right, window, &p, xn) {
                found += 1;
                // One pixel of disparity is z²/(f·b) of depth; the match is far better than that.
                let one_px = depth * depth / (rig.left.fx * rig.baseline_m());
                assert!(
                    (n.triangulated.p_left.z - depth).abs() < 0.25 * one_px,
                    "{case}: z = {} (one pixel = {one_px} m)",
                    n.triangulated.p_left.z
                );
                assert!(n.score < 0.2, "a clean stereo match: {}", n.score);
            }
        }
        assert!(found >= 3, "{case}: features in {found} of 4 windows");
    }
}

#[test]
fn repeated_texture_is_refused_as_ambiguous() {
    let rig = thesis_rig(320, 240);
    // Vertical stripes every 0.25 m: about 5 px apart at 8 m, inside the epipolar segment.
    let stripes = |x: f64, y: f64| {
        128.0 + 100.0 * (x * std::f64::consts::TAU / 0.25).sin() + 20.0 * (y * 9.0).sin()
    };
    let (left, right) = plane_pair(&rig, 8.0, stripes);
    let r = find_new_landmark(&rig, &left, &right, [130, 70, 180, 170], &params(), None);
    assert!(
        matches!(r, Err(InitFailure::Ambiguous) | Err(InitFailure::NoFeature)),
        "{:?}",
        r.map(|n| n.triangulated.p_left)
    );
}

#[test]
fn a_flat_image_has_no_feature() {
    let rig = thesis_rig(320, 240);
    let flat = GrayImage::new(320, 240, 90);
    let r = find_new_landmark(&rig, &flat, &flat, [100, 50, 150, 150], &params(), None);
    assert_eq!(r.err(), Some(InitFailure::NoFeature));
}
