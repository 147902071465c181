//! `navgate maps` through the real binary on a real SQLite file: save (the hidden `maps synth
//! --save-loop`), list, show, export, import, delete, rollback; a refused import leaves the
//! file's rows as they were; and the crash test: the saving process SIGKILLed at random
//! moments 100 times, after each the store opens and its head is the previous or the new
//! version, never a mix.

use navgate::maps::codec::{hex, sha256, HEADER_LEN};
use navgate::maps::store::{Store, StoreOptions};
use navgate::rng::SplitMix64;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_navgate");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navgate-maps-it-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// `navgate maps ARGS` with the environment's NAVGATE_* removed and `env` added.
fn maps(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.arg("maps").args(args);
    for (k, _) in std::env::vars().filter(|(k, _)| k.starts_with("NAVGATE_")) {
        c.env_remove(k);
    }
    c.envs(env.iter().copied()).output().expect("run navgate")
}

fn last_json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {last:?}"))
}

fn ok(args: &[&str]) -> serde_json::Value {
    let out = maps(args, &[]);
    assert!(out.status.success(), "{args:?}: {out:?}");
    last_json(&out)
}

fn refused(args: &[&str], env: &[(&str, &str)], words: &[&str]) {
    let out = maps(args, env);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    for w in words {
        assert!(
            err.contains(w),
            "{args:?}: stderr {err:?} does not name {w:?}"
        );
    }
}

/// Every row of the store's tables, read with SQLite directly.
fn rows(store: &Path) -> Vec<String> {
    let c = rusqlite::Connection::open(store).expect("sqlite");
    let mut out = Vec::new();
    for sql in [
        "SELECT route_id || name || created_unix_ms FROM routes ORDER BY 1",
        "SELECT version_id || sha256 || bytes || saved_unix_ms || hex(blob) FROM versions ORDER BY 1",
        "SELECT seq || route_id || version_id || set_unix_ms || reason FROM heads ORDER BY seq",
    ] {
        let mut st = c.prepare(sql).expect("prepare");
        let r = st.query_map([], |r| r.get::<_, String>(0)).expect("query");
        out.extend(r.map(|r| r.expect("row")));
    }
    out
}

