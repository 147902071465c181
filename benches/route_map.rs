//! A stored route map's speed and memory, on a 10 km map (issue 19's figures): save (encode +
//! one SQLite transaction), load (read + decode + validate + the relocaliser's index),
//! relocalisation query near a position and over the whole route, and the estimator's frame
//! time with and without a save running on another thread. (The daemon's memory with a map
//! active is measured on the daemon itself: docs/route-map-driving.md.)
//!
//! The map: `navgate::maps::synthetic` at the density `bus-line` learnt (a SIFT fingerprint
//! every 20 m of 80 keypoints, a node every 4.4 m with 30 landmarks); its descriptors are
//! random, so the query's verification finds nothing to accept in most candidates and checks
//! all of them (the slowest case). The queries are stored fingerprints seen again (keypoints
//! moved by 3 px, descriptors by ±6 per bin).
//!
//! Targets: query ≤ 30 ms, load ≤ 200 ms, save ≤ 1 s, frame p99 moved ≤ 1 ms by a save.
//!
//! Run: `cargo bench --bench route_map` (`ROUTE_MAP_KM=20` for another length).

use nalgebra::{Matrix2, Vector2, Vector3};
use navgate::maps::store::{Store, StoreOptions};
use navgate::maps::synthetic::{route_map, SynthParams};
use navgate::rng::SplitMix64;
use navgate::sensors::dataset::OursSource;
use navgate::sensors::{FrameSource, StereoFrame};
use navgate::slam::estimator::run_inline;
use navgate::slam::highlevel::loop_closure::LoopConfig;
use navgate::slam::relocal::RelocConfig;
use navgate::slam::{Estimator, EstimatorConfig};
use navgate::vision::sift::SiftFeature;
use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn p99(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[(v.len() * 99 / 100).min(v.len() - 1)]
}

