//! The store's reads: routes, versions by recency, a version's row, its blob and map.

use super::{sqlite_at, Store, StoreError};
use crate::maps::codec::{self, hex};
use crate::maps::format::RouteMap;
use rusqlite::{Connection, OptionalExtension};
use serde::Serialize;

/// A version's row without its blob.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VersionInfo {
    pub version_id: String,
    pub route_id: String,
    pub format_version: u16,
    pub created_unix_ms: i64,
    pub saved_unix_ms: i64,
    pub parents: Vec<String>,
    /// SHA-256 of the payload (the content hash) as recorded at save.
    pub sha256: String,
    pub bytes: u64,
    /// [`crate::maps::format::MapSummary`] as saved.
    pub summary: serde_json::Value,
}

/// A route and its head.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouteInfo {
    pub name: String,
    pub route_id: String,
    pub head: VersionInfo,
    /// Version ids, most recently head first (the head first).
    pub versions: Vec<String>,
    pub total_bytes: u64,
}

pub(super) fn route_id(conn: &Connection, name: &str) -> rusqlite::Result<Option<String>> {
    conn.query_row("SELECT route_id FROM routes WHERE name = ?1", [name], |r| {
        r.get(0)
    })
    .optional()
}

/// The route's version ids, most recently head first.
pub(super) fn versions_by_recency(
    conn: &Connection,
    route_id: &str,
) -> rusqlite::Result<Vec<String>> {
    let mut st = conn.prepare_cached(
        "SELECT v.version_id FROM versions v
         JOIN (SELECT version_id, max(seq) AS last FROM heads WHERE route_id = ?1
               GROUP BY version_id) h ON h.version_id = v.version_id
         WHERE v.route_id = ?1 ORDER BY h.last DESC",
    )?;
    let rows = st.query_map([route_id], |r| r.get(0))?;
    rows.collect()
}

pub(super) fn version_info(conn: &Connection, version_id: &str) -> rusqlite::Result<VersionInfo> {
    conn.query_row(
        "SELECT version_id, route_id, format_version, created_unix_ms, saved_unix_ms, parents,
                sha256, bytes, summary FROM versions WHERE version_id = ?1",
        [version_id],
        |r| {
            let parents: String = r.get(5)?;
            let summary: String = r.get(8)?;
            Ok(VersionInfo {
                version_id: r.get(0)?,
                route_id: r.get(1)?,
                format_version: r.get(2)?,
                created_unix_ms: r.get(3)?,
                saved_unix_ms: r.get(4)?,
                parents: parents
                    .split(',')
                    .filter(|p| !p.is_empty())
                    .map(str::to_string)
                    .collect(),
                sha256: r.get(6)?,
                bytes: r.get::<_, i64>(7)?.max(0) as u64,
                summary: serde_json::from_str(&summary).unwrap_or(serde_json::Value::Null),
            })
        },
    )
}

/// The version of `versions` that `spec` names: its full id or a unique prefix of it.
pub(super) fn resolve(versions: &[String], name: &str, spec: &str) -> Result<String, StoreError> {
    let spec_l = spec.to_ascii_lowercase();
    let hits: Vec<&String> = versions.iter().filter(|v| v.starts_with(&spec_l)).collect();
    match hits.as_slice() {
        [one] if !spec.is_empty() => Ok((*one).clone()),
        [] | [_] => Err(StoreError::NoVersion {
            name: name.to_string(),
            spec: spec.to_string(),
        }),
        many => Err(StoreError::AmbiguousVersion {
            name: name.to_string(),
            spec: spec.to_string(),
            candidates: many
                .iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

impl Store {
    fn route(&self, name: &str) -> Result<(String, Vec<String>), StoreError> {
        let at = |e| sqlite_at(&self.path, e);
        let id = route_id(&self.conn, name)
            .map_err(at)?
            .ok_or_else(|| StoreError::NoRoute {
                name: name.to_string(),
            })?;
        let versions = versions_by_recency(&self.conn, &id).map_err(at)?;
        Ok((id, versions))
    }

    /// Every route with its head, by name.
    pub fn list(&self) -> Result<Vec<RouteInfo>, StoreError> {
        let names: Vec<String> = {
            let mut st = self
                .conn
                .prepare("SELECT name FROM routes ORDER BY name")
                .map_err(|e| sqlite_at(&self.path, e))?;
            let rows = st
                .query_map([], |r| r.get(0))
                .map_err(|e| sqlite_at(&self.path, e))?;
            rows.collect::<rusqlite::Result<_>>()
                .map_err(|e| sqlite_at(&self.path, e))?
        };
        names.iter().map(|n| self.show(n)).collect()
    }

    /// A route, its head and its versions.
    pub fn show(&self, name: &str) -> Result<RouteInfo, StoreError> {
        let (id, versions) = self.route(name)?;
        let at = |e| sqlite_at(&self.path, e);
        let head = versions.first().ok_or_else(|| StoreError::NoRoute {
            name: name.to_string(),
        })?;
        let head = version_info(&self.conn, head).map_err(at)?;
        let total: i64 = self
            .conn
            .query_row(
                "SELECT coalesce(sum(bytes), 0) FROM versions WHERE route_id = ?1",
                [&id],
                |r| r.get(0),
            )
            .map_err(at)?;
        Ok(RouteInfo {
            name: name.to_string(),
            route_id: id,
            head,
            versions,
            total_bytes: total.max(0) as u64,
        })
    }

    /// Every version's row of a route, most recently head first.
    pub fn versions(&self, name: &str) -> Result<Vec<VersionInfo>, StoreError> {
        let (_, versions) = self.route(name)?;
        versions
            .iter()
            .map(|v| version_info(&self.conn, v).map_err(|e| sqlite_at(&self.path, e)))
            .collect()
    }

    /// The stored file of a version (default: the head), its hash checked against the row's.
    pub fn blob(
        &self,
        name: &str,
        version: Option<&str>,
    ) -> Result<(Vec<u8>, VersionInfo), StoreError> {
        let (_, versions) = self.route(name)?;
        let id = match version {
            Some(spec) => resolve(&versions, name, spec)?,
            None => versions
                .first()
                .cloned()
                .ok_or_else(|| StoreError::NoRoute {
                    name: name.to_string(),
                })?,
        };
        let at = |e| sqlite_at(&self.path, e);
        let info = version_info(&self.conn, &id).map_err(at)?;
        let blob: Vec<u8> = self
            .conn
            .query_row(
                "SELECT blob FROM versions WHERE version_id = ?1",
                [&id],
                |r| r.get(0),
            )
            .map_err(at)?;
        let corrupt = |problem| StoreError::Corrupt {
            name: name.to_string(),
            version: id.clone(),
            problem,
        };
        let header = codec::read_header(&blob).map_err(corrupt)?;
        if hex(&header.sha256) != info.sha256 {
            return Err(corrupt(codec::CodecError::Hash {
                expected: info.sha256.clone(),
                got: hex(&header.sha256),
            }));
        }
        Ok((blob, info))
    }

    /// The map of a version (default: the head), decoded and validated.
    pub fn load(
        &self,
        name: &str,
        version: Option<&str>,
    ) -> Result<(RouteMap, VersionInfo), StoreError> {
        let (blob, info) = self.blob(name, version)?;
        let (map, _) = codec::decode(&blob).map_err(|problem| StoreError::Corrupt {
            name: name.to_string(),
            version: info.version_id.clone(),
            problem,
        })?;
        Ok((map, info))
    }
}
