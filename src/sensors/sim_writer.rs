//! The dataset writer of `navgate sim`: renders a scenario's drive on several threads and
//! writes it in our layout (see [`crate::sensors::dataset::ours`]): `dataset.toml`,
//! `rig.toml`, `times.txt`, `left/`, `right/`, `gps.nmea`, `groundtruth.csv`,
//! `scenario.toml` and `contact_sheet.png`.
//!
//! Frame `k` is at `t = k / fps`; `frames = ⌊duration · fps⌋`. GPS epochs at whole seconds
//! up to the last frame. Each thread renders every n-th frame and runs its own auto-exposure
//! chain (the exposure of frame `k` follows from the metered mean of frame `k − n`; with
//! n = 2 at 30 fps that is a 67 ms control delay), so output is deterministic for a given
//! thread count.

mod contact;

use crate::camera::{rig_to_toml, StereoRig};
use crate::drive::ground_truth::CSV_HEADER;
use crate::geo::{LocalTangentPlane, Wgs84};
use crate::sensors::dataset::{write_gray_png, DatasetError, DatasetInfo};
use crate::sim::gps_model::nmea_out::{epoch_lines, receiver_emit_config};
use crate::sim::gps_model::stats::ErrorStats;
use crate::sim::gps_model::{simulate, GpsTrack};
use crate::sim::render::RenderOptions;
use crate::sim::route::Route;
use crate::sim::scenario::Scenario;
use crate::sim::texture::Photos;
use crate::sim::truth::truth_per_frame;
use crate::sim::world::SimWorld;
use crate::vision::GrayImage;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Contact sheet: 4 × 3 thumbnails.
const SHEET_FRAMES: usize = 12;

#[derive(Debug, thiserror::Error)]
pub enum SimWriteError {
    #[error("{0}")]
    Dataset(#[from] DatasetError),
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("invalid scenario origin: {0}")]
    Origin(#[from] crate::geo::GeoError),
    #[error("the drive has no frames (duration {duration_s} s at {fps} fps)")]
    NoFrames { duration_s: f64, fps: f64 },
    #[error("a render thread panicked")]
    Thread,
}

/// What to write.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Dataset length; default: the scenario's `duration_s`, else until the route ends.
    pub seconds: Option<f64>,
    pub render: RenderOptions,
    pub threads: usize,
    /// Print a progress line on stderr.
    pub progress: bool,
    /// The dataset starts at this drive time (the receiver still runs from 0).
    pub from_s: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seconds: None,
            render: RenderOptions::default(),
            threads: 2,
            progress: false,
            from_s: 0.0,
        }
    }
}

/// The last stdout line of `navgate sim`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SimSummary {
    pub frames: usize,
    /// Dataset duration, seconds.
    pub seconds: f64,
    /// Frames rendered (and written) per wall-clock second.
    pub fps_rendered: f64,
    pub out: PathBuf,
    pub gps_fixes: usize,
    pub outage_seconds: f64,
    /// The simulated receiver's horizontal error over the written fixes (what `navgate eval
    /// --baseline raw-gps` must find again); `None` for fewer than 10 fixes.
    pub gps_error: Option<ErrorStats>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SimWriteError + '_ {
    move |source| SimWriteError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_text(path: &Path, text: &str) -> Result<(), SimWriteError> {
    std::fs::write(path, text).map_err(io_err(path))
}

