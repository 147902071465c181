//! Reads a dataset's GPS receiver log (`gps.nmea`) into a [`GpsLog`] (decoding and dataset
//! time: [`crate::drive::gps_log`]).

use super::text::read_text;
use super::DatasetError;
use crate::drive::GpsLog;
use chrono::NaiveDateTime;
use std::path::Path;

/// Reads and decodes `path` ([`GpsLog::decode`]).
pub fn read_gps_log(path: &Path, utc_start: NaiveDateTime) -> Result<GpsLog, DatasetError> {
    let text = read_text(path)?;
    Ok(GpsLog::decode(text.as_bytes(), utc_start))
}
