//! Configuration: the commented `config/navgate.toml` embedded as the default, then a file, then
//! `NAVGATE_<SECTION>_<KEY>` environment variables, then CLI flags. Unknown keys are rejected and
//! every error names the key, the value and what is allowed. Each subsystem takes only its own
//! section.

use crate::gateway::GatewayConfig;
use crate::nmea::{EmitConfig, NmeaVersion, SentenceSet, Talker};
use crate::slam::EstimatorConfig;
use layers::{merge, parse_table, set, with_keys};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The embedded default (every key commented).
pub const DEFAULT_TOML: &str = include_str!("../config/navgate.toml");

/// Serial speeds accepted for the receiver and the navigator port.
pub const BAUD_RATES: [u32; 6] = [4800, 9600, 19200, 38400, 57600, 115200];
/// Output rates accepted.
pub const RATES_HZ: [u32; 4] = [1, 2, 5, 10];

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("config file {path} is not valid TOML: {message}")]
    Syntax { path: String, message: String },
    #[error("{origin}: `{key}`: {message}")]
    Field {
        origin: String,
        key: String,
        message: String,
    },
    #[error("`{key}` = {value}: allowed: {allowed}")]
    Invalid {
        key: String,
        value: String,
        allowed: String,
    },
    #[error("environment variable {var}: {message}")]
    Env { var: String, message: String },
    #[error("{0}")]
    Estimator(String),
}

impl ConfigError {
    /// A field error of [`Config::estimator`] told where the key came from.
    fn with_origin(self, origin: &str) -> Self {
        match self {
            ConfigError::Field { key, message, .. } => ConfigError::Field {
                origin: origin.to_string(),
                key,
                message,
            },
            ConfigError::Estimator(m) => ConfigError::Estimator(format!("{origin}: {m}")),
            e => e,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub gps: GpsConfig,
    pub camera: CameraConfig,
    pub output: OutputConfig,
    pub log: LogConfig,
    /// The SLAM's low level: any key of [`crate::slam::LowLevelConfig`] (checked by
    /// [`Config::estimator`] at load).
    #[serde(default)]
    pub slam: toml::Table,
    /// The GPS fusion: any key of [`crate::slam::fusion::gps::GpsConfig`].
    #[serde(default)]
    pub fusion: toml::Table,
    /// The route map store.
    pub maps: MapsConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsConfig {
    pub path: PathBuf,
    pub baud: u32,
    /// Accept sentences without `*hh` from any receiver; without it, only from one that has
    /// sent no checksum at all ([`crate::nmea::Framer`]).
    pub allow_missing_checksum: bool,
    pub uere_m: f64,
    pub lost_after_ms: u32,
}

/// Where frames come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraSource {
    /// Pass-through gateway, GPS only.
    None,
    /// A recorded dataset directory, played at its frame times.
    Dataset,
    /// A scenario rendered live by the simulator.
    Sim,
    /// V4L2 cameras: `path` = "LEFT,RIGHT" devices, or one side-by-side device.
    V4l2,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub source: CameraSource,
    pub path: String,
    pub speed: f64,
    pub lost_after_ms: u32,
    pub predict_max_ms: u32,
    pub rig: String,
    pub max_skew_ms: u32,
}

/// Sentence names accepted in `output.sentences`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SentenceName {
    GGA,
    RMC,
    VTG,
    GSA,
    GST,
    GLL,
    ZDA,
    GSV,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    pub path: String,
    pub baud: u32,
    pub rate_hz: u32,
    pub talker: Talker,
    pub nmea_version: NmeaVersion,
    pub sentences: Vec<SentenceName>,
    pub compat_estimated: bool,
    pub fix_timeout_ms: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    pub level: String,
}

const SECTIONS: [&str; 7] = ["gps", "camera", "output", "log", "slam", "fusion", "maps"];

impl Config {
    /// The embedded default alone.
    pub fn default_config() -> Result<Config, ConfigError> {
        Self::load(None, std::iter::empty(), &[])
    }

