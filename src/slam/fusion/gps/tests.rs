use super::*;
use crate::geo::Enu;
use crate::nmea::{FixQuality, GstSigma};
use crate::time::Timestamp;
use proptest::prelude::*;

const ORIGIN: Wgs84 = Wgs84::new(40.4818, -3.3643, 640.0);

fn ltp() -> LocalTangentPlane {
    LocalTangentPlane::new(ORIGIN).expect("valid origin")
}

/// A valid GPS fix at `(east, north)` of [`ORIGIN`] with `hdop`.
fn fix_at(e_m: f64, n_m: f64, hdop: Option<f64>) -> GpsFix {
    let p = ltp().wgs84_from_enu(Enu::new(e_m, n_m, 0.0));
    GpsFix {
        lat_deg: Some(p.lat_deg),
        lon_deg: Some(p.lon_deg),
        quality: FixQuality::Gps,
        valid: true,
        hdop,
        ..GpsFix::empty(Timestamp::default())
    }
}

#[test]
fn hdop_times_uere_is_the_horizontal_radius() {
    let cfg = GpsConfig::default();
    let m = measurement(&fix_at(120.0, -35.0, Some(1.5)), &ltp(), &cfg).expect("measurement");
    assert!(
        (m.en_m - Vector2::new(120.0, -35.0)).norm() < 1e-6,
        "{}",
        m.en_m
    );
    // √(σx² + σy²) = HDOP · UERE, σx = σy (eq. 5.22-5.23).
    let radius = (m.cov_m2[(0, 0)] + m.cov_m2[(1, 1)]).sqrt();
    assert!((radius - 1.5 * 7.22).abs() < 1e-9, "{radius}");
    assert_eq!(m.cov_m2[(0, 0)], m.cov_m2[(1, 1)]);
    assert_eq!(m.cov_m2[(0, 1)], 0.0);
    assert!(!m.from_gst);
}

#[test]
fn the_receivers_gst_sigma_is_preferred_unless_switched_off() {
    let mut fix = fix_at(0.0, 0.0, Some(2.0));
    fix.sigma = Some(GstSigma {
        lat_m: 3.0,
        lon_m: 1.5,
        alt_m: Some(6.0),
    });
    let m = measurement(&fix, &ltp(), &GpsConfig::default()).expect("measurement");
    assert!(m.from_gst);
    assert_eq!(m.cov_m2, Matrix2::new(2.25, 0.0, 0.0, 9.0), "east = lon");
    let hdop_only = GpsConfig {
        use_gst: false,
        ..GpsConfig::default()
    };
    let m = measurement(&fix, &ltp(), &hdop_only).expect("measurement");
    assert!(!m.from_gst);
    assert!((m.cov_m2[(0, 0)] - (2.0 * 7.22) * (2.0 * 7.22) / 2.0).abs() < 1e-9);
    // A zero GST σ (some receivers send 0.0 before they converge) falls back to HDOP.
    fix.sigma = Some(GstSigma {
        lat_m: 0.0,
        lon_m: 0.0,
        alt_m: None,
    });
    let m = measurement(&fix, &ltp(), &GpsConfig::default()).expect("measurement");
    assert!(!m.from_gst);
}

#[test]
fn unusable_fixes_say_why() {
    let cfg = GpsConfig::default();
    let mut invalid = fix_at(0.0, 0.0, Some(1.0));
    invalid.valid = false;
    assert_eq!(measurement(&invalid, &ltp(), &cfg), Err(GpsError::Invalid));
    let mut estimated = fix_at(0.0, 0.0, Some(1.0));
    estimated.quality = FixQuality::Estimated;
    assert!(matches!(
        measurement(&estimated, &ltp(), &cfg),
        Err(GpsError::NotMeasured(_))
    ));
    let mut no_pos = fix_at(0.0, 0.0, Some(1.0));
    no_pos.lat_deg = None;
    assert_eq!(
        measurement(&no_pos, &ltp(), &cfg),
        Err(GpsError::NoPosition)
    );
    assert_eq!(
        measurement(&fix_at(0.0, 0.0, None), &ltp(), &cfg),
        Err(GpsError::NoUncertainty)
    );
    assert!(matches!(
        measurement(&fix_at(0.0, 0.0, Some(0.0)), &ltp(), &cfg),
        Err(GpsError::BadUncertainty { .. })
    ));
}

#[test]
fn a_bad_config_names_its_key() {
    let bad = GpsConfig {
        uere_95_m: -1.0,
        ..GpsConfig::default()
    };
    let e = bad.validate().expect_err("negative UERE");
    assert!(e.to_string().starts_with("fusion.uere_95_m = -1"), "{e}");
    let bad = GpsConfig {
        gate_chi2: f64::NAN,
        ..GpsConfig::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(GpsError::Config {
            key: "gate_chi2",
            ..
        })
    ));
    GpsConfig::default().validate().expect("defaults are valid");
}

