//! The low-level SLAM on rendered drives (`navgate sim` writes them): it tracks, and bad frames
//! (all black, all white, frozen, wrong size) flag it lost without corrupting the filter, and it
//! recovers when texture returns.

use navgate::drive::GroundTruth;
use navgate::sensors::dataset::{Dataset, OursSource};
use navgate::sensors::{FrameSource, StereoFrame};
use navgate::slam::{LocalEstimate, LowLevel, LowLevelConfig};
use navgate::vision::GrayImage;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

/// A rendered dataset of `seconds` of `scenario`, written once per test binary run.
///
/// The tests run in parallel and several share one drive, so the render is serialised by a lock
/// and written to a staging folder that is renamed into place: no test ever reads a dataset whose
/// frames are still being written.
fn dataset(scenario: &str, seconds: &str) -> PathBuf {
    static RENDER: Mutex<()> = Mutex::new(());
    let _guard = RENDER.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let out = tmp.join(format!("slam-{scenario}-{seconds}"));
    if !out.join("dataset.toml").is_file() {
        let staging = tmp.join(format!(
            "slam-{scenario}-{seconds}.part-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&staging);
        let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
            .args(["sim", "--scenario", scenario, "--seconds", seconds, "--out"])
            .arg(&staging)
            .output()
            .expect("runs navgate sim");
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let _ = std::fs::remove_dir_all(&out);
        std::fs::rename(&staging, &out).expect("move the rendered drive into place");
    }
    out
}

fn load(dir: &Path) -> (OursSource, Vec<StereoFrame>, GroundTruth) {
    let mut src = OursSource::open(dir).expect("dataset");
    let gt = src.ground_truth().expect("ground truth").clone();
    let mut frames = Vec::new();
    while let Some(f) = src.next_frame() {
        frames.push(f.expect("frame"));
    }
    (src, frames, gt)
}

/// The estimate's ground-plane position `(x, z)` in the first camera frame (through the
/// sub-map chain), moved into the ground truth's ENU frame with the first true pose (yaw from
/// east, counter-clockwise).
fn enu(gt: &GroundTruth, e: &LocalEstimate) -> [f64; 2] {
    let p0 = gt.poses()[0];
    let (s, c) = p0.yaw_rad.sin_cos();
    let t = (e.start_from_submap * e.submap_from_vehicle)
        .translation
        .vector;
    [
        p0.east_m + t.z * c + t.x * s,
        p0.north_m + t.z * s - t.x * c,
    ]
}

fn assert_sane(e: &LocalEstimate, slam: &LowLevel) {
    let x = slam.ekf().state_vector();
    assert!(
        x.iter().all(|v| v.is_finite()),
        "frame {}: NaN in the state",
        e.frame
    );
    let p = slam.ekf().covariance();
    assert!(
        p.iter().all(|v| v.is_finite()),
        "frame {}: NaN in P",
        e.frame
    );
    let eig = p.clone().symmetric_eigen().eigenvalues;
    let scale = eig.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    assert!(
        eig.iter().all(|v| *v >= -1e-9 * scale),
        "frame {}: P not PSD (min eigenvalue {})",
        e.frame,
        eig.min()
    );
}

#[test]
fn tracks_a_rendered_street_drive() {
    let dir = dataset("city-loop", "12");
    let (src, frames, gt) = load(&dir);
    // The thesis's matching, the two plane-fitting options and sub-maps of 10 m.
    let configs = [
        ("default", LowLevelConfig::default()),
        (
            "submaps_10m",
            LowLevelConfig {
                submap_length_m: 10.0,
                ..LowLevelConfig::default()
            },
        ),
        (
            "track_refine",
            LowLevelConfig {
                track_refine: true,
                ..LowLevelConfig::default()
            },
        ),
        (
            "stereo_plane",
            LowLevelConfig {
                stereo_plane: true,
                ..LowLevelConfig::default()
            },
        ),
    ];
    for (name, cfg) in configs {
        let mut slam = LowLevel::new(*src.rig(), cfg, src.dashboard_rows());
        let mut last: Option<LocalEstimate> = None;
        let mut measured = 0usize;
        let mut handovers = 0;
        for f in &frames {
            let e = slam.step(&f.left, &f.right, f.t.as_secs_f64());
            assert_sane(&e, &slam);
            assert!(!e.lost || e.frame < 5, "{name}: lost at frame {}", e.frame);
            measured += e.measured;
            if let Some(h) = &e.handover {
                handovers += 1;
                // The vehicle starts the new sub-map at its origin, the path goes on unbroken.
                assert_eq!(h.submap, e.submap);
                assert!(e.submap_from_vehicle.translation.vector.norm() < 1e-12);
                assert!(e.pose_covariance_planar.amax() < 1e-12);
                assert!(h.moved >= 10, "{name}: {} landmarks moved", h.moved);
                let prev = last
                    .as_ref()
                    .map(|l| enu(&gt, l))
                    .expect("not the first frame");
                let now = enu(&gt, &e);
                assert!((now[0] - prev[0]).hypot(now[1] - prev[1]) < 1.0);
                // The start-frame σ does not collapse with the local covariance.
                let prev_var = last
                    .as_ref()
                    .expect("previous frame")
                    .start_pose_covariance_planar
                    .trace();
                assert!(e.start_pose_covariance_planar.trace() >= 0.9 * prev_var);
            }
            last = Some(e);
        }
        let last = last.expect("frames");
        let end = gt.poses().last().expect("truth");
        assert!((end.t_s - last.t_s).abs() < 1e-3, "same end time");
        let truth = [end.east_m, end.north_m];
        let est = enu(&gt, &last);
        let err = (est[0] - truth[0]).hypot(est[1] - truth[1]);
        let dist = gt.total_distance_m();
        println!("{name}: estimate {est:?}, truth {truth:?}");
        println!(
            "{name}: 12 s: {dist:.1} m driven, end error {err:.3} m ({:.2} %), {:.1} measured per frame",
            100.0 * err / dist,
            measured as f64 / frames.len() as f64
        );
        assert!(dist > 20.0, "the car moves: {dist} m");
        if slam.config().submap_length_m > 0.0 {
            let expected = (dist / slam.config().submap_length_m).floor() as i32;
            assert!(
                (handovers - expected).abs() <= 1,
                "{handovers} hand-overs in {dist} m"
            );
        } else {
            assert_eq!(handovers, 0);
        }
        // A regression guard, not the target: 5.1 % when written (default), nearly all of it a
        // 5 % short scale while accelerating from rest (not the motion model's lag: σ_a = 2, 4
        // and 8 m/s² give the same). The accuracy target is measured on the whole loop with
        // `navgate eval`.
        assert!(
            err < 0.06 * dist + 0.3,
            "{name}: end error {err} m over {dist} m"
        );
    }
}

#[test]
fn black_white_frozen_and_mismatched_frames_flag_lost_and_recover() {
    let dir = dataset("city-loop", "12");
    let (src, frames, _) = load(&dir);
    let cfg = LowLevelConfig::default();
    let lost_after = cfg.lost_after_frames as u64;
    let mut slam = LowLevel::new(*src.rig(), cfg.clone(), src.dashboard_rows());
    let (w, h) = (frames[0].left.width, frames[0].left.height);
    let black = GrayImage::new(w, h, 0);
    let white = GrayImage::new(w, h, 255);
    let small = GrayImage::new(w / 2, h / 2, 128);
    let mut lost_seen = [false; 3];
    let mut recovered_at = None;
    for (k, f) in frames.iter().enumerate() {
        let t = f.t.as_secs_f64();
        let k = k as u64;
        let e = match k {
            120..=139 => slam.step(&black, &black, t),
            140..=159 => slam.step(&white, &white, t),
            200 => slam.step(&small, &f.right, t),
            _ => slam.step(&f.left, &f.right, t),
        };
        assert_sane(&e, &slam);
        if (120 + lost_after..=139).contains(&k) {
            assert!(e.lost, "frame {k}: black frames must flag lost");
            lost_seen[0] = true;
        }
        if (140 + lost_after..=159).contains(&k) {
            assert!(e.lost, "frame {k}: white frames must flag lost");
            lost_seen[1] = true;
        }
        if k == 200 {
            assert!(e.lost && e.frame_problem.is_some(), "size mismatch flagged");
            lost_seen[2] = true;
        }
        if k > 160 && k < 200 && recovered_at.is_none() && !e.lost && e.measured >= cfg.min_measured
        {
            recovered_at = Some(k);
        }
        if k > 230 {
            assert!(!e.lost, "frame {k}: tracking resumed after the bad frames");
        }
    }
    assert_eq!(lost_seen, [true; 3]);
    let back = recovered_at.expect("recovers after the white frames");
    println!("recovered at frame {back} (texture back at 160)");
    assert!(back <= 190, "recovery within a second: {back}");
}

#[test]
fn frozen_frames_keep_the_filter_sane() {
    let dir = dataset("city-loop", "12");
    let (src, frames, _) = load(&dir);
    let mut slam = LowLevel::new(*src.rig(), LowLevelConfig::default(), src.dashboard_rows());
    for (k, f) in frames.iter().enumerate() {
        let shown = if (150..180).contains(&k) {
            &frames[149]
        } else {
            f
        };
        let e = slam.step(&shown.left, &shown.right, f.t.as_secs_f64());
        assert_sane(&e, &slam);
        if k > 240 {
            assert!(!e.lost, "frame {k}: tracking after a frozen second");
        }
    }
}

#[test]
fn tracks_all_51_frames_of_the_real_kitti_clip() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/kitti_odometry/seq06_frames000-050");
    if !dir.is_dir() {
        println!("SKIPPED: {} not present", dir.display());
        return;
    }
    let mut src = navgate::sensors::dataset::open_dataset(&dir).expect("KITTI clip");
    let rig = *src.rig();
    let gt = src.ground_truth().expect("poses.txt").clone();
    let mut slam = LowLevel::new(rig, LowLevelConfig::default(), src.dashboard_rows());
    let mut last = None;
    let mut frames = 0;
    while let Some(f) = src.next_frame() {
        let f = f.expect("frame");
        let e = slam.step(&f.left, &f.right, f.t.as_secs_f64());
        assert_sane(&e, &slam);
        assert!(!e.lost, "frame {}: lost", e.frame);
        frames += 1;
        last = Some(e);
    }
    assert_eq!(frames, 51);
    // KITTI ground truth is the camera's own frame: east = x, north = z, as our trajectory.
    let last = last.expect("frames");
    let end = gt.poses().last().expect("truth");
    let t = last.submap_from_vehicle.translation.vector;
    let err = (t.x - end.east_m).hypot(t.z - end.north_m);
    let dist = gt.total_distance_m();
    println!(
        "KITTI 06 frames 0-50: {dist:.1} m, end error {err:.3} m ({:.2} %)",
        100.0 * err / dist
    );
    assert!(err <= 0.02 * dist, "end error {err} m over {dist} m");
}

/// `navgate replay DIR --out RUN ARGS...` into a fresh RUN; its last line's JSON.
fn replay_json(dir: &Path, run: &Path, args: &[&str]) -> serde_json::Value {
    let _ = std::fs::remove_dir_all(run);
    let out = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("replay")
        .arg(dir)
        .arg("--out")
        .arg(run)
        .args(args)
        .output()
        .expect("runs navgate replay");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(stdout.lines().last().expect("a line")).expect("JSON last line")
}

#[test]
fn replay_cli_writes_trajectory_timing_overlays_and_a_json_line() {
    let dir = dataset("city-loop", "12");
    let run = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("slam-replay-cli");
    let json = replay_json(
        &dir,
        &run,
        &["--loops", "off", "--timing", "--overlay-every", "100"],
    );
    assert_eq!(json["frames"], 360);
    assert!(json["high_level"].is_null(), "--loops off: {json}");
    for key in [
        "median_frame_ms",
        "p99_frame_ms",
        "landmarks_mean",
        "lost_frames",
    ] {
        assert!(json[key].is_number(), "{key}: {json}");
    }
    // Σ NIS / Σ dof: on rendered frames the matches beat the assumed 0.5 px (0.3-0.5 on
    // city-loop); far above 1 would mean the filter is over-confident.
    let nis = json["nis_per_dof"].as_f64().expect("nis_per_dof");
    assert!(nis > 0.05 && nis < 1.5, "nis_per_dof {nis}");
    let traj = std::fs::read_to_string(run.join("trajectory.csv")).expect("trajectory.csv");
    assert_eq!(
        traj.lines().next(),
        Some("t,lat,lon,east,north,sigma_e,sigma_n,source")
    );
    assert_eq!(traj.lines().count(), 361);
    let timing = std::fs::read_to_string(run.join("timing.csv")).expect("timing.csv");
    assert!(timing
        .starts_with("frame,t,total_ms,selection_ms,measurement_ms,update_ms,initialisation_ms"));
    assert_eq!(timing.lines().count(), 361);
    let overlays = std::fs::read_dir(run.join("overlay"))
        .expect("overlay/")
        .count();
    assert_eq!(overlays, 4, "frames 0, 100, 200, 300");
    // A bad parameter names its key; `--gps on` is refused with a reason.
    let bad = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("replay")
        .arg(&dir)
        .args(["--slam", "patch_size=10", "--out"])
        .arg(&run)
        .output()
        .expect("runs");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("slam.patch_size = 10"));
    // GPS fusion needs the high level; a bad fusion parameter names its key.
    let gps = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("replay")
        .arg(&dir)
        .args(["--gps", "on", "--loops", "off"])
        .output()
        .expect("runs");
    assert!(!gps.status.success());
    assert!(String::from_utf8_lossy(&gps.stderr).contains("--gps on"));
    let bad = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("replay")
        .arg(&dir)
        .args(["--gps", "on", "--fusion", "uere_95_m=-2"])
        .output()
        .expect("runs");
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("fusion.uere_95_m = -2"), "{err}");
}