fn dataset() -> PathBuf {
    let out =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-data/city-loop-40s-320x240");
    if !out.join("dataset.toml").is_file() {
        eprintln!("rendering {} ...", out.display());
        let status = Command::new(env!("CARGO_BIN_EXE_navgate"))
            .args(["sim", "--scenario", "city-loop", "--seconds", "40"])
            .args(["--resolution", "320x240", "--out"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .expect("runs navgate sim");
        assert!(status.success(), "navgate sim failed");
    }
    out
}

/// Frame times (ms) of the estimator with its graph inline over `frames`.
fn frame_times(frames: &[StereoFrame], rig: navgate::camera::StereoRig, rows: u32) -> Vec<f64> {
    let cfg = EstimatorConfig::new(true, false);
    let (mut est, topo) = Estimator::new(rig, &cfg, rows).expect("estimator");
    let mut topo = topo.expect("graph");
    let mut out = Vec::with_capacity(frames.len());
    for f in frames {
        let t = Instant::now();
        let r = est.step(&f.left, &f.right, f.t.as_secs_f64());
        out.push(t.elapsed().as_secs_f64() * 1e3);
        run_inline(&mut est, &mut topo, r.jobs);
    }
    out
}

fn main() {
    let km: f64 = std::env::var("ROUTE_MAP_KM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10.0);
    let params = SynthParams {
        name: "bench".into(),
        length_m: km * 1e3,
        node_spacing_m: 4.4,
        turn_every_m: 20.0,
        keypoints: 80,
        landmarks_per_submap: 30,
        ..SynthParams::default()
    };
    let map = route_map(&params);
    let s = map.summary();
    println!(
        "map: {km} km, {} nodes, {} fingerprints, {} keypoints, {} landmarks",
        s.nodes, s.fingerprints, s.keypoints, s.landmarks
    );
    let dir = std::env::temp_dir().join(format!("navgate-route-map-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("maps.sqlite");
    let mut store = Store::open(&path, StoreOptions::default()).expect("store");
    let mut save_ms = Vec::new();
    for k in 0..5 {
        let mut m = map.clone();
        m.version_id =
            navgate::maps::format::VersionId::from_parts(1_800_000_000_000 + k, [k as u8; 10]);
        if k > 0 {
            m.parents = vec![map.version_id];
        }
        let t = Instant::now();
        store.save(&m).expect("save");
        save_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) / 5;
    let mut load_ms = Vec::new();
    let mut loaded = None;
    for _ in 0..5 {
        let t = Instant::now();
        let (m, _) = store.load("bench", None).expect("load");
        let localiser = m.localiser(RelocConfig::default());
        load_ms.push(t.elapsed().as_secs_f64() * 1e3);
        loaded = Some((m, localiser));
    }
    let (stored, mut localiser) = loaded.expect("loaded");
    // Queries: stored fingerprints seen again.
    let mut rng = SplitMix64::new(19, 1);
    let loops = LoopConfig::default();
    let (mut near_ms, mut global_ms) = (Vec::new(), Vec::new());
    let step = (stored.fingerprints.len() / 30).max(1);
    for f in stored.fingerprints.iter().step_by(step) {
        let features: Vec<SiftFeature> = f
            .keypoints
            .iter()
            .enumerate()
            .map(|(k, kp)| {
                let mut d = f.descriptor(k).expect("descriptor");
                for v in &mut d {
                    *v = (i32::from(*v) + (rng.uniform() * 13.0) as i32 - 6).clamp(0, 255) as u8;
                }
                SiftFeature {
                    px: Vector2::new(f64::from(kp.px[0]) + 3.0, f64::from(kp.px[1])),
                    scale_px: kp.scale_px,
                    orientation_rad: kp.orientation_rad,
                    response: 0.0,
                    octave: i32::from(kp.octave),
                    descriptor: d,
                }
            })
            .collect();
        let points: Vec<Vector3<f64>> = f
            .keypoints
            .iter()
            .map(|kp| Vector3::from(kp.point_m.map(f64::from)))
            .collect();
        let node = stored.nodes.iter().find(|n| n.id == f.node).expect("node");
        let at = Vector2::new(node.pose.x_m + 5.0, node.pose.y_m);
        let (_, q) = localiser.query(
            &features,
            &points,
            Some((at, Matrix2::identity() * 4.0)),
            &loops,
            320.0,
            200.0,
            0.3,
        );
        near_ms.push(q.ms);
        let (_, q) = localiser.query(&features, &points, None, &loops, 320.0, 200.0, 0.3);
        global_ms.push(q.ms);
    }
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "save  {:8.1} ms median ({} KB, {:.0} KB/km)",
        median(&mut save_ms.clone()),
        bytes / 1024,
        bytes as f64 / 1024.0 / km
    );
    println!(
        "load  {:8.1} ms median (read, decode, validate, index)",
        median(&mut load_ms.clone())
    );
    println!(
        "query {:8.2} ms median, {:.2} max near a position; {:.2} median, {:.2} max over the whole route",
        median(&mut near_ms.clone()),
        max(&near_ms),
        median(&mut global_ms.clone()),
        max(&global_ms)
    );
    // The frame loop with a save running beside it.
    let ds = dataset();
    let mut source = OursSource::open(&ds).expect("dataset");
    let rig = *source.rig();
    let rows = source.dashboard_rows();
    let mut frames: Vec<StereoFrame> = Vec::new();
    while let Some(f) = source.next_frame() {
        frames.push(f.expect("frame"));
        if frames.len() == 600 {
            break;
        }
    }
    let _ = frame_times(&frames, rig, rows);
    let mut idle = frame_times(&frames, rig, rows);
    let stop = Arc::new(AtomicBool::new(false));
    let saver = {
        let (stop, map) = (stop.clone(), map.clone());
        let path = dir.join("busy.sqlite");
        std::thread::spawn(move || {
            let mut store = Store::open(&path, StoreOptions::default()).expect("store");
            let mut k = 0u64;
            let mut saves = 0;
            while !stop.load(Ordering::Relaxed) {
                let mut m = map.clone();
                k += 1;
                m.version_id =
                    navgate::maps::format::VersionId::from_parts(1_900_000_000_000 + k, [7; 10]);
                m.parents = vec![map.version_id];
                store.save(&m).expect("save");
                saves += 1;
            }
            saves
        })
    };
    let mut busy = frame_times(&frames, rig, rows);
    stop.store(true, Ordering::Relaxed);
    let saves = saver.join().expect("saver");
    let (pi, pb) = (p99(&mut idle), p99(&mut busy));
    println!(
        "frame p99 {pi:.2} ms idle, {pb:.2} ms with {saves} saves running beside it ({:+.2} ms); median {:.2} / {:.2} ms",
        pb - pi,
        median(&mut idle),
        median(&mut busy)
    );
    println!(
        "{}",
        serde_json::json!({
            "km": km,
            "bytes": bytes,
            "kb_per_km": bytes as f64 / 1024.0 / km,
            "save_ms": median(&mut save_ms),
            "load_ms": median(&mut load_ms),
            "query_near_ms": median(&mut near_ms),
            "query_near_max_ms": max(&near_ms),
            "query_global_ms": median(&mut global_ms),
            "query_global_max_ms": max(&global_ms),
            "frame_p99_idle_ms": pi,
            "frame_p99_saving_ms": pb,
            "saves_during": saves,
        })
    );
    let _ = std::fs::remove_dir_all(&dir);
}
