//! The trajectory of a run: one [`TrajectoryRow`] per estimate, and the text of
//! `trajectory.csv` (`t,lat,lon,east,north,sigma_e,sigma_n,source`).
//!
//! Numbers are written in Rust's shortest round-trip form (so a written file reads back
//! bit-exact); NaN is an empty field. Reading the file back is the evaluation's
//! ([`crate::eval::read_trajectory_csv`]).

/// What produced a trajectory row (the `source` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The receiver's fix.
    Gps,
    /// GPS fused with vision.
    Fused,
    /// Vision only (no GPS in use).
    Vision,
    /// Relocalised on a stored route map.
    Map,
    /// Extrapolated from the last fix at constant speed and heading (the navigator baseline).
    DeadReckoning,
    /// No estimate.
    None,
}

impl Source {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Gps => "gps",
            Self::Fused => "fused",
            Self::Vision => "vision",
            Self::Map => "map",
            Self::DeadReckoning => "dead-reckoning",
            Self::None => "none",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "gps" => Self::Gps,
            "fused" => Self::Fused,
            "vision" => Self::Vision,
            "map" => Self::Map,
            "dead-reckoning" => Self::DeadReckoning,
            "none" => Self::None,
            _ => return None,
        })
    }

    /// A row whose position leans on GPS (the run is then scored unaligned).
    pub fn uses_gps(self) -> bool {
        matches!(self, Self::Gps | Self::Fused)
    }

    /// A row produced while GPS was not in use: such rows form run-side outages.
    pub fn is_outage(self) -> bool {
        matches!(self, Self::Vision | Self::DeadReckoning | Self::None)
    }
}

/// One row of `trajectory.csv`. Unknown values are NaN (written as empty fields).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRow {
    /// Dataset time, seconds.
    pub t_s: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub east_m: f64,
    pub north_m: f64,
    /// 1σ east, metres.
    pub sigma_e_m: f64,
    /// 1σ north, metres.
    pub sigma_n_m: f64,
    pub source: Source,
}

impl TrajectoryRow {
    /// A row at `t_s` without any estimate (`source = none`, every value NaN).
    pub fn empty(t_s: f64) -> Self {
        Self {
            t_s,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            east_m: f64::NAN,
            north_m: f64::NAN,
            sigma_e_m: f64::NAN,
            sigma_n_m: f64::NAN,
            source: Source::None,
        }
    }

    /// Whether the row carries a horizontal position.
    pub fn has_position(&self) -> bool {
        self.east_m.is_finite() && self.north_m.is_finite()
    }
}

/// The `trajectory.csv` header.
pub const TRAJECTORY_HEADER: &str = "t,lat,lon,east,north,sigma_e,sigma_n,source";

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// `trajectory.csv` text for `rows`.
pub fn trajectory_csv(rows: &[TrajectoryRow]) -> String {
    let mut s = String::with_capacity(64 * (rows.len() + 1));
    s.push_str(TRAJECTORY_HEADER);
    s.push('\n');
    for r in rows {
        let fields = [
            r.t_s,
            r.lat_deg,
            r.lon_deg,
            r.east_m,
            r.north_m,
            r.sigma_e_m,
            r.sigma_n_m,
        ];
        for v in fields {
            s.push_str(&num(v));
            s.push(',');
        }
        s.push_str(r.source.as_str());
        s.push('\n');
    }
    s
}
