//! Consistency of the filter: average NEES of the planar pose `(x, z, ψ)` over 20 seeded runs
//! against the two-sided 95 % χ² band `[χ²_0.025(60)/20, χ²_0.975(60)/20]`.
//!
//! Street run (the must-show): points on both sides of the true path (a corridor 3-12 m to
//! each side, from 1.2 m below to 6 m above the camera, extended 45 m before the start and after
//! the end). Truth: the filter's own turning planar motion model with random impulses
//! (σ_a = 1.5 m/s², σ_α = 0.5 rad/s², `Δt = 1/30 s`, 10 m/s). Measurements: the true stereo
//! pixels of the thesis rig at 320x240 plus Gaussian noise of the low level's measured match
//! noise, triangulated (or, for the pixel model, used as they are). A landmark is visible when
//! its true position projects into both images 10 px inside the border at a depth of 2 m to
//! the setup's maximum; random visible points are added while fewer than 12 are visible,
//! landmarks are removed when they leave the view. The filter starts at the truth with
//! `P = 0`; the first landmark is `known` and given its exact position (what `known` asserts).

use crate::camera::testutil::thesis_rig;
use crate::camera::{triangulate, StereoRig};
use crate::rng::SplitMix64;
use crate::slam::lowlevel::config::MeasurementModel;
use crate::slam::lowlevel::ekf_update::{PixelMeasurement, PointMeasurement};
use crate::slam::lowlevel::measurement::{
    d_h_d_landmark, d_h_d_pose, landmark_in_vehicle, triangulation_covariance_at,
};
use crate::slam::lowlevel::motion::{apply_motion, apply_motion_turning};
use crate::slam::lowlevel::state::yaw_rad;
use crate::slam::{Ekf, LandmarkId, MotionNoise, VehicleState};
use nalgebra::{Matrix3, Matrix4, SMatrix, Vector2, Vector3, Vector4};
use std::f64::consts::PI;

const RUNS: u64 = 20;
const FRAMES: usize = 300;
const DT_S: f64 = 1.0 / 30.0;
const NOISE: MotionNoise = MotionNoise {
    sigma_accel_mps2: 1.5,
    sigma_yaw_accel_radps2: 0.5,
};
const SIGMA_PX: f64 = 1.0;
const MARGIN_PX: f64 = 10.0;
const MIN_DEPTH_M: f64 = 2.0;
const MIN_VISIBLE: usize = 12;
/// The standard normal's 0.975 quantile.
const Z_975: f64 = 1.959_963_984_540_054;

/// Wilson-Hilferty: `χ²_p(k) ≈ k·(1 − 2/(9k) + z_p·√(2/(9k)))³`.
fn chi2_quantile(z_p: f64, dof: f64) -> f64 {
    let c = 2.0 / (9.0 * dof);
    dof * (1.0 - c + z_p * c.sqrt()).powi(3)
}

/// Fraction of frames whose run-averaged NEES lies in the 95 % band for 3 dof and `RUNS` runs.
fn fraction_in_band(average: &[f64]) -> f64 {
    let dof = 3.0 * RUNS as f64;
    let band = chi2_quantile(-Z_975, dof) / RUNS as f64..=chi2_quantile(Z_975, dof) / RUNS as f64;
    average.iter().filter(|v| band.contains(v)).count() as f64 / average.len() as f64
}

/// Planar NEES `eᵀ·Σ⁻¹·e`, `e = (x, z, ψ)_true − (x, z, ψ)_est`; ∞ while `Σ` is singular.
fn planar_nees(truth: &VehicleState, ekf: &Ekf) -> f64 {
    let est = ekf.vehicle();
    let dyaw = yaw_rad(&truth.q_submap_from_vehicle) - yaw_rad(&est.q_submap_from_vehicle);
    let e = Vector3::new(
        truth.p_submap_m.x - est.p_submap_m.x,
        truth.p_submap_m.z - est.p_submap_m.z,
        (dyaw + PI).rem_euclid(2.0 * PI) - PI,
    );
    let sigma = ekf.vehicle_pose_covariance_planar();
    sigma
        .cholesky()
        .map_or(f64::INFINITY, |c| e.dot(&c.solve(&e)))
}