/// Writes the dataset of `sc` (its source text `scenario_text`) seen by `rig` into `out`;
/// `photos` texture the city (procedural stand-ins when missing).
pub fn write_dataset(
    sc: &Scenario,
    scenario_text: &str,
    rig: &StereoRig,
    photos: &Photos,
    out: &Path,
    opts: &SimOptions,
) -> Result<SimSummary, SimWriteError> {
    let started = Instant::now();
    let world = SimWorld::new(sc, rig, photos, opts.render);
    let route = &world.route;
    let fps = world.fps;
    let duration = opts
        .seconds
        .or(sc.scenario.duration_s)
        .unwrap_or(route.end_t_s);
    // Frames `first .. first + frames` of the drive; file k of the dataset is drive frame
    // `first + k` (its time in times.txt is the drive's).
    let first = (opts.from_s.max(0.0) * fps - 1e-9).ceil() as usize;
    let frames = ((duration * fps + 1e-9).floor() as usize).saturating_sub(first);
    if frames == 0 {
        return Err(SimWriteError::NoFrames {
            duration_s: duration - opts.from_s,
            fps,
        });
    }
    let last_t = (first + frames - 1) as f64 / fps;
    let o = sc.origin;
    let origin = Wgs84::new(o.lat_deg, o.lon_deg, o.h_m);
    let ltp = LocalTangentPlane::new(origin)?;
    for d in [out.to_path_buf(), out.join("left"), out.join("right")] {
        std::fs::create_dir_all(&d).map_err(io_err(&d))?;
    }
    // Pure products first: truth, GPS, text files.
    let truth = truth_per_frame(route, &ltp, first, frames, fps);
    let mut track = simulate(sc, &world.city, route, last_t);
    // The receiver ran from the start; the dataset holds its epochs from the first frame on.
    track.epochs.retain(|e| e.t_s >= first as f64 / fps - 1e-9);
    write_gps(&out.join("gps.nmea"), &track, &ltp, o.geoid_sep_m)?;
    let mut csv = String::with_capacity(64 * (frames + 1));
    csv.push_str(CSV_HEADER);
    csv.push('\n');
    let mut times = String::with_capacity(12 * frames);
    for row in &truth {
        csv.push_str(&row.csv_row());
        csv.push('\n');
        times.push_str(&format!("{:.6}\n", row.t_s));
    }
    write_text(&out.join("groundtruth.csv"), &csv)?;
    write_text(&out.join("times.txt"), &times)?;
    write_text(&out.join("scenario.toml"), scenario_text)?;
    write_text(&out.join("rig.toml"), &rig_to_toml(rig))?;
    let render_opts = *world.render_options();
    let info = DatasetInfo {
        name: sc.scenario.name.clone(),
        frames,
        fps,
        width: rig.left.width,
        height: rig.left.height,
        utc_start: sc.scenario.utc_start.naive_utc(),
        origin,
        dashboard_rows: render_opts.dashboard_rows,
    };
    write_text(&out.join("dataset.toml"), &info.to_toml())?;
    let exposure0 = world.warm_up_exposure_at(first);
    let sheet_at = sheet_frames(route, first, frames, fps);
    let threads = opts.threads.clamp(1, 16);
    let done = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let render_start = Instant::now();
    let results: Vec<Result<Vec<Sample>, SimWriteError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|w| {
                let (world, done, failed, sheet_at) = (&world, &done, &failed, &sheet_at);
                s.spawn(move || {
                    let chain = Chain {
                        first,
                        w,
                        n: threads,
                        frames,
                    };
                    render_chain(world, out, chain, exposure0, sheet_at, done, failed)
                })
            })
            .collect();
        while opts.progress
            && done.load(Ordering::Relaxed) < frames
            && !failed.load(Ordering::Relaxed)
        {
            std::thread::sleep(std::time::Duration::from_millis(250));
            progress_line(done.load(Ordering::Relaxed), frames, render_start);
        }
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or(Err(SimWriteError::Thread)))
            .collect()
    });
    if opts.progress {
        progress_line(done.load(Ordering::Relaxed), frames, render_start);
        eprintln!();
    }
    let mut samples = Vec::new();
    for r in results {
        samples.extend(r?);
    }
    samples.sort_by_key(|x| x.0);
    let sheet = contact::contact_sheet(&samples);
    write_gray_png(&out.join("contact_sheet.png"), &sheet)?;
    let wall = started.elapsed().as_secs_f64();
    Ok(SimSummary {
        frames,
        seconds: frames as f64 / fps,
        fps_rendered: frames as f64 / wall.max(1e-9),
        out: out.to_path_buf(),
        gps_fixes: track.fixes(),
        outage_seconds: track.outage_seconds(),
        gps_error: ErrorStats::from_errors(&track.fix_errors_m()),
    })
}

