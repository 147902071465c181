//! `navgate sim`: renders a scenario into a dataset in our layout; the last stdout line is a
//! JSON summary (`frames, seconds, fps_rendered, out, gps_fixes, outage_seconds, gps_error,
//! scenario`: the scenario file written into the dataset). `--random SEED` draws the scenario
//! ([`generate`]) instead of loading one.

use super::SimArgs;
use crate::camera::{rig_from_toml, CameraIntrinsics, StereoRig};
use crate::sensors::dataset::read_gray_png;
use crate::sensors::sim_writer::{write_dataset, SimOptions};
use crate::sim::scenario::generate::{generate, to_toml};
use crate::sim::scenario::{Scenario, BUILTIN};
use crate::sim::texture::{
    texture_from_gray, Photos, BRICK_PHOTO_METRES_PER_TEXEL, GRASS_PHOTO_METRES_PER_TEXEL,
    GRAVEL_PHOTO_METRES_PER_TEXEL,
};
use anyhow::{bail, Context};
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Rigs shipped in `config/rigs/`, embedded.
const RIGS: [(&str, &str); 3] = [
    (
        "thesis-320x240",
        include_str!("../../config/rigs/thesis-320x240.toml"),
    ),
    (
        "thesis-640x480",
        include_str!("../../config/rigs/thesis-640x480.toml"),
    ),
    ("kitti-00", include_str!("../../config/rigs/kitti-00.toml")),
];

/// The photo textures of the checkout's shared data, if present.
const DEFAULT_TEXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/textures");

/// Scenario text and where relative paths in it resolve: a shipped name, else a file.
fn load_scenario(arg: &str) -> anyhow::Result<(Scenario, String, Option<PathBuf>)> {
    if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == arg) {
        let sc = Scenario::from_toml(text, &format!("{name} (built in)"))?;
        return Ok((sc, text.to_string(), None));
    }
    let path = Path::new(arg);
    if !path.exists() {
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        bail!(
            "no scenario `{arg}`: give a file or one of {}",
            names.join(", ")
        );
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let sc = Scenario::from_toml(&text, &path.display().to_string())?;
    Ok((sc, text, path.parent().map(Path::to_path_buf)))
}

/// `camera.rig`: a file (relative to the scenario's folder) or a shipped rig name.
fn load_rig(name: &str, base: Option<&Path>) -> anyhow::Result<StereoRig> {
    let file = base.map_or_else(|| PathBuf::from(name), |b| b.join(name));
    let text = if file.is_file() {
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?
    } else if let Some((_, t)) = RIGS.iter().find(|(n, _)| *n == name) {
        (*t).to_string()
    } else {
        let names: Vec<&str> = RIGS.iter().map(|(n, _)| *n).collect();
        bail!(
            "`camera.rig` = {name:?}: not a file, nor one of {}",
            names.join(", ")
        );
    };
    rig_from_toml(&text).with_context(|| format!("rig {name}"))
}

/// Intrinsics for another resolution of the same sensor: `f' = f·s`, `c' = (c + ½)·s − ½`.
fn scaled(c: &CameraIntrinsics, width: u32, height: u32) -> CameraIntrinsics {
    let (sx, sy) = (
        f64::from(width) / f64::from(c.width),
        f64::from(height) / f64::from(c.height),
    );
    CameraIntrinsics {
        width,
        height,
        fx: c.fx * sx,
        fy: c.fy * sy,
        cx: (c.cx + 0.5) * sx - 0.5,
        cy: (c.cy + 0.5) * sy - 0.5,
        distortion: c.distortion,
    }
}

fn parse_resolution(s: &str) -> anyhow::Result<(u32, u32)> {
    match s {
        "320x240" => Ok((320, 240)),
        "640x480" => Ok((640, 480)),
        _ => bail!("--resolution {s}: allowed: 320x240, 640x480"),
    }
}