    /// Layers: default → `file` → `NAVGATE_*` from `env` → `overrides` (`section.key`, text).
    pub fn load(
        file: Option<&Path>,
        env: impl Iterator<Item = (String, String)>,
        overrides: &[(&str, String)],
    ) -> Result<Config, ConfigError> {
        let mut table = parse_table(DEFAULT_TOML, "built-in default")?;
        let mut origin = "built-in default".to_string();
        if let Some(path) = file {
            let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
                path: path.to_path_buf(),
                source,
            })?;
            let display = path.display().to_string();
            merge(&mut table, parse_table(&text, &display)?);
            origin = display;
        }
        for (var, text) in env {
            let Some(rest) = var.strip_prefix("NAVGATE_") else {
                continue;
            };
            let rest = rest.to_ascii_lowercase();
            let Some((section, key)) = SECTIONS.iter().find_map(|s| {
                rest.strip_prefix(&format!("{s}_"))
                    .map(|k| (*s, k.to_string()))
            }) else {
                return Err(ConfigError::Env {
                    var,
                    message: format!(
                        "no such section; allowed: NAVGATE_{{{}}}_<KEY>",
                        SECTIONS.join(",").to_uppercase()
                    ),
                });
            };
            set(&mut table, section, &key, &text);
            origin = format!("{origin} + environment");
        }
        for (dotted, text) in overrides {
            let (section, key) = dotted.split_once('.').unwrap_or(("", dotted));
            set(&mut table, section, key, text);
        }
        if !overrides.is_empty() {
            origin = format!("{origin} + command line");
        }
        let cfg: Config =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let key = e.path().to_string();
                ConfigError::Field {
                    origin: origin.clone(),
                    key,
                    message: e.into_inner().to_string(),
                }
            })?;
        cfg.validate()?;
        cfg.estimator(true, true)
            .map_err(|e| e.with_origin(&origin))?;
        Ok(cfg)
    }

    /// The estimator's configuration: the thesis's defaults for the levels that run
    /// ([`EstimatorConfig::new`]) with `[slam]` applied to the low level and `[fusion]` to the
    /// GPS fusion; an unknown key, a value of the wrong type or outside what is allowed is an
    /// error naming `slam.KEY` or `fusion.KEY`.
    pub fn estimator(
        &self,
        high_level: bool,
        fuse_gps: bool,
    ) -> Result<EstimatorConfig, ConfigError> {
        let mut cfg = EstimatorConfig::new(high_level, fuse_gps);
        cfg.lowlevel = with_keys(&cfg.lowlevel, &self.slam, "slam")?;
        cfg.fusion = with_keys(&cfg.fusion, &self.fusion, "fusion")?;
        cfg.validate()
            .map_err(|e| ConfigError::Estimator(e.to_string()))?;
        Ok(cfg)
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let list = |v: &[u32]| v.iter().map(u32::to_string).collect::<Vec<_>>().join(", ");
        let invalid = |key: &str, value: String, allowed: String| {
            Err(ConfigError::Invalid {
                key: key.to_string(),
                value,
                allowed,
            })
        };
        if !BAUD_RATES.contains(&self.gps.baud) {
            return invalid("gps.baud", self.gps.baud.to_string(), list(&BAUD_RATES));
        }
        if !BAUD_RATES.contains(&self.output.baud) {
            return invalid(
                "output.baud",
                self.output.baud.to_string(),
                list(&BAUD_RATES),
            );
        }
        if !RATES_HZ.contains(&self.output.rate_hz) {
            return invalid(
                "output.rate_hz",
                self.output.rate_hz.to_string(),
                list(&RATES_HZ),
            );
        }
        if !(self.gps.uere_m.is_finite() && self.gps.uere_m > 0.0 && self.gps.uere_m < 1000.0) {
            return invalid(
                "gps.uere_m",
                self.gps.uere_m.to_string(),
                "a number of metres in (0, 1000)".into(),
            );
        }
        if self.output.sentences.is_empty() {
            return invalid(
                "output.sentences",
                "[]".into(),
                "at least one of GGA, RMC, VTG, GSA, GST, GLL, ZDA, GSV".into(),
            );
        }
        if self.gps.path.as_os_str().is_empty() {
            return invalid(
                "gps.path",
                "\"\"".into(),
                "a device, pty, FIFO or file path".into(),
            );
        }
        if self.camera.source != CameraSource::None && self.camera.path.is_empty() {
            return invalid(
                "camera.path",
                "\"\"".into(),
                "a dataset directory (source = \"dataset\") or a scenario name or file (source = \"sim\")".into(),
            );
        }
        if self.camera.source == CameraSource::V4l2 && self.camera.rig.is_empty() {
            return invalid(
                "camera.rig",
                "\"\"".into(),
                "a rig calibration file (TOML, as config/rigs/) for the V4L2 cameras".into(),
            );
        }
        if !(self.camera.speed.is_finite() && self.camera.speed > 0.0 && self.camera.speed <= 100.0)
        {
            return invalid(
                "camera.speed",
                self.camera.speed.to_string(),
                "a factor in (0, 100]".into(),
            );
        }
        for (key, v, lo, hi) in [
            (
                "output.fix_timeout_ms",
                self.output.fix_timeout_ms,
                100,
                60_000,
            ),
            ("camera.max_skew_ms", self.camera.max_skew_ms, 1, 100),
            (
                "camera.lost_after_ms",
                self.camera.lost_after_ms,
                50,
                60_000,
            ),
            ("gps.lost_after_ms", self.gps.lost_after_ms, 50, 60_000),
            (
                "camera.predict_max_ms",
                self.camera.predict_max_ms,
                0,
                60_000,
            ),
        ] {
            if !(lo..=hi).contains(&v) {
                return invalid(key, v.to_string(), format!("{lo} to {hi}"));
            }
        }
        if self.output.path.is_empty() {
            return invalid(
                "output.path",
                "\"\"".into(),
                "a device, pty, FIFO or file path, or \"-\"".into(),
            );
        }
        self.maps.validate()
    }

    /// When a source counts as lost, and how long the filter alone may carry the output.
    pub fn degrade(&self) -> crate::gateway::DegradeConfig {
        crate::gateway::DegradeConfig {
            camera_timeout_ms: i64::from(self.camera.lost_after_ms),
            gps_timeout_ms: i64::from(self.gps.lost_after_ms),
            predict_max_ms: i64::from(self.camera.predict_max_ms),
        }
    }

    /// The output policy's section.
    pub fn gateway(&self) -> GatewayConfig {
        let mut set = SentenceSet::default();
        for s in &self.output.sentences {
            match s {
                SentenceName::GGA => set.gga = true,
                SentenceName::RMC => set.rmc = true,
                SentenceName::VTG => set.vtg = true,
                SentenceName::GSA => set.gsa = true,
                SentenceName::GST => set.gst = true,
                SentenceName::GLL => set.gll = true,
                SentenceName::ZDA => set.zda = true,
                SentenceName::GSV => set.gsv = true,
            }
        }
        GatewayConfig {
            emit: EmitConfig {
                talker: self.output.talker,
                version: self.output.nmea_version,
                sentences: set,
                compat_estimated: self.output.compat_estimated,
            },
            rate_hz: self.output.rate_hz,
            fix_timeout_ms: i64::from(self.output.fix_timeout_ms),
            uere_m: self.gps.uere_m,
            allow_missing_checksum: self.gps.allow_missing_checksum,
        }
    }
}

mod layers;
mod maps;
pub use maps::{MapsConfig, StoreEnv};
#[cfg(test)]
mod tests;