fn true_trajectory(
    rng: &mut SplitMix64,
    v0_mps: f64,
    noise: &MotionNoise,
    turning: bool,
) -> Vec<VehicleState> {
    let mut s = VehicleState::at_origin(Vector3::new(0.0, 0.0, v0_mps), Vector3::zeros());
    let mut out = vec![s];
    for _ in 0..FRAMES {
        let n = Vector2::new(
            noise.sigma_accel_mps2 * DT_S * rng.normal(),
            noise.sigma_yaw_accel_radps2 * DT_S * rng.normal(),
        );
        s = if turning {
            apply_motion_turning(&s, DT_S, &n)
        } else {
            apply_motion(&s, DT_S, &n)
        };
        out.push(s);
    }
    out
}

/// Corridor points every 0.4 m of path on each side.
fn corridor(rng: &mut SplitMix64, truth: &[VehicleState]) -> Vec<Vector3<f64>> {
    let dir = |s: &VehicleState| s.v_submap_mps.normalize();
    let (first, last) = (truth[0], truth[truth.len() - 1]);
    let mut stations: Vec<(Vector3<f64>, Vector3<f64>)> = (1..=225)
        .rev()
        .map(|k| {
            (
                first.p_submap_m - dir(&first) * (f64::from(k) * 0.2),
                dir(&first),
            )
        })
        .collect();
    stations.extend(truth.iter().map(|s| (s.p_submap_m, dir(s))));
    stations.extend((1..=225).map(|k| {
        (
            last.p_submap_m + dir(&last) * (f64::from(k) * 0.2),
            dir(&last),
        )
    }));
    let mut points = Vec::new();
    let mut travelled = 0.0;
    for w in stations.windows(2) {
        travelled += (w[1].0 - w[0].0).norm();
        while travelled >= 0.4 {
            travelled -= 0.4;
            let (p, d) = w[1];
            let side = Vector3::new(d.z, 0.0, -d.x);
            for sign in [-1.0, 1.0] {
                let lateral = sign * rng.range(3.0, 12.0);
                let offset =
                    d * rng.range(-0.2, 0.2) + Vector3::new(0.0, rng.range(-6.0, 1.2), 0.0);
                points.push(p + side * lateral + offset);
            }
        }
    }
    points
}

/// True `(uL, vL, uR, vR)` of a point visible at a depth of 2 m to `max_depth_m`.
fn visible(
    rig: &StereoRig,
    s: &VehicleState,
    y: &Vector3<f64>,
    max_depth_m: f64,
) -> Option<Vector4<f64>> {
    let h = landmark_in_vehicle(s, y);
    if !(MIN_DEPTH_M..=max_depth_m).contains(&h.z) {
        return None;
    }
    let (l, r) = rig.project_stereo(&h)?;
    (rig.left.contains(l, MARGIN_PX) && rig.right.contains(r, MARGIN_PX))
        .then(|| Vector4::new(l.x, l.y, r.x, r.y))
}

/// Triangulation of the true pixels plus `N(0, σ²)` noise: `(z, R at the measured pixels)`.
fn measure(
    rig: &StereoRig,
    rng: &mut SplitMix64,
    px: &Vector4<f64>,
) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    let n = px + Vector4::from_fn(|_, _| SIGMA_PX * rng.normal());
    let t = triangulate(rig, Vector2::new(n[0], n[1]), Vector2::new(n[2], n[3])).ok()?;
    Some((t.p_left, t.covariance(SIGMA_PX)))
}

/// How the street run's filter is set up.
#[derive(Clone, Copy, Debug)]
struct Setup {
    /// Pixel noise of the simulated matches and the filter's `σ`, px.
    sigma_px: f64,
    /// Farthest visible (and so initialised) landmark, metres.
    max_depth_m: f64,
    first_estimate_jacobians: bool,
    model: MeasurementModel,
}

/// True pixels plus `N(0, σ²)` noise.
fn noisy(rng: &mut SplitMix64, px: &Vector4<f64>, sigma_px: f64) -> Vector4<f64> {
    px + Vector4::from_fn(|_, _| sigma_px * rng.normal())
}

/// What one street run gives.
struct StreetRun {
    /// Planar NEES for frames 1..=FRAMES.
    nees: Vec<f64>,
    /// Estimated over true path length, `Σ|p̂ₖ − p̂ₖ₋₁| / Σ|pₖ − pₖ₋₁|`.
    path_ratio: f64,
}

