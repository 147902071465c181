//! The route map store: one SQLite file (rusqlite, SQLite bundled), the crate's one place that
//! reads and writes maps.
//!
//! - WAL journal, `synchronous = FULL`: a save is one `BEGIN IMMEDIATE` transaction (route row,
//!   version row with the encoded file as its blob, head pointer, pruning) that a SIGKILL or a
//!   power cut leaves wholly done or wholly undone; readers never block the writer.
//! - A version's blob is the map file exactly as [`super::codec`] wrote it (export writes it
//!   back byte for byte); its SHA-256 is the content hash, checked again on every load.
//! - Heads: every save, import and rollback appends a head pointer; a route's head is its
//!   newest. A rollback re-points to an older version's row, the same blob.
//! - Pruning: after a save only the `keep_versions` versions most recently head are kept; the
//!   head never goes.
//! - `PRAGMA max_page_count` (tests) and a full disk fail a save with [`StoreError::Full`],
//!   the transaction rolled back and the previous head intact.
//! - Schema: [`schema`] (`user_version` migrations).

mod read;
mod save;
pub mod schema;

pub use read::{RouteInfo, VersionInfo};

use super::codec::{self, CodecError, Encoded};
use super::format::RouteMap;
use rusqlite::{Connection, ErrorCode, TransactionBehavior};
use save::set_head;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Versions kept per route unless configured (`[maps] keep_versions`).
pub const DEFAULT_KEEP_VERSIONS: usize = 5;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StoreError {
    #[error("cannot open the map store {path}: {message}")]
    Open { path: PathBuf, message: String },
    #[error("{path} is not a navgate map store ({message})")]
    NotAStore { path: PathBuf, message: String },
    #[error("the map store {path} has schema version {found}, newer than this navgate's {known}")]
    NewerSchema {
        path: PathBuf,
        found: i64,
        known: i64,
    },
    #[error("the disk holding the map store {path} is full: the save was rolled back, the previous version is intact")]
    Full { path: PathBuf },
    #[error("map store {path}: {message}")]
    Sqlite { path: PathBuf, message: String },
    #[error("no route named {name:?} in the store")]
    NoRoute { name: String },
    #[error("route {name:?} has no version {spec:?}")]
    NoVersion { name: String, spec: String },
    #[error("route {name:?}: version {spec:?} is ambiguous: {candidates}")]
    AmbiguousVersion {
        name: String,
        spec: String,
        candidates: String,
    },
    #[error("route {name:?}: {message}")]
    RouteConflict { name: String, message: String },
    #[error("version {version} is already in the store with other content")]
    VersionConflict { version: String },
    #[error("route {name:?} has no older version to roll back to")]
    NothingToRollBack { name: String },
    #[error("route {name:?} version {version}: the stored map is corrupt: {problem}")]
    Corrupt {
        name: String,
        version: String,
        problem: CodecError,
    },
    #[error(transparent)]
    Codec(#[from] CodecError),
}

/// How a store is opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StoreOptions {
    /// Versions kept per route, at least 1.
    pub keep_versions: usize,
    /// `PRAGMA max_page_count`: caps the file (4 KiB pages) as a full disk would.
    pub max_page_count: Option<u32>,
}

impl Default for StoreOptions {
    fn default() -> Self {
        Self {
            keep_versions: DEFAULT_KEEP_VERSIONS,
            max_page_count: None,
        }
    }
}

/// Why a head pointer was set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadReason {
    Save,
    Import,
    Rollback,
}

impl HeadReason {
    fn as_str(self) -> &'static str {
        match self {
            HeadReason::Save => "save",
            HeadReason::Import => "import",
            HeadReason::Rollback => "rollback",
        }
    }
}

/// What a save or an import did.
#[derive(Debug, Clone, PartialEq)]
pub struct SaveOutcome {
    pub version: VersionInfo,
    /// The same version (same hash) was already stored: nothing changed.
    pub already_present: bool,
    /// Versions pruned to keep `keep_versions`.
    pub pruned: Vec<String>,
}

/// What a rollback did.
#[derive(Debug, Clone, PartialEq)]
pub struct RollbackOutcome {
    pub previous_head: String,
    pub head: VersionInfo,
}

/// An open store.
pub struct Store {
    conn: Connection,
    path: PathBuf,
    keep_versions: usize,
}

/// Unix milliseconds now.
pub fn now_unix_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

