//! Configuration: the commented `config/navgate.toml` embedded as the default, then a file, then
//! `NAVGATE_<SECTION>_<KEY>` environment variables, then CLI flags. Unknown keys are rejected and
//! every error names the key, the value and what is allowed. Each subsystem takes only its own
//! section.

use crate::gateway::GatewayConfig;
use crate::nmea::{EmitConfig, NmeaVersion, SentenceSet, Talker};
use crate::slam::EstimatorConfig;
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

/// `base` with the keys of `keys` (the config's `[section]`) applied, each replacing the
/// value of the same key; an unknown key or a value of the wrong type names `section.key`.
fn with_keys<T>(base: &T, keys: &toml::Table, section: &str) -> Result<T, ConfigError>
where
    T: Serialize + serde::de::DeserializeOwned,
{
    let field = |key: String, message: String| ConfigError::Field {
        origin: String::new(),
        key: format!("{section}.{key}"),
        message,
    };
    let mut table = toml::Table::try_from(base).map_err(|e| field(String::new(), e.to_string()))?;
    for (key, value) in keys {
        if !table.contains_key(key) {
            let known: Vec<&str> = table.keys().map(String::as_str).collect();
            return Err(field(
                key.clone(),
                format!("unknown key; known: {}", known.join(", ")),
            ));
        }
        table.insert(key.clone(), value.clone());
    }
    serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| field(e.path().to_string(), e.into_inner().to_string()))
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

const SECTIONS: [&str; 6] = ["gps", "camera", "output", "log", "slam", "fusion"];

/// Deep-merges `over` into `base` (tables merge key by key; other values replace).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn parse_table(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    text.parse::<toml::Table>()
        .map_err(|e| ConfigError::Syntax {
            path: origin.to_string(),
            message: e.to_string(),
        })
}

/// A value given as text (env var, CLI): TOML if it parses as a value, else a string; a
/// comma-separated list where the default is an array.
fn value_from_text(text: &str, default: Option<&toml::Value>) -> toml::Value {
    if let Ok(t) = format!("v = {text}").parse::<toml::Table>() {
        if let Some(v) = t.get("v") {
            return v.clone();
        }
    }
    if matches!(default, Some(toml::Value::Array(_))) {
        let items = text
            .split(',')
            .map(|s| toml::Value::String(s.trim().to_string()))
            .collect();
        return toml::Value::Array(items);
    }
    toml::Value::String(text.to_string())
}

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
        Ok(())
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

fn set(table: &mut toml::Table, section: &str, key: &str, text: &str) {
    let sec = table
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(sec) = sec {
        let v = value_from_text(text, sec.get(key));
        sec.insert(key.to_string(), v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> impl Iterator<Item = (String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect::<Vec<_>>()
            .into_iter()
    }

    #[test]
    fn embedded_default_is_valid() {
        let c = Config::default_config().expect("default");
        assert_eq!(c.output.rate_hz, 1);
        assert_eq!(c.camera.source, CameraSource::None);
        assert!(c.gateway().emit.sentences.gga);
    }

    #[test]
    fn layers_apply_in_order() {
        let dir = std::env::temp_dir().join(format!("navgate-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let file = dir.join("a.toml");
        std::fs::write(&file, "[output]\nrate_hz = 5\ntalker = \"GN\"\n").expect("write");
        let c = Config::load(
            Some(&file),
            env(&[
                ("NAVGATE_OUTPUT_RATE_HZ", "10"),
                ("NAVGATE_OUTPUT_SENTENCES", "GGA,RMC"),
                ("PATH", "/bin"),
            ]),
            &[("gps.path", "/dev/pts/7".to_string())],
        )
        .expect("load");
        assert_eq!(c.output.rate_hz, 10);
        assert_eq!(c.output.talker, Talker::GN);
        assert_eq!(
            c.output.sentences,
            vec![SentenceName::GGA, SentenceName::RMC]
        );
        assert_eq!(c.gps.path, PathBuf::from("/dev/pts/7"));
    }

    #[test]
    fn errors_name_key_value_and_allowed() {
        let e =
            Config::load(None, env(&[("NAVGATE_OUTPUT_RATE_HZ", "3")]), &[]).expect_err("bad rate");
        assert_eq!(e.to_string(), "`output.rate_hz` = 3: allowed: 1, 2, 5, 10");
        let e =
            Config::load(None, env(&[("NAVGATE_OUTPUT_RAT_HZ", "3")]), &[]).expect_err("unknown");
        let m = e.to_string();
        assert!(
            m.contains("output") && m.contains("rat_hz") && m.contains("rate_hz"),
            "{m}"
        );
        let e =
            Config::load(None, env(&[("NAVGATE_OUTPUT_TALKER", "GX")]), &[]).expect_err("talker");
        let m = e.to_string();
        assert!(
            m.contains("output.talker") && m.contains("GX") && m.contains("GP"),
            "{m}"
        );
        let e = Config::load(None, env(&[("NAVGATE_CAMERA_SOURCE", "webcam")]), &[])
            .expect_err("camera");
        assert!(
            e.to_string().contains("camera.source") && e.to_string().contains("none"),
            "{e}"
        );
        let e = Config::load(None, env(&[("NAVGATE_GPS_BAUD", "1200")]), &[]).expect_err("baud");
        assert_eq!(
            e.to_string(),
            "`gps.baud` = 1200: allowed: 4800, 9600, 19200, 38400, 57600, 115200"
        );
        let e = Config::load(None, env(&[("NAVGATE_FOO_BAR", "1")]), &[]).expect_err("section");
        assert!(e.to_string().contains("NAVGATE_FOO_BAR"), "{e}");
    }

    #[test]
    fn syntax_error_names_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("navgate-cfg-syntax-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let file = dir.join("bad.toml");
        std::fs::write(&file, "[output]\nrate_hz = = 5\n").expect("write");
        let e = Config::load(Some(&file), std::iter::empty(), &[]).expect_err("syntax");
        let m = e.to_string();
        assert!(m.contains("bad.toml") && m.contains("line 2"), "{m}");
    }
}