/// One street run: truth and filter both use the turning motion model (the low level's
/// default); `R` of a triangulated point is evaluated at the prediction, as the low level does
/// (see [`triangulation_covariance_at`]).
fn street_run(seed: u64, setup: Setup) -> StreetRun {
    let rig = thesis_rig(320, 240);
    let sigma = setup.sigma_px;
    let mut rng = SplitMix64::new(seed, 0);
    let truth = true_trajectory(&mut rng, 10.0, &NOISE, true);
    let world = corridor(&mut rng, &truth);
    let mut ekf = Ekf::new(truth[0], SMatrix::zeros());
    ekf.set_velocity_turns_with_heading(true);
    ekf.set_first_estimate_jacobians(setup.first_estimate_jacobians);
    let visible = |s: &VehicleState, y: &Vector3<f64>| visible(&rig, s, y, setup.max_depth_m);
    let mut map: Vec<(LandmarkId, usize)> = Vec::new();
    let mut nees = Vec::with_capacity(FRAMES);
    let (mut estimated_m, mut true_m) = (0.0, 0.0);
    for (k, s_true) in truth.iter().enumerate() {
        let before = ekf.vehicle().p_submap_m;
        if k > 0 {
            ekf.predict(DT_S, &NOISE).expect("valid step");
            let vehicle = ekf.vehicle();
            let (mut points, mut pixels, mut gone) = (Vec::new(), Vec::new(), Vec::new());
            for &(id, wi) in &map {
                let Some(px) = visible(s_true, &world[wi]) else {
                    gone.push(id);
                    continue;
                };
                let z_px = noisy(&mut rng, &px, sigma);
                match setup.model {
                    MeasurementModel::Point => {
                        let Ok(t) = triangulate(
                            &rig,
                            Vector2::new(z_px[0], z_px[1]),
                            Vector2::new(z_px[2], z_px[3]),
                        ) else {
                            continue;
                        };
                        let r = ekf
                            .predicted_measurement(id)
                            .and_then(|h| triangulation_covariance_at(&rig, &h, sigma));
                        if let Some(r) = r {
                            points.push(PointMeasurement {
                                id,
                                z_vehicle_m: t.p_left,
                                r,
                            });
                        }
                    }
                    MeasurementModel::Pixels => {
                        // As `slam::lowlevel::track`: `∂u/∂h` at the prediction, `∂h/∂pose` at the
                        // linearisation point.
                        let y = ekf.landmark(id).expect("in the map");
                        let y_lin = ekf.linearisation_point(id).expect("in the map");
                        let h = landmark_in_vehicle(&vehicle, &y);
                        let Some((predicted_px, d_px_d_h)) = rig.project_stereo_with_jacobian(&h)
                        else {
                            continue;
                        };
                        let d_pose = d_px_d_h * d_h_d_pose(&vehicle, &y_lin);
                        let d_landmark = d_px_d_h * d_h_d_landmark(&vehicle);
                        pixels.push(PixelMeasurement {
                            id,
                            z_px,
                            predicted_px,
                            d_pose,
                            d_landmark,
                            r: Matrix4::identity() * sigma * sigma,
                        });
                    }
                }
            }
            match setup.model {
                MeasurementModel::Point => ekf.update(&points).map(|_| ()),
                MeasurementModel::Pixels => ekf.update_pixels(&pixels).map(|_| ()),
            }
            .expect("update");
            for id in gone {
                ekf.remove_landmark(id);
                map.retain(|&(m, _)| m != id);
            }
        }
        let mut candidates: Vec<usize> = (0..world.len())
            .filter(|wi| !map.iter().any(|&(_, m)| m == *wi))
            .filter(|&wi| visible(s_true, &world[wi]).is_some())
            .collect();
        while map.len() < MIN_VISIBLE && !candidates.is_empty() {
            let wi = candidates.swap_remove((rng.uniform() * candidates.len() as f64) as usize);
            let known = k == 0 && map.is_empty();
            let (z, r) = if known {
                (landmark_in_vehicle(s_true, &world[wi]), Matrix3::zeros())
            } else {
                let px = visible(s_true, &world[wi]).expect("candidate is visible");
                let n = noisy(&mut rng, &px, sigma);
                let Ok(t) = triangulate(&rig, Vector2::new(n[0], n[1]), Vector2::new(n[2], n[3]))
                else {
                    continue;
                };
                (t.p_left, t.covariance(sigma))
            };
            map.push((ekf.add_landmark(&z, &r, known).expect("finite"), wi));
        }
        if k > 0 {
            nees.push(planar_nees(s_true, &ekf));
            estimated_m += (ekf.vehicle().p_submap_m - before).norm();
            true_m += (s_true.p_submap_m - truth[k - 1].p_submap_m).norm();
        }
    }
    StreetRun {
        nees,
        path_ratio: estimated_m / true_m,
    }
}