/// Contact-sheet frames evenly spaced in distance travelled (a red-light stop would otherwise
/// fill the sheet with one view), evenly in time when the vehicle never moves.
fn sheet_frames(route: &Route, first: usize, frames: usize, fps: f64) -> Vec<usize> {
    let s_at = |k: usize| route.state((first + k) as f64 / fps).s_m;
    let (s0, s1) = (s_at(0), s_at(frames - 1));
    let mut at: Vec<usize> = if s1 - s0 < 1.0 {
        (0..SHEET_FRAMES)
            .map(|i| i * (frames - 1) / (SHEET_FRAMES - 1).max(1))
            .collect()
    } else {
        let mut k = 0;
        (0..SHEET_FRAMES)
            .map(|i| {
                let goal = s0 + (s1 - s0) * i as f64 / (SHEET_FRAMES - 1).max(1) as f64;
                while k + 1 < frames && s_at(k) < goal {
                    k += 1;
                }
                k
            })
            .collect()
    };
    at.dedup();
    at
}

fn progress_line(done: usize, frames: usize, since: Instant) {
    let rate = done as f64 / since.elapsed().as_secs_f64().max(1e-9);
    eprint!(
        "\rsim: {done}/{frames} frames ({:.0} %), {rate:.1} frames/s   ",
        100.0 * done as f64 / frames as f64
    );
}

fn write_gps(
    path: &Path,
    track: &GpsTrack,
    ltp: &LocalTangentPlane,
    geoid_sep_m: f64,
) -> Result<(), SimWriteError> {
    let cfg = receiver_emit_config();
    let file = std::fs::File::create(path).map_err(io_err(path))?;
    let mut w = std::io::BufWriter::new(file);
    for e in &track.epochs {
        for line in epoch_lines(e, ltp, geoid_sep_m, &cfg) {
            w.write_all(line.as_bytes()).map_err(io_err(path))?;
        }
    }
    w.flush().map_err(io_err(path))
}

/// A contact-sheet sample: frame index, left and right images.
type Sample = (usize, GrayImage, GrayImage);

/// Dataset frames `w, w + n, w + 2n, … < frames`, dataset frame k being drive frame `first + k`.
#[derive(Debug, Clone, Copy)]
struct Chain {
    first: usize,
    w: usize,
    n: usize,
    frames: usize,
}

/// Renders and writes a [`Chain`]'s frames; returns the contact-sheet samples.
fn render_chain(
    world: &SimWorld,
    out: &Path,
    Chain {
        first,
        w,
        n,
        frames,
    }: Chain,
    exposure0: f32,
    sheet_at: &[usize],
    done: &AtomicUsize,
    failed: &AtomicBool,
) -> Result<Vec<Sample>, SimWriteError> {
    let mut exposure = exposure0;
    let mut samples = Vec::new();
    for k in (w..frames).step_by(n) {
        if failed.load(Ordering::Relaxed) {
            break;
        }
        let (left, right) = world.render(first + k, exposure);
        exposure = world.next_exposure(exposure, &left);
        let name = format!("{k:06}.png");
        let written = write_gray_png(&out.join("left").join(&name), &left)
            .and_then(|()| write_gray_png(&out.join("right").join(&name), &right));
        if let Err(e) = written {
            failed.store(true, Ordering::Relaxed);
            return Err(e.into());
        }
        if sheet_at.contains(&k) {
            samples.push((k, left, right));
        }
        done.fetch_add(1, Ordering::Relaxed);
    }
    Ok(samples)
}
