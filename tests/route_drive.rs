//! A route learnt and driven through the real binary: `navgate sim` renders 40 s of
//! `bus-line`, `navgate replay --gps on --route R --learn` learns it into a real SQLite store,
//! `navgate replay --gps off --route R` drives it without any fix: the map places the drive
//! (a whole-route relocalisation confirmed by a second match), its rows say `map`, and they
//! lie within metres of the ground truth. A route not stored is refused by name, and learning
//! a new route without the receiver is refused. And the daemon (`navgate demo`) learning a
//! route: a checkpoint every `maps.save_every_km` and the final save, one version kept.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_navgate");

/// navgate with the environment's NAVGATE_* removed.
fn command() -> Command {
    let mut c = Command::new(BIN);
    for (k, _) in std::env::vars().filter(|(k, _)| k.starts_with("NAVGATE_")) {
        c.env_remove(k);
    }
    c
}

fn navgate(args: &[&str]) -> Output {
    command().args(args).output().expect("run navgate")
}

fn last_json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| {
        panic!(
            "last line is not JSON ({e}): {last:?}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn ok(args: &[&str]) -> serde_json::Value {
    let out = navgate(args);
    assert!(
        out.status.success(),
        "navgate {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    last_json(&out)
}

/// `(t, lat, lon)` of the ground truth.
fn truth(ds: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(ds.join("groundtruth.csv")).expect("ground truth");
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .take(3)
                .filter_map(|v| v.parse().ok())
                .collect();
            (f.len() == 3).then(|| (f[0], f[1], f[2]))
        })
        .collect()
}

/// `(error m, source)` of each placed row of a run.
fn errors(ds: &Path, run: &Path) -> Vec<(f64, String)> {
    let truth = truth(ds);
    let text = std::fs::read_to_string(run.join("trajectory.csv")).expect("trajectory");
    let mut out = Vec::new();
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let (Ok(t), Ok(lat), Ok(lon)) = (
            f[0].parse::<f64>(),
            f[1].parse::<f64>(),
            f[2].parse::<f64>(),
        ) else {
            continue;
        };
        let k = truth
            .partition_point(|r| r.0 < t - 1e-6)
            .min(truth.len() - 1);
        let (_, tl, tn) = truth[k];
        let dn = (lat - tl) * 111_000.0;
        let de = (lon - tn) * 111_000.0 * tl.to_radians().cos();
        out.push((de.hypot(dn), f[7].to_string()));
    }
    out
}

#[test]
fn a_route_learnt_with_gps_is_driven_without_it() {
    let work: PathBuf =
        std::env::temp_dir().join(format!("navgate-route-it-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).expect("temp dir");
    let ds = work.join("dataset");
    let store = work.join("maps.sqlite");
    let (ds_s, store_s) = (
        ds.to_str().expect("as set up"),
        store.to_str().expect("as set up"),
    );
    ok(&[
        "sim",
        "--scenario",
        "bus-line",
        "--seconds",
        "40",
        "--out",
        ds_s,
    ]);
    // Not stored yet: driving it is refused by name; learning it needs the receiver.
    let out = navgate(&["replay", ds_s, "--route", "line-7", "--maps-store", store_s]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no route \"line-7\"") && err.contains("--learn"),
        "{err}"
    );
    let out = navgate(&[
        "replay",
        ds_s,
        "--route",
        "line-7",
        "--learn",
        "--maps-store",
        store_s,
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs the receiver"));
    // Day 1: learnt with GPS.
    let learn = work.join("learn");
    let j = ok(&[
        "replay",
        ds_s,
        "--gps",
        "on",
        "--route",
        "line-7",
        "--learn",
        "--maps-store",
        store_s,
        "--out",
        learn.to_str().expect("as set up"),
    ]);
    let learnt = &j["route"]["learnt"];
    assert!(
        learnt["bytes"].as_u64().expect("as set up") > 10_000,
        "{learnt}"
    );
    assert!(
        learnt["summary"]["fingerprints"]
            .as_u64()
            .expect("as set up")
            >= 10,
        "{learnt}"
    );
    let listed = ok(&["maps", "list", "--store", store_s]);
    assert_eq!(listed["routes"][0]["name"], "line-7");
    // Driven without any fix: placed by the map, rows in the tangent plane, source `map`.
    let drive = work.join("drive");
    let j = ok(&[
        "replay",
        ds_s,
        "--gps",
        "off",
        "--route",
        "line-7",
        "--maps-store",
        store_s,
        "--out",
        drive.to_str().expect("as set up"),
    ]);
    let used = &j["route"]["use"];
    assert!(used["placed_at_s"].as_f64().is_some(), "{used}");
    assert!(
        used["constraints"].as_u64().expect("as set up") >= 5,
        "{used}"
    );
    let e = errors(&ds, &drive);
    let map_rows: Vec<f64> = e.iter().filter(|r| r.1 == "map").map(|r| r.0).collect();
    assert!(
        map_rows.len() > e.len() / 2,
        "{} of {} rows by the map",
        map_rows.len(),
        e.len()
    );
    let mean = e.iter().map(|r| r.0).sum::<f64>() / e.len() as f64;
    let max = e.iter().map(|r| r.0).fold(0.0, f64::max);
    eprintln!(
        "drive without GPS on the map: {} rows placed, mean {mean:.2} m, max {max:.2} m",
        e.len()
    );
    assert!(mean < 3.0 && max < 10.0, "mean {mean:.2} m, max {max:.2} m");
    let events = std::fs::read_to_string(drive.join("map.csv")).expect("map.csv");
    assert!(events.lines().any(|l| l.ends_with(",placed")), "{events}");
    let _ = std::fs::remove_dir_all(&work);
}

/// The daemon learning a route (`navgate demo`, the same pipeline as `navgate run`): a
/// checkpoint every `maps.save_every_km` made on the graph worker and saved by the maps
/// thread, then the final map; each save replaces the drive's previous checkpoint, so the
/// store holds one version of the drive.
#[test]
fn the_daemon_checkpoints_a_learnt_route_and_keeps_one_version() {
    let work: PathBuf =
        std::env::temp_dir().join(format!("navgate-route-daemon-it-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).expect("temp dir");
    let store = work.join("maps.sqlite");
    let nmea = work.join("out.nmea");
    let out = command()
        .env("NAVGATE_MAPS_SAVE_EVERY_KM", "0.5")
        .args([
            "demo",
            "--scenario",
            "bus-line",
            "--seconds",
            "120",
            "--speed",
            "2",
        ])
        .args(["--route", "line-9", "--learn", "--maps-store"])
        .arg(&store)
        .arg("--nmea-out")
        .arg(&nmea)
        .output()
        .expect("run navgate demo");
    let log =
        String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{log}");
    let saves = log.matches("route map saved").count();
    assert!(saves >= 2, "{saves} saves: {log}");
    let shown = ok(&[
        "maps",
        "show",
        "line-9",
        "--store",
        store.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        shown["versions"].as_array().map(Vec::len),
        Some(1),
        "{shown}"
    );
    let length = shown["head"]["summary"]["length_m"]
        .as_f64()
        .expect("length");
    assert!(length > 500.0, "{shown}");
    let _ = std::fs::remove_dir_all(&work);
}
