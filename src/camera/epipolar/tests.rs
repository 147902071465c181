use super::*;
use crate::camera::testutil::{skewed_rig, thesis_rig};
use nalgebra::{Vector2, Vector3};

fn grid_points(rig: &StereoRig) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for u in (0..rig.left.width).step_by(20) {
        for v in (0..rig.left.height).step_by(20) {
            let xn = rig
                .left
                .undistort_pixel(Vector2::new(f64::from(u), f64::from(v)), 1e-9)
                .expect("undistorts");
            for z in [2.0, 5.0, 12.0, 30.0, 60.0] {
                out.push(Vector3::new(xn.x * z, xn.y * z, z));
            }
        }
    }
    out
}

#[test]
fn essential_and_fundamental_matrices_hold_for_projected_points() {
    for rig in [thesis_rig(320, 240), skewed_rig()] {
        let (e, f) = (rig.essential(), rig.fundamental());
        for p in grid_points(&rig) {
            let q = rig.right_from_left(&p);
            if q.z <= 0.0 {
                continue;
            }
            let (xl, xr) = (p / p.z, q / q.z);
            assert!((xr.transpose() * e * xl)[0].abs() < 1e-12, "E at {p:?}");
            let Some((l, r)) = rig.project_stereo(&p) else {
                continue;
            };
            let ul = rig.left.undistorted_pixel(l).expect("undistorts");
            let ur = rig.right.undistorted_pixel(r).expect("undistorts");
            let algebraic =
                (Vector3::new(ur.x, ur.y, 1.0).transpose() * f * Vector3::new(ul.x, ul.y, 1.0))[0];
            let line = rig.epipolar_line_right(l).expect("line");
            assert!(algebraic.abs() < 1e-9, "xᵀFx = {algebraic:e} at {p:?}");
            assert!(
                line.distance_px(ur).abs() < 1e-6,
                "{}",
                line.distance_px(ur)
            );
        }
    }
}

#[test]
fn essential_matrix_of_the_thesis_rig_is_the_baseline_cross_product() {
    let rig = thesis_rig(320, 240);
    let e = rig.essential();
    // T = (−0.4, 0, 0): E = [T]× has only the (1,2) and (2,1) entries.
    assert!((e[(1, 2)] - 0.4).abs() < 1e-15 && (e[(2, 1)] + 0.4).abs() < 1e-15);
    assert!(e.iter().filter(|x| **x != 0.0).count() == 2);
    // A rectified rig without distortion has horizontal epipolar lines through the same row.
    let mut pinhole = rig;
    pinhole.left.distortion = Default::default();
    pinhole.right.distortion = Default::default();
    let line = pinhole
        .epipolar_line_right(Vector2::new(40.0, 77.0))
        .expect("line");
    assert!(line.abc.x.abs() < 1e-15);
    assert!(line.distance_px(Vector2::new(300.0, 77.0)).abs() < 1e-12);
}

#[test]
fn search_curve_holds_the_match_of_every_depth_in_range() {
    for rig in [thesis_rig(320, 240), skewed_rig()] {
        for u in (10..310).step_by(50) {
            for v in (10..230).step_by(50) {
                let px = Vector2::new(f64::from(u), f64::from(v));
                let Ok(seg) = rig.epipolar_search(px, 3.0, 60.0) else {
                    continue;
                };
                assert!(seg
                    .samples_px
                    .windows(2)
                    .all(|w| (w[1] - w[0]).norm() <= 1.0));
                assert_eq!(seg.samples_px.len(), seg.depths_m.len());
                let xn = rig.left.undistort_pixel(px, 1e-9).expect("undistorts");
                for z in [3.0, 3.7, 8.0, 21.0, 59.0] {
                    let p = Vector3::new(xn.x * z, xn.y * z, z);
                    let Some((_, r)) = rig.project_stereo(&p) else {
                        continue;
                    };
                    if !rig.right.contains(r, 0.0) {
                        continue;
                    }
                    let nearest = seg
                        .samples_px
                        .iter()
                        .map(|s| (s - r).norm())
                        .fold(f64::INFINITY, f64::min);
                    assert!(nearest <= 0.51, "{px:?} z={z}: {nearest} px from curve");
                }
            }
        }
    }
}