fn gps(en: [f64; 2], sigma_m: f64) -> GpsMeasurement {
    GpsMeasurement {
        en_m: Vector2::new(en[0], en[1]),
        cov_m2: Matrix2::identity() * sigma_m * sigma_m,
        from_gst: false,
        velocity_en_mps: None,
    }
}

#[test]
fn equal_uncertainties_fuse_to_the_midpoint_with_half_the_covariance() {
    let x_p = Vector2::new(10.0, 0.0);
    let p_p = Matrix2::identity() * 4.0;
    let Fusion::Fused { en_m, cov_m2, nis } = fuse(&x_p, &p_p, &gps([12.0, 2.0], 2.0), 0.0) else {
        panic!("no gate")
    };
    assert!((en_m - Vector2::new(11.0, 1.0)).norm() < 1e-12);
    assert!((cov_m2 - Matrix2::identity() * 2.0).norm() < 1e-12);
    // ν = (2, 2), S = 8·I: NIS = 8/8 = 1.
    assert!((nis - 1.0).abs() < 1e-12);
}

#[test]
fn the_gate_rejects_a_multipath_jump_and_passes_an_ordinary_fix() {
    let x_p = Vector2::new(0.0, 0.0);
    let p_p = Matrix2::identity() * 1.0;
    let gate = GpsConfig::default().gate_chi2;
    // 40 m off with σ 5 m: NIS = 1600 / 26 ≈ 62.
    assert!(matches!(
        fuse(&x_p, &p_p, &gps([40.0, 0.0], 5.0), gate),
        Fusion::Rejected { nis } if nis > 60.0
    ));
    assert!(matches!(
        fuse(&x_p, &p_p, &gps([6.0, 3.0], 5.0), gate),
        Fusion::Fused { .. }
    ));
    // Off, as in the thesis, every fix is fused.
    assert!(matches!(
        fuse(&x_p, &p_p, &gps([40.0, 0.0], 5.0), 0.0),
        Fusion::Fused { .. }
    ));
}

#[test]
fn an_exact_prediction_ignores_the_fix_and_a_lost_one_takes_it() {
    let x_p = Vector2::new(3.0, 4.0);
    let Fusion::Fused { en_m, cov_m2, .. } =
        fuse(&x_p, &Matrix2::zeros(), &gps([9.0, 9.0], 3.0), 0.0)
    else {
        panic!("fused")
    };
    assert_eq!(en_m, x_p);
    assert_eq!(cov_m2, Matrix2::zeros());
    let Fusion::Fused { en_m, cov_m2, .. } = fuse(
        &x_p,
        &(Matrix2::identity() * 1e12),
        &gps([9.0, 9.0], 3.0),
        GpsConfig::default().gate_chi2,
    ) else {
        panic!("fused")
    };
    assert!((en_m - Vector2::new(9.0, 9.0)).norm() < 1e-9);
    assert!((cov_m2 - Matrix2::identity() * 9.0).norm() < 1e-6);
}

#[test]
fn heading_needs_a_baseline() {
    let a = Vector2::new(0.0, 0.0);
    let north = heading_from_fused(&a, &Vector2::new(0.0, 10.0), 5.0).expect("10 m");
    assert!((north - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert_eq!(heading_from_fused(&a, &Vector2::new(1.0, 1.0), 5.0), None);
}

fn spd() -> impl Strategy<Value = Matrix2<f64>> {
    (0.01f64..100.0, 0.01f64..100.0, -1.0f64..1.0).prop_map(|(a, b, r)| {
        let c = r * 0.95 * (a * b).sqrt();
        Matrix2::new(a, c, c, b)
    })
}

proptest! {
    /// The fused covariance equals `P_p − P_p·S⁻¹·P_p` (eq. 5.29), is symmetric, and is no larger
    /// than either input (`P_f ≤ P_p`, `P_f ≤ P_gps` in the Loewner order).
    #[test]
    fn fusion_never_adds_uncertainty(p_p in spd(), r in spd(), dx in -50.0f64..50.0, dy in -50.0f64..50.0) {
        let m = GpsMeasurement { en_m: Vector2::new(dx, dy), cov_m2: r, from_gst: true, velocity_en_mps: None };
        let Fusion::Fused { cov_m2, .. } = fuse(&Vector2::zeros(), &p_p, &m, 0.0) else {
            panic!("no gate");
        };
        let s_inv = (p_p + r).try_inverse().expect("S invertible");
        let textbook = p_p - p_p * s_inv * p_p;
        let scale = p_p.norm().max(r.norm());
        prop_assert!((cov_m2 - textbook).norm() <= 1e-9 * scale);
        prop_assert_eq!(cov_m2[(0, 1)], cov_m2[(1, 0)]);
        for other in [p_p, r] {
            let eig = (other - cov_m2).symmetric_eigen().eigenvalues;
            prop_assert!(eig.min() >= -1e-9 * scale, "P_f exceeds an input: {}", eig);
        }
    }
}
