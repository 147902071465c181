//! `navgate sim` end to end (the written dataset read back by our own dataset reader), and the
//! GPS error model calibrated against a real phone drive.

use navgate::sensors::dataset::{png_size, Dataset, OursSource};
use navgate::sensors::FrameSource;
use navgate::sim::city::City;
use navgate::sim::gps_model::simulate;
use navgate::sim::gps_model::stats::ErrorStats;
use navgate::sim::route::Route;
use navgate::sim::scenario::{builtin, Scenario};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navgate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn sim_writes_the_contract_layout_for_three_seconds() {
    let out = tmp_dir("sim3");
    let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args([
            "sim",
            "--scenario",
            "city-loop",
            "--seconds",
            "3",
            "--resolution",
            "320x240",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs navgate");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let last = stdout.lines().last().expect("a JSON line");
    let json: serde_json::Value = serde_json::from_str(last).expect("last line is JSON");
    assert_eq!(json["frames"], 90);
    assert_eq!(json["seconds"], 3.0);
    assert_eq!(
        json["gps_fixes"], 3,
        "epochs at 0, 1, 2 s, all with a fix on this street"
    );
    assert_eq!(json["outage_seconds"], 0.0);
    assert!(json["fps_rendered"].as_f64().expect("number") > 0.0);
    assert_eq!(json["out"].as_str().map(Path::new), Some(out.as_path()));

    // Every contract file, read back by our dataset reader.
    let mut src = OursSource::open(&out).expect("our reader accepts the dataset");
    let info = src.info().clone();
    assert_eq!((info.frames, info.width, info.height), (90, 320, 240));
    assert_eq!(info.dashboard_rows, 24, "city-loop: a tenth of 240 rows");
    assert_eq!(info.fps, 30.0);
    assert_eq!(
        info.utc_start.and_utc().to_rfc3339(),
        "2024-05-14T10:00:00+00:00"
    );
    assert_eq!(src.times_s().len(), 90);
    assert!((src.times_s()[89] - 89.0 / 30.0).abs() < 1e-6);
    assert_eq!(src.ground_truth().expect("groundtruth.csv").len(), 90);
    let log = src.gps_log().expect("gps.nmea");
    assert_eq!(log.stats.bad(), 0, "{:?}", log.stats);
    assert_eq!(log.valid_fixes().count(), 3);
    assert!(log
        .valid_fixes()
        .all(|f| (f.t_s - f.t_s.round()).abs() < 1e-9 && f.t_s <= 3.0));
    for side in ["left", "right"] {
        let n = std::fs::read_dir(out.join(side)).expect("folder").count();
        assert_eq!(n, 90, "{side}/");
        assert_eq!(
            png_size(&out.join(side).join("000089.png")).expect("png"),
            (320, 240)
        );
    }
    let frame = src.next_frame().expect("a frame").expect("readable");
    let mean =
        frame.left.data.iter().map(|&v| f64::from(v)).sum::<f64>() / frame.left.data.len() as f64;
    let sd = (frame
        .left
        .data
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / frame.left.data.len() as f64)
        .sqrt();
    assert!(
        (40.0..200.0).contains(&mean) && sd > 15.0,
        "mean {mean}, σ {sd}: an exposed, textured street"
    );
    assert_ne!(frame.left, frame.right, "stereo pair");
    let header = std::fs::read_to_string(out.join("groundtruth.csv")).expect("csv");
    assert_eq!(header.lines().next(), Some("t,lat,lon,east,north,up,yaw"));
    let copied = std::fs::read_to_string(out.join("scenario.toml")).expect("scenario copy");
    assert_eq!(copied, builtin("city-loop").expect("shipped"));
    assert_eq!(
        png_size(&out.join("contact_sheet.png")).expect("sheet"),
        (4 * 324 + 4, 4 * 244 + 12)
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// `navgate eval --baseline raw-gps` on a simulated dataset finds the error level the simulator
/// put into its GPS (NMEA rounding: 1e-5 arc-minute ≈ 2 cm).
#[test]
fn eval_of_the_raw_gps_reports_the_simulated_error() {
    let out = tmp_dir("sim-eval");
    let sim = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args(["sim", "--scenario", "canyon", "--seconds", "15", "--out"])
        .arg(&out)
        .output()
        .expect("runs navgate sim");
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let last = |o: &std::process::Output| -> serde_json::Value {
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        serde_json::from_str(text.lines().last().expect("a line")).expect("JSON")
    };
    let simulated = last(&sim)["gps_error"].clone();
    let eval = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("eval")
        .arg(&out)
        .args(["--baseline", "raw-gps"])
        .output()
        .expect("runs navgate eval");
    assert!(
        eval.status.success(),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let scored = last(&eval);
    assert_eq!(scored["frames"], simulated["count"]);
    for (e, s) in [("mean_error_m", "mean_m"), ("max_error_m", "max_m")] {
        let (e, s) = (
            scored[e].as_f64().expect(e),
            simulated[s].as_f64().expect(s),
        );
        assert!((e - s).abs() < 0.02, "{e} vs simulated {s}");
        assert!(s > 0.3, "a real error level, not zero: {s}");
    }
    assert!(out.join("eval-raw-gps/report.md").is_file());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sim_rejects_an_unknown_scenario_and_a_bad_resolution() {
    let out = tmp_dir("simbad");
    let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args(["sim", "--scenario", "atlantis", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && err.contains("atlantis") && err.contains("city-loop"),
        "{err}"
    );
    let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args([
            "sim",
            "--scenario",
            "canyon",
            "--resolution",
            "800x600",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && err.contains("320x240, 640x480"),
        "{err}"
    );
}

/// `(second of day, lat°, lon°)` of every GGA with a position.
fn gga_positions(text: &str) -> HashMap<i64, (f64, f64)> {
    let mut out = HashMap::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split(',').collect();
        if !f[0].ends_with("GGA") || f.len() < 6 || f[2].len() < 4 || f[4].len() < 5 {
            continue;
        }
        let parse = |v: &str, deg_digits: usize, hemi: &str, neg: &str| -> Option<f64> {
            let d: f64 = v[..deg_digits].parse().ok()?;
            let m: f64 = v[deg_digits..].parse().ok()?;
            let x = d + m / 60.0;
            Some(if hemi == neg { -x } else { x })
        };
        let t = &f[1];
        let (Ok(h), Ok(m), Ok(s)) = (
            t[..2].parse::<i64>(),
            t[2..4].parse::<i64>(),
            t[4..].parse::<f64>(),
        ) else {
            continue;
        };
        if let (Some(lat), Some(lon)) = (parse(f[2], 2, f[3], "S"), parse(f[4], 3, f[5], "W")) {
            out.insert(h * 3600 + m * 60 + s.round() as i64, (lat, lon));
        }
    }
    out
}

#[test]
fn gps_model_matches_the_real_phone_drive() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/nmea_drives/gsdc2021/2020-05-14-US-MTV-1");
    let (phone, span) = (
        dir.join("Pixel4_chipset.nmea"),
        dir.join("SPAN_Pixel4_1Hz.nmea"),
    );
    if !phone.is_file() || !span.is_file() {
        println!("SKIPPED: {} not present", dir.display());
        return;
    }
    let p = gga_positions(&std::fs::read_to_string(&phone).expect("phone log"));
    let g = gga_positions(&std::fs::read_to_string(&span).expect("truth log"));
    let mut seconds: Vec<i64> = p.keys().filter(|t| g.contains_key(t)).copied().collect();
    seconds.sort_unstable();
    // Local metres per degree at the drive (spherical, 6371 km: ample for metre-level errors).
    let r = 6_371_000.0f64;
    let errors: Vec<[f64; 2]> = seconds
        .iter()
        .map(|t| {
            let ((la, lo), (lt, ln)) = (p[t], g[t]);
            [
                (lo - ln).to_radians() * r * lt.to_radians().cos(),
                (la - lt).to_radians() * r,
            ]
        })
        .collect();
    let real = ErrorStats::from_errors(&errors).expect("a long drive");
    println!("real phone (GSDC 2021 MTV-1, Pixel 4 chipset vs SPAN): {real:?}");
    // Longest outage: the longest run of SPAN seconds without a valid phone fix, between the
    // phone's first and last fix (the logs start and end at different times).
    let (first, last) = (seconds[0], seconds[seconds.len() - 1]);
    let mut truth_s: Vec<i64> = g
        .keys()
        .filter(|t| (first..=last).contains(*t))
        .copied()
        .collect();
    truth_s.sort_unstable();
    let (mut longest_s, mut run_s) = (0, 0);
    for t in &truth_s {
        run_s = if p.contains_key(t) { 0 } else { run_s + 1 };
        longest_s = longest_s.max(run_s);
    }
    println!(
        "real phone: {} of {} truth seconds with a fix, longest outage {longest_s} s",
        seconds.len(),
        truth_s.len()
    );
    assert!(real.count > 1500);

    // The open-road scenario's receiver, driven for 20 laps (~1.5 h) so the statistics settle.
    let mut sc = Scenario::builtin("open-road")
        .expect("shipped")
        .expect("valid");
    sc.route.laps = 20;
    let city = City::new(&sc);
    let route = Route::new(&sc, &city.grid);
    let track = simulate(&sc, &city, &route, route.end_t_s);
    let sim: Vec<[f64; 2]> = track
        .epochs
        .iter()
        .filter_map(|e| e.fix.as_ref())
        .map(|f| [f.error_m[0], f.error_m[1]])
        .collect();
    assert_eq!(sim.len(), track.epochs.len(), "open road: never an outage");
    let model = ErrorStats::from_errors(&sim).expect("a long run");
    println!("open-road model ({} fixes): {model:?}", model.count);
    let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b;
    assert!(
        close(model.mean_m, real.mean_m, 0.2),
        "mean {} vs {}",
        model.mean_m,
        real.mean_m
    );
    assert!(
        close(model.median_m, real.median_m, 0.2),
        "median {} vs {}",
        model.median_m,
        real.median_m
    );
    assert!(
        close(model.p95_m, real.p95_m, 0.25),
        "95 % {} vs {}",
        model.p95_m,
        real.p95_m
    );
    assert!(
        (model.acf_1 - real.acf_1).abs() < 0.08,
        "acf(1 s) {} vs {}",
        model.acf_1,
        real.acf_1
    );
    let (tm, tr) = (
        model.autocorr_time_s.expect("decorrelates"),
        real.autocorr_time_s.expect("decorrelates"),
    );
    assert!(
        tm > 0.5 * tr && tm < 2.0 * tr,
        "autocorrelation time {tm} s vs {tr} s"
    );
}
