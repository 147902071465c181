use super::*;
use crate::camera::testutil::{numeric_jacobian, relative_error, skewed_rig, thesis_rig};
use crate::camera::{CameraIntrinsics, Distortion};
use nalgebra::{Matrix3, Rotation3, Vector2, Vector3, Vector4};
use proptest::prelude::*;

const DEPTHS_M: [f64; 7] = [2.0, 3.0, 5.0, 10.0, 20.0, 40.0, 60.0];

/// Left-frame points on the rays of a left pixel grid (whole image) at 2-60 m that both cameras see.
fn stereo_points(
    rig: &StereoRig,
    step_px: usize,
) -> Vec<(Vector3<f64>, Vector2<f64>, Vector2<f64>)> {
    let mut out = Vec::new();
    for u in (0..rig.left.width as usize).step_by(step_px) {
        for v in (0..rig.left.height as usize).step_by(step_px) {
            let xn = rig
                .left
                .undistort_pixel(Vector2::new(u as f64, v as f64), 1e-9)
                .expect("undistorts");
            for z in DEPTHS_M {
                let p = Vector3::new(xn.x * z, xn.y * z, z);
                if let Some((l, r)) = rig.project_stereo(&p) {
                    if rig.right.contains(r, 0.0) {
                        out.push((p, l, r));
                    }
                }
            }
        }
    }
    out
}

fn pixels_vec(l: Vector2<f64>, r: Vector2<f64>) -> Vector4<f64> {
    Vector4::new(l.x, l.y, r.x, r.y)
}

fn triangulate_vec(rig: &StereoRig, t: &Vector4<f64>) -> Vector3<f64> {
    triangulate(rig, Vector2::new(t[0], t[1]), Vector2::new(t[2], t[3]))
        .expect("triangulates")
        .p_left
}

#[test]
fn triangulation_recovers_projected_points() {
    for rig in [thesis_rig(320, 240), thesis_rig(640, 480), skewed_rig()] {
        let points = stereo_points(&rig, 12);
        assert!(points.len() > 1000, "{} points", points.len());
        for (p, l, r) in points {
            let tri = triangulate(&rig, l, r).expect("triangulates");
            let err = (tri.p_left - p).norm() / p.norm();
            assert!(err < 1e-6, "{p:?} → {:?} ({err:e})", tri.p_left);
            assert!(
                tri.reprojection_rms_px < 1e-6,
                "{}",
                tri.reprojection_rms_px
            );
        }
    }
}

#[test]
fn triangulation_jacobian_matches_central_differences_for_exact_and_noisy_matches() {
    for rig in [thesis_rig(320, 240), skewed_rig()] {
        let mut worst = 0.0f64;
        for (i, (_, l, r)) in stereo_points(&rig, 24).into_iter().enumerate() {
            // Every other match gets an inconsistent right pixel (non-zero LS residual).
            let noise = if i % 2 == 0 {
                Vector4::zeros()
            } else {
                Vector4::new(0.3, -0.4, -0.2, 0.7)
            };
            let t = pixels_vec(l, r) + noise;
            let Ok(tri) = triangulate(&rig, Vector2::new(t[0], t[1]), Vector2::new(t[2], t[3]))
            else {
                continue;
            };
            let numeric = numeric_jacobian(|q: &Vector4<f64>| triangulate_vec(&rig, q), &t, 2e-3);
            worst = worst.max(relative_error(&tri.d_point_d_pixels, &numeric));
        }
        println!("triangulation Jacobian: worst relative error {worst:e}");
        assert!(worst < 1e-6, "worst relative error {worst:e}");
    }
}

/// Near the image centre `∂Z/∂u_L ≈ −∂Z/∂u_R ≈ Z²/(f·b)` (eq. 4.23 differentiated), so one pixel
/// of disparity error moves the depth by `Z²/(f·b)`; with σ = 1 px on both `u_L` and `u_R` the
/// depth std is `√2·Z²/(f·b)`.
#[test]
fn depth_uncertainty_matches_the_one_pixel_disparity_rule_near_the_centre() {
    let rig = thesis_rig(320, 240);
    let (f, b) = (rig.left.fx, rig.baseline_m());
    for du in [-10.0, 0.0, 10.0] {
        for dv in [-10.0, 0.0, 10.0] {
            let px = Vector2::new(rig.left.cx + du, rig.left.cy + dv);
            let xn = rig.left.undistort_pixel(px, 1e-9).expect("undistorts");
            for z in DEPTHS_M {
                let p = Vector3::new(xn.x * z, xn.y * z, z);
                let (l, r) = rig.project_stereo(&p).expect("projects");
                let tri = triangulate(&rig, l, r).expect("triangulates");
                let one_px = z * z / (f * b);
                let dz_dul = tri.d_point_d_pixels[(2, 0)];
                let dz_dur = tri.d_point_d_pixels[(2, 2)];
                let sigma_z = tri.covariance(1.0)[(2, 2)].sqrt();
                for (what, got, want) in [
                    ("∂Z/∂uL", -dz_dul, one_px),
                    ("∂Z/∂uR", dz_dur, one_px),
                    ("σ_Z", sigma_z, std::f64::consts::SQRT_2 * one_px),
                ] {
                    let ratio = got / want;
                    assert!(
                        (ratio - 1.0).abs() < 0.10,
                        "{what} at {px:?}, Z={z}: {ratio}"
                    );
                }
            }
        }
    }
}