fn load_photos(dir: &Path) -> Photos {
    let load = |name: &str, mpt: f64| {
        read_gray_png(&dir.join(name))
            .ok()
            .map(|img| texture_from_gray(&img, mpt))
    };
    let brick = load("brick.png", BRICK_PHOTO_METRES_PER_TEXEL);
    let grass = load("grass.png", GRASS_PHOTO_METRES_PER_TEXEL);
    let gravel = load("gravel.png", GRAVEL_PHOTO_METRES_PER_TEXEL);
    Photos::or_procedural(brick.as_ref(), grass.as_ref(), gravel.as_ref(), 17)
}

/// A scenario's world for live rendering (`camera.source = "sim"`, `navgate demo`): the
/// scenario, its rig at the scenario's resolution, the world, and the drive's length (the
/// scenario's `duration_s`, else the route's end).
pub fn sim_world(
    arg: &str,
) -> anyhow::Result<(Scenario, StereoRig, crate::sim::world::SimWorld, f64)> {
    let (sc, _, base) = load_scenario(arg)?;
    let mut rig = load_rig(&sc.camera.rig, base.as_deref())?;
    rig.left = scaled(&rig.left, sc.camera.width, sc.camera.height);
    rig.right = scaled(&rig.right, sc.camera.width, sc.camera.height);
    let photos = load_photos(Path::new(DEFAULT_TEXTURES));
    let world = crate::sim::world::SimWorld::new(
        &sc,
        &rig,
        &photos,
        crate::sim::render::RenderOptions::default(),
    );
    let seconds = sc.scenario.duration_s.unwrap_or(world.route.end_t_s);
    Ok((sc, rig, world, seconds))
}

pub(super) fn sim(args: SimArgs) -> anyhow::Result<ExitCode> {
    let (mut sc, text, base) = match (&args.scenario, args.random) {
        (_, Some(seed)) => {
            let sc = generate(seed, args.minutes)?;
            let text = to_toml(&sc)?;
            (sc, text, None)
        }
        (Some(name), None) => load_scenario(name)?,
        (None, None) => bail!("give --scenario NAME|FILE or --random SEED"),
    };
    if let Some(r) = &args.resolution {
        (sc.camera.width, sc.camera.height) = parse_resolution(r)?;
    }
    if let Some(s) = args.seconds {
        if !(s.is_finite() && s > 0.0) {
            bail!("--seconds {s}: allowed: a positive number of seconds");
        }
    }
    let mut rig = load_rig(&sc.camera.rig, base.as_deref())?;
    rig.left = scaled(&rig.left, sc.camera.width, sc.camera.height);
    rig.right = scaled(&rig.right, sc.camera.width, sc.camera.height);
    let textures = args
        .textures
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_TEXTURES));
    let photos = load_photos(&textures);
    if !photos.real.iter().all(|r| *r) {
        eprintln!(
            "sim: photo textures not all found in {}: procedural stand-ins used",
            textures.display()
        );
    }
    if !(args.from.is_finite() && args.from >= 0.0) {
        bail!(
            "--from {}: allowed: a drive time in seconds, 0 or more",
            args.from
        );
    }
    let opts = SimOptions {
        seconds: args.seconds,
        from_s: args.from,
        threads: args.threads,
        // A progress line is for a person watching: not for a pipe or a log.
        progress: std::io::stderr().is_terminal(),
        ..SimOptions::default()
    };
    let summary = write_dataset(&sc, &text, &rig, &photos, &args.out, &opts)
        .with_context(|| format!("writing the dataset to {}", args.out.display()))?;
    // The summary plus the scenario file the dataset holds (what `--scenario` reproduces).
    let mut json = serde_json::to_value(&summary)?;
    if let Some(obj) = json.as_object_mut() {
        obj.insert(
            "scenario".into(),
            serde_json::Value::String(args.out.join("scenario.toml").display().to_string()),
        );
    }
    println!("{}", serde_json::to_string(&json)?);
    Ok(ExitCode::SUCCESS)
}