impl Store {
    /// Opens (creating the file and its folder on first use) and migrates the store at `path`.
    pub fn open(path: &Path, options: StoreOptions) -> Result<Store, StoreError> {
        let open_err = |message: String| StoreError::Open {
            path: path.to_path_buf(),
            message,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| open_err(format!("cannot create {}: {e}", dir.display())))?;
        }
        let mut conn = Connection::open(path).map_err(|e| open_err(e.to_string()))?;
        let setup = |conn: &Connection| -> rusqlite::Result<String> {
            conn.busy_timeout(Duration::from_secs(10))?;
            let mode: String =
                conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get(0))?;
            conn.pragma_update(None, "synchronous", "FULL")?;
            conn.pragma_update(None, "foreign_keys", "ON")?;
            if let Some(n) = options.max_page_count {
                conn.pragma_update(None, "max_page_count", n)?;
            }
            Ok(mode)
        };
        let mode = setup(&conn).map_err(|e| sqlite_at(path, e))?;
        if !mode.eq_ignore_ascii_case("wal") {
            return Err(open_err(format!("journal mode is {mode}, WAL is needed")));
        }
        schema::migrate(&mut conn).map_err(|p| match p {
            schema::SchemaProblem::Foreign(message) => StoreError::NotAStore {
                path: path.to_path_buf(),
                message,
            },
            schema::SchemaProblem::Newer { found } => StoreError::NewerSchema {
                path: path.to_path_buf(),
                found,
                known: schema::SCHEMA_VERSION,
            },
            schema::SchemaProblem::Sqlite(message) => open_err(message),
        })?;
        Ok(Store {
            conn,
            path: path.to_path_buf(),
            keep_versions: options.keep_versions.max(1),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Encodes and saves `map` as its route's new head.
    pub fn save(&mut self, map: &RouteMap) -> Result<SaveOutcome, StoreError> {
        let encoded = codec::encode(map)?;
        self.put(map, &encoded, HeadReason::Save)
    }

    /// Saves a drive's checkpoint `map` as the new head, deleting its previous checkpoint
    /// `replaces` (same route) in the same transaction: a long drive saved every few km
    /// keeps one version of it, and its parent among the kept ones.
    pub fn save_checkpoint(
        &mut self,
        map: &RouteMap,
        replaces: Option<&crate::maps::format::VersionId>,
    ) -> Result<SaveOutcome, StoreError> {
        let encoded = codec::encode(map)?;
        self.put_replacing(map, &encoded, HeadReason::Save, replaces)
    }

    /// Saves `map` whose file `encoded` already is (`encoded` must be [`codec::encode`]`(map)`).
    pub(crate) fn save_encoded(
        &mut self,
        map: &RouteMap,
        encoded: &Encoded,
    ) -> Result<SaveOutcome, StoreError> {
        debug_assert_eq!(codec::encode(map).ok().as_ref(), Some(encoded));
        self.put(map, encoded, HeadReason::Save)
    }

    /// Imports a map file: checked as [`codec::decode`] does (magic, version, hash, every count
    /// and reference) before anything is written; refused, the store is untouched.
    pub fn import(&mut self, bytes: &[u8]) -> Result<SaveOutcome, StoreError> {
        let (map, sha256) = codec::decode(bytes)?;
        let encoded = Encoded {
            bytes: bytes.to_vec(),
            sha256,
        };
        self.put(&map, &encoded, HeadReason::Import)
    }

    /// Makes `version` (default: the version that was head before the current one) the
    /// route's head again: a new head pointer to its unchanged row.
    pub fn rollback(
        &mut self,
        name: &str,
        version: Option<&str>,
    ) -> Result<RollbackOutcome, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| sqlite_at(&self.path, e))?;
        let at = |e| sqlite_at(&self.path, e);
        let route_id =
            read::route_id(&tx, name)
                .map_err(at)?
                .ok_or_else(|| StoreError::NoRoute {
                    name: name.to_string(),
                })?;
        let recent = read::versions_by_recency(&tx, &route_id).map_err(at)?;
        let head = recent.first().cloned().ok_or_else(|| StoreError::NoRoute {
            name: name.to_string(),
        })?;
        let target = match version {
            Some(spec) => read::resolve(&recent, name, spec)?,
            None => recent
                .get(1)
                .cloned()
                .ok_or_else(|| StoreError::NothingToRollBack {
                    name: name.to_string(),
                })?,
        };
        if target != head {
            set_head(&tx, &route_id, &target, HeadReason::Rollback, now_unix_ms()).map_err(at)?;
        }
        let info = read::version_info(&tx, &target).map_err(at)?;
        tx.commit().map_err(at)?;
        Ok(RollbackOutcome {
            previous_head: head,
            head: info,
        })
    }

    /// Deletes a route with all its versions; the number of versions deleted.
    pub fn delete(&mut self, name: &str) -> Result<usize, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| sqlite_at(&self.path, e))?;
        let at = |e| sqlite_at(&self.path, e);
        let route_id =
            read::route_id(&tx, name)
                .map_err(at)?
                .ok_or_else(|| StoreError::NoRoute {
                    name: name.to_string(),
                })?;
        let n: i64 = tx
            .query_row(
                "SELECT count(*) FROM versions WHERE route_id = ?1",
                [&route_id],
                |r| r.get(0),
            )
            .map_err(at)?;
        tx.execute("DELETE FROM routes WHERE route_id = ?1", [&route_id])
            .map_err(at)?;
        tx.commit().map_err(at)?;
        Ok(n as usize)
    }
}

/// A SQLite error as ours: a full disk (or page cap) is [`StoreError::Full`], a file that is
/// not a database [`StoreError::NotAStore`].
fn sqlite_at(path: &Path, e: rusqlite::Error) -> StoreError {
    let path = path.to_path_buf();
    match e.sqlite_error_code() {
        Some(ErrorCode::DiskFull) => StoreError::Full { path },
        Some(ErrorCode::NotADatabase) => StoreError::NotAStore {
            path,
            message: e.to_string(),
        },
        _ => StoreError::Sqlite {
            path,
            message: e.to_string(),
        },
    }
}

#[cfg(test)]
mod tests;
