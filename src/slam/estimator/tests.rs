use super::*;
use crate::nmea::EpochDecoder;
use crate::sim::gps_model::nmea_out::{epoch_lines, receiver_emit_config};
use crate::sim::gps_model::simulate;
use crate::sim::render::RenderOptions;
use crate::sim::scenario::Scenario;
use crate::sim::texture::Photos;
use crate::sim::world::SimWorld;

/// Frames of the drive used below (12 s of `city-loop` at 30 fps, 320×240: the alignment
/// needs 7 s, the first fused fix comes after).
const FRAMES: usize = 360;

struct Drive {
    rig: StereoRig,
    frames: Vec<(f64, GrayImage, GrayImage)>,
    /// `(t_s, fix)`, one per receiver epoch.
    fixes: Vec<(f64, GpsFix)>,
    origin: LocalTangentPlane,
    dashboard_rows: u32,
    /// The true (east, north) of the left camera at each frame, metres.
    truth_en_m: Vec<(f64, f64)>,
}

/// `frames` frames of the drive and the receiver's fixes over [`FRAMES`].
fn drive(frames: usize) -> Drive {
    let sc = Scenario::builtin("city-loop")
        .expect("city-loop is built in")
        .expect("city-loop parses");
    let rig = StereoRig::thesis(320, 240);
    let world = SimWorld::new(&sc, &rig, &Photos::procedural(17), RenderOptions::default());
    let mut exposure = world.warm_up_exposure_at(0);
    let frames: Vec<(f64, GrayImage, GrayImage)> = (0..frames)
        .map(|k| {
            let (l, r) = world.render(k, exposure);
            exposure = world.next_exposure(exposure, &l);
            (k as f64 / world.fps, l, r)
        })
        .collect();
    let o = sc.origin;
    let origin =
        LocalTangentPlane::new(Wgs84::new(o.lat_deg, o.lon_deg, 0.0)).expect("a valid origin");
    let track = simulate(&sc, &world.city, &world.route, FRAMES as f64 / world.fps);
    let emit = receiver_emit_config();
    let mut fixes = Vec::new();
    for epoch in &track.epochs {
        let text: String = epoch_lines(epoch, &origin, 0.0, &emit).concat();
        let (decoded, _, _) = EpochDecoder::decode_all(text.as_bytes(), false);
        fixes.extend(decoded.into_iter().map(|f| (epoch.t_s, f)));
    }
    let truth_en_m = frames
        .iter()
        .map(|(t, _, _)| {
            let p = crate::sim::truth::truth_at(&world.route, &origin, *t);
            (p.east_m, p.north_m)
        })
        .collect();
    Drive {
        rig,
        frames,
        truth_en_m,
        fixes,
        origin,
        dashboard_rows: SimWorld::dashboard_rows(&sc, &rig),
    }
}

/// Everything a run gives, for comparing runs.
#[derive(Debug, PartialEq)]
struct Run {
    world: Vec<Option<Pose2>>,
    placed: Vec<Option<Placement>>,
    stats: EstimatorStats,
}

/// The drive through the estimator with the graph inline; `fixes_ahead`: every fix queued
/// before the first frame (a replay) rather than as its time comes (live).
fn run(d: &Drive, cfg: &EstimatorConfig, fixes_ahead: bool) -> Run {
    let (mut est, topo) = Estimator::new(d.rig, cfg, d.dashboard_rows).expect("a valid config");
    let mut topo = topo.expect("the high level runs");
    est.set_origin(d.origin);
    let mut next_fix = 0;
    if fixes_ahead {
        for (t, f) in &d.fixes {
            est.on_fix(*t, f).expect("a usable fix");
        }
        next_fix = d.fixes.len();
    }
    let mut out = Run {
        world: Vec::new(),
        placed: Vec::new(),
        stats: EstimatorStats::default(),
    };
    for (t_s, l, r) in &d.frames {
        while let Some((t, f)) = d.fixes.get(next_fix).filter(|(t, _)| t <= t_s) {
            est.on_fix(*t, f).expect("a usable fix");
            next_fix += 1;
        }
        let frame = est.step(l, r, *t_s);
        out.world
            .push(frame.high.as_ref().map(|h| h.world_from_vehicle));
        out.placed.push(frame.placement);
        run_inline(&mut est, &mut topo, frame.jobs);
    }
    for (t, f) in &d.fixes[next_fix..] {
        est.on_fix(*t, f).expect("a usable fix");
    }
    out.stats = est.stats();
    out
}

