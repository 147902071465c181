use super::*;
use crate::maps::codec::encode;
use crate::maps::format::{RouteId, VersionId};
use crate::maps::synthetic::{route_map, SynthParams};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navgate-maps-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn map(name: &str, km: f64, seed: u64) -> RouteMap {
    route_map(&SynthParams {
        name: name.into(),
        length_m: km * 1000.0,
        seed,
        ..SynthParams::default()
    })
}

/// The next version of `m`: new id, `m` its parent, one section seen again.
fn next(m: &RouteMap, k: u8) -> RouteMap {
    let mut n = m.clone();
    n.parents = vec![m.version_id];
    n.version_id = VersionId::from_parts(1_760_000_000_000 + u64::from(k), [k; 10]);
    n.sections[0].drives_seen += 1;
    n
}

/// Every row of every table, and the pragmas that matter: what "left as it was" compares.
fn dump(store: &Store) -> String {
    let c = &store.conn;
    let mut out = String::new();
    for (table, cols) in [
        ("routes", "route_id, name, created_unix_ms"),
        (
            "versions",
            "version_id, route_id, sha256, bytes, saved_unix_ms, hex(blob)",
        ),
        ("heads", "seq, route_id, version_id, set_unix_ms, reason"),
    ] {
        let mut st = c
            .prepare(&format!("SELECT {cols} FROM {table} ORDER BY 1"))
            .expect("prepare");
        let n = st.column_count();
        let rows = st
            .query_map([], |r| {
                (0..n)
                    .map(|k| {
                        r.get::<_, rusqlite::types::Value>(k)
                            .map(|v| format!("{v:?}"))
                    })
                    .collect::<rusqlite::Result<Vec<_>>>()
            })
            .expect("query");
        for row in rows {
            out.push_str(&format!("{table}: {}\n", row.expect("row").join(" | ")));
        }
    }
    let v: i64 = c
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .expect("pragma");
    out.push_str(&format!("user_version {v}\n"));
    out
}

#[test]
fn a_new_store_is_created_in_wal_mode_at_the_current_schema() {
    let d = dir("new");
    let path = d.join("deep/er/maps.sqlite");
    let store = Store::open(&path, StoreOptions::default()).expect("opens");
    assert!(path.exists());
    let c = &store.conn;
    let mode: String = c
        .pragma_query_value(None, "journal_mode", |r| r.get(0))
        .expect("mode");
    assert_eq!(mode, "wal");
    let v: i64 = c
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .expect("v");
    assert_eq!(v, schema::SCHEMA_VERSION);
    drop(store);
    // Opening again applies nothing and keeps the content.
    let store = Store::open(&path, StoreOptions::default()).expect("reopens");
    assert!(store.list().expect("list").is_empty());
}

#[test]
fn save_list_show_load_and_delete() {
    let d = dir("crud");
    let mut store = Store::open(&d.join("m.sqlite"), StoreOptions::default()).expect("opens");
    let a = map("bus-12", 0.3, 1);
    let b = map("loop.b", 0.2, 2);
    let out = store.save(&a).expect("saves");
    assert!(!out.already_present && out.pruned.is_empty());
    assert_eq!(
        out.version.sha256,
        encode(&a).expect("encodes").sha256_hex()
    );
    store.save(&b).expect("saves");
    let names: Vec<String> = store
        .list()
        .expect("list")
        .into_iter()
        .map(|r| r.name)
        .collect();
    assert_eq!(names, vec!["bus-12", "loop.b"]);
    let (back, info) = store.load("bus-12", None).expect("loads");
    assert_eq!(back, a);
    assert_eq!(info.summary["nodes"], 31);
    // The same version again changes nothing; other content under its id is refused.
    let before = dump(&store);
    assert!(store.save(&a).expect("idempotent").already_present);
    assert_eq!(dump(&store), before);
    let mut changed = a.clone();
    changed.sections[0].drives_seen = 9;
    assert!(matches!(
        store.save(&changed),
        Err(StoreError::VersionConflict { .. })
    ));
    assert_eq!(store.delete("bus-12").expect("deletes"), 1);
    assert!(matches!(
        store.show("bus-12"),
        Err(StoreError::NoRoute { .. })
    ));
    assert!(matches!(
        store.delete("bus-12"),
        Err(StoreError::NoRoute { .. })
    ));
    assert_eq!(store.list().expect("list").len(), 1);
}

