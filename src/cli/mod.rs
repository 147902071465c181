//! The command-line contract: `navgate run | demo | nmea check | sim | replay | eval | posegraph | maps`. Machine-readable commands end
//! with one JSON object on the last line. Names and flags are stable once released.

mod check;
mod demo;
mod eval;
mod maps;
mod posegraph;
mod replay;
mod route;
mod run;
mod sd_notify;
mod sim;

pub use eval::{eval_dataset, EvalDatasetError};
pub use sim::sim_world;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "navgate",
    version,
    about = "GPS + stereo-vision gateway: corrected NMEA for an unmodified car navigator"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the daemon: receiver (+ camera, SLAM, fusion) → corrected NMEA → navigator, until
    /// SIGINT/SIGTERM; last line JSON.
    Run(RunArgs),
    /// The whole daemon on a simulated drive (camera rendered live, receiver NMEA through a
    /// pty), corrected NMEA into a pty, a live status line; last line JSON.
    Demo(DemoArgs),
    /// Score a run (trajectory.csv, timing.csv) against a dataset's ground truth; last line JSON.
    Eval(EvalArgs),
    /// Run the SLAM over a dataset as fast as it goes; writes trajectory.csv (and timing.csv);
    /// last line JSON.
    Replay(ReplayArgs),
    /// Render a scenario into a dataset (stereo PNGs, GPS NMEA, ground truth); last line JSON.
    Sim(SimArgs),
    /// Optimise a 2D pose graph (g2o, TORO or iSAM text); last line JSON.
    Posegraph(PosegraphArgs),
    /// Route maps in the store: list, show, export, import, delete, rollback; last line JSON.
    Maps {
        #[command(subcommand)]
        command: maps::MapsCommand,
    },
    /// NMEA tools.
    Nmea {
        #[command(subcommand)]
        command: NmeaCommand,
    },
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Config file (TOML); layered over the built-in default, under NAVGATE_* env and flags.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Receiver: serial device, pty, FIFO, or a log file (replayed on a 9600-baud fake clock).
    #[arg(long, value_name = "PATH")]
    pub gps: Option<PathBuf>,
    /// Navigator port: serial device, pty, FIFO, capture file, or "-" for stdout.
    #[arg(long, value_name = "PATH")]
    pub nmea_out: Option<String>,
    /// Frames for the SLAM: "none" (pass-through), "dataset:DIR" (a recorded dataset at its
    /// frame times), "sim:SCENARIO" (rendered live) or "v4l2:LEFT,RIGHT" / "v4l2:SIDE_BY_SIDE"
    /// (live cameras; needs camera.rig); sets camera.source and camera.path.
    #[arg(long, value_name = "SOURCE")]
    pub camera: Option<String>,
    #[command(flatten)]
    pub route: route::RouteArgs,
}

#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Scenario the simulator drives and renders live: a built-in name or a scenario file.
    #[arg(long, value_name = "NAME|FILE", default_value = "city-loop")]
    pub scenario: String,
    /// Instead of a scenario: a receiver log replayed through the pass-through gateway (no
    /// camera).
    #[arg(long, value_name = "FILE", conflicts_with = "scenario")]
    pub log: Option<PathBuf>,
    /// Speed factor (1 = real time).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Write the corrected NMEA to this path instead of a new pty.
    #[arg(long, value_name = "PATH")]
    pub nmea_out: Option<String>,
    /// Stop after this many seconds of drive (or log) time (default: all of it).
    #[arg(long, value_name = "S")]
    pub seconds: Option<f64>,
    /// Config file layered over the built-in default.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub route: route::RouteArgs,
}

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Dataset folder with ground truth (our layout, KITTI odometry or EuRoC ASL).
    #[arg(value_name = "DATASET")]
    pub dataset: PathBuf,
    /// Run folder holding trajectory.csv (and timing.csv if measured).
    #[arg(long, value_name = "RUNDIR", required_unless_present = "baseline")]
    pub run: Option<PathBuf>,
    /// Score a baseline computed from the dataset instead of a run: `raw-gps` = the receiver's
    /// fixes as received, `dead-reckoning` = those fixes with constant speed and heading through
    /// every gap, as a navigator alone does (report default: DATASET/eval-BASELINE).
    #[arg(long, value_name = "NAME", conflicts_with = "run")]
    pub baseline: Option<crate::eval::Baseline>,
    /// Where report.md and trajectory.svg go (default: the run folder).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Dataset folder (our layout, KITTI odometry or EuRoC ASL).
    #[arg(value_name = "DATASET")]
    pub dataset: PathBuf,
    /// Fuse the dataset's GPS log (`on`) or vision only (`off`).
    #[arg(long, value_enum, default_value = "off")]
    pub gps: replay::GpsMode,
    /// The high level (`on`, the thesis's method and the default): fingerprint sub-maps every
    /// 10 m, SIFT fingerprints at turns, loop closing and MLR on a worker, the low level as
    /// `LowLevelConfig::under_high_level`; also writes RUNDIR/corrected/trajectory.csv (every
    /// frame through its sub-map's finally corrected origin) and RUNDIR/loops.csv. `off`: the
    /// low level alone, with its own defaults (one sub-map, no stereo refinement).
    #[arg(long, value_enum, default_value = "on")]
    pub loops: replay::LoopsMode,
    /// Run folder for trajectory.csv and timing.csv (default: DATASET/runs/replay).
    #[arg(long, value_name = "RUNDIR")]
    pub out: Option<PathBuf>,
    /// Also write timing.csv (per frame, per task).
    #[arg(long)]
    pub timing: bool,
    /// Measurement model (default: point, the thesis's).
    #[arg(long, value_enum)]
    pub measurement: Option<crate::slam::MeasurementModel>,
    /// Patch warp (default: fronto-parallel, the thesis's).
    #[arg(long, value_enum)]
    pub warp: Option<crate::slam::PatchWarp>,
    /// Initialise landmarks while fewer than this many are visible.
    #[arg(long, value_name = "N")]
    pub min_visible: Option<usize>,
    /// Any low-level parameter, as TOML (`--slam pixel_sigma=0.5 --slam init_depth_m=[3,40]`);
    /// keys are those of `slam::LowLevelConfig` (the config's `[slam]`), applied after the
    /// other flags.
    #[arg(long, value_name = "KEY=VALUE")]
    pub slam: Vec<String>,
    /// Any GPS fusion parameter with `--gps on`, as TOML (`--fusion gate_chi2=0 --fusion
    /// 'heading="kalman"'`); keys are those of `slam::fusion::gps::GpsConfig` (the config's
    /// `[fusion]`).
    #[arg(long, value_name = "KEY=VALUE")]
    pub fusion: Vec<String>,
    /// Print progress on stderr even when it is not a terminal (on a terminal it always is).
    #[arg(long)]
    pub progress: bool,
    /// The daemon's config file: its `[slam]` and `[fusion]` sections configure the estimator
    /// (then `NAVGATE_SLAM_*`/`NAVGATE_FUSION_*`, then the flags).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Write every N-th frame's debug overlay (red measured, blue failed, yellow not visible)
    /// as RUNDIR/overlay/FRAME.png.
    #[arg(long, value_name = "N")]
    pub overlay_every: Option<u64>,
    #[command(flatten)]
    pub route: route::RouteArgs,
}

