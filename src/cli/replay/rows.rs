//! The replay's rows: the trajectory (`trajectory.csv`), where each frame was in its node (for
//! the corrected map) and the per-frame figures (`timing.csv`, the JSON summary).

use crate::drive::{Source, TrajectoryRow};
use crate::slam::graph::Pose2;
use crate::slam::highlevel::frame::{scaled, HighLevelFrame};
use crate::slam::highlevel::handover::planar_pose;
use crate::slam::{LocalEstimate, Placement};
use std::fmt::Write as _;

/// The `timing.csv` header (per frame; milliseconds).
pub const TIMING_HEADER: &str =
    "frame,t,total_ms,selection_ms,measurement_ms,update_ms,initialisation_ms,landmarks,visible,measured,initialised,lost";

/// Where one frame of the high level was: its node, its pose in the node, and what its row
/// said.
pub struct LocalRow {
    pub t_s: f64,
    pub node: usize,
    pub node_from_vehicle: Pose2,
    pub sigma_m: (f64, f64),
    pub source: Source,
}

impl LocalRow {
    /// Frame `e` in its node `f.node`, at the odometry `scale` of the frame.
    pub fn new(e: &LocalEstimate, f: &HighLevelFrame, scale: f64, row: &TrajectoryRow) -> Self {
        Self {
            t_s: e.t_s,
            node: f.node.index(),
            node_from_vehicle: scaled(
                Pose2::from_vector(&planar_pose(&e.submap_from_vehicle)),
                scale,
            ),
            sigma_m: (row.sigma_e_m, row.sigma_n_m),
            source: row.source,
        }
    }
}

/// A vision-only row at `(east, north)` with σ `(σ_e, σ_n)`, no geodetic position.
pub fn vision_row(t_s: f64, east_m: f64, north_m: f64, sigma_m: (f64, f64)) -> TrajectoryRow {
    TrajectoryRow {
        t_s,
        lat_deg: f64::NAN,
        lon_deg: f64::NAN,
        east_m,
        north_m,
        sigma_e_m: sigma_m.0,
        sigma_n_m: sigma_m.1,
        source: Source::Vision,
    }
}

/// The row of a frame placed on the tangent plane: `source = fused` while fixes are being
/// fused, `map` while a stored route map's constraints carry it, `vision` while vision
/// carries the vehicle alone.
pub fn placed_row(t_s: f64, p: &Placement) -> TrajectoryRow {
    TrajectoryRow {
        t_s,
        lat_deg: p.wgs84.lat_deg,
        lon_deg: p.wgs84.lon_deg,
        east_m: p.enu_from_vehicle.x,
        north_m: p.enu_from_vehicle.z,
        sigma_e_m: p.sigma_en_m.0,
        sigma_n_m: p.sigma_en_m.1,
        source: if p.gps_fused {
            Source::Fused
        } else if p.map {
            Source::Map
        } else {
            Source::Vision
        },
    }
}

/// `(σ_x, σ_z)` of the low level's coupling-summed start-frame planar covariance.
fn start_sigma(e: &LocalEstimate) -> (f64, f64) {
    let c = &e.start_pose_covariance_planar;
    (c[(0, 0)].max(0.0).sqrt(), c[(1, 1)].max(0.0).sqrt())
}

/// A row of the low level alone: ground-plane `(x, z)` of the left camera in the start frame
/// (through the sub-map chain).
pub fn trajectory_row(e: &LocalEstimate) -> TrajectoryRow {
    let p = (e.start_from_submap * e.submap_from_vehicle)
        .translation
        .vector;
    vision_row(e.t_s, p.x, p.z, start_sigma(e))
}

/// A row of the world-frame trajectory (the high level's).
pub fn world_row(e: &LocalEstimate, world_from_vehicle: &Pose2) -> TrajectoryRow {
    vision_row(
        e.t_s,
        world_from_vehicle.x,
        world_from_vehicle.z,
        start_sigma(e),
    )
}