#[test]
fn every_maps_command_on_a_real_store() {
    let d = dir("cli");
    let store = d.join("maps.sqlite");
    let s = store.to_str().expect("utf-8 path");
    let file_a = d.join("a.ngmap");
    let a = file_a.to_str().expect("utf-8");
    let made = ok(&["synth", "--km", "0.5", "--out", a]);
    let sha_a = made["sha256"].as_str().expect("sha").to_string();
    let bytes_a = std::fs::read(&file_a).expect("file");
    assert_eq!(made["bytes"], bytes_a.len());

    let imported = ok(&["import", a, "--store", s]);
    assert_eq!(imported["name"], "synthetic");
    assert_eq!(imported["sha256"], sha_a.as_str());
    assert_eq!(imported["already_present"], false);
    let version_a = imported["version"].as_str().expect("id").to_string();
    assert_eq!(ok(&["import", a, "--store", s])["already_present"], true);

    let saved = ok(&["synth", "--km", "0.5", "--save-loop", "2", "--store", s]);
    let list = ok(&["list", "--store", s]);
    assert_eq!(list["routes"].as_array().map(Vec::len), Some(1));
    assert_eq!(list["routes"][0]["versions"], 3);
    assert_eq!(list["routes"][0]["sha256"], saved["head"]);
    let show = ok(&["show", "synthetic", "--store", s]);
    assert_eq!(show["intact"], true);
    assert_eq!(show["versions"].as_array().map(Vec::len), Some(3));
    assert_eq!(show["versions"][2]["version_id"], version_a.as_str());
    assert_eq!(show["versions"][1]["parents"][0], version_a.as_str());

    // Rollback: to the previous head, then to a by its id; the export is a's file exactly.
    let back = ok(&["rollback", "synthetic", "--store", s]);
    assert_eq!(back["head"], show["versions"][1]["version_id"]);
    assert_eq!(back["previous_head"], show["versions"][0]["version_id"]);
    let back = ok(&["rollback", "synthetic", &version_a[..20], "--store", s]);
    assert_eq!(back["head"], version_a.as_str());
    assert_eq!(back["sha256"], sha_a.as_str());
    let file_b = d.join("b.ngmap");
    let b = file_b.to_str().expect("utf-8");
    let exported = ok(&["export", "synthetic", b, "--store", s]);
    assert_eq!(exported["sha256"], sha_a.as_str());
    assert_eq!(
        std::fs::read(&file_b).expect("exported"),
        bytes_a,
        "bit for bit"
    );

    // Refused imports leave every row as it was.
    let before = rows(&store);
    let cases: [(&str, Vec<u8>, &[&str]); 3] = [
        (
            "truncated",
            bytes_a[..bytes_a.len() / 3].to_vec(),
            &["truncated"],
        ),
        (
            "corrupted",
            {
                let mut c = bytes_a.clone();
                c[bytes_a.len() - 100] ^= 0x40;
                c
            },
            &["content hash mismatch"],
        ),
        (
            "foreign",
            std::fs::read(BIN).expect("binary")[..4096].to_vec(),
            &["not a navgate route map"],
        ),
    ];
    for (what, bytes, words) in cases {
        let f = d.join(format!("{what}.ngmap"));
        std::fs::write(&f, bytes).expect("write");
        let f = f.to_str().expect("utf-8").to_string();
        let mut w = words.to_vec();
        w.push(&f);
        refused(&["import", &f, "--store", s], &[], &w);
        assert_eq!(rows(&store), before, "{what}: the store changed");
    }

    // The store from the environment; config errors name the key; unknown routes.
    let env = [("NAVGATE_MAPS_STORE", s)];
    let out = maps(&["list"], &env);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(last_json(&out)["store"], s);
    refused(
        &["list"],
        &[("NAVGATE_MAPS_KEEP_VERSIONS", "0")],
        &["maps.keep_versions", "1 to 100"],
    );
    refused(
        &["list", "--store", s],
        &[("NAVGATE_MAPS_ACTIVE", "no spaces")],
        &["maps.active"],
    );
    refused(
        &["show", "nope", "--store", s],
        &[],
        &["no route named \"nope\""],
    );
    refused(
        &["rollback", "synthetic", "zzzz", "--store", s],
        &[],
        &["no version \"zzzz\""],
    );

    // Delete: the active route only with --force.
    let active = [("NAVGATE_MAPS_ACTIVE", "synthetic")];
    refused(
        &["delete", "synthetic", "--store", s],
        &active,
        &["active route", "--force"],
    );
    let out = maps(&["delete", "synthetic", "--force", "--store", s], &active);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(last_json(&out)["versions"], 3);
    assert_eq!(ok(&["list", "--store", s])["routes"], serde_json::json!([]));
}

/// What the saving child said before it was killed.
struct Said {
    /// Hashes whose save returned.
    saved: Vec<String>,
    /// A hash whose save had begun and not returned.
    in_flight: Option<String>,
}

fn said(lines: &[String]) -> Said {
    let mut s = Said {
        saved: Vec::new(),
        in_flight: None,
    };
    for l in lines {
        if let Some(h) = l.strip_prefix("saving ") {
            s.in_flight = Some(h.to_string());
        } else if let Some(h) = l.strip_prefix("saved ") {
            s.saved.push(h.to_string());
            s.in_flight = None;
        }
    }
    s
}