/// The default (`--loops on`) on the 12 s drive (92 m, one turn): nodes every 10 m of sub-map, the turn's
/// SIFT fingerprint, the corrected trajectory and the loop logs written, JSON figures present.
/// No revisit in 12 s, so no loop; the whole-loop figures are measured with `navgate eval` and
/// `tools/loop-score.py` (README).
#[test]
fn replay_with_the_high_level_chains_sub_maps_and_writes_its_logs() {
    let dir = dataset("city-loop", "12");
    let run = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("slam-replay-loops");
    let json = replay_json(&dir, &run, &[]);
    let hl = &json["high_level"];
    let nodes = hl["nodes"].as_u64().expect("nodes");
    assert!((8..=11).contains(&nodes), "{nodes} nodes over ~92 m: {hl}");
    assert_eq!(
        hl["edges"].as_u64(),
        Some(nodes - 1),
        "a chain, no loop: {hl}"
    );
    assert_eq!(hl["loops_closed"], 0);
    let online = std::fs::read_to_string(run.join("trajectory.csv")).expect("trajectory.csv");
    let corrected =
        std::fs::read_to_string(run.join("corrected/trajectory.csv")).expect("corrected");
    assert_eq!(online.lines().count(), 361);
    // Without a loop the corrected map is the online one (to rounding: MLR's steps on a
    // chain leave it at its optimum, the odometry).
    for (a, b) in online.lines().zip(corrected.lines()).skip(1) {
        let en = |row: &str| -> Vec<f64> {
            row.split(',')
                .skip(3)
                .take(2)
                .map(|v| v.parse().expect("east/north"))
                .collect()
        };
        let (a_en, b_en) = (en(a), en(b));
        assert!(
            (a_en[0] - b_en[0]).hypot(a_en[1] - b_en[1]) < 1e-9,
            "online {a} against corrected {b}"
        );
    }
    let sift = std::fs::read_to_string(run.join("sift.csv")).expect("sift.csv");
    assert!(sift.starts_with("node,t,keypoints"));
    assert!(std::fs::read_to_string(run.join("loops.csv"))
        .expect("loops.csv")
        .starts_with("query,candidate"));
}