fn average<F: Fn(u64) -> Vec<f64>>(run: F) -> Vec<f64> {
    let mut sum = vec![0.0; FRAMES];
    for seed in 0..RUNS {
        for (acc, v) in sum.iter_mut().zip(run(1000 + seed)) {
            *acc += v / RUNS as f64;
        }
    }
    sum
}

#[test]
fn wilson_hilferty_matches_the_chi_square_table() {
    assert!((chi2_quantile(-Z_975, 60.0) - 40.48).abs() < 0.02);
    assert!((chi2_quantile(Z_975, 60.0) - 83.30).abs() < 0.02);
}

fn street_fraction(setup: Setup) -> f64 {
    let avg = average(|seed| street_run(seed, setup).nees);
    let fraction = fraction_in_band(&avg);
    let every_30th: Vec<String> = avg.iter().step_by(30).map(|v| format!("{v:.2}")).collect();
    eprintln!(
        "{setup:?}: fraction in band {fraction:.3}; NEES every 30th frame: {}",
        every_30th.join(" ")
    );
    fraction
}

/// Pixel noise of the street runs: the low level's matches on rendered drives have
/// `Σ NIS / Σ dof ≈ 0.3` with its `pixel_sigma = 0.5` (`navgate replay` reports `nis_per_dof`),
/// so their own noise is about `0.5·√0.3 ≈ 0.27` px.
const MATCH_SIGMA_PX: f64 = 0.3;

/// The must-show: with first-estimates Jacobians the point-measurement filter is consistent;
/// with the thesis's relinearised Jacobians the same runs are over-confident in yaw (average
/// NEES climbing to ~8 by frame 300). Landmarks within 20 m: beyond, a 0.3 px match gives
/// under 3.6 px of disparity and the triangulated point is no longer near-Gaussian (at 40 m:
/// 0.66 with first estimates, 0.76 without; see `survey`).
#[test]
fn street_run_planar_nees_is_in_the_95_percent_band_on_90_percent_of_frames() {
    let setup = Setup {
        sigma_px: MATCH_SIGMA_PX,
        max_depth_m: 20.0,
        first_estimate_jacobians: true,
        model: MeasurementModel::Point,
    };
    let fraction = street_fraction(setup);
    assert!(
        fraction >= 0.9,
        "fraction of frames in the band {fraction:.3}"
    );
    let relinearised = street_fraction(Setup {
        first_estimate_jacobians: false,
        ..setup
    });
    assert!(
        relinearised < 0.6,
        "the thesis's Jacobians are consistent after all ({relinearised:.3}): revisit the default"
    );
}

#[test]
#[ignore = "survey: prints the street-run fraction of each setup (about 10 s)"]
fn survey() {
    for model in [MeasurementModel::Point, MeasurementModel::Pixels] {
        for first_estimate_jacobians in [false, true] {
            for max_depth_m in [20.0, 40.0] {
                for sigma_px in [0.3, 0.5] {
                    street_fraction(Setup {
                        sigma_px,
                        max_depth_m,
                        first_estimate_jacobians,
                        model,
                    });
                }
            }
        }
    }
}

/// Impulses of the manoeuvring-at-rest run.
const SLOW_NOISE: MotionNoise = MotionNoise {
    sigma_accel_mps2: 0.5,
    sigma_yaw_accel_radps2: 0.1,
};

