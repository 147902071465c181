//! `navgate eval` figures against closed forms, its files, and the CLI's JSON line.

mod dataset_fixture;

use dataset_fixture::run::{balanced, close, dataset, row, run_from, score, times};
use dataset_fixture::{fresh_dir, gps_nmea, ground_truth, ltp};
use navgate::cli::eval_dataset;
use navgate::drive::{GroundTruth, Source, TrajectoryRow};
use navgate::eval::{trajectory_from_gps_log, write_trajectory_csv, RunInput};
use navgate::sensors::dataset::open_dataset;
use std::path::{Path, PathBuf};

/// A 60 s drive at 10 Hz: east at 10 m/s, then a gentle left curve.
fn curved(t: f64) -> [f64; 2] {
    if t < 30.0 {
        [10.0 * t, 0.0]
    } else {
        let a = (t - 30.0) * 10.0 / 200.0;
        [300.0 + 200.0 * a.sin(), 200.0 * (1.0 - a.cos())]
    }
}

#[test]
fn the_ground_truth_scored_as_a_run_has_zero_error() {
    let gt = ground_truth(&times(600, 10.0), curved);
    let data = dataset("identity", &gt, None);
    for source in [Source::Fused, Source::Vision] {
        let r = score("identity", &data, &run_from(&gt, |_, _, p| (p, source)));
        assert_eq!(r.matched.len(), 600);
        let e = r.errors;
        assert!(
            e.max <= 1e-6 && e.mean <= 1e-6 && e.rms <= 1e-6,
            "{source:?}: {e:?}"
        );
        assert!(r.drift_pct.expect("> 100 m") <= 1e-6);
        assert_eq!(r.aligned, source == Source::Vision);
    }
}

