//! Low-level SLAM frame time on one core (release build), on rendered city drives.
//!
//! Renders (once, cached in `target/bench-data/`) 40 s of `city-loop` at 320x240 and 640x480
//! with `navgate sim`, decodes every frame into memory, then steps the estimator
//! ([`Estimator`]: the low level alone, and under the high level with its graph inline) and
//! reports the median and 99th percentile of the frame time and the per-task medians beside the
//! thesis's own (table 6.2 region: 25 ms per frame at 320x240 on a 2 GHz laptop; measurement
//! 3 ms, update 5 ms, feature initialisation 7 ms). Each configuration runs the whole sequence
//! twice and keeps the second pass (warm caches); frame times are wall-clock per `step`.
//!
//! Targets: 320x240 median ≤ 2.5 ms, p99 ≤ 10 ms; 640x480 median ≤ 8 ms.
//!
//! Run: `cargo bench --bench slam`. `SLAM_BENCH_ONLY=320` (or `640`) runs one resolution;
//! `SLAM_BENCH_OPTIONS=1` also times the options (pixel measurement, affine warp, no warp).

use navgate::sensors::dataset::OursSource;
use navgate::sensors::{FrameSource, StereoFrame};
use navgate::slam::estimator::run_inline;
use navgate::slam::{
    Estimator, EstimatorConfig, LowLevelConfig, MeasurementModel, PatchWarp, TaskTimes,
};
use std::path::PathBuf;
use std::process::Command;

const SECONDS: &str = "40";

fn dataset(resolution: &str) -> PathBuf {
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target/bench-data")
        .join(format!("city-loop-{SECONDS}s-{resolution}"));
    if !out.join("dataset.toml").is_file() {
        eprintln!("rendering {} ...", out.display());
        let status = Command::new(env!("CARGO_BIN_EXE_navgate"))
            .args(["sim", "--scenario", "city-loop", "--seconds", SECONDS])
            .args(["--resolution", resolution, "--out"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .expect("runs navgate sim");
        assert!(status.success(), "navgate sim failed");
    }
    out
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn p99(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((0.99 * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
}

fn run(name: &str, src: &OursSource, frames: &[StereoFrame], cfg: &EstimatorConfig) {
    let mut times: Vec<TaskTimes> = Vec::new();
    let mut landmarks = 0usize;
    let mut measured = 0usize;
    for pass in 0..2 {
        let (mut slam, mut topo) =
            Estimator::new(*src.rig(), cfg, src.dashboard_rows()).expect("a valid config");
        times.clear();
        landmarks = 0;
        measured = 0;
        for f in frames {
            let r = slam.step(&f.left, &f.right, f.t.as_secs_f64());
            if let Some(topo) = topo.as_mut() {
                run_inline(&mut slam, topo, r.jobs);
            }
            let e = r.local;
            if pass == 1 {
                times.push(e.times);
                landmarks += e.landmarks.len();
                measured += e.measured;
            }
        }
    }
    let n = frames.len() as f64;
    let col = |f: fn(&TaskTimes) -> f64| times.iter().map(f).collect::<Vec<f64>>();
    let mut total = col(|t| t.total_ms);
    println!(
        "{name}: median {:.3} ms, p99 {:.3} ms per frame over {} frames; {:.1} landmarks, {:.1} measured",
        median(&mut total),
        p99(&mut total),
        frames.len(),
        landmarks as f64 / n,
        measured as f64 / n
    );
    type Task = (&'static str, fn(&TaskTimes) -> f64, f64);
    let tasks: [Task; 4] = [
        ("selection", |t| t.selection_ms, f64::NAN),
        ("measurement", |t| t.measurement_ms, 3.0),
        ("update", |t| t.update_ms, 5.0),
        ("initialisation", |t| t.initialisation_ms, 7.0),
    ];
    for (task, f, thesis) in tasks {
        let mut v = col(f);
        let mean = v.iter().sum::<f64>() / n;
        println!(
            "  {task:<15} median {:.3} ms, mean {mean:.3} ms, p99 {:.3} ms (thesis {})",
            median(&mut v),
            p99(&mut v),
            if thesis.is_nan() {
                "-".to_string()
            } else {
                format!("{thesis} ms")
            }
        );
    }
}

fn main() {
    let only = std::env::var("SLAM_BENCH_ONLY").ok();
    let options = std::env::var("SLAM_BENCH_OPTIONS").is_ok();
    for res in ["320x240", "640x480"] {
        if only.as_deref().is_some_and(|o| !res.starts_with(o)) {
            continue;
        }
        let dir = dataset(res);
        let mut src = OursSource::open(&dir).expect("dataset");
        let mut frames = Vec::new();
        while let Some(f) = src.next_frame() {
            frames.push(f.expect("frame"));
        }
        let alone = EstimatorConfig::new(false, false);
        let base = alone.lowlevel.clone();
        run(&format!("{res} default"), &src, &frames, &alone);
        run(
            &format!("{res} under the high level"),
            &src,
            &frames,
            &EstimatorConfig::new(true, false),
        );
        if options {
            let variants = [
                (
                    "pixels",
                    LowLevelConfig {
                        measurement: MeasurementModel::Pixels,
                        ..base.clone()
                    },
                ),
                (
                    "affine",
                    LowLevelConfig {
                        warp: PatchWarp::Affine,
                        ..base.clone()
                    },
                ),
                (
                    "no warp",
                    LowLevelConfig {
                        warp: PatchWarp::None,
                        ..base.clone()
                    },
                ),
            ];
            for (name, lowlevel) in variants {
                let cfg = EstimatorConfig {
                    lowlevel,
                    ..alone.clone()
                };
                run(&format!("{res} {name}"), &src, &frames, &cfg);
            }
        }
    }
}
