//! `navgate sim --random`: a generated scenario file that reloads and reproduces the dataset.

use navgate::sensors::dataset::{Dataset, OursSource};
use navgate::sim::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navgate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `navgate sim ARGS --out OUT`; the last stdout line as JSON.
fn sim(args: &[&str], out: &Path) -> serde_json::Value {
    let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .arg("sim")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("runs navgate");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let last = stdout.lines().last().expect("a JSON line");
    serde_json::from_str(last).expect("last line is JSON")
}

#[test]
fn random_scenario_is_written_reloads_and_reproduces_the_dataset() {
    let (a, b) = (tmp_dir("rand-a"), tmp_dir("rand-b"));
    let json = sim(&["--random", "7", "--minutes", "0.1"], &a);
    let file = a.join("scenario.toml");
    assert_eq!(
        json["scenario"].as_str().map(Path::new),
        Some(file.as_path())
    );
    let text = std::fs::read_to_string(&file).expect("scenario.toml");
    let sc = Scenario::from_toml(&text, "scenario.toml").expect("validates");
    assert_eq!(sc.scenario.name, "random-7");
    assert!(!sc.scenario.description.is_empty());
    let frames = json["frames"].as_u64().expect("frames");
    assert!(frames >= 30, "{frames} frames");
    let src = OursSource::open(&a).expect("our reader accepts the dataset");
    assert_eq!(src.info().frames as u64, frames);
    assert_eq!(
        src.ground_truth().expect("groundtruth").len() as u64,
        frames
    );

    // The written file renders the same drive.
    let again = sim(&["--scenario", file.to_str().expect("utf-8")], &b);
    assert_eq!(again["frames"], json["frames"]);
    for f in ["groundtruth.csv", "gps.nmea", "times.txt", "scenario.toml"] {
        assert_eq!(
            std::fs::read(a.join(f)).expect("a"),
            std::fs::read(b.join(f)).expect("b"),
            "{f} differs"
        );
    }
    assert_eq!(
        std::fs::read(a.join("left/000010.png")).expect("a"),
        std::fs::read(b.join("left/000010.png")).expect("b"),
        "frames differ"
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn random_and_scenario_are_mutually_exclusive() {
    let run = Command::new(env!("CARGO_BIN_EXE_navgate"))
        .args([
            "sim",
            "--random",
            "1",
            "--scenario",
            "city-loop",
            "--out",
            "/nonexistent",
        ])
        .output()
        .expect("runs navgate");
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("cannot be used with"), "{err}");
}