/// Everything the replay keeps per frame.
pub struct Tally {
    pub rows: Vec<TrajectoryRow>,
    pub local_rows: Vec<LocalRow>,
    /// Dataset time of each node (node 0 at 0).
    pub node_times: Vec<f64>,
    pub timing: String,
    pub fusion_ms: Vec<f64>,
    /// The fusion's resets, in order.
    pub resets: Vec<crate::slam::FusionReset>,
    totals_ms: Vec<f64>,
    landmarks_sum: usize,
    measured_sum: usize,
    lost_frames: usize,
    nis_sum: f64,
    nis_dof: usize,
    task_sums: [f64; 4],
}

impl Tally {
    pub fn new(frames_hint: usize) -> Self {
        Self {
            rows: Vec::with_capacity(frames_hint),
            local_rows: Vec::new(),
            node_times: vec![0.0],
            timing: format!("{TIMING_HEADER}\n"),
            fusion_ms: Vec::new(),
            resets: Vec::new(),
            totals_ms: Vec::new(),
            landmarks_sum: 0,
            measured_sum: 0,
            lost_frames: 0,
            nis_sum: 0.0,
            nis_dof: 0,
            task_sums: [0.0; 4],
        }
    }

    /// One frame's timing row and sums.
    pub fn frame(&mut self, e: &LocalEstimate) {
        let t = &e.times;
        let _ = writeln!(
            self.timing,
            "{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{},{},{}",
            e.frame,
            e.t_s,
            t.total_ms,
            t.selection_ms,
            t.measurement_ms,
            t.update_ms,
            t.initialisation_ms,
            e.landmarks.len(),
            e.visible,
            e.measured,
            e.initialised,
            u8::from(e.lost)
        );
        self.totals_ms.push(t.total_ms);
        for (s, v) in self.task_sums.iter_mut().zip([
            t.selection_ms,
            t.measurement_ms,
            t.update_ms,
            t.initialisation_ms,
        ]) {
            *s += v;
        }
        self.landmarks_sum += e.landmarks.len();
        self.measured_sum += e.measured;
        if let Some(u) = e.update {
            self.nis_sum += u.nis;
            self.nis_dof += u.dof;
        }
        self.lost_frames += usize::from(e.lost);
    }

    /// The `q` quantile of the frame times (nearest rank).
    fn quantile_ms(&self, q: f64) -> Option<f64> {
        let mut sorted = self.totals_ms.clone();
        sorted.sort_by(f64::total_cmp);
        (!sorted.is_empty()).then(|| {
            let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
            sorted[k - 1]
        })
    }

    /// The per-frame figures of the JSON summary.
    pub fn summary(&self, frames: usize) -> serde_json::Value {
        let n = frames.max(1) as f64;
        serde_json::json!({
            "median_frame_ms": self.quantile_ms(0.5),
            "p99_frame_ms": self.quantile_ms(0.99),
            "mean_selection_ms": self.task_sums[0] / n,
            "mean_measurement_ms": self.task_sums[1] / n,
            "mean_update_ms": self.task_sums[2] / n,
            "mean_initialisation_ms": self.task_sums[3] / n,
            "landmarks_mean": self.landmarks_sum as f64 / n,
            "measured_mean": self.measured_sum as f64 / n,
            // Σ NIS / Σ dof over all updates: ≈ 1 when `pixel_sigma` is the matcher's real noise.
            "nis_per_dof": (self.nis_dof > 0).then(|| self.nis_sum / self.nis_dof as f64),
            "lost_frames": self.lost_frames,
        })
    }

    /// The human line before the JSON.
    pub fn line(&self, frames: usize, wall_s: f64) -> String {
        let n = frames.max(1) as f64;
        format!(
            "replay: {} frames in {:.1} s, median {:.3} ms/frame, {:.1} landmarks ({:.1} measured), {} lost",
            frames,
            wall_s,
            self.quantile_ms(0.5).unwrap_or(f64::NAN),
            self.landmarks_sum as f64 / n,
            self.measured_sum as f64 / n,
            self.lost_frames
        )
    }
}
