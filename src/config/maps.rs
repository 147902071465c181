//! `[maps]`: the route map store (docs/route-maps.md) — where it is, how many versions of a
//! route it keeps, which route is driven when none is named.

use super::ConfigError;
use crate::maps::validate::check_route_name;
use serde::{Deserialize, Serialize};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// The installed service's state folder (systemd `StateDirectory=navgate`).
pub const SERVICE_STATE_DIR: &str = "/var/lib/navgate";
/// The store's file name in a state folder.
pub const STORE_FILE: &str = "maps.sqlite";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapsConfig {
    /// The SQLite file; empty: [`MapsConfig::store_path`]'s default.
    pub store: String,
    /// Versions kept per route (1-100); the head is never pruned.
    pub keep_versions: u32,
    /// The route driven when none is named on the command line; empty: none.
    pub active: String,
    /// A SIFT fingerprint every this many metres while a route is learnt or driven (5-200).
    pub sift_every_m: f64,
    /// Length of a section along the route, metres (20-1000).
    pub section_length_m: f64,
    /// A stored fingerprint keeps at most this many keypoints, the strongest (0: all; else
    /// 16-1000).
    pub keypoints_per_fingerprint: u32,
    /// Save a learnt map every this many km as well as at the end (0.5-100).
    pub save_every_km: f64,
}

/// What the default store path depends on.
pub struct StoreEnv<'a> {
    /// `$STATE_DIRECTORY` (systemd sets it for a unit with `StateDirectory=`; `:`-separated).
    pub state_directory: Option<OsString>,
    pub xdg_state_home: Option<OsString>,
    pub home: Option<OsString>,
    /// Whether this process may create files in a folder.
    pub writable: &'a dyn Fn(&Path) -> bool,
}

impl StoreEnv<'_> {
    /// This process's environment; writability by `access(W_OK)`.
    pub fn current() -> StoreEnv<'static> {
        StoreEnv {
            state_directory: std::env::var_os("STATE_DIRECTORY"),
            xdg_state_home: std::env::var_os("XDG_STATE_HOME"),
            home: std::env::var_os("HOME"),
            writable: &|p: &Path| nix::unistd::access(p, nix::unistd::AccessFlags::W_OK).is_ok(),
        }
    }
}

impl MapsConfig {
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=100).contains(&self.keep_versions) {
            return Err(ConfigError::Invalid {
                key: "maps.keep_versions".into(),
                value: self.keep_versions.to_string(),
                allowed: "1 to 100".into(),
            });
        }
        for (key, value, lo, hi) in [
            ("maps.sift_every_m", self.sift_every_m, 5.0, 200.0),
            ("maps.section_length_m", self.section_length_m, 20.0, 1000.0),
            ("maps.save_every_km", self.save_every_km, 0.5, 100.0),
        ] {
            if !(lo..=hi).contains(&value) {
                return Err(ConfigError::Invalid {
                    key: key.into(),
                    value: value.to_string(),
                    allowed: format!("{lo} to {hi}"),
                });
            }
        }
        if self.keypoints_per_fingerprint != 0
            && !(16..=1000).contains(&self.keypoints_per_fingerprint)
        {
            return Err(ConfigError::Invalid {
                key: "maps.keypoints_per_fingerprint".into(),
                value: self.keypoints_per_fingerprint.to_string(),
                allowed: "0 (all) or 16 to 1000".into(),
            });
        }
        if !self.active.is_empty() {
            check_route_name(&self.active).map_err(|e| ConfigError::Invalid {
                key: "maps.active".into(),
                value: format!("{:?}", self.active),
                allowed: format!("empty (no active route) or a route name ({e})"),
            })?;
        }
        Ok(())
    }

    /// The store's path: `store` when set; else, in order, `$STATE_DIRECTORY/maps.sqlite` (the
    /// service under systemd), `/var/lib/navgate/maps.sqlite` when this process may write
    /// there (root, or the folder made writable for it), `$XDG_STATE_HOME/navgate/maps.sqlite`,
    /// `$HOME/.local/state/navgate/maps.sqlite` (an ordinary user's run).
    pub fn store_path(&self, env: &StoreEnv<'_>) -> Result<PathBuf, ConfigError> {
        if !self.store.is_empty() {
            return Ok(PathBuf::from(&self.store));
        }
        let non_empty = |v: &Option<OsString>| v.clone().filter(|s| !s.is_empty());
        if let Some(dirs) = non_empty(&env.state_directory) {
            let first = dirs
                .to_string_lossy()
                .split(':')
                .next()
                .unwrap_or("")
                .to_string();
            if !first.is_empty() {
                return Ok(Path::new(&first).join(STORE_FILE));
            }
        }
        let service = Path::new(SERVICE_STATE_DIR);
        let creatable = !service.exists() && service.parent().is_some_and(|p| (env.writable)(p));
        if (service.is_dir() && (env.writable)(service)) || creatable {
            return Ok(service.join(STORE_FILE));
        }
        if let Some(x) = non_empty(&env.xdg_state_home) {
            return Ok(PathBuf::from(x).join("navgate").join(STORE_FILE));
        }
        if let Some(h) = non_empty(&env.home) {
            return Ok(PathBuf::from(h)
                .join(".local/state/navgate")
                .join(STORE_FILE));
        }
        Err(ConfigError::Invalid {
            key: "maps.store".into(),
            value: "\"\"".into(),
            allowed: "a path (no default here: no $STATE_DIRECTORY, /var/lib/navgate not \
                      writable, no $XDG_STATE_HOME or $HOME)"
                .into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(store: &str) -> MapsConfig {
        MapsConfig {
            store: store.into(),
            keep_versions: 5,
            active: String::new(),
            sift_every_m: 20.0,
            section_length_m: 100.0,
            keypoints_per_fingerprint: 0,
            save_every_km: 2.0,
        }
    }

    #[test]
    fn store_path_order() {
        let never = |_: &Path| false;
        let env = |sd: Option<&str>, xdg: Option<&str>, home: Option<&str>| StoreEnv {
            state_directory: sd.map(OsString::from),
            xdg_state_home: xdg.map(OsString::from),
            home: home.map(OsString::from),
            writable: &never,
        };
        let all = env(Some("/var/lib/navgate:/x"), Some("/s"), Some("/h"));
        assert_eq!(
            cfg("/m.db").store_path(&all).ok(),
            Some(PathBuf::from("/m.db"))
        );
        let p = cfg("").store_path(&all).ok();
        assert_eq!(p, Some(PathBuf::from("/var/lib/navgate/maps.sqlite")));
        let p = cfg("").store_path(&env(None, Some("/s"), Some("/h"))).ok();
        assert_eq!(p, Some(PathBuf::from("/s/navgate/maps.sqlite")));
        let p = cfg("").store_path(&env(None, None, Some("/h"))).ok();
        assert_eq!(
            p,
            Some(PathBuf::from("/h/.local/state/navgate/maps.sqlite"))
        );
        let e = cfg("")
            .store_path(&env(None, None, None))
            .expect_err("no default");
        assert!(e.to_string().contains("maps.store"), "{e}");
        let always = |_: &Path| true;
        let root = StoreEnv {
            writable: &always,
            ..env(None, Some("/s"), Some("/h"))
        };
        let p = cfg("").store_path(&root).ok();
        assert_eq!(p, Some(PathBuf::from("/var/lib/navgate/maps.sqlite")));
    }
}