#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// A shipped scenario (city-loop, bus-line, open-road, canyon, highway) or a scenario TOML
    /// file.
    #[arg(
        long,
        value_name = "NAME|FILE",
        required_unless_present = "random",
        conflicts_with = "random"
    )]
    pub scenario: Option<String>,
    /// Instead of --scenario: a scenario drawn from this seed (written to DIR/scenario.toml, so
    /// `--scenario DIR/scenario.toml` renders the same dataset).
    #[arg(long, value_name = "SEED")]
    pub random: Option<u64>,
    /// With --random: about how long the drive lasts, minutes.
    #[arg(long, value_name = "M", default_value_t = 3.0, requires = "random")]
    pub minutes: f64,
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// 320x240 or 640x480 (default: the scenario's).
    #[arg(long, value_name = "WxH")]
    pub resolution: Option<String>,
    /// Drive time at which the dataset ends (default: the scenario's duration, or the whole
    /// route).
    #[arg(long, value_name = "S")]
    pub seconds: Option<f64>,
    /// Drive time at which the dataset starts (the receiver's error process still runs from
    /// 0); times.txt and gps.nmea keep the drive's times.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub from: f64,
    /// Folder with brick.png, grass.png, gravel.png (default: the checkout's shared data;
    /// procedural stand-ins when missing).
    #[arg(long, value_name = "DIR")]
    pub textures: Option<PathBuf>,
    /// Render threads (each renders every n-th frame).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

#[derive(Debug, clap::Args)]
pub struct PosegraphArgs {
    /// Pose graph file; the format is detected from its content unless --format is given.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Solver.
    #[arg(long, value_enum, default_value = "mlr")]
    pub method: crate::slam::graph::Method,
    /// Initial estimate: the file's (odometry), rotation-first (lago), or lago when it lowers
    /// the cost (auto).
    #[arg(long, value_enum, default_value = "auto")]
    pub init: crate::slam::graph::Init,
    /// Read the file as this format.
    #[arg(long, value_enum)]
    pub format: Option<crate::slam::graph::Format>,
    /// Write the optimised graph here (g2o).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// A pose graph of the same nodes whose (odometry-chained) poses are the truth: adds the
    /// rigidly aligned RMS position and heading errors.
    #[arg(long, value_name = "FILE")]
    pub ground_truth: Option<PathBuf>,
    /// Relinearisations at most.
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub max_iterations: usize,
}

#[derive(Debug, Subcommand)]
pub enum NmeaCommand {
    /// Parse NMEA logs: per-file counts (sentences, ok, bad by reason, fixes); last line JSON.
    Check {
        /// Log files (raw NMEA; bytes outside `$`/`!` lines, such as `#` comments, are skipped).
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
        /// Accept sentences without a checksum from any receiver (without it: only from a
        /// receiver that sends none at all).
        #[arg(long)]
        allow_missing_checksum: bool,
        /// Print every rejected line before its file's counts, as
        /// `FILE:LINE: REASON: DETAIL: TEXT` (LINE 1-based, counted in `\n`).
        #[arg(long)]
        show_bad: bool,
    },
}

/// Entry point of the binary: parses, dispatches, and turns errors into exit code 1 (usage
/// errors: 2, from clap).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Demo(args) => demo::demo(args),
        Command::Sim(args) => sim::sim(args),
        Command::Eval(args) => eval::eval(args),
        Command::Replay(args) => replay::replay(args),
        Command::Posegraph(args) => posegraph::posegraph(args),
        Command::Maps { command } => maps::maps(command),
        Command::Nmea {
            command:
                NmeaCommand::Check {
                    files,
                    allow_missing_checksum,
                    show_bad,
                },
        } => check::check(&files, allow_missing_checksum, show_bad),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("navgate: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Sets up `tracing` to stderr with the config's filter (RUST_LOG overrides).
pub(crate) fn init_logging(level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .or_else(|_| tracing_subscriber::EnvFilter::try_new(level))
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    use std::io::IsTerminal;
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .try_init();
}
