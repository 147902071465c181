//! GPS fusion per fix on the frame side (thesis §5.7; the thesis took 4 ms): a fix's
//! measurement from the receiver's epoch (tangent plane, GST covariance), and the node's
//! fusion at its hand-over (coupling summation, Kalman update, heading, anchor request), after
//! a minute of 10 m/s driving with a fix every second.
//!
//! Run: `cargo bench --bench gps_fusion`. Target: ≤ 0.2 ms per fix, median.

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use nalgebra::{Isometry3, Matrix2, Matrix3, Translation3, UnitQuaternion, Vector2, Vector3};
use navgate::geo::{Enu, LocalTangentPlane, Wgs84};
use navgate::nmea::{FixQuality, GpsFix, GstSigma};
use navgate::slam::fusion::frame::GpsFusion;
use navgate::slam::fusion::gps::{measurement, GpsConfig, GpsMeasurement};
use navgate::slam::graph::Pose2;
use navgate::slam::highlevel::fingerprint::FingerprintConfig;
use navgate::slam::highlevel::handover::Handover;
use navgate::slam::highlevel::HighLevel;
use navgate::slam::LocalEstimate;
use navgate::time::Timestamp;

const DT_S: f64 = 0.1;

fn iso(p: &Pose2) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.x, 0.0, p.z),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -p.theta),
    )
}

fn estimate(t_s: f64, local: &Pose2, handover: Option<Handover>) -> LocalEstimate {
    let mut e = LocalEstimate::at_pose(t_s, iso(local), handover, Vec::new());
    e.pose_covariance_planar = Matrix3::identity() * 1e-4;
    e.speed_mps = 10.0;
    e
}

fn handover(previous_from_new: &Pose2) -> Handover {
    Handover {
        submap: 1,
        previous_from_new: iso(previous_from_new),
        pose_covariance_planar: Matrix3::from_diagonal(&Vector3::new(0.01, 0.04, 1e-5)),
        moved: 20,
        previous_landmarks_m: Vec::new(),
    }
}

/// A minute of driving north-east with a fix every second (σ 2 m), then one more fix due.
fn state() -> (GpsFusion, HighLevel, f64) {
    let fixes: Vec<(f64, GpsMeasurement)> = (1..=61)
        .map(|k| {
            let t = f64::from(k);
            (
                t,
                GpsMeasurement {
                    en_m: Vector2::new(7.07 * t, 7.07 * t),
                    cov_m2: Matrix2::identity() * 4.0,
                    from_gst: true,
                    velocity_en_mps: None,
                },
            )
        })
        .collect();
    let mut fusion = GpsFusion::new(GpsConfig::default(), fixes);
    let mut front = HighLevel::new(FingerprintConfig::default());
    let mut local = Pose2::IDENTITY;
    let step = Pose2::new(0.0, 10.0 * DT_S, 0.0);
    let mut t = 0.0;
    while t < 60.0 - 1e-9 {
        t += DT_S;
        local = local.compose(&step);
        let h = fusion.fix_due(t + 1e-9).then(|| {
            let h = handover(&local);
            local = Pose2::IDENTITY;
            h
        });
        let e = estimate(t, &local, h);
        let mut frame = front.on_estimate(&e);
        fusion
            .on_estimate(&e, &front, &frame)
            .apply(&e, &mut front, &mut frame);
    }
    (fusion, front, t)
}

fn bench(c: &mut Criterion) {
    let ltp = LocalTangentPlane::new(Wgs84::new(40.48, -3.36, 640.0)).expect("origin");
    let g = ltp.wgs84_from_enu(Enu::new(120.0, 80.0, 0.0));
    let fix = GpsFix {
        lat_deg: Some(g.lat_deg),
        lon_deg: Some(g.lon_deg),
        quality: FixQuality::Gps,
        valid: true,
        hdop: Some(1.2),
        sigma: Some(GstSigma {
            lat_m: 1.5,
            lon_m: 1.2,
            alt_m: None,
        }),
        ..GpsFix::empty(Timestamp::default())
    };
    let cfg = GpsConfig::default();
    c.bench_function("gps measurement (epoch to ENU + covariance)", |b| {
        b.iter(|| measurement(black_box(&fix), &ltp, &cfg))
    });

    let (fusion, front, t) = state();
    assert!(fusion.stats.fused > 50, "{:?}", fusion.stats);
    let next = t + 1.0;
    c.bench_function("a fix's node: high level and gps fusion", |b| {
        b.iter_batched(
            || (fusion.clone(), front.clone()),
            |(mut fusion, mut front)| {
                let e = estimate(
                    next,
                    &Pose2::IDENTITY,
                    Some(handover(&Pose2::new(0.0, 10.0, 0.0))),
                );
                let mut frame = front.on_estimate(&e);
                fusion
                    .on_estimate(&e, &front, &frame)
                    .apply(&e, &mut front, &mut frame);
                black_box(frame.world_from_vehicle)
            },
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
