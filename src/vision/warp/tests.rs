use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error, thesis_camera};
use crate::vision::patch::{search_ellipse, SearchRegion, SearchResult};
use nalgebra::{Translation3, UnitQuaternion};

const SIZE: u32 = 11;

/// Grey level of the textured plane at `(X, Y)` metres (wavelengths 0.17-0.41 m, 4-20 px).
fn plane_texture(x: f64, y: f64) -> f64 {
    use std::f64::consts::TAU;
    128.0
        + 40.0 * (TAU * (0.9 * x + 0.4 * y) / 0.21).sin()
        + 35.0 * (TAU * (-0.3 * x + 1.0 * y) / 0.17 + 1.3).sin()
        + 25.0 * (TAU * (0.7 * x - 0.7 * y) / 0.29 + 0.4).sin()
        + 20.0 * (TAU * x / 0.41).cos() * (TAU * y / 0.31).sin()
}

/// The plane `Z = plane_z_m` of the capture frame seen by a camera at `camera_from_capture`,
/// rendered (3 × 3 samples per pixel) within `radius` px of `around`; grey 128 elsewhere.
fn render(
    cam: &CameraIntrinsics,
    camera_from_capture: &Isometry3<f64>,
    plane_z_m: f64,
    around: Vector2<f64>,
    radius: f64,
) -> GrayImage {
    let mut img = GrayImage::new(cam.width, cam.height, 128);
    let capture_from_camera = camera_from_capture.inverse();
    let origin = capture_from_camera.translation.vector;
    for y in 0..cam.height {
        for x in 0..cam.width {
            let (u, v) = (f64::from(x), f64::from(y));
            if (u - around.x).abs() > radius || (v - around.y).abs() > radius {
                continue;
            }
            let mut sum = 0.0;
            for k in 0..9 {
                let px = Vector2::new(
                    u + f64::from(k % 3 - 1) / 3.0,
                    v + f64::from(k / 3 - 1) / 3.0,
                );
                let dir = capture_from_camera.rotation * cam.ray(px).expect("undistorts");
                let t = (plane_z_m - origin.z) / dir.z;
                assert!(t > 0.0, "plane behind the camera");
                let p = origin + dir * t;
                sum += plane_texture(p.x, p.y);
            }
            img.set(x, y, (sum / 9.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    img
}

struct Scene {
    cam: CameraIntrinsics,
    now_from_capture: Isometry3<f64>,
    source: PatchSource,
    now: GrayImage,
    truth_now_px: Vector2<f64>,
}

fn scene(capture_px: (i32, i32), plane_z_m: f64, now_from_capture: Isometry3<f64>) -> Scene {
    let u0 = Vector2::new(f64::from(capture_px.0), f64::from(capture_px.1));
    scene_at(u0, plane_z_m, now_from_capture)
}

/// The landmark at the (possibly sub-pixel) capture pixel `u0`, captured with
/// [`PatchSource::capture_subpixel`].
fn scene_at(u0: Vector2<f64>, plane_z_m: f64, now_from_capture: Isometry3<f64>) -> Scene {
    let cam = thesis_camera(320, 240);
    let before = render(
        &cam,
        &Isometry3::identity(),
        plane_z_m,
        u0,
        2.0 * f64::from(SIZE) + 1.0,
    );
    let source =
        PatchSource::capture_subpixel(&before, &cam, u0, SIZE, plane_z_m).expect("captures");
    let xn = cam.undistort_pixel(u0, 1e-9).expect("undistorts");
    let landmark = Point3::new(xn.x, xn.y, 1.0) * plane_z_m;
    let truth_now_px = cam
        .project(&(now_from_capture * landmark).coords)
        .expect("visible now");
    assert!(cam.contains(truth_now_px, 16.0), "{truth_now_px:?}");
    let now = render(&cam, &now_from_capture, plane_z_m, truth_now_px, 30.0);
    Scene {
        cam,
        now_from_capture,
        source,
        now,
        truth_now_px,
    }
}

/// Best NSSD and sub-pixel position of `template` within 2σ = 3 px of the truth (σ 1.5 px).
fn best_match(s: &Scene, template: &Patch) -> (f32, Vector2<f64>) {
    let region = SearchRegion::new(s.truth_now_px, Matrix2::identity() * 2.25, 2.0).expect("spd");
    match search_ellipse(&s.now, template, &region, 4.0) {
        SearchResult::Found(m) => (m.score, m.px),
        other => panic!("no candidate: {other:?}"),
    }
}

/// Warped templates match the second view better than the captured patch (the fronto-parallel
/// one at least as well if `fronto_may_tie`), and where it is (the fronto-parallel warp rounds
/// every pixel, so its position is looser).
fn assert_warps_help(s: &Scene, label: &str, fronto_may_tie: bool) {
    let (raw, raw_px) = best_match(s, s.source.patch());
    let fp = warp_fronto_parallel(&s.source, &s.cam, &s.now_from_capture, SIZE).expect("fp");
    let af = warp_affine(&s.source, &s.cam, &s.now_from_capture, SIZE).expect("affine");
    let (fp_score, fp_px) = best_match(s, &fp);
    let (af_score, af_px) = best_match(s, &af);
    let err = |p: Vector2<f64>| (p - s.truth_now_px).norm();
    eprintln!(
        "{label}: raw {raw:.3} ({:.2} px), fronto {fp_score:.3} ({:.2} px), affine {af_score:.3} ({:.2} px)",
        err(raw_px),
        err(fp_px),
        err(af_px)
    );
    let fronto_ok = fp_score < raw || (fronto_may_tie && fp_score <= raw);
    assert!(
        fronto_ok,
        "{label}: fronto-parallel {fp_score} vs raw {raw}"
    );
    assert!(af_score < raw, "{label}: affine {af_score} vs raw {raw}");
    assert!(af_score < 0.15, "{label}: affine {af_score}");
    assert!(err(af_px) < 0.25, "{label}: affine at {af_px:?}");
    assert!(err(fp_px) < 0.5, "{label}: fronto-parallel at {fp_px:?}");
}

fn yaw(rad: f64, t: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rad),
    )
}

#[test]
fn identity_pose_reproduces_the_captured_patch() {
    let s = scene((170, 110), 5.0, Isometry3::identity());
    let fp = warp_fronto_parallel(&s.source, &s.cam, &Isometry3::identity(), SIZE).expect("fp");
    assert_eq!(fp.pixels(), s.source.patch().pixels());
    let af = warp_affine(&s.source, &s.cam, &Isometry3::identity(), SIZE).expect("affine");
    for (a, b) in af.pixels().iter().zip(s.source.patch().pixels()) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    let (score, px) = best_match(&s, s.source.patch());
    assert!(
        score < 1e-4 && (px - s.truth_now_px).norm() < 0.1,
        "{score} at {px:?}"
    );
}

#[test]
fn forward_and_backward_translation_by_distance_ratio() {
    for (ratio, label) in [(0.8, "approach 0.8"), (1.25, "recede 1.25")] {
        let z = 5.0;
        let s = scene(
            (225, 160),
            z,
            yaw(0.0, Vector3::new(0.0, 0.0, z * ratio - z)),
        );
        assert_warps_help(&s, label, false);
    }
}

#[test]
fn yaw_rotation_of_twenty_degrees() {
    // Pure yaw from the compressed left edge (x_n ≈ −1.1) to x_n ≈ −0.4: the lens compression
    // and the perspective stretch nearly cancel (A ≈ [[1.03, −0.01], [0.03, 0.95]]), too little
    // to move any rounded pixel of an 11 × 11 patch, so the fronto-parallel warp ties.
    let s = scene((40, 100), 6.0, yaw(20f64.to_radians(), Vector3::zeros()));
    assert!(s.truth_now_px.x > 100.0, "{:?}", s.truth_now_px);
    assert_warps_help(&s, "yaw 20°", true);
    // Yaw 20° while driving 1.5 m towards the plane.
    let s = scene(
        (60, 90),
        6.0,
        yaw(20f64.to_radians(), Vector3::new(0.0, 0.0, -1.5)),
    );
    assert_warps_help(&s, "yaw 20° + approach", false);
}

#[test]
fn lateral_offset_into_the_distorted_corner() {
    let (cam, z) = (thesis_camera(320, 240), 4.0);
    let xn_now = cam
        .undistort_pixel(Vector2::new(290.0, 215.0), 1e-9)
        .expect("corner");
    let xn_capture = cam
        .undistort_pixel(Vector2::new(170.0, 125.0), 1e-9)
        .expect("centre");
    let t = (xn_now - xn_capture) * z;
    let s = scene((170, 125), z, yaw(0.0, Vector3::new(t.x, t.y, 0.0)));
    assert!((s.truth_now_px - Vector2::new(290.0, 215.0)).norm() < 1e-6);
    assert_warps_help(&s, "lateral to the corner", false);
}

#[test]
fn affine_map_matches_finite_differences_of_the_plane_induced_map() {
    let cam = thesis_camera(320, 240);
    let img = GrayImage::new(320, 240, 100);
    let poses = [
        Isometry3::identity(),
        yaw(0.35, Vector3::new(0.4, -0.1, -1.5)),
        yaw(-0.2, Vector3::new(-1.1, 0.3, 2.0)),
        Isometry3::from_parts(
            Translation3::new(0.2, 0.1, -0.5),
            UnitQuaternion::from_euler_angles(0.1, -0.15, 0.05),
        ),
    ];
    // The fronto-parallel plane, and planes tilted about each axis (a facade seen obliquely,
    // the road seen from above it).
    let normals = [
        None,
        Some(Vector3::new(0.35, 0.0, -0.94)),
        Some(Vector3::new(0.0, -0.35, -0.94)),
    ];
    for ((x, y), normal) in [(160, 120), (40, 30), (290, 210), (100, 200)]
        .into_iter()
        .flat_map(|c| normals.iter().map(move |n| (c, n)))
    {
        let mut src = PatchSource::capture(&img, &cam, x, y, SIZE, 7.0).expect("fits");
        if let Some(n) = normal {
            assert!(src.set_plane_normal(n), "({x},{y}) {n:?} is not edge-on");
        }
        for iso in &poses {
            for off in [Vector2::zeros(), Vector2::new(3.5, -2.25)] {
                let u = Vector2::new(f64::from(x), f64::from(y)) + off;
                let (m, a) = d_now_d_capture(&src, &cam, iso, u).expect("projects");
                let exact = map_to_now(&src, &cam, iso, u).expect("projects");
                assert!((m - exact).norm() < 1e-9);
                let f = |v: &Vector2<f64>| map_to_now(&src, &cam, iso, *v).expect("projects");
                let numeric = numeric_jacobian(f, &u, 0.5);
                let err = relative_error(&a, &numeric);
                assert!(err < 1e-6, "({x},{y}) {normal:?} {iso:?}: {err:e}");
            }
        }
    }
}

#[test]
fn a_plane_seen_edge_on_is_refused_and_a_fronto_normal_changes_nothing() {
    let cam = thesis_camera(320, 240);
    let img = GrayImage::new(320, 240, 100);
    let mut src = PatchSource::capture(&img, &cam, 160, 120, SIZE, 7.0).expect("fits");
    let before = src.clone();
    // The optical axis lies in the plane x = 0.
    assert!(!src.set_plane_normal(&Vector3::new(1.0, 0.0, 0.0)));
    assert_eq!(src, before);
    assert!(src.set_plane_normal(&Vector3::new(0.0, 0.0, -2.0)));
    for (col, row) in [(0, 0), (11, 11), (22, 3)] {
        let (a, b) = (
            src.point_capture_m(col, row),
            before.point_capture_m(col, row),
        );
        assert!((a.expect("on plane") - b.expect("on plane")).norm() < 1e-12);
    }
}

#[test]
fn fronto_parallel_copies_source_pixels_and_fills_every_hole() {
    let s = scene((200, 140), 5.0, yaw(0.0, Vector3::new(0.0, 0.0, -1.0)));
    let fp = warp_fronto_parallel(&s.source, &s.cam, &s.now_from_capture, SIZE).expect("fp");
    for v in fp.pixels() {
        assert!(s.source.window.contains(v), "{v} is not a source pixel");
    }
    // Magnified ×5: only ~4 % of the cells are hit, below the minimum.
    let close = yaw(0.0, Vector3::new(0.0, 0.0, -4.0));
    assert_eq!(warp_fronto_parallel(&s.source, &s.cam, &close, SIZE), None);
    assert!(warp_affine(&s.source, &s.cam, &close, SIZE).is_some());
    // Shrunk ×4: the needed source (44 px) is far larger than the 23 px window.
    let far = yaw(0.0, Vector3::new(0.0, 0.0, 15.0));
    assert_eq!(warp_affine(&s.source, &s.cam, &far, SIZE), None);
    // Behind the camera.
    let behind = yaw(0.0, Vector3::new(0.0, 0.0, -6.0));
    assert_eq!(warp_fronto_parallel(&s.source, &s.cam, &behind, SIZE), None);
    assert_eq!(warp_affine(&s.source, &s.cam, &behind, SIZE), None);
    assert_eq!(
        warp_affine(&s.source, &s.cam, &Isometry3::identity(), 10),
        None
    );
}

#[test]
fn holes_take_the_nearest_filled_cell() {
    let size = 9usize;
    let mut state = 12345u32;
    for _ in 0..50 {
        let mut filled = vec![false; size * size];
        let mut values = vec![-1.0f32; size * size];
        for k in 0..size * size {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            if state >> 29 == 0 {
                filled[k] = true;
                values[k] = k as f32;
            }
        }
        if !filled.iter().any(|&f| f) {
            continue;
        }
        let before = values.clone();
        fill_nearest(&mut values, size, &filled);
        for cell in 0..size * size {
            let d2 = |k: usize| {
                let dx = (k % size) as i64 - (cell % size) as i64;
                let dy = (k / size) as i64 - (cell / size) as i64;
                dx * dx + dy * dy
            };
            let nearest = (0..size * size).filter(|&k| filled[k]).map(d2).min();
            let source = values[cell] as usize;
            assert!(filled[source], "cell {cell} got an unfilled value");
            assert_eq!(Some(d2(source)), nearest, "cell {cell}");
            if filled[cell] {
                assert_eq!(values[cell], before[cell]);
            }
        }
    }
}

#[test]
fn capture_validates_inputs_and_stores_the_plane() {
    let cam = thesis_camera(320, 240);
    let img = GrayImage::new(320, 240, 50);
    assert!(matches!(
        PatchSource::capture(&img, &cam, 10, 100, SIZE, 5.0),
        Err(WarpError::WindowOutside { window: 23, .. })
    ));
    assert!(PatchSource::capture(&img, &cam, 11, 11, SIZE, 5.0).is_ok());
    assert!(PatchSource::capture(&img, &cam, 308, 228, SIZE, 5.0).is_ok());
    assert!(PatchSource::capture(&img, &cam, 309, 228, SIZE, 5.0).is_err());
    assert_eq!(
        PatchSource::capture(&img, &cam, 100, 100, 10, 5.0),
        Err(WarpError::InvalidSize { size: 10 })
    );
    assert!(matches!(
        PatchSource::capture(&img, &cam, 100, 100, SIZE, 0.0),
        Err(WarpError::InvalidDepth { .. })
    ));
    let src = PatchSource::capture(&img, &cam, 100, 80, SIZE, 5.0).expect("fits");
    let p = src.point_capture_m(11, 11).expect("centre");
    assert!((p.z - 5.0).abs() < 1e-12);
    assert!((cam.project(&p).expect("front") - Vector2::new(100.0, 80.0)).norm() < 1e-6);
    assert_eq!(src.point_capture_m(23, 0), None);
}

#[test]
fn subpixel_capture_centres_the_warps_on_the_landmark() {
    let (z, offset) = (5.0, Vector2::new(0.4, -0.35));
    let u0 = Vector2::new(225.0, 160.0) + offset;
    let approach = yaw(0.0, Vector3::new(0.0, 0.0, -1.0));
    let s = scene_at(u0, z, approach);
    assert_eq!(s.source.centre_px(), (225, 160));
    assert_eq!(s.source.landmark_px(), u0);
    let af = warp_affine(&s.source, &s.cam, &s.now_from_capture, SIZE).expect("affine");
    let (_, af_px) = best_match(&s, &af);
    // The integer capture tracks the rounded pixel, |A·offset| ≈ 0.66 px from the landmark.
    let rounded = PatchSource::capture(&render_before(&s, u0, z), &s.cam, 225, 160, SIZE, z)
        .expect("captures");
    let af_rounded = warp_affine(&rounded, &s.cam, &s.now_from_capture, SIZE).expect("affine");
    let (_, rounded_px) = best_match(&s, &af_rounded);
    let (err, err_rounded) = (
        (af_px - s.truth_now_px).norm(),
        (rounded_px - s.truth_now_px).norm(),
    );
    eprintln!("sub-pixel capture: {err:.2} px from the landmark, rounded {err_rounded:.2} px");
    assert!(
        err < 0.25 && err_rounded > 0.4,
        "sub-pixel {err}, rounded {err_rounded}"
    );
    // At the identity the affine warp is the bilinear resampling around the landmark.
    let before = render_before(&s, u0, z);
    let id = warp_affine(&s.source, &s.cam, &Isometry3::identity(), SIZE).expect("affine");
    for (k, v) in id.pixels().iter().enumerate() {
        let (dx, dy) = ((k % 11) as f64 - 5.0, (k / 11) as f64 - 5.0);
        let want = before
            .sample_bilinear(u0.x + dx, u0.y + dy)
            .expect("inside");
        assert!(
            (f64::from(*v) - want).abs() < 1e-3,
            "cell {k}: {v} vs {want}"
        );
    }
}

fn render_before(s: &Scene, u0: Vector2<f64>, z: f64) -> GrayImage {
    render(
        &s.cam,
        &Isometry3::identity(),
        z,
        u0,
        2.0 * f64::from(SIZE) + 1.0,
    )
}