#[test]
fn known_offset_rotation_and_noise_give_closed_form_figures() {
    let gt = ground_truth(&times(600, 10.0), curved);
    let data = dataset("closed_form", &gt, None);
    // A constant (3, 4) m offset: every error is 5 m.
    let r = score(
        "offset",
        &data,
        &run_from(&gt, |_, _, p| ([p[0] + 3.0, p[1] + 4.0], Source::Fused)),
    );
    for v in [r.errors.mean, r.errors.median, r.errors.max, r.errors.rms] {
        assert!(close(v, 5.0, 1e-9), "{:?}", r.errors);
    }
    // Rotated by θ about the origin (GPS-fused, so unaligned): e = 2‖p‖ sin(θ/2).
    let th: f64 = 0.01;
    let rot = |p: [f64; 2]| {
        [
            th.cos() * p[0] - th.sin() * p[1],
            th.sin() * p[0] + th.cos() * p[1],
        ]
    };
    let r = score(
        "rotation",
        &data,
        &run_from(&gt, |_, _, p| (rot(p), Source::Fused)),
    );
    let want: Vec<f64> = gt
        .poses()
        .iter()
        .map(|p| 2.0 * p.east_m.hypot(p.north_m) * (th / 2.0).sin())
        .collect();
    let n = want.len() as f64;
    assert!(close(r.errors.mean, want.iter().sum::<f64>() / n, 1e-9));
    assert!(close(
        r.errors.max,
        want.iter().copied().fold(0.0, f64::max),
        1e-9
    ));
    assert!(close(
        r.errors.rms,
        (want.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        1e-9
    ));
    assert!(!r.aligned);
    // "Noise" of known magnitudes 1, 2, 3, 4 m in turning directions.
    let r = score(
        "noise",
        &data,
        &run_from(&gt, |k, _, p| {
            let (m, a) = ((k % 4 + 1) as f64, 0.7 * k as f64);
            ([p[0] + m * a.cos(), p[1] + m * a.sin()], Source::Gps)
        }),
    );
    let e = r.errors;
    assert!(
        close(e.mean, 2.5, 1e-9) && close(e.median, 2.5, 1e-9) && close(e.max, 4.0, 1e-9),
        "{e:?}"
    );
    assert!(close(e.rms, 7.5f64.sqrt(), 1e-9), "{e:?}");
}

#[test]
fn a_rotated_vision_only_run_aligns_to_zero_ate() {
    let gt = ground_truth(&times(600, 10.0), curved);
    let data = dataset("aligned", &gt, None);
    let th: f64 = 0.3;
    let moved = |p: [f64; 2]| {
        let q = [p[0] - 50.0, p[1] + 20.0];
        [
            th.cos() * q[0] - th.sin() * q[1] + 60.0,
            th.sin() * q[0] + th.cos() * q[1] - 15.0,
        ]
    };
    let r = score(
        "aligned",
        &data,
        &run_from(&gt, |_, _, p| (moved(p), Source::Vision)),
    );
    assert!(r.aligned);
    assert!(
        r.errors.rms <= 1e-6 && r.errors.max <= 1e-6,
        "{:?}",
        r.errors
    );
    assert!(close(r.alignment.theta_rad, -th, 1e-9), "{:?}", r.alignment);
    let want: f64 = (gt
        .poses()
        .iter()
        .map(|p| {
            let q = moved([p.east_m, p.north_m]);
            (q[0] - p.east_m).powi(2) + (q[1] - p.north_m).powi(2)
        })
        .sum::<f64>()
        / 600.0)
        .sqrt();
    assert!(
        want > 10.0 && close(r.ate_unaligned_m, want, 1e-9),
        "{} vs {want}",
        r.ate_unaligned_m
    );
    // The same run flagged as fused is scored as it is.
    let fused = score(
        "aligned_fused",
        &data,
        &run_from(&gt, |_, _, p| (moved(p), Source::Fused)),
    );
    assert!(close(fused.errors.rms, want, 1e-9));
}

#[test]
fn drift_of_a_scaled_run_is_the_scale_error() {
    // 50 s at 10 m/s heading 30° north of east: 500 m.
    let dir = [30f64.to_radians().cos(), 30f64.to_radians().sin()];
    let gt = ground_truth(&times(501, 10.0), |t| {
        [5.0 + 10.0 * t * dir[0], -7.0 + 10.0 * t * dir[1]]
    });
    let data = dataset("drift", &gt, None);
    for s in [1.02, 0.97] {
        let scaled = |p: [f64; 2]| [5.0 + s * (p[0] - 5.0), -7.0 + s * (p[1] + 7.0)];
        let r = score(
            "drift",
            &data,
            &run_from(&gt, |_, _, p| (scaled(p), Source::Fused)),
        );
        let want = (s - 1.0f64).abs() * 100.0;
        assert!(r.drift.len() >= 4, "{:?}", r.drift);
        for d in &r.drift {
            assert!(close(d.mean_pct, want, 1e-6), "{s}: {d:?}");
        }
        assert!(close(r.drift_pct.expect("segments"), want, 1e-6));
    }
    // Under 100 m of path: no segment, no drift figure.
    let short = ground_truth(&times(50, 10.0), |t| [t, 0.0]);
    let data = dataset("drift_short", &short, None);
    let r = score(
        "drift_short",
        &data,
        &run_from(&short, |_, _, p| (p, Source::Fused)),
    );
    assert!(r.drift.is_empty() && r.drift_pct.is_none());
}

/// 60 s east at 10 m/s; GPS at 1 Hz, invalid for t ∈ [20, 30]; the run drifts north by
/// `c · (distance since t = 19)` until GPS is back at t = 31, and runs on vision alone (without
/// error) for t ∈ [40, 45].
fn outage_case(name: &str) -> (GroundTruth, PathBuf, Vec<TrajectoryRow>, f64) {
    let gt = ground_truth(&times(600, 10.0), |t| [10.0 * t, 0.0]);
    let epochs: Vec<f64> = (0..60).map(f64::from).collect();
    let nmea = gps_nmea(&gt, &epochs, |t| !(20.0..=30.0).contains(&t));
    let data = dataset(name, &gt, Some(&nmea));
    let c = 0.05;
    let rows = run_from(&gt, |_, t, p| {
        if (19.0..=31.0).contains(&t) {
            ([p[0], p[1] + c * 10.0 * (t - 19.0)], Source::Fused)
        } else if (40.0..=45.0).contains(&t) {
            (p, Source::Vision)
        } else {
            (p, Source::Fused)
        }
    });
    (gt, data, rows, c)
}

#[test]
fn outages_are_found_and_their_error_grows_with_distance() {
    let (_, data, rows, c) = outage_case("outage");
    let r = score("outage", &data, &rows);
    assert_eq!(
        r.outages.len(),
        2,
        "{:#?}",
        r.outages
            .iter()
            .map(|o| (o.t_start_s, o.t_end_s))
            .collect::<Vec<_>>()
    );
    let o = &r.outages[0];
    assert_eq!(
        (o.t_start_s, o.t_end_s),
        (19.0, 31.0),
        "from the last valid fix to the next one"
    );
    assert!(close(o.distance_m, 120.0, 1e-9));
    assert_eq!(o.samples.len(), 121);
    for x in &o.samples {
        assert!(close(x.since_start_m, 10.0 * (x.t_s - 19.0), 1e-9));
        assert!(close(x.error_m, c * x.since_start_m, 1e-9), "{x:?}");
    }
    assert!(close(o.max_error_m.expect("samples"), 6.0, 1e-9));
    assert!(close(o.max_error_pct.expect("moving"), 100.0 * c, 1e-9));
    let v = &r.outages[1];
    assert_eq!(
        (v.t_start_s, v.t_end_s),
        (39.9, 45.1),
        "the run's own vision-only span"
    );
    assert!(close(v.max_error_m.expect("samples"), 0.0, 1e-9));
    assert!(close(r.outage_error_max_m().expect("outages"), 6.0, 1e-9));
    assert!(close(r.outage_error_pct_max().expect("outages"), 5.0, 1e-9));
    // The JSON lists each outage with its distance, for judging an exit against it.
    let json = r.to_json();
    let list = json["outage_list"].as_array().expect("outage_list");
    assert_eq!(list.len(), 2);
    assert_eq!(list[0]["t_start_s"].as_f64(), Some(19.0));
    assert!(close(
        list[0]["distance_m"].as_f64().expect("distance"),
        120.0,
        1e-9
    ));
    assert_eq!(list[0]["exit_error_m"].as_f64(), o.exit_error_m);
    // At the 49 valid fix epochs only t = 31 s (the outage's end, 6 m off) has an error.
    let (at_fixes, n) = r.at_fix_epochs.expect("a GPS log");
    assert_eq!(n, 49);
    assert!(close(at_fixes.mean, 6.0 / 49.0, 1e-9), "{at_fixes:?}");
}

#[test]
fn cli_prints_the_json_line_and_writes_report_and_svg() {
    let (_, data, rows, _) = outage_case("cli");
    let run = fresh_dir("eval-cli/run");
    write_trajectory_csv(&run.join("trajectory.csv"), &rows).expect("run");
    let timing: String = (1..=200)
        .map(|k| format!("{},{},{k},0.5\n", k - 1, f64::from(k - 1) / 10.0))
        .collect();
    std::fs::write(
        run.join("timing.csv"),
        format!("frame,t,total_ms,track_ms\n{timing}"),
    )
    .expect("timing");
    let report_dir = fresh_dir("eval-cli/report");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args([
            "eval".as_ref(),
            data.as_os_str(),
            "--run".as_ref(),
            run.as_os_str(),
            "--report".as_ref(),
            report_dir.as_os_str(),
        ])
        .output()
        .expect("run navgate");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let last = stdout.lines().last().expect("output");
    let json: serde_json::Value = serde_json::from_str(last).expect("last line is JSON");
    let keys = [
        "frames",
        "mean_error_m",
        "median_error_m",
        "max_error_m",
        "ate_m",
        "drift_pct",
        "outage_error_max_m",
        "outage_error_pct_max",
        "median_frame_ms",
        "p99_frame_ms",
    ];
    for k in keys {
        assert!(json.get(k).is_some_and(|v| v.is_number()), "{k} in {json}");
    }
    assert_eq!(json["frames"], 600);
    assert_eq!(json["median_frame_ms"], 100.5);
    assert_eq!(json["p99_frame_ms"], 198.0);
    assert!(close(
        json["outage_error_max_m"].as_f64().expect("number"),
        6.0,
        1e-9
    ));
    let md = std::fs::read_to_string(report_dir.join("report.md")).expect("report.md");
    for want in [
        "| ATE (RMSE) |",
        "## Drift",
        "## GPS outages",
        "### Outage 1",
        "| 19.000 | 31.000 |",
        "## Frame time",
    ] {
        assert!(md.contains(want), "report.md lacks {want:?}:\n{md}");
    }
    let svg = std::fs::read_to_string(report_dir.join("trajectory.svg")).expect("svg");
    let n = balanced(&svg).unwrap_or_else(|e| panic!("malformed SVG: {e}"));
    assert!(n > 10);
    for class in ["ground-truth", "raw-gps", "estimate", "outage", "scale-bar"] {
        assert!(svg.contains(&format!("class=\"{class}\"")), "no {class}");
    }
    assert!(
        svg.matches("<polyline class=\"raw-gps\"").count() >= 2,
        "raw GPS breaks at the outage"
    );
    // Without timing.csv the frame-time figures are null, and the files go to the run folder.
    std::fs::remove_file(run.join("timing.csv")).expect("rm");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args([
            "eval".as_ref(),
            data.as_os_str(),
            "--run".as_ref(),
            run.as_os_str(),
        ])
        .output()
        .expect("run navgate");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("line")).expect("JSON");
    assert!(
        json["median_frame_ms"].is_null() && json["p99_frame_ms"].is_null(),
        "{json}"
    );
    assert!(run.join("report.md").is_file() && run.join("trajectory.svg").is_file());
}