#[test]
fn search_curve_end_points_are_the_depth_limits() {
    let rig = thesis_rig(320, 240);
    let px = Vector2::new(200.0, 150.0);
    let xn = rig.left.undistort_pixel(px, 1e-9).expect("undistorts");
    let seg = rig.epipolar_search(px, 4.0, 40.0).expect("segment");
    for (z, end) in [(4.0, seg.near_px), (40.0, seg.far_px)] {
        let (_, r) = rig
            .project_stereo(&Vector3::new(xn.x * z, xn.y * z, z))
            .expect("projects");
        assert!((r - end).norm() < 1e-9, "z = {z}");
    }
    assert_eq!(seg.depths_m.first(), Some(&40.0));
    assert!((seg.depths_m.last().expect("samples") - 4.0).abs() < 1e-12);
    // To infinity: the far end is the left ray's direction seen by the right camera.
    let to_inf = rig
        .epipolar_search(px, 4.0, f64::INFINITY)
        .expect("segment");
    let r_inf = rig
        .right
        .project(&(rig.right_from_left_r * Vector3::new(xn.x, xn.y, 1.0)))
        .expect("projects");
    assert!((to_inf.far_px - r_inf).norm() < 1e-9);
    assert_eq!(to_inf.depths_m[0], f64::INFINITY);
}

/// Our rig's search lengths (the thesis quotes 35-130 px for its own rig at 320x240): near the
/// centre the curve is the rectified disparity range `f·b·(1/z_min − 1/z_max)`; towards the edges
/// distortion compresses it and bends it off the chord by `band_px`.
#[test]
fn search_length_follows_the_rig_disparity_range() {
    for (w, h) in [(320u32, 240u32), (640, 480)] {
        let rig = thesis_rig(w, h);
        let centre = Vector2::new(rig.left.cx + 20.0, rig.left.cy);
        let seg = rig
            .epipolar_search(centre, 3.0, f64::INFINITY)
            .expect("segment");
        let expected = rig.disparity_px_at_depth(3.0);
        println!(
            "{w}x{h}: f = {:.3} px, disparity at 3 m = {expected:.2} px, at 60 m = {:.2} px; \
             centre curve {:.2} px long, band {:.4} px",
            rig.left.fx,
            rig.disparity_px_at_depth(60.0),
            seg.chord_px(),
            seg.band_px
        );
        assert!(
            (seg.chord_px() / expected - 1.0).abs() < 0.05,
            "{}",
            seg.chord_px()
        );
        let corner = Vector2::new(f64::from(w) - 5.0, 4.0);
        let seg = rig
            .epipolar_search(corner, 3.0, f64::INFINITY)
            .expect("segment");
        println!(
            "{w}x{h}: corner curve {:.2} px long, band {:.3} px, {} samples",
            seg.chord_px(),
            seg.band_px,
            seg.samples_px.len()
        );
        assert!(seg.chord_px() < expected, "distortion compresses the edge");
        assert!(seg.band_px > 0.0);
        for s in &seg.samples_px {
            let d = s - seg.far_px;
            let c = seg.near_px - seg.far_px;
            assert!((c.x * d.y - c.y * d.x).abs() / c.norm() <= seg.band_px + 1e-12);
        }
    }
}

#[test]
fn search_rejects_bad_depth_ranges_and_curves_outside_the_image() {
    let rig = thesis_rig(320, 240);
    let px = Vector2::new(160.0, 120.0);
    for (lo, hi) in [
        (0.0, 10.0),
        (5.0, 5.0),
        (10.0, 3.0),
        (-1.0, 4.0),
        (f64::NAN, 4.0),
    ] {
        let err = rig.epipolar_search(px, lo, hi).expect_err("bad range");
        assert!(
            matches!(err, CameraError::InvalidDepthRange { .. }),
            "{err:?}"
        );
    }
    // At the left edge, depths of 0.5-0.6 m put the match ~120-145 px left of the image.
    let err = rig
        .epipolar_search(Vector2::new(2.0, 120.0), 0.5, 0.6)
        .expect_err("outside");
    assert!(
        matches!(err, CameraError::EpipolarOutsideImage { .. }),
        "{err:?}"
    );
}
