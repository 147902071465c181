//! The store's schema and its migrations: `PRAGMA user_version` is the number of migrations
//! applied; each runs in its own transaction with the `user_version` bump, so a crash leaves
//! the file at the old or the new schema. `PRAGMA application_id` marks the file as ours.

use rusqlite::{Connection, TransactionBehavior};

/// `'NGMS'`: a navgate map store.
pub const APPLICATION_ID: i32 = 0x4e47_4d53;

/// Migration `k` takes the schema from version `k` to `k + 1`.
pub const MIGRATIONS: &[&str] = &[
    // 1: routes, their versions (the encoded map file as the blob, its SHA-256 and summary),
    //    and the head pointers (the newest `seq` of a route is its head; a rollback appends one).
    "CREATE TABLE routes (
         route_id TEXT PRIMARY KEY,
         name TEXT NOT NULL UNIQUE,
         created_unix_ms INTEGER NOT NULL
     ) STRICT;
     CREATE TABLE versions (
         version_id TEXT PRIMARY KEY,
         route_id TEXT NOT NULL REFERENCES routes(route_id) ON DELETE CASCADE,
         format_version INTEGER NOT NULL,
         created_unix_ms INTEGER NOT NULL,
         saved_unix_ms INTEGER NOT NULL,
         parents TEXT NOT NULL,
         sha256 TEXT NOT NULL,
         bytes INTEGER NOT NULL,
         summary TEXT NOT NULL,
         blob BLOB NOT NULL
     ) STRICT;
     CREATE INDEX versions_route ON versions(route_id);
     CREATE TABLE heads (
         seq INTEGER PRIMARY KEY AUTOINCREMENT,
         route_id TEXT NOT NULL REFERENCES routes(route_id) ON DELETE CASCADE,
         version_id TEXT NOT NULL REFERENCES versions(version_id) ON DELETE CASCADE,
         set_unix_ms INTEGER NOT NULL,
         reason TEXT NOT NULL CHECK (reason IN ('save', 'import', 'rollback'))
     ) STRICT;
     CREATE INDEX heads_route ON heads(route_id, seq);",
];

/// The schema this code writes.
pub const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// Why a file is not a store this code can use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SchemaProblem {
    /// Another program's SQLite database.
    Foreign(String),
    /// A newer navgate's store.
    Newer {
        found: i64,
    },
    Sqlite(String),
}

impl From<rusqlite::Error> for SchemaProblem {
    fn from(e: rusqlite::Error) -> Self {
        SchemaProblem::Sqlite(e.to_string())
    }
}

/// Brings the file to [`SCHEMA_VERSION`] (a new file from 0), refusing a foreign or newer one.
/// The version is read inside each migration's write transaction, so two processes opening a
/// new store at once apply each migration once.
pub fn migrate(conn: &mut Connection) -> Result<(), SchemaProblem> {
    loop {
        let tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let version: i64 = tx.pragma_query_value(None, "user_version", |r| r.get(0))?;
        let app: i32 = tx.pragma_query_value(None, "application_id", |r| r.get(0))?;
        let tables: i64 = tx.query_row(
            "SELECT count(*) FROM sqlite_schema WHERE type = 'table'",
            [],
            |r| r.get(0),
        )?;
        if app != APPLICATION_ID && (app != 0 || version != 0 || tables != 0) {
            return Err(SchemaProblem::Foreign(format!(
                "application_id {app:#x}, user_version {version}, {tables} tables"
            )));
        }
        if version > SCHEMA_VERSION {
            return Err(SchemaProblem::Newer { found: version });
        }
        let Some(sql) = MIGRATIONS.get(version.max(0) as usize) else {
            return Ok(());
        };
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "application_id", APPLICATION_ID)?;
        tx.pragma_update(None, "user_version", version + 1)?;
        tx.commit()?;
    }
}