/// The median of the save durations seen, µs.
fn median_us(v: &[f64]) -> Option<f64> {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

#[test]
fn sigkill_while_saving_never_leaves_a_mix() {
    let d = dir("crash");
    let store = d.join("maps.sqlite");
    let s = store.to_str().expect("utf-8").to_string();
    let mut rng = SplitMix64::new(0x5eed, 19);
    let mut head: Option<String> = None;
    let (mut kills_in_save, mut saves) = (0, 0);
    let mut save_us: Vec<f64> = Vec::new();
    let start = Instant::now();
    for round in 0..100 {
        let mut child = Command::new(BIN)
            .args([
                "maps",
                "synth",
                "--km",
                "2",
                "--save-loop",
                "1000",
                "--store",
                &s,
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        let reader = std::thread::spawn(move || {
            let mut lines = Vec::new();
            for l in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(l.clone());
                lines.push((Instant::now(), l));
            }
            lines
        });
        if round % 2 == 0 {
            // Anywhere: start-up, opening (and creating) the store, encoding, saving.
            std::thread::sleep(Duration::from_micros((rng.uniform() * 400_000.0) as u64));
        } else {
            // Inside a save: a random moment of the save as long as the saves seen so far
            // took (median; a 2 km map's commit takes 5-20 ms, less or more under load).
            let begun = rx.iter().find(|l| l.starts_with("saving ")).is_some();
            assert!(begun, "round {round}: the child never began a save");
            let window_us = median_us(&save_us).unwrap_or(10_000.0);
            std::thread::sleep(Duration::from_micros((rng.uniform() * window_us) as u64));
        }
        child.kill().expect("SIGKILL");
        let status = child.wait().expect("wait");
        let timed = reader.join().expect("reader");
        for pair in timed.windows(2) {
            if pair[0].1.starts_with("saving ") && pair[1].1.starts_with("saved ") {
                save_us.push((pair[1].0 - pair[0].0).as_secs_f64() * 1e6);
            }
        }
        let lines: Vec<String> = timed.into_iter().map(|(_, l)| l).collect();
        assert!(
            !status.success(),
            "round {round}: the child ended before the kill"
        );
        let said = said(&lines);
        saves += said.saved.len();
        kills_in_save += usize::from(said.in_flight.is_some());

        let opened = Store::open(&store, StoreOptions::default())
            .unwrap_or_else(|e| panic!("round {round}: the store does not open: {e}"));
        let previous = said.saved.last().cloned().or(head.clone());
        let now = match opened.load("synthetic", None) {
            Ok((map, info)) => {
                let (blob, _) = opened.blob("synthetic", None).expect("blob");
                let got = hex(&navgate::maps::codec::read_header(&blob)
                    .expect("header")
                    .sha256);
                assert_eq!(got, info.sha256, "round {round}: row and blob disagree");
                assert_eq!(
                    hex(&sha256(&blob[HEADER_LEN..])),
                    got,
                    "round {round}: blob not its hash"
                );
                assert_eq!(map.name, "synthetic");
                Some(info.sha256)
            }
            Err(navgate::maps::StoreError::NoRoute { .. }) => None,
            Err(e) => panic!("round {round}: the head does not load: {e}"),
        };
        let allowed = [previous.clone(), said.in_flight.clone()];
        assert!(
            now == previous || (now.is_some() && now == said.in_flight),
            "round {round}: head {now:?}, allowed {allowed:?}"
        );
        // Every kept version is whole too.
        for v in opened.versions("synthetic").unwrap_or_default() {
            opened
                .load("synthetic", Some(&v.version_id))
                .unwrap_or_else(|e| panic!("round {round}: version {} broken: {e}", v.version_id));
        }
        head = now;
    }
    println!(
        "100 kills in {:.1} s: {saves} saves completed, {kills_in_save} kills during a save",
        start.elapsed().as_secs_f64()
    );
    assert!(head.is_some(), "no save ever completed");
    assert!(
        kills_in_save >= 20,
        "only {kills_in_save} kills landed during a save"
    );
    assert!(saves >= 50, "only {saves} saves completed");
}