/// The linearised covariance agrees with Monte-Carlo triangulation of 1-px Gaussian pixel noise.
#[test]
fn covariance_matches_monte_carlo_at_ten_metres() {
    let rig = thesis_rig(640, 480);
    let p = Vector3::new(1.5, -0.5, 10.0);
    let (l, r) = rig.project_stereo(&p).expect("projects");
    let tri = triangulate(&rig, l, r).expect("triangulates");
    let cov = tri.covariance(1.0);
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut gauss = || {
        let mut uniform = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (uniform(), uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let n = 4000;
    let mut sum = Vector3::zeros();
    let mut sum_sq = Matrix3::zeros();
    for _ in 0..n {
        let noise = Vector4::new(gauss(), gauss(), gauss(), gauss());
        let q = triangulate_vec(&rig, &(pixels_vec(l, r) + noise));
        sum += q;
        sum_sq += q * q.transpose();
    }
    let mean = sum / f64::from(n);
    let sample_cov = sum_sq / f64::from(n) - mean * mean.transpose();
    for i in 0..3 {
        let ratio = (sample_cov[(i, i)] / cov[(i, i)]).sqrt();
        assert!((ratio - 1.0).abs() < 0.08, "axis {i}: std ratio {ratio}");
    }
}

#[test]
fn covariance_is_symmetric_positive_definite() {
    let rig = skewed_rig();
    for (_, l, r) in stereo_points(&rig, 40) {
        let tri = triangulate(&rig, l, r).expect("triangulates");
        let cov = tri.covariance(1.0);
        assert!((cov - cov.transpose()).norm() <= 1e-12 * cov.norm());
        assert!(cov.symmetric_eigenvalues().min() > 0.0);
        let general = tri.covariance_from(&nalgebra::Matrix4::identity());
        assert!((general - cov).norm() <= 1e-12 * cov.norm());
    }
}

#[test]
fn rejects_non_positive_disparity() {
    let rig = thesis_rig(320, 240);
    let l = Vector2::new(150.0, 120.0);
    for ur in [150.0, 158.0] {
        let err = triangulate(&rig, l, Vector2::new(ur, 120.0)).expect_err("no disparity");
        assert!(
            matches!(err, CameraError::NonPositiveDisparity { disparity_px } if disparity_px <= 0.0),
            "{err:?}"
        );
        assert!(err.to_string().contains("non-positive disparity"));
    }
}

fn pinhole(width: u32) -> CameraIntrinsics {
    CameraIntrinsics {
        width,
        height: 240,
        fx: 180.0,
        fy: 180.0,
        cx: 159.5,
        cy: 119.5,
        distortion: Distortion::default(),
    }
}

#[test]
fn rejects_points_behind_the_right_camera() {
    // Right camera 0.4 m to the right, looking along the left camera's +x axis.
    let r = Matrix3::new(0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let rig = StereoRig {
        left: pinhole(320),
        right: pinhole(320),
        right_from_left_r: r,
        right_from_left_t: -(r * Vector3::new(0.4, 0.0, 0.0)),
    };
    let p = Vector3::new(0.1, 0.0, 0.05);
    let p_right = rig.right_from_left(&p);
    assert!(p_right.z < 0.0);
    let px = |cam: &CameraIntrinsics, q: Vector3<f64>| {
        cam.pixel_from_distorted(Vector2::new(q.x / q.z, q.y / q.z))
    };
    let err = triangulate(&rig, px(&rig.left, p), px(&rig.right, p_right)).expect_err("behind");
    assert!(
        matches!(err, CameraError::BehindCamera { side: Side::Right, depth_m } if depth_m < 0.0),
        "{err:?}"
    );
}

#[test]
fn rejects_points_on_the_left_image_plane() {
    let rig = StereoRig {
        left: pinhole(320),
        right: pinhole(320),
        right_from_left_r: Matrix3::identity(),
        right_from_left_t: Vector3::new(-0.4, 0.0, 0.0),
    };
    let p = Vector3::new(0.0001, 0.0, 0.0005);
    let l = rig.left.pixel_from_distorted(Vector2::new(p.x / p.z, 0.0));
    let r = rig
        .right
        .pixel_from_distorted(Vector2::new((p.x - 0.4) / p.z, 0.0));
    let err = triangulate(&rig, l, r).expect_err("too close");
    assert!(
        matches!(
            err,
            CameraError::BehindCamera {
                side: Side::Left,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn rejects_pixels_the_lens_model_cannot_undistort() {
    let mut rig = thesis_rig(320, 240);
    rig.right.distortion = Distortion {
        k1: -0.6,
        ..Default::default()
    };
    let err = triangulate(&rig, Vector2::new(300.0, 120.0), Vector2::new(310.0, 120.0))
        .expect_err("folded lens");
    assert!(
        matches!(
            err,
            CameraError::Undistort {
                side: Side::Right,
                ..
            }
        ),
        "{err:?}"
    );
}

proptest! {
    #[test]
    fn triangulate_round_trip(
        x in -1.0f64..1.0, y in -0.6f64..0.6, z in 2.0f64..60.0,
        roll in -0.02f64..0.02, yaw in -0.03f64..0.03,
    ) {
        let mut rig = skewed_rig();
        rig.right_from_left_r = *Rotation3::from_euler_angles(roll, yaw, 0.0).matrix();
        let p = Vector3::new(x * z, y * z, z);
        let (l, r) = rig.project_stereo(&p).expect("in front of both");
        let tri = triangulate(&rig, l, r).expect("triangulates");
        prop_assert!((tri.p_left - p).norm() / p.norm() < 1e-6);
        prop_assert!(tri.disparity_px > 0.0);
    }
}
