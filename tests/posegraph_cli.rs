//! `navgate posegraph` through the real binary: last-line JSON, `--out` round trip, errors on
//! bad files, and on the shared benchmark graphs MLR within 1 % of Gauss-Newton.
//!
//! `tests/data/posegraph_two_laps.g2o`: a 5 m square driven twice (40 poses, 1 m steps), noisy
//! odometry (σ 5 cm, 0.03 rad) and 20 lap-to-lap loop edges; made for these tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_navgate");

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("posegraph")
        .args(args)
        .output()
        .expect("run navgate")
}

fn last_json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {last:?}"))
}

fn small() -> String {
    manifest()
        .join("tests/data/posegraph_two_laps.g2o")
        .display()
        .to_string()
}

#[test]
fn small_graph_every_method_ends_with_json() {
    let mut costs = Vec::new();
    for method in ["mlr", "gauss-newton", "linear"] {
        let out = run(&[&small(), "--method", method]);
        assert!(out.status.success(), "{method}: {out:?}");
        let j = last_json(&out);
        assert_eq!(j["nodes"], 40);
        assert_eq!(j["edges"], 59);
        assert_eq!(j["method"], method);
        for key in ["initial_cost", "final_cost", "ms"] {
            assert!(
                j[key].as_f64().is_some_and(f64::is_finite),
                "{method} {key}: {j}"
            );
        }
        assert!(j["iterations"].as_u64().is_some());
        let (initial, last) = (
            j["initial_cost"].as_f64().expect("n"),
            j["final_cost"].as_f64().expect("n"),
        );
        assert!(last < initial, "{method}: {last} !< {initial}");
        costs.push(last);
    }
    assert!(
        costs[0] <= costs[1] * 1.01,
        "MLR {} vs GN {}",
        costs[0],
        costs[1]
    );
    assert!(costs[2] >= costs[1], "linear correction below the optimum?");
}

#[test]
fn out_writes_g2o_that_reads_back_at_the_optimum() {
    let dir = std::env::temp_dir().join(format!("navgate-posegraph-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let out_file = dir.join("opt.g2o");
    let out = run(&[
        &small(),
        "--method",
        "gauss-newton",
        "--out",
        out_file.to_str().expect("utf8"),
    ]);
    assert!(out.status.success(), "{out:?}");
    let optimum = last_json(&out)["final_cost"].as_f64().expect("n");
    let again = run(&[
        out_file.to_str().expect("utf8"),
        "--method",
        "gauss-newton",
        "--init",
        "odometry",
    ]);
    let j = last_json(&again);
    let start = j["initial_cost"].as_f64().expect("n");
    assert!(
        (start - optimum).abs() <= 1e-9 * optimum,
        "{start} vs {optimum}"
    );
    assert_eq!(j["format"], "g2o");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_file_exits_nonzero_naming_the_line() {
    let dir = std::env::temp_dir().join(format!("navgate-posegraph-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bad = dir.join("bad.g2o");
    std::fs::write(
        &bad,
        "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 zero 1 0 0 1 0 1\n",
    )
    .expect("write");
    let out = run(&[bad.to_str().expect("utf8")]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("line 3") && err.contains("not a finite number"),
        "{err}"
    );
    let missing = run(&["/nonexistent/graph.g2o"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("cannot read"));
    let _ = std::fs::remove_dir_all(&dir);
}

fn shared(rel: &str) -> Option<PathBuf> {
    let p = manifest().join("../shared/data/pose_graphs").join(rel);
    if p.is_file() {
        Some(p)
    } else {
        println!("SKIPPED: {} not present", p.display());
        None
    }
}

#[test]
fn shared_graphs_mlr_within_one_percent_of_gauss_newton() {
    for rel in [
        "se_sync_g2o/2d/intel.g2o",
        "se_sync_g2o/2d/CSAIL.g2o",
        "se_sync_g2o/2d/manhattan.g2o",
        "isam/manhattanOlson3500.txt",
    ] {
        let Some(path) = shared(rel) else { continue };
        let p = path.to_str().expect("utf8");
        let gn = last_json(&run(&[p, "--method", "gauss-newton"]));
        let mlr = last_json(&run(&[p, "--method", "mlr"]));
        let (g, m) = (
            gn["final_cost"].as_f64().expect("n"),
            mlr["final_cost"].as_f64().expect("n"),
        );
        println!(
            "{rel}: GN {g:.4}, MLR {m:.4} ({:+.3} %)",
            100.0 * (m / g - 1.0)
        );
        assert!(m <= 1.01 * g && m >= 0.999 * g, "{rel}: MLR {m} vs GN {g}");
    }
}

#[test]
fn m3500_against_its_noise_free_ground_truth() {
    let (Some(graph), Some(truth)) = (
        shared("isam/manhattanOlson3500.txt"),
        shared("isam/groundtruth/manhattanOlson3500_groundtruth.txt"),
    ) else {
        return;
    };
    let out = run(&[
        graph.to_str().expect("utf8"),
        "--ground-truth",
        truth.to_str().expect("utf8"),
    ]);
    assert!(out.status.success(), "{out:?}");
    let j = last_json(&out);
    let rms = j["rms_position_m"].as_f64().expect("n");
    let heading = j["rms_heading_deg"].as_f64().expect("n");
    println!("M3500: RMS position {rms:.3} m, RMS heading {heading:.3}°");
    // odometry alone drifts by tens of metres; the optimum is within a metre
    assert!(rms < 1.0 && heading < 5.0, "{j}");
}
