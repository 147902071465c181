//! A save's transaction: route, version, head pointer, pruning.

use super::now_unix_ms;
use super::{read, sqlite_at, HeadReason, SaveOutcome, Store, StoreError};
use crate::maps::codec::Encoded;
use crate::maps::format::{RouteMap, VersionId};
use rusqlite::{params, Connection, OptionalExtension, TransactionBehavior};

impl Store {
    /// One transaction: the route (created on its first version), the version, its head
    /// pointer, the pruning.
    pub(super) fn put(
        &mut self,
        map: &RouteMap,
        encoded: &Encoded,
        reason: HeadReason,
    ) -> Result<SaveOutcome, StoreError> {
        self.put_replacing(map, encoded, reason, None)
    }

    /// [`Store::put`], and in the same transaction the version `replaces` deleted (a drive's
    /// earlier checkpoint: the drive's versions do not push its parent out of the kept ones).
    pub(super) fn put_replacing(
        &mut self,
        map: &RouteMap,
        encoded: &Encoded,
        reason: HeadReason,
        replaces: Option<&VersionId>,
    ) -> Result<SaveOutcome, StoreError> {
        let route_id = map.route_id.to_string();
        let version_id = map.version_id.to_string();
        let sha = encoded.sha256_hex();
        let now = now_unix_ms();
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| sqlite_at(&self.path, e))?;
        let result = (|| -> Result<SaveOutcome, StoreError> {
            let at = |e| sqlite_at(&self.path, e);
            let by_name: Option<String> = tx
                .query_row(
                    "SELECT route_id FROM routes WHERE name = ?1",
                    [&map.name],
                    |r| r.get(0),
                )
                .optional()
                .map_err(at)?;
            let by_id: Option<String> = tx
                .query_row(
                    "SELECT name FROM routes WHERE route_id = ?1",
                    [&route_id],
                    |r| r.get(0),
                )
                .optional()
                .map_err(at)?;
            let conflict = |message: String| StoreError::RouteConflict {
                name: map.name.clone(),
                message,
            };
            match (&by_name, &by_id) {
                (Some(id), _) if *id != route_id => {
                    return Err(conflict(format!(
                        "the store's route of that name is {id}, this map is route {route_id}"
                    )));
                }
                (None, Some(name)) => {
                    return Err(conflict(format!(
                        "its route {route_id} is stored as {name:?}"
                    )));
                }
                (None, None) => {
                    tx.execute(
                        "INSERT INTO routes (route_id, name, created_unix_ms) VALUES (?1, ?2, ?3)",
                        params![route_id, map.name, map.created_unix_ms],
                    )
                    .map_err(at)?;
                }
                _ => {}
            }
            let existing: Option<String> = tx
                .query_row(
                    "SELECT sha256 FROM versions WHERE version_id = ?1",
                    [&version_id],
                    |r| r.get(0),
                )
                .optional()
                .map_err(at)?;
            if let Some(existing) = existing {
                if existing != sha {
                    return Err(StoreError::VersionConflict {
                        version: version_id.clone(),
                    });
                }
                let version = read::version_info(&tx, &version_id).map_err(at)?;
                return Ok(SaveOutcome {
                    version,
                    already_present: true,
                    pruned: Vec::new(),
                });
            }
            let parents: Vec<String> = map.parents.iter().map(VersionId::to_string).collect();
            let summary = serde_json::to_string(&map.summary()).unwrap_or_default();
            tx.execute(
                "INSERT INTO versions (version_id, route_id, format_version, created_unix_ms,
                     saved_unix_ms, parents, sha256, bytes, summary, blob)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
                params![
                    version_id,
                    route_id,
                    map.format_version,
                    map.created_unix_ms,
                    now,
                    parents.join(","),
                    sha,
                    encoded.bytes.len() as i64,
                    summary,
                    encoded.bytes,
                ],
            )
            .map_err(at)?;
            set_head(&tx, &route_id, &version_id, reason, now).map_err(at)?;
            let mut pruned = Vec::new();
            if let Some(old) = replaces
                .map(VersionId::to_string)
                .filter(|v| *v != version_id)
            {
                let n = tx
                    .execute(
                        "DELETE FROM versions WHERE version_id = ?1 AND route_id = ?2",
                        [&old, &route_id],
                    )
                    .map_err(at)?;
                if n > 0 {
                    pruned.push(old);
                }
            }
            pruned.extend(prune(&tx, &route_id, self.keep_versions).map_err(at)?);
            let version = read::version_info(&tx, &version_id).map_err(at)?;
            Ok(SaveOutcome {
                version,
                already_present: false,
                pruned,
            })
        })();
        match result {
            Ok(outcome) if outcome.already_present => Ok(outcome),
            Ok(outcome) => {
                tx.commit().map_err(|e| sqlite_at(&self.path, e))?;
                Ok(outcome)
            }
            // Dropping the transaction rolls it back.
            Err(e) => Err(e),
        }
    }
}

pub(super) fn set_head(
    conn: &Connection,
    route_id: &str,
    version_id: &str,
    reason: HeadReason,
    now: i64,
) -> rusqlite::Result<()> {
    conn.execute(
        "INSERT INTO heads (route_id, version_id, set_unix_ms, reason) VALUES (?1, ?2, ?3, ?4)",
        params![route_id, version_id, now, reason.as_str()],
    )
    .map(|_| ())
}
/// Deletes the route's versions beyond the `keep` most recently head (the head is the most
/// recent: never deleted); their ids.
fn prune(conn: &Connection, route_id: &str, keep: usize) -> rusqlite::Result<Vec<String>> {
    let recent = read::versions_by_recency(conn, route_id)?;
    let doomed: Vec<String> = recent.into_iter().skip(keep.max(1)).collect();
    for v in &doomed {
        conn.execute("DELETE FROM versions WHERE version_id = ?1", [v])?;
    }
    Ok(doomed)
}
