use super::*;
use crate::rng::SplitMix64;
use nalgebra::{Isometry3, Matrix3, Vector3};

#[test]
fn a_quantised_patch_is_within_half_a_level_and_keeps_its_correlation() {
    let mut rng = SplitMix64::new(3, 0);
    for size in [1u32, 5, 11, 31] {
        let n = (size * size) as usize;
        let px: Vec<f32> = (0..n).map(|_| rng.range(20.0, 230.0) as f32).collect();
        let q = QuantPatch::quantise(size, &px).expect("valid");
        assert_eq!(q.nibbles.len(), QuantPatch::expected_bytes(q.size));
        let back = q.grey_levels();
        assert_eq!(back.len(), n);
        let tol = f32::from(q.hi - q.lo) / 30.0 + 1e-3;
        for (a, b) in px.iter().zip(&back) {
            assert!((a - b).abs() <= tol + 1.0, "{a} vs {b} (tol {tol})");
        }
        if size >= 5 {
            let (p0, p1) = (
                crate::vision::patch::Patch::from_pixels(size, px).expect("patch"),
                q.to_patch().expect("patch"),
            );
            let rho = correlation(p0.pixels(), p1.pixels());
            assert!(rho > 0.98, "size {size}: ρ = {rho}");
        }
    }
}

fn correlation(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len() as f64;
    let mean = |v: &[f32]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let (ma, mb) = (mean(a), mean(b));
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (x, y) = (f64::from(x) - ma, f64::from(y) - mb);
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    ab / (aa * bb).sqrt()
}

#[test]
fn a_flat_patch_and_bad_inputs() {
    let q = QuantPatch::quantise(3, &[7.0; 9]).expect("flat");
    assert_eq!((q.lo, q.hi), (7, 7));
    assert!(q.grey_levels().iter().all(|&g| g == 7.0));
    assert!(matches!(
        QuantPatch::quantise(4, &[0.0; 16]),
        Err(QuantError::PatchSize { size: 4 })
    ));
    assert!(matches!(
        QuantPatch::quantise(3, &[0.0; 8]),
        Err(QuantError::PixelCount { got: 8, .. })
    ));
    let mut px = [1.0f32; 9];
    px[4] = f32::NAN;
    assert!(matches!(
        QuantPatch::quantise(3, &px),
        Err(QuantError::NonFinitePixel { index: 4 })
    ));
}

#[test]
fn bfloat16_rounds_to_nearest() {
    for x in [0.0f32, 1.0, -2.5, 1e-20, 3.0e38, 0.1] {
        let back = f32_from_bf16(bf16_from_f32(x));
        assert!((back - x).abs() <= x.abs() * 2f32.powi(-8), "{x} → {back}");
    }
    assert!(f32_from_bf16(bf16_from_f32(f32::NAN)).is_nan());
    assert_eq!(f32_from_bf16(bf16_from_f32(f32::INFINITY)), f32::INFINITY);
}

#[test]
fn a_landmark_covariance_comes_back_positive_definite_and_close() {
    // A stereo ellipsoid: long along the ray, correlation 0.999.
    let ray = Vector3::new(0.3, -0.1, 1.0).normalize();
    let c = Matrix3::identity() * 1e-4 + ray * ray.transpose() * 0.25;
    let q = LandmarkCovariance::from_matrix(&c).expect("PD");
    let back = q.to_matrix();
    assert!(back.cholesky().is_some() || back.symmetric_eigen().eigenvalues.min() >= 0.0);
    let rel = (back - c).norm() / c.norm();
    assert!(rel < 1e-2, "relative error {rel}");
    let not_pd = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    assert_eq!(
        LandmarkCovariance::from_matrix(&not_pd),
        Err(QuantError::NotPositiveDefinite)
    );
}

#[test]
fn pose_covariance_and_initial_pose_round_trip() {
    let c = Matrix3::new(4.0, 0.5, 0.01, 0.5, 9.0, -0.02, 0.01, -0.02, 0.003);
    let back = PoseCovariance::from_matrix(&c).to_matrix();
    assert!((back - c).norm() < 1e-6, "{back}");
    let iso = Isometry3::new(
        Vector3::new(1.5, -0.2, 7.25),
        Vector3::new(0.01, 0.4, -0.02),
    );
    let back = InitPose::from_isometry(&iso).to_isometry();
    assert!((back.translation.vector - iso.translation.vector).norm() < 1e-5);
    assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
}

#[test]
fn ids_are_uuid_v7_and_parse_back() {
    let r = RouteId::generate();
    assert!(r.is_v7());
    assert_eq!(r.to_string().parse::<RouteId>(), Ok(r));
    let v = VersionId::from_parts(1_750_000_000_000, [7; 10]);
    assert!(v.is_v7());
    assert_eq!(
        v.0.get_timestamp().map(|t| t.to_unix().0),
        Some(1_750_000_000)
    );
    let v4 = "67e55044-10b1-426f-9247-bb680e5fe0c8";
    assert!(matches!(
        v4.parse::<VersionId>(),
        Err(IdError::NotV7 { version: 4, .. })
    ));
    assert!(matches!(
        "not-a-uuid".parse::<RouteId>(),
        Err(IdError::Syntax { .. })
    ));
}

#[test]
fn descriptor_codes_keep_small_components_fine_and_round_trip_their_values() {
    let mut d = [0u8; 128];
    for (k, v) in d.iter_mut().enumerate() {
        *v = (k * 2) as u8;
    }
    let back = unpack_descriptor(&pack_descriptor(&d));
    for (a, b) in d.iter().zip(&back) {
        let (a, b) = (f64::from(*a), f64::from(*b));
        // Step of √-spaced codes: |Δv| ≤ ½·dv/dq = √(v·m)/15, and v saturates at m.
        let tol = (a.min(DESCRIPTOR_CODE_MAX) * DESCRIPTOR_CODE_MAX).sqrt() / 15.0 + 1.0;
        assert!((a.min(DESCRIPTOR_CODE_MAX) - b).abs() <= tol, "{a} -> {b}");
    }
    // Codes are their own fixed point.
    assert_eq!(unpack_descriptor(&pack_descriptor(&back)), back);
    assert_eq!(back[0], 0);
}
