//! Scenario files (`config/scenarios/*.toml`): the city, the route, the lighting, the GPS
//! receiver and the traffic of one simulated drive. Every key is documented in
//! `config/scenarios/README.md`; `city-loop.toml` is the commented example.
//!
//! Grid coordinates: north-south streets are numbered `i = 0..=columns` from west to east,
//! east-west streets `j = 0..=rows` from south to north; intersection `[i, j]` is where they
//! cross, and `[0, 0]` is the scenario's geodetic origin. A span `[[i0, j0], [i1, j1]]` is the
//! stretch of one street between two of its intersections.

use chrono::{DateTime, Utc};
use serde::{Deserialize, Serialize};

mod check;
mod corners;
pub mod generate;
mod gps_vehicle;

pub use corners::{largest_corner_radius_m, CAR_HALF_WIDTH_M};
pub use gps_vehicle::{GpsSection, VehicleKind, VehicleSection};

/// Intersection `[i, j]` of the grid.
pub type Node = [u32; 2];
/// The stretch of one street between two of its intersections.
pub type Span = [Node; 2];

/// The shipped scenarios, embedded so the binary works from anywhere.
pub const BUILTIN: [(&str, &str); 5] = [
    (
        "city-loop",
        include_str!("../../config/scenarios/city-loop.toml"),
    ),
    (
        "bus-line",
        include_str!("../../config/scenarios/bus-line.toml"),
    ),
    (
        "open-road",
        include_str!("../../config/scenarios/open-road.toml"),
    ),
    ("canyon", include_str!("../../config/scenarios/canyon.toml")),
    (
        "highway",
        include_str!("../../config/scenarios/highway.toml"),
    ),
];

/// The text of a shipped scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// A bad scenario: every variant names where it came from and the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("scenario {origin}: not valid TOML: {message}")]
    Syntax { origin: String, message: String },
    #[error("scenario {origin}: `{key}`: {message}")]
    Field {
        origin: String,
        key: String,
        message: String,
    },
    #[error("scenario {origin}: `{key}` = {value}: allowed: {allowed}")]
    Invalid {
        origin: String,
        key: String,
        value: String,
        allowed: String,
    },
}

/// One simulated drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub scenario: Meta,
    pub origin: Origin,
    pub camera: CameraSection,
    /// One entry per lap (the last repeats for later laps).
    pub lighting: Vec<Lighting>,
    pub city: CitySection,
    pub route: RouteSection,
    #[serde(default)]
    pub tunnel: Vec<TunnelSection>,
    #[serde(default)]
    pub outage: Vec<OutageSection>,
    #[serde(default)]
    pub gps: GpsSection,
    #[serde(default)]
    pub vehicle: Vec<VehicleSection>,
    /// Streets whose buildings were rebuilt (road works, new facades: a stored route map's
    /// section that no longer matches).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub change: Vec<ChangeSection>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub seed: u64,
    /// Another day on the same city and route: the receiver's error process, its sky and the
    /// cameras' sensor noise follow this seed instead of `seed` (buildings, furniture and
    /// textures keep `seed`); traffic, lane offset and the laps' times are the file's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive_seed: Option<u64>,
    /// Dataset time 0 (RFC 3339).
    pub utc_start: DateTime<Utc>,
    /// Length of the dataset, seconds; default: until the route ends (then the car stays parked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

impl Meta {
    /// The seed of what changes from one drive to the next: `drive_seed`, else `seed`.
    pub fn drive_seed(&self) -> u64 {
        self.drive_seed.unwrap_or(self.seed)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Ellipsoidal height of the road at the origin, metres.
    pub h_m: f64,
    /// Geoid separation N (GGA field 11): `alt_msl = h − N`.
    #[serde(default)]
    pub geoid_sep_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    /// `config/rigs/NAME.toml`, or a path (relative to the scenario file).
    pub rig: String,
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    /// Height of the left camera above the road, metres.
    #[serde(default = "default_camera_height")]
    pub height_m: f64,
    /// Fraction of the image height at the bottom showing the car's dashboard (0..0.5); the
    /// SLAM masks it (`dashboard_rows` in `dataset.toml`).
    #[serde(default = "default_dashboard_fraction")]
    pub dashboard_fraction: f64,
}

fn default_camera_height() -> f64 {
    1.4
}

fn default_dashboard_fraction() -> f64 {
    0.1
}

/// Sun and sky of one lap. Units: a horizontal surface under a zenith sun of `sun = 1` receives 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Local solar time, hours; the sun's elevation and azimuth follow from it, the origin's
    /// latitude and the date of `utc_start`.
    pub time_of_day_h: f64,
    #[serde(default = "one")]
    pub sun: f64,
    #[serde(default = "default_sky")]
    pub sky: f64,
}

