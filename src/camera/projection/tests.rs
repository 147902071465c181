use super::*;
use crate::camera::testutil::{
    numeric_jacobian, relative_error, skewed_rig, thesis_camera, thesis_rig, THESIS_DISTORTION,
};
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;

const DEPTHS_M: [f64; 6] = [2.0, 5.0, 10.0, 20.0, 40.0, 60.0];

/// Left-frame points along the rays of a pixel grid covering the whole image, at 2-60 m depth.
fn points_across_fov(cam: &CameraIntrinsics, step_px: usize) -> Vec<Vector3<f64>> {
    let mut points = Vec::new();
    let (w, h) = (cam.width as usize, cam.height as usize);
    let us = (0..w).step_by(step_px).chain([w - 1]);
    for u in us {
        for v in (0..h).step_by(step_px).chain([h - 1]) {
            let xn = cam
                .undistort_pixel(Vector2::new(u as f64, v as f64), 1e-9)
                .expect("every pixel undistorts");
            for z in DEPTHS_M {
                points.push(Vector3::new(xn.x * z, xn.y * z, z));
            }
        }
    }
    points
}

#[test]
fn pixel_jacobian_matches_central_differences_across_the_field_of_view() {
    for cam in [
        thesis_camera(320, 240),
        thesis_camera(640, 480),
        skewed_rig().right,
    ] {
        let mut worst = 0.0f64;
        for p in points_across_fov(&cam, 16) {
            let (px, analytic) = cam.d_pixel_d_point(&p).expect("in front");
            assert_eq!(Some(px), cam.project(&p));
            let numeric = numeric_jacobian(
                |q: &Vector3<f64>| cam.project(q).expect("in front"),
                &p,
                1e-4 * p.norm(),
            );
            worst = worst.max(relative_error(&analytic, &numeric));
        }
        assert!(worst < 1e-6, "worst relative error {worst:e}");
    }
}

#[test]
fn distortion_jacobian_matches_central_differences() {
    let d = skewed_rig().right.distortion;
    for i in -12..=12 {
        for j in -9..=9 {
            let xn = Vector2::new(f64::from(i) * 0.1, f64::from(j) * 0.1);
            let numeric = numeric_jacobian(|x: &Vector2<f64>| d.distort(*x), &xn, 1e-4);
            let err = relative_error(&d.d_distorted_d_normalised(xn), &numeric);
            assert!(err < 1e-6, "at {xn:?}: {err:e}");
        }
    }
}

#[test]
fn stereo_jacobian_matches_central_differences() {
    for rig in [thesis_rig(320, 240), skewed_rig()] {
        let mut checked = 0;
        for p in points_across_fov(&rig.left, 20) {
            let Some((pixels, analytic)) = rig.project_stereo_with_jacobian(&p) else {
                continue;
            };
            let (l, r) = rig.project_stereo(&p).expect("projects");
            assert_eq!(pixels, nalgebra::Vector4::new(l.x, l.y, r.x, r.y));
            let numeric = numeric_jacobian(
                |q: &Vector3<f64>| {
                    rig.project_stereo_with_jacobian(q)
                        .expect("projects near p")
                        .0
                },
                &p,
                1e-4 * p.norm(),
            );
            let err = relative_error(&analytic, &numeric);
            assert!(err < 1e-6, "at {p:?}: {err:e}");
            checked += 1;
        }
        assert!(
            checked > 500,
            "only {checked} points projected into both cameras"
        );
    }
}

#[test]
fn undistorted_pixel_jacobian_matches_central_differences() {
    let cam = skewed_rig().right;
    for u in (0..320).step_by(29) {
        for v in (0..240).step_by(23) {
            let px = Vector2::new(f64::from(u), f64::from(v));
            let xn = cam.undistort_pixel(px, 1e-9).expect("undistorts");
            let analytic = cam.d_undistorted_d_pixel(xn).expect("regular");
            let numeric = numeric_jacobian(
                |q: &Vector2<f64>| cam.undistorted_pixel(*q).expect("undistorts"),
                &px,
                1e-2,
            );
            let err = relative_error(&analytic, &numeric);
            assert!(err < 1e-6, "at {px:?}: {err:e}");
        }
    }
}

