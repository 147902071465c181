use super::*;
use crate::camera::testutil::thesis_camera;
use crate::vision::patch::{search_ellipse, SearchRegion, SearchResult};
use crate::vision::testutil::{render_plane as render, Plane};
use crate::vision::warp::warp_fronto_parallel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const SIZE: u32 = 11;

/// A facade 35° off the optical axis, seen obliquely (normal 36° from the viewing ray, 71° from the optical axis), then
/// approached by 2.5 m: the fronto-parallel template's match slides, the plane fit finds the
/// facade and the landmark.
#[test]
fn the_plane_fit_recovers_the_landmark_on_an_oblique_facade() {
    let cam = thesis_camera(320, 240);
    let p0 = Vector3::new(5.6, 0.3, 8.0);
    let plane = Plane::new(p0, Vector3::new(-1.0, 0.0, -0.35));
    let capture = render(&cam, &Isometry3::identity(), &plane);
    let px0 = cam.project(&p0).expect("in view");
    let src = PatchSource::capture_subpixel(&capture, &cam, px0, SIZE, p0.z).expect("captures");
    let now_from_capture = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -2.5),
        UnitQuaternion::from_euler_angles(0.0, 0.02, 0.0),
    );
    let now = render(&cam, &now_from_capture, &plane);
    let truth = cam
        .project(&(now_from_capture * nalgebra::Point3::from(p0)).coords)
        .expect("in view");
    let tpl = warp_fronto_parallel(&src, &cam, &now_from_capture, SIZE).expect("warps");
    let region =
        SearchRegion::new(truth, nalgebra::Matrix2::identity() * 4.0, 3.0).expect("region");
    let SearchResult::Found(m) = search_ellipse(&now, &tpl, &region, 1.0) else {
        panic!("no match");
    };
    let r = refine_track_match(
        &src,
        &cam,
        &now_from_capture,
        &now,
        m.px,
        &TrackRefineParams::default(),
    )
    .expect("converges");
    let (search_err, refined_err) = ((m.px - truth).norm(), (r.px - truth).norm());
    println!(
        "search error {search_err:.3} px, refined {refined_err:.3} px, rms {:.2}",
        r.rms
    );
    assert!(refined_err < 0.05, "refined error {refined_err} px");
    assert!(
        search_err > 0.1,
        "the fronto-parallel match no longer slides: {search_err} px"
    );
    // The fitted plane is the facade (m ∝ n up to sign), within 10°.
    let cos = r.plane_m.normalize().dot(&plane.n).abs();
    assert!(
        cos > 10f64.to_radians().cos(),
        "normal {:?}",
        r.plane_m.normalize()
    );
}

/// Where the predicted map is right, the fit keeps the landmark where the search put it to
/// within its sub-pixel error, and leaves `A` near the prediction.
#[test]
fn a_correct_prediction_is_kept() {
    let cam = thesis_camera(320, 240);
    let p0 = Vector3::new(-0.8, -0.2, 9.0);
    let plane = Plane::new(p0, Vector3::new(0.0, 0.0, -1.0));
    let capture = render(&cam, &Isometry3::identity(), &plane);
    let px0 = cam.project(&p0).expect("in view");
    let src = PatchSource::capture_subpixel(&capture, &cam, px0, SIZE, p0.z).expect("captures");
    let now_from_capture = Isometry3::from_parts(
        Translation3::new(0.1, 0.0, -1.5),
        UnitQuaternion::identity(),
    );
    let now = render(&cam, &now_from_capture, &plane);
    let truth = cam
        .project(&(now_from_capture * nalgebra::Point3::from(p0)).coords)
        .expect("in view");
    let start = truth + Vector2::new(0.3, -0.2);
    let r = refine_track_match(
        &src,
        &cam,
        &now_from_capture,
        &now,
        start,
        &TrackRefineParams::default(),
    )
    .expect("converges");
    let (m0, _) = src.plane();
    assert!((r.px - truth).norm() < 0.05, "{:?} against {truth:?}", r.px);
    assert!(
        (r.plane_m - m0).norm() * p0.z < 0.05,
        "{:?} against {m0:?}",
        r.plane_m
    );
}

/// A flat patch has no texture to fit: the normal equations are singular or the fit runs away,
/// and the caller is told so.
#[test]
fn a_flat_patch_is_refused() {
    let cam = thesis_camera(320, 240);
    let flat = GrayImage::new(320, 240, 90);
    let src = PatchSource::capture(&flat, &cam, 160, 120, SIZE, 10.0).expect("captures");
    let r = refine_track_match(
        &src,
        &cam,
        &Isometry3::identity(),
        &flat,
        Vector2::new(160.0, 120.0),
        &TrackRefineParams::default(),
    );
    assert!(r.is_none(), "{r:?}");
}

/// `∂x/∂m` of the plane-induced map against central differences.
#[test]
fn the_plane_jacobian_matches_finite_differences() {
    let cam = thesis_camera(320, 240);
    let now_from_capture = Isometry3::from_parts(
        Translation3::new(0.2, -0.05, -1.3),
        UnitQuaternion::from_euler_angles(0.01, 0.04, -0.02),
    );
    let r = *now_from_capture.rotation.to_rotation_matrix().matrix();
    let t = now_from_capture.translation.vector;
    let m = Vector3::new(0.05, -0.02, 0.11);
    let ray = Vector3::new(0.31, -0.12, 1.0);
    let (_, analytic) = plane_map(&cam, &r, &t, &m, &ray).expect("maps");
    let h = 1e-7;
    for k in 0..3 {
        let mut dm = Vector3::zeros();
        dm[k] = h;
        let (plus, _) = plane_map(&cam, &r, &t, &(m + dm), &ray).expect("maps");
        let (minus, _) = plane_map(&cam, &r, &t, &(m - dm), &ray).expect("maps");
        let numeric = (plus - minus) / (2.0 * h);
        let err = (analytic.column(k) - numeric).norm() / numeric.norm().max(1e-9);
        assert!(
            err < 1e-6,
            "column {k}: {:?} against {numeric:?}",
            analytic.column(k)
        );
    }
}