fn one() -> f64 {
    1.0
}
fn default_sky() -> f64 {
    0.35
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CitySection {
    /// East-west size of each block column, metres (one per column).
    pub block_widths_m: Vec<f64>,
    /// North-south size of each block row, metres (one per row).
    pub block_depths_m: Vec<f64>,
    /// Width of each north-south street `i`, kerb to kerb, metres (columns + 1 values).
    pub ns_street_widths_m: Vec<f64>,
    /// Width of each east-west street `j`, metres (rows + 1 values).
    pub ew_street_widths_m: Vec<f64>,
    #[serde(default = "default_sidewalk")]
    pub sidewalk_m: f64,
    #[serde(default)]
    pub buildings: BuildingSection,
    #[serde(default)]
    pub furniture: FurnitureSection,
    /// Streets lined with tall buildings (multipath, high HDOP).
    #[serde(default)]
    pub canyon: Vec<CanyonSection>,
}

fn default_sidewalk() -> f64 {
    3.0
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BuildingSection {
    pub height_m: [f64; 2],
    pub frontage_m: [f64; 2],
    pub depth_m: [f64; 2],
    pub setback_m: [f64; 2],
    /// Fraction of the frontage that is built (the rest: empty lots).
    pub density: f64,
}

impl Default for BuildingSection {
    fn default() -> Self {
        Self {
            height_m: [8.0, 24.0],
            frontage_m: [10.0, 30.0],
            depth_m: [10.0, 20.0],
            setback_m: [0.0, 1.5],
            density: 1.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FurnitureSection {
    pub trees_per_100m: f64,
    pub lamps_per_100m: f64,
    /// Along each kerb of streets at least 14 m wide.
    pub parked_cars_per_100m: f64,
}

impl Default for FurnitureSection {
    fn default() -> Self {
        Self {
            trees_per_100m: 3.0,
            lamps_per_100m: 3.0,
            parked_cars_per_100m: 4.0,
        }
    }
}

/// The buildings along `spans` (both sides) drawn from `seed` instead of the city's; every
/// other building stays as it was.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChangeSection {
    pub spans: Vec<Span>,
    pub seed: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanyonSection {
    pub spans: Vec<Span>,
    pub height_m: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteSection {
    /// Intersections in driving order; consecutive ones (and the last and the first) share a
    /// street. The drive starts at rest midway between the first two and ends there.
    pub waypoints: Vec<Node>,
    #[serde(default = "one_u32")]
    pub laps: u32,
    pub speed_limit_kmh: f64,
    #[serde(default = "default_turn_radius")]
    pub turn_radius_m: f64,
    /// Distance right of the street's centre line; default a quarter of the street width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lane_offset_m: Option<f64>,
    #[serde(default = "default_accel")]
    pub max_accel_mps2: f64,
    #[serde(default = "default_decel")]
    pub max_decel_mps2: f64,
    #[serde(default = "default_lateral")]
    pub max_lateral_mps2: f64,
    #[serde(default)]
    pub speed_limit: Vec<SpeedLimitSection>,
    #[serde(default)]
    pub stop: Vec<StopSection>,
    /// Corners with their own radius (highway curves); the others use `turn_radius_m`.
    #[serde(default)]
    pub curve: Vec<CurveSection>,
}

impl RouteSection {
    /// Corner radius at `waypoints[k]`: its `[[route.curve]]`, else `turn_radius_m`.
    pub fn corner_radius_m(&self, k: usize) -> f64 {
        self.curve
            .iter()
            .find(|c| c.waypoint == k)
            .map_or(self.turn_radius_m, |c| c.radius_m)
    }
}

fn one_u32() -> u32 {
    1
}
fn default_turn_radius() -> f64 {
    8.0
}
fn default_accel() -> f64 {
    1.5
}
fn default_decel() -> f64 {
    2.5
}
fn default_lateral() -> f64 {
    2.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedLimitSection {
    pub spans: Vec<Span>,
    pub kmh: f64,
}

/// A corner rounded with its own radius: the turn at `waypoints[waypoint]`. The arc must fit
/// the leg lengths and stay on the street surface (inside a tunnel: between its walls).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveSection {
    pub waypoint: usize,
    pub radius_m: f64,
}

/// A traffic light: stop (0 km/h) before entering `waypoints[waypoint]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSection {
    pub waypoint: usize,
    pub duration_s: f64,
    /// Laps (1-based) in which the light is red; default every lap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub laps: Option<Vec<u32>>,
}

/// Covered street segments: walls, ceiling, ceiling lamps; no GPS inside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TunnelSection {
    pub spans: Vec<Span>,
    #[serde(default = "default_tunnel_height")]
    pub height_m: f64,
    #[serde(default = "default_lamp_spacing")]
    pub lamp_spacing_m: f64,
    /// Illumination of every surface inside (outdoors a sunlit road gets ~1).
    #[serde(default = "default_tunnel_light")]
    pub light: f64,
    /// Radiance of the ceiling lamps.
    #[serde(default = "default_lamp_emissive")]
    pub lamp_emissive: f64,
}

fn default_tunnel_height() -> f64 {
    5.5
}
fn default_lamp_spacing() -> f64 {
    12.0
}
fn default_tunnel_light() -> f64 {
    0.12
}
fn default_lamp_emissive() -> f64 {
    1.6
}

/// Streets where the receiver has no fix (narrow streets, overpasses).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutageSection {
    pub spans: Vec<Span>,
}

impl Scenario {
    /// Parses and validates a scenario; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::new(text);
        let scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let message = e.into_inner().message().to_string();
            if key == "." || key.is_empty() {
                ScenarioError::Syntax {
                    origin: origin.to_string(),
                    message,
                }
            } else {
                ScenarioError::Field {
                    origin: origin.to_string(),
                    key,
                    message,
                }
            }
        })?;
        scenario.validate().map_err(|c| ScenarioError::Invalid {
            origin: origin.to_string(),
            key: c.key,
            value: c.value,
            allowed: c.allowed,
        })?;
        Ok(scenario)
    }

    /// A shipped scenario by name.
    pub fn builtin(name: &str) -> Option<Result<Self, ScenarioError>> {
        builtin(name).map(|text| Self::from_toml(text, &format!("{name} (built in)")))
    }

    /// Lighting of lap `lap` (0-based).
    pub fn lighting_for_lap(&self, lap: usize) -> Lighting {
        let i = lap.min(self.lighting.len().saturating_sub(1));
        self.lighting[i]
    }
}

#[cfg(test)]
mod tests;