#[test]
fn names_and_route_ids_stay_paired() {
    let d = dir("pair");
    let mut store = Store::open(&d.join("m.sqlite"), StoreOptions::default()).expect("opens");
    let a = map("r1", 0.1, 1);
    store.save(&a).expect("saves");
    let other_route = map("r1", 0.1, 7);
    let e = store
        .save(&other_route)
        .expect_err("another route of that name");
    assert!(matches!(e, StoreError::RouteConflict { .. }), "{e}");
    let mut renamed = next(&a, 1);
    renamed.name = "r2".into();
    let e = store.save(&renamed).expect_err("a route under two names");
    assert!(e.to_string().contains("stored as \"r1\""), "{e}");
}

#[test]
fn the_last_versions_are_kept_and_the_head_never_goes() {
    let d = dir("keep");
    let options = StoreOptions {
        keep_versions: 3,
        ..StoreOptions::default()
    };
    let mut store = Store::open(&d.join("m.sqlite"), options).expect("opens");
    let mut versions = vec![map("r", 0.2, 1)];
    for k in 1..5 {
        let n = next(&versions[k - 1], k as u8);
        versions.push(n);
    }
    let mut pruned = Vec::new();
    for v in &versions {
        pruned.extend(store.save(v).expect("saves").pruned);
    }
    let ids = |vs: &[RouteMap]| {
        vs.iter()
            .map(|v| v.version_id.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(pruned, ids(&versions[..2]));
    let kept = store.show("r").expect("show").versions;
    assert_eq!(
        kept,
        ids(&[
            versions[4].clone(),
            versions[3].clone(),
            versions[2].clone()
        ])
    );
    // Roll back to the oldest kept, then save twice: the rolled-back head stays, the
    // versions head least recently go.
    let oldest = versions[2].version_id.to_string();
    store.rollback("r", Some(&oldest)).expect("rolls back");
    let a = next(&versions[2], 10);
    let b = next(&a, 11);
    let p1 = store.save(&a).expect("saves").pruned;
    let p2 = store.save(&b).expect("saves").pruned;
    assert_eq!(p1, ids(&versions[3..4]));
    assert_eq!(p2, ids(&versions[4..5]));
    assert_eq!(
        store.show("r").expect("show").versions,
        ids(&[b, a, versions[2].clone()])
    );
}

#[test]
fn rollback_restores_the_older_version_bit_for_bit() {
    let d = dir("rollback");
    let mut store = Store::open(&d.join("m.sqlite"), StoreOptions::default()).expect("opens");
    let v1 = map("r", 0.5, 1);
    let file1 = encode(&v1).expect("encodes");
    store.save(&v1).expect("saves");
    let v2 = next(&v1, 1);
    store.save(&v2).expect("saves");
    let v3 = next(&v2, 2);
    store.save(&v3).expect("saves");
    // Default: the version head before the current one.
    let r = store.rollback("r", None).expect("rolls back");
    assert_eq!(r.previous_head, v3.version_id.to_string());
    assert_eq!(r.head.version_id, v2.version_id.to_string());
    // To v1 by a prefix of its id that only it has.
    let id1 = v1.version_id.to_string();
    let r = store.rollback("r", Some(&id1[..24])).expect("rolls back");
    assert_eq!(r.head.sha256, file1.sha256_hex());
    let (blob, info) = store.blob("r", None).expect("head");
    assert_eq!(blob, file1.bytes, "the head is v1's file, byte for byte");
    assert_eq!(info.version_id, id1);
    assert_eq!(store.load("r", None).expect("loads").0, v1);
    // Unknown, ambiguous, nothing older.
    assert!(matches!(
        store.rollback("r", Some("ffff")),
        Err(StoreError::NoVersion { .. })
    ));
    assert!(matches!(
        store.rollback("r", Some("0")),
        Err(StoreError::AmbiguousVersion { .. })
    ));
    let mut alone = map("alone", 0.1, 3);
    alone.route_id = RouteId::from_parts(5, [5; 10]);
    store.save(&alone).expect("saves");
    let e = store.rollback("alone", None).expect_err("one version");
    assert!(matches!(e, StoreError::NothingToRollBack { .. }), "{e}");
}

#[test]
fn a_refused_import_leaves_the_store_as_it_was() {
    let d = dir("import");
    let mut store = Store::open(&d.join("m.sqlite"), StoreOptions::default()).expect("opens");
    let v1 = map("r", 0.3, 1);
    store.save(&v1).expect("saves");
    let good = encode(&next(&v1, 1)).expect("encodes").bytes;
    let before = dump(&store);
    let mut corrupted = good.clone();
    corrupted[good.len() / 2] ^= 1;
    let mut bad_version = good.clone();
    bad_version[8] = 9;
    for (what, bytes) in [
        ("truncated", good[..good.len() - 10].to_vec()),
        ("content hash", corrupted),
        ("version", bad_version),
        (
            "not a navgate route map",
            b"PK\x03\x04 a zip file, say, long enough to have a header".to_vec(),
        ),
    ] {
        let e = store.import(&bytes).expect_err(what);
        assert!(e.to_string().contains(what), "{what}: {e}");
        assert_eq!(dump(&store), before, "{what}: the store changed");
    }
    let out = store.import(&good).expect("imports");
    assert_eq!(store.blob("r", None).expect("head").0, good);
    assert_eq!(out.version.version_id, next(&v1, 1).version_id.to_string());
}

#[test]
fn a_full_disk_fails_the_save_and_keeps_the_previous_version() {
    let d = dir("full");
    let path = d.join("m.sqlite");
    let v1 = map("r", 0.2, 1);
    let file1 = encode(&v1).expect("encodes");
    {
        let mut store = Store::open(&path, StoreOptions::default()).expect("opens");
        store.save(&v1).expect("saves");
    }
    let pages: i64 = {
        let store = Store::open(&path, StoreOptions::default()).expect("opens");
        store
            .conn
            .pragma_query_value(None, "page_count", |r| r.get(0))
            .expect("pages")
    };
    // Room for a few pages more: a 2 km map (~600 KB, 150 pages) does not fit.
    let options = StoreOptions {
        max_page_count: Some(pages as u32 + 8),
        ..StoreOptions::default()
    };
    let mut store = Store::open(&path, options).expect("opens");
    let before = dump(&store);
    let mut big = map("r", 2.0, 2);
    big.route_id = v1.route_id;
    big.parents = vec![v1.version_id];
    let e = store.save(&big).expect_err("full");
    assert!(matches!(e, StoreError::Full { .. }), "{e}");
    assert!(
        e.to_string().contains("full") && e.to_string().contains("intact"),
        "{e}"
    );
    assert_eq!(dump(&store), before);
    drop(store);
    let store = Store::open(&path, StoreOptions::default()).expect("reopens");
    let (blob, _) = store.blob("r", None).expect("head");
    assert_eq!(blob, file1.bytes);
}

#[test]
fn foreign_newer_and_non_database_files_are_refused() {
    let d = dir("foreign");
    std::fs::create_dir_all(&d).expect("dir");
    let other = d.join("other.sqlite");
    {
        let c = Connection::open(&other).expect("sqlite");
        c.execute_batch("CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1);")
            .expect("table");
    }
    let e = Store::open(&other, StoreOptions::default())
        .err()
        .expect("foreign");
    assert!(matches!(e, StoreError::NotAStore { .. }), "{e}");
    let newer = d.join("newer.sqlite");
    drop(Store::open(&newer, StoreOptions::default()).expect("opens"));
    {
        let c = Connection::open(&newer).expect("sqlite");
        c.pragma_update(None, "user_version", 99).expect("pragma");
    }
    let e = Store::open(&newer, StoreOptions::default())
        .err()
        .expect("newer");
    assert!(
        matches!(e, StoreError::NewerSchema { found: 99, .. }),
        "{e}"
    );
    let text = d.join("notes.txt");
    std::fs::write(
        &text,
        "this is not a database, it is a text file of some length....",
    )
    .expect("write");
    let e = Store::open(&text, StoreOptions::default())
        .err()
        .expect("not a database");
    assert!(matches!(e, StoreError::NotAStore { .. }), "{e}");
}
