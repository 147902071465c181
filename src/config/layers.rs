//! The layers' table work: merging a file over the default, a value from text (environment,
//! flags), a section's keys over a subsystem's defaults.

use super::ConfigError;
use serde::Serialize;

/// `base` with the keys of `keys` (the config's `[section]`) applied, each replacing the
/// value of the same key; an unknown key or a value of the wrong type names `section.key`.
pub(super) fn with_keys<T>(base: &T, keys: &toml::Table, section: &str) -> Result<T, ConfigError>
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

/// Deep-merges `over` into `base` (tables merge key by key; other values replace).
pub(super) fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

pub(super) fn parse_table(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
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

/// Sets `section.key` from text.
pub(super) fn set(table: &mut toml::Table, section: &str, key: &str, text: &str) {
    let sec = table
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(sec) = sec {
        let v = value_from_text(text, sec.get(key));
        sec.insert(key.to_string(), v);
    }
}
