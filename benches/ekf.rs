//! EKF costs at the thesis's sub-map size: 60 landmarks (state 193), prediction and the stacked
//! update (eq. 4.58-4.63) with 10 and 30 landmarks measured, 3D points and four pixels, plus
//! landmark initialisation and the 30 innovation covariances of a frame's search regions.
//!
//! Run: `cargo bench --bench ekf`. Target: the whole frame (selection + matching + update +
//! initialisation) ≤ 2.5 ms median.

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use nalgebra::{Matrix3, Matrix4, SMatrix, UnitQuaternion, Vector3};
use navgate::camera::StereoRig;
use navgate::slam::lowlevel::measurement::{landmark_in_vehicle, stereo_pixels_of_landmark};
use navgate::slam::{Ekf, MotionNoise, PixelMeasurement, PointMeasurement, VehicleState};

const NOISE: MotionNoise = MotionNoise {
    sigma_accel_mps2: 1.5,
    sigma_yaw_accel_radps2: 0.7,
};

fn rig() -> StereoRig {
    StereoRig::thesis(320, 240)
}

/// Deterministic pseudo-random numbers in [−1, 1).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// A filter with 60 landmarks 8-25 m ahead, all correlated with the vehicle, after 10 frames.
fn filter_with_60_landmarks() -> Ekf {
    let vehicle = VehicleState {
        p_submap_m: Vector3::new(0.5, 0.0, 4.0),
        q_submap_from_vehicle: UnitQuaternion::from_euler_angles(0.0, 0.1, 0.0),
        v_submap_mps: Vector3::new(0.3, 0.0, 9.0),
        w_vehicle_radps: Vector3::new(0.0, 0.05, 0.0),
    };
    let mut ekf = Ekf::new(vehicle, SMatrix::identity() * 1e-4);
    let mut s = 7u64;
    for _ in 0..60 {
        let depth = 16.5 + 8.5 * lcg(&mut s);
        let z = Vector3::new(0.6 * depth * lcg(&mut s), 0.3 * depth * lcg(&mut s), depth);
        let r = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.05 * depth));
        ekf.add_landmark(&z, &r, false).expect("finite");
    }
    for _ in 0..10 {
        ekf.predict(1.0 / 30.0, &NOISE).expect("valid step");
    }
    ekf
}

fn point_measurements(ekf: &Ekf, count: usize) -> Vec<PointMeasurement> {
    let vehicle = ekf.vehicle();
    let mut s = 11u64;
    ekf.landmark_ids()
        .iter()
        .step_by(60 / count)
        .take(count)
        .map(|&id| {
            let h = landmark_in_vehicle(&vehicle, &ekf.landmark(id).expect("in"));
            let noise = Vector3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 0.05;
            PointMeasurement {
                id,
                z_vehicle_m: h + noise,
                r: Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.05 * h.norm())),
            }
        })
        .collect()
}

fn pixel_measurements(ekf: &Ekf, count: usize) -> Vec<PixelMeasurement> {
    let (rig, vehicle) = (rig(), ekf.vehicle());
    ekf.landmark_ids()
        .iter()
        .filter_map(|&id| {
            let y = ekf.landmark(id)?;
            let (px, d_pose, d_landmark) = stereo_pixels_of_landmark(&rig, &vehicle, &y)?;
            Some(PixelMeasurement {
                id,
                z_px: px + nalgebra::Vector4::new(0.5, -0.3, 0.4, -0.2),
                predicted_px: px,
                d_pose,
                d_landmark,
                r: Matrix4::identity(),
            })
        })
        .take(count)
        .collect()
}

fn bench(c: &mut Criterion) {
    let base = filter_with_60_landmarks();
    c.bench_function("predict, 60 landmarks", |b| {
        b.iter_batched_ref(
            || base.clone(),
            |ekf| ekf.predict(black_box(1.0 / 30.0), &NOISE),
            BatchSize::SmallInput,
        )
    });
    for count in [10, 30] {
        let measurements = point_measurements(&base, count);
        let report = base
            .clone()
            .update(&measurements)
            .expect("the update succeeds");
        assert_eq!(report.measurements, count);
        c.bench_function(&format!("update, 60 landmarks, {count} points"), |b| {
            b.iter_batched_ref(
                || base.clone(),
                |ekf| ekf.update(black_box(&measurements)),
                BatchSize::SmallInput,
            )
        });
    }
    let pixels = pixel_measurements(&base, 30);
    assert_eq!(pixels.len(), 30, "30 landmarks project");
    base.clone()
        .update_pixels(&pixels)
        .expect("the update succeeds");
    c.bench_function("update_pixels, 60 landmarks, 30 measured", |b| {
        b.iter_batched_ref(
            || base.clone(),
            |ekf| ekf.update_pixels(black_box(&pixels)),
            BatchSize::SmallInput,
        )
    });
    let ids: Vec<_> = base.landmark_ids().iter().take(30).copied().collect();
    c.bench_function("innovation_covariance x 30", |b| {
        b.iter(|| {
            ids.iter()
                .filter_map(|&id| base.innovation_covariance(id, &Matrix3::identity()))
                .count()
        })
    });
    c.bench_function("add_landmark to 60 + remove", |b| {
        b.iter_batched_ref(
            || base.clone(),
            |ekf| {
                let id =
                    ekf.add_landmark(&Vector3::new(1.0, 0.0, 8.0), &Matrix3::identity(), false);
                id.map(|id| ekf.remove_landmark(id))
            },
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