#[test]
fn projection_rejects_points_behind_the_camera() {
    let cam = thesis_camera(320, 240);
    assert!(cam.d_pixel_d_point(&Vector3::new(0.0, 0.0, -1.0)).is_none());
    assert!(cam.d_pixel_d_point(&Vector3::new(1.0, 0.0, 0.0)).is_none());
    let rig = thesis_rig(320, 240);
    assert!(rig
        .project_stereo_with_jacobian(&Vector3::new(0.0, 0.0, -3.0))
        .is_none());
}

/// Every pixel of the 320x240 and 640x480 images undistorts and re-distorts to < 0.01 px.
#[test]
fn undistortion_converges_on_every_pixel_of_both_thesis_resolutions() {
    for (w, h) in [(320u32, 240u32), (640, 480)] {
        let cam = thesis_camera(w, h);
        let mut worst_px = 0.0f64;
        for v in 0..h {
            for u in 0..w {
                let px = Vector2::new(f64::from(u), f64::from(v));
                let xn = cam
                    .undistort_pixel(px, 0.01)
                    .unwrap_or_else(|| panic!("{w}x{h}: pixel {px:?} did not undistort"));
                let back = cam.pixel_from_distorted(cam.distortion.distort(xn));
                worst_px = worst_px.max((back - px).norm());
            }
        }
        println!("undistortion {w}x{h}: worst round trip {worst_px:e} px");
        assert!(worst_px < 0.01, "{w}x{h}: worst round trip {worst_px} px");
    }
}

#[test]
fn thesis_cameras_have_a_100_degree_horizontal_field_of_view() {
    for (w, h) in [(320u32, 240u32), (640, 480)] {
        let hfov_deg = thesis_camera(w, h)
            .horizontal_fov_rad()
            .expect("edge rays")
            .to_degrees();
        assert!((hfov_deg - 100.0).abs() < 0.01, "{w}x{h}: {hfov_deg}°");
    }
    let fx_320 = thesis_camera(320, 240).fx;
    assert!((fx_320 - 180.02).abs() < 0.01, "fx = {fx_320}");
    // Without distortion the same focal length would see only 2·atan(159.5/180.02) ≈ 83.08°.
    let mut pinhole = thesis_camera(320, 240);
    pinhole.distortion = Default::default();
    let pinhole_deg = pinhole.horizontal_fov_rad().expect("rays").to_degrees();
    assert!((pinhole_deg - 83.08).abs() < 0.01, "{pinhole_deg}");
}

#[test]
fn focal_for_hfov_rejects_a_lens_that_folds_back() {
    let folding = Distortion {
        k1: -0.6,
        ..Default::default()
    };
    assert!(focal_px_for_hfov(&folding, 159.5, 100f64.to_radians()).is_none());
    assert!(focal_px_for_hfov(&THESIS_DISTORTION, 159.5, 100f64.to_radians()).is_some());
}

proptest! {
    #[test]
    fn pixel_ray_pixel_round_trip(u in 0.0f64..319.0, v in 0.0f64..239.0) {
        let cam = skewed_rig().right;
        let px = Vector2::new(u, v);
        let ray = cam.ray(px).expect("ray");
        let back = cam.project(&(ray * 7.5)).expect("in front");
        prop_assert!((back - px).norm() < 1e-6, "{px:?} → {back:?}");
    }

    #[test]
    fn distort_undistort_round_trip(x in -1.2f64..1.2, y in -0.9f64..0.9) {
        let d = THESIS_DISTORTION;
        let xn = Vector2::new(x, y);
        let back = d.undistort(d.distort(xn), 1e-9).expect("converges");
        prop_assert!((back - xn).norm() < 1e-12, "{xn:?} → {back:?}");
    }

    #[test]
    fn project_unproject_round_trip(x in -1.1f64..1.1, y in -0.8f64..0.8, z in 2.0f64..60.0) {
        let cam = thesis_camera(640, 480);
        let p = Vector3::new(x * z, y * z, z);
        let px = cam.project(&p).expect("in front");
        let xn = cam.undistort_pixel(px, 1e-9).expect("undistorts");
        prop_assert!((xn - Vector2::new(x, y)).norm() < 1e-9);
    }
}
