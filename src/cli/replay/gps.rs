//! `navgate replay --gps on`: the dataset's receiver log fused at both levels
//! ([`crate::slam::fusion::frame`]) in the tangent plane of the ground truth's origin (or of the
//! first valid fix without one): every epoch queued in the estimator before the first frame,
//! `lat`/`lon` filled, `source = fused` while fixes are being fused, `vision` while vision
//! carries the vehicle alone, `none` before the first fixes have placed the vision frame.

use crate::drive::TimedFix;
use crate::drive::{Source, TrajectoryRow};
use crate::geo::{Enu, LocalTangentPlane, Wgs84};
use crate::sensors::dataset::Dataset;
use crate::slam::fusion::frame::GpsFusion;
use crate::slam::fusion::gps::GpsError;
use crate::slam::graph::Pose2;
use crate::slam::{Estimator, EstimatorError};
use anyhow::{bail, Context};
use std::collections::BTreeMap;

/// What the log gave before fusion: usable fixes, and the others by reason.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct GpsInput {
    pub epochs: usize,
    pub usable: usize,
    pub unusable: BTreeMap<String, usize>,
    pub nmea_bad_lines: u64,
    /// UTC of dataset time 0 (the output's time base).
    #[serde(skip)]
    pub utc_start: chrono::NaiveDateTime,
}

/// The receiver log of a dataset and the tangent plane its fixes are fused in.
pub struct ReceiverLog {
    pub origin: LocalTangentPlane,
    /// Every epoch, on dataset time.
    pub receiver: Vec<TimedFix>,
    pub nmea_bad_lines: u64,
    pub utc_start: chrono::NaiveDateTime,
}

/// `source`'s GPS log and its tangent plane.
pub fn input(source: &dyn Dataset) -> anyhow::Result<ReceiverLog> {
    let Some(log) = source.gps_log() else {
        bail!("--gps on: the dataset has no GPS log (gps.nmea)");
    };
    let origin = source
        .ground_truth()
        .and_then(|gt| gt.origin())
        .or_else(|| {
            log.fixes
                .iter()
                .find_map(|f| match (f.fix.valid, f.fix.lat_deg, f.fix.lon_deg) {
                    (true, Some(lat), Some(lon)) => Some(Wgs84::new(lat, lon, 0.0)),
                    _ => None,
                })
        })
        .context("--gps on: the GPS log has no valid fix")?;
    let origin = LocalTangentPlane::new(origin).context("--gps on: the tangent plane's origin")?;
    Ok(ReceiverLog {
        origin,
        receiver: log.fixes.clone(),
        nmea_bad_lines: log.stats.bad(),
        utc_start: log.utc_start,
    })
}

/// Queues every epoch of the log in `estimator`; what was usable, and the rest by reason.
pub fn queue(estimator: &mut Estimator, log: &ReceiverLog) -> GpsInput {
    let mut input = GpsInput {
        epochs: log.receiver.len(),
        nmea_bad_lines: log.nmea_bad_lines,
        utc_start: log.utc_start,
        ..GpsInput::default()
    };
    for f in &log.receiver {
        match estimator.on_fix(f.t_s, &f.fix) {
            Ok(()) => input.usable += 1,
            Err(e) => {
                let reason = match e {
                    EstimatorError::Fusion(GpsError::NotMeasured(_)) => "not measured".to_string(),
                    e => e.to_string(),
                };
                *input.unusable.entry(reason).or_default() += 1;
            }
        }
    }
    input
}

/// `RUNDIR/output.nmea`: what the navigator receives (see [`crate::outputs::track_nmea`]),
/// with the daemon's default output policy; returns the number of cycles.
pub fn write_output_nmea(
    path: &std::path::Path,
    rows: &[TrajectoryRow],
    input: &GpsInput,
    receiver: &[TimedFix],
) -> anyhow::Result<usize> {
    let gateway = crate::config::Config::default_config()?.gateway();
    let cycles = crate::outputs::track_nmea::track_cycles(
        rows,
        receiver,
        input.utc_start,
        &gateway.emit,
        f64::from(gateway.rate_hz),
    );
    let text: String = cycles
        .iter()
        .flat_map(|c| c.1.iter().map(String::as_str))
        .collect();
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(cycles.len())
}

/// The row of a frame whose vehicle is at `world_from_vehicle` (the high level's world),
/// placed by the fusion's final alignment (the corrected map).
pub fn fused_row(
    t_s: f64,
    world_from_vehicle: &Pose2,
    sigma_m: (f64, f64),
    gps: &GpsFusion,
    ltp: &LocalTangentPlane,
) -> TrajectoryRow {
    let Some(p) = gps.enu_from_vehicle(world_from_vehicle) else {
        return TrajectoryRow::empty(t_s);
    };
    let g = ltp.wgs84_from_enu(Enu::new(p.x, p.z, 0.0));
    TrajectoryRow {
        t_s,
        lat_deg: g.lat_deg,
        lon_deg: g.lon_deg,
        east_m: p.x,
        north_m: p.z,
        sigma_e_m: sigma_m.0,
        sigma_n_m: sigma_m.1,
        source: if gps.fused_recently(t_s) {
            Source::Fused
        } else {
            Source::Vision
        },
    }
}