/// Benign regime: the vehicle starts at rest and manoeuvres gently (σ_a = 0.5 m/s²,
/// σ_α = 0.1 rad/s², so it keeps facing the landmarks); 12 persistent
/// landmarks 5-15 m ahead are measured every frame with Gaussian 3D noise whose covariance is
/// the triangulation covariance at the true point. Exercises predict, the known landmark,
/// initialisation and the stacked update together where linearisation errors are small.
fn persistent_run(seed: u64) -> Vec<f64> {
    let rig = thesis_rig(320, 240);
    let mut rng = SplitMix64::new(seed, 1);
    let truth = true_trajectory(&mut rng, 0.0, &SLOW_NOISE, false);
    let world: Vec<Vector3<f64>> = (0..12)
        .map(|_| {
            Vector3::new(
                rng.range(-5.0, 5.0),
                rng.range(-2.0, 1.0),
                rng.range(5.0, 15.0),
            )
        })
        .collect();
    let mut gaussian = |s: &VehicleState, y: &Vector3<f64>| {
        let h = landmark_in_vehicle(s, y);
        let r = triangulation_covariance_at(&rig, &h, SIGMA_PX)?;
        Some((
            h + r.cholesky()?.l() * Vector3::from_fn(|_, _| rng.normal()),
            r,
        ))
    };
    let mut ekf = Ekf::new(truth[0], SMatrix::zeros());
    let mut ids = Vec::new();
    for (i, y) in world.iter().enumerate() {
        let (z, r) = match i {
            0 => (landmark_in_vehicle(&truth[0], y), Matrix3::zeros()),
            _ => gaussian(&truth[0], y).expect("in front"),
        };
        ids.push(ekf.add_landmark(&z, &r, i == 0).expect("finite"));
    }
    let mut nees = Vec::with_capacity(FRAMES);
    for s_true in &truth[1..] {
        ekf.predict(DT_S, &SLOW_NOISE).expect("valid step");
        let measurements: Vec<PointMeasurement> = ids
            .iter()
            .zip(&world)
            .filter_map(|(&id, y)| {
                let (z_vehicle_m, r) = gaussian(s_true, y)?;
                Some(PointMeasurement { id, z_vehicle_m, r })
            })
            .collect();
        ekf.update(&measurements).expect("update");
        nees.push(planar_nees(s_true, &ekf));
    }
    nees
}

#[test]
fn persistent_landmarks_with_gaussian_point_noise_are_consistent() {
    let avg = average(persistent_run);
    let fraction = fraction_in_band(&avg);
    eprintln!("persistent landmarks: fraction of frames in the 95 % band {fraction:.3}");
    assert!(fraction >= 0.9, "fraction {fraction:.3}");
}

/// Filter-independent: information-form fusion of `n` triangulations of one static point.
/// Returns the average NEES after 1, 10 and 100 fusions over 200 trials.
fn fused_triangulation_nees(depth_m: f64, r_at_estimate: bool) -> [f64; 3] {
    let rig = thesis_rig(320, 240);
    let mut rng = SplitMix64::new(77, depth_m as u64);
    let p = Vector3::new(0.3 * depth_m, 0.1 * depth_m, depth_m);
    let (l, r) = rig.project_stereo(&p).expect("in view");
    let px = Vector4::new(l.x, l.y, r.x, r.y);
    let mut nees = [0.0; 3];
    for _ in 0..200 {
        let (mut info, mut info_z, mut est) = (Matrix3::zeros(), Vector3::zeros(), p);
        let mut fused = 0;
        while fused < 100 {
            let Some((z, mut r)) = measure(&rig, &mut rng, &px) else {
                continue;
            };
            if r_at_estimate && fused > 0 {
                r = triangulation_covariance_at(&rig, &est, SIGMA_PX).unwrap_or(r);
            }
            let r_inv = r.try_inverse().expect("positive definite");
            info += r_inv;
            info_z += r_inv * z;
            est = info.try_inverse().expect("positive definite") * info_z;
            fused += 1;
            if let Some(slot) = [1, 10, 100].iter().position(|&c| c == fused) {
                nees[slot] += (est - p).dot(&(info * (est - p))) / 200.0;
            }
        }
    }
    nees
}

#[test]
fn fused_triangulations_are_consistent_only_with_r_at_the_estimate() {
    for depth_m in [3.0, 10.0] {
        let at_measured = fused_triangulation_nees(depth_m, false);
        let at_estimate = fused_triangulation_nees(depth_m, true);
        eprintln!("{depth_m} m: NEES after 1/10/100 fusions, R at the measured pixels {at_measured:.2?}, at the estimate {at_estimate:.2?}");
        assert!(at_measured[2] > 10.0, "{at_measured:?}");
        assert!(at_estimate.iter().all(|&v| v < 4.5), "{at_estimate:?}");
    }
}

mod scale;