#[test]
fn raw_gps_scores_as_a_run() {
    let (gt, data, _, _) = outage_case("raw_gps");
    let src = open_dataset(&data).expect("dataset");
    let rows = trajectory_from_gps_log(src.gps_log().expect("gps.nmea"), &ltp());
    assert_eq!(rows.len(), 60);
    assert_eq!(rows.iter().filter(|r| r.source == Source::None).count(), 11);
    let r = score("raw_gps", &data, &rows);
    assert_eq!(r.matched.len(), 49);
    assert!(!r.aligned);
    // NMEA carries 1e-5 arc-minute (≈ 2 cm): the receiver's own positions score to that.
    assert!(r.errors.max < 0.02, "{:?}", r.errors);
    let (at_fixes, n) = r.at_fix_epochs.expect("a GPS log");
    assert_eq!(n, 49, "raw GPS is scored at exactly its fix epochs");
    assert!(close(at_fixes.mean, r.errors.mean, 1e-12));
    assert_eq!(r.outages.len(), 1);
    assert_eq!((r.outages[0].t_start_s, r.outages[0].t_end_s), (19.0, 31.0));
    assert!(gt.len() == 600);
}

#[test]
fn kitti_ground_truth_scores_through_eval() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/kitti_odometry/seq06_frames000-050");
    if !dir.is_dir() {
        println!("SKIPPED: {} not present", dir.display());
        return;
    }
    let gt = open_dataset(&dir)
        .expect("KITTI")
        .ground_truth()
        .expect("poses")
        .clone();
    let th: f64 = 1.0;
    let rows = run_from(&gt, |_, _, p| {
        (
            [
                th.cos() * p[0] - th.sin() * p[1],
                th.sin() * p[0] + th.cos() * p[1],
            ],
            Source::Vision,
        )
    });
    let r = score("kitti", &dir, &rows);
    assert_eq!(r.matched.len(), 51);
    assert!(
        r.errors.max <= 1e-6 && r.ate_unaligned_m > 1.0,
        "{:?}",
        r.errors
    );
    assert!(
        r.outages.len() == 1 && r.outages[0].max_error_pct.is_some(),
        "a vision-only run is one outage"
    );
}

#[test]
fn missing_ground_truth_and_disjoint_times_are_errors() {
    let gt = ground_truth(&times(20, 10.0), |t| [t, 0.0]);
    let data = dataset("errors", &gt, None);
    let run = fresh_dir("eval-errors/run");
    let late: Vec<TrajectoryRow> = (0..5)
        .map(|k| row(100.0 + f64::from(k), [0.0, 0.0], Source::Gps))
        .collect();
    write_trajectory_csv(&run.join("trajectory.csv"), &late).expect("run");
    let e = eval_dataset(&data, RunInput::Dir(&run), None)
        .expect_err("no overlap")
        .to_string();
    assert!(
        e.contains("trajectory.csv") && e.contains("0.000..1.900"),
        "{e}"
    );
    std::fs::remove_file(data.join("groundtruth.csv")).expect("rm");
    let e = eval_dataset(&data, RunInput::Dir(&run), None)
        .expect_err("no ground truth")
        .to_string();
    assert!(e.contains("no ground truth"), "{e}");
}