/// Two runs are the same, frame by frame (the first difference named).
fn assert_same(a: &Run, b: &Run, what: &str) {
    for (k, (x, y)) in a.world.iter().zip(&b.world).enumerate() {
        assert_eq!(x, y, "{what}: world pose of frame {k}");
    }
    for (k, (x, y)) in a.placed.iter().zip(&b.placed).enumerate() {
        assert_eq!(x, y, "{what}: placement of frame {k}");
    }
    assert_eq!(a.stats, b.stats, "{what}");
}

#[test]
fn the_estimator_fuses_gps_reproducibly_whether_fixes_come_ahead_or_live() {
    let d = drive(FRAMES);
    assert!(d.fixes.len() >= 7, "{} fixes", d.fixes.len());
    let cfg = EstimatorConfig::default();
    let ahead = run(&d, &cfg, true);
    let again = run(&d, &cfg, true);
    let live = run(&d, &cfg, false);
    assert_same(&ahead, &again, "an inline run is deterministic");
    assert_same(
        &ahead,
        &live,
        "a fix queued ahead is fused as one that comes live",
    );
    assert_eq!(ahead.stats.frames, FRAMES as u64);
    assert!(ahead.stats.gps.fused >= 1, "{:?}", ahead.stats.gps);
    assert!(ahead.stats.gps.aligned_at_s.is_some());
    // Placed from the alignment on, on the globe near the origin.
    let placed: Vec<&Placement> = ahead.placed.iter().flatten().collect();
    assert!(!placed.is_empty());
    let last = placed[placed.len() - 1];
    assert!(last.gps_fused);
    let (e, n) = d.truth_en_m[FRAMES - 1];
    let off_m = (last.enu_from_vehicle.x - e).hypot(last.enu_from_vehicle.z - n);
    assert!(off_m < 5.0, "{off_m:.2} m from the truth");
    let back = d.origin.enu_from_wgs84(last.wgs84);
    assert!((back.e_m - last.enu_from_vehicle.x).abs() < 1e-6);
    assert!(last.sigma_en_m.0.is_finite() && last.sigma_en_m.0 > 0.0);
}

#[test]
fn without_fusion_a_fix_is_refused_and_counted() {
    let d = drive(1);
    let cfg = EstimatorConfig::new(true, false);
    let (mut est, _) = Estimator::new(d.rig, &cfg, 0).expect("a valid config");
    let err = est.on_fix(0.0, &d.fixes[0].1).expect_err("fusion off");
    assert!(matches!(err, EstimatorError::FusionOff));
    assert_eq!(est.stats().fixes_unusable, 1);
    let (l, r) = (&d.frames[0].1, &d.frames[0].2);
    let frame = est.step(l, r, 0.0);
    assert!(frame.high.is_some() && frame.placement.is_none());
}

#[test]
fn the_first_measured_fix_is_the_origin_unless_one_is_set() {
    let d = drive(1);
    let (mut est, _) =
        Estimator::new(d.rig, &EstimatorConfig::default(), 0).expect("a valid config");
    let mut invalid = d.fixes[0].1.clone();
    invalid.valid = false;
    assert!(est.on_fix(0.0, &invalid).is_err());
    assert!(est.origin().is_none(), "an invalid fix is no origin");
    est.on_fix(0.0, &d.fixes[0].1).expect("a usable fix");
    let o = est.origin().expect("an origin").origin();
    assert_eq!(Some(o.lat_deg), d.fixes[0].1.lat_deg);
}

#[test]
fn the_config_names_what_is_wrong() {
    let rig = StereoRig::thesis(320, 240);
    let mut cfg = EstimatorConfig::new(false, true);
    let err = Estimator::new(rig, &cfg, 0)
        .err()
        .expect("fusion without the high level");
    assert!(matches!(err, EstimatorError::FusionWithoutHighLevel));
    cfg.high_level = true;
    cfg.lowlevel.patch_size = 8;
    let err = Estimator::new(rig, &cfg, 0).err().expect("an even patch");
    assert!(err.to_string().starts_with("slam.patch_size"), "{err}");
    cfg.lowlevel.patch_size = 11;
    cfg.fusion.gate_chi2 = -1.0;
    let err = Estimator::new(rig, &cfg, 0).err().expect("a negative gate");
    assert!(err.to_string().starts_with("fusion.gate_chi2"), "{err}");
}
