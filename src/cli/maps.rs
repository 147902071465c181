//! `navgate maps list | show NAME | export NAME FILE | import FILE | delete NAME |
//! rollback NAME [VERSION]`: the route map store (docs/route-maps.md). Each prints a summary,
//! then one JSON object on the last line; errors exit 1 with the message on stderr.
//!
//! The store: `--store PATH`, else `[maps] store` of `--config FILE` / `NAVGATE_MAPS_STORE`,
//! else the default of [`crate::config::MapsConfig::store_path`].
//!
//! Hidden, for the tests and the size measurement: `maps synth --km K [--seed S] [--name N]
//! (--out FILE | --save-loop COUNT)` makes a synthetic map ([`crate::maps::synthetic`]) and
//! writes its file, or saves COUNT new versions of it in a row, printing `saving SHA256`
//! before and `saved SHA256` after each save (the crash test kills it between).

use crate::config::{Config, StoreEnv};
use crate::maps::codec::encode;
use crate::maps::store::{now_unix_ms, Store, StoreOptions};
use crate::maps::synthetic::{route_map, SynthParams};
use crate::maps::VersionId;
use anyhow::{bail, Context};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct StoreArgs {
    /// The store's SQLite file (created on first use); overrides `[maps] store`.
    #[arg(long, value_name = "PATH")]
    pub store: Option<PathBuf>,
    /// Config file (its `[maps]`), layered over the built-in default, under NAVGATE_* env.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
pub enum MapsCommand {
    /// The stored routes with their heads; last line JSON.
    List(StoreArgs),
    /// A route: its head, its versions, whether the head's file is intact; last line JSON.
    Show {
        name: String,
        #[command(flatten)]
        store: StoreArgs,
    },
    /// Writes a version's map file (default: the head) byte for byte; last line JSON.
    Export {
        name: String,
        file: PathBuf,
        /// A version id or a unique prefix of it.
        #[arg(long, value_name = "VERSION")]
        version: Option<String>,
        #[command(flatten)]
        store: StoreArgs,
    },
    /// Adds a map file as its route's new head, after checking its magic, format version,
    /// hash, counts and references (a refused file leaves the store as it was); last line JSON.
    Import {
        file: PathBuf,
        #[command(flatten)]
        store: StoreArgs,
    },
    /// Deletes a route with all its versions; last line JSON.
    Delete {
        name: String,
        /// Delete it even when it is `[maps] active`.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        store: StoreArgs,
    },
    /// Makes VERSION (default: the version that was head before the current one) the route's
    /// head again, bit for bit; last line JSON.
    Rollback {
        name: String,
        /// A version id or a unique prefix of it.
        version: Option<String>,
        #[command(flatten)]
        store: StoreArgs,
    },
    /// A synthetic map: writes its file or saves versions of it in a loop (tests).
    #[command(hide = true)]
    Synth {
        #[arg(long, default_value_t = 1.0)]
        km: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "synthetic")]
        name: String,
        /// Keypoints per SIFT fingerprint (default: `SynthParams`').
        #[arg(long)]
        keypoints: Option<usize>,
        /// Landmarks per sub-map.
        #[arg(long)]
        landmarks: Option<usize>,
        /// A turn (and a fingerprint) every this many metres.
        #[arg(long, value_name = "M")]
        turn_every: Option<f64>,
        #[arg(long, value_name = "FILE", conflicts_with = "save_loop")]
        out: Option<PathBuf>,
        #[arg(long, value_name = "COUNT")]
        save_loop: Option<u64>,
        #[command(flatten)]
        store: StoreArgs,
    },
}

/// The config's `[maps]` with `--store` applied, and the store's path.
fn resolve(args: &StoreArgs) -> anyhow::Result<(Config, PathBuf)> {
    let overrides: Vec<(&str, String)> = args
        .store
        .iter()
        .map(|p| ("maps.store", p.display().to_string()))
        .collect();
    let cfg = Config::load(args.config.as_deref(), std::env::vars(), &overrides)
        .context("configuration")?;
    let path = cfg.maps.store_path(&StoreEnv::current())?;
    Ok((cfg, path))
}

fn open(args: &StoreArgs) -> anyhow::Result<(Config, Store)> {
    let (cfg, path) = resolve(args)?;
    let options = StoreOptions {
        keep_versions: cfg.maps.keep_versions as usize,
        ..StoreOptions::default()
    };
    Ok((cfg, Store::open(&path, options)?))
}

fn print(lines: &[String], last: serde_json::Value) -> anyhow::Result<ExitCode> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for l in lines {
        writeln!(out, "{l}")?;
    }
    writeln!(out, "{last}")?;
    Ok(ExitCode::SUCCESS)
}

/// Writes `bytes` to `file` through a sibling temporary and a rename: never a partial file.
fn write_file(file: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let mut tmp = file.as_os_str().to_owned();
    tmp.push(".part");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, file).with_context(|| format!("cannot write {}", file.display()))
}

pub(super) fn maps(command: MapsCommand) -> anyhow::Result<ExitCode> {
    match command {
        MapsCommand::List(args) => {
            let (cfg, store) = open(&args)?;
            let routes = store.list()?;
            let lines = routes
                .iter()
                .map(|r| {
                    format!(
                        "{}: {} version(s), head {} ({} bytes, {:.0} m){}",
                        r.name,
                        r.versions.len(),
                        r.head.version_id,
                        r.head.bytes,
                        r.head.summary["length_m"].as_f64().unwrap_or(0.0),
                        if r.name == cfg.maps.active {
                            ", active"
                        } else {
                            ""
                        }
                    )
                })
                .collect::<Vec<_>>();
            let json_routes: Vec<_> = routes
                .iter()
                .map(|r| {
                    json!({
                        "name": r.name, "route_id": r.route_id, "head": r.head.version_id,
                        "versions": r.versions.len(), "bytes": r.head.bytes,
                        "total_bytes": r.total_bytes, "sha256": r.head.sha256,
                        "saved_unix_ms": r.head.saved_unix_ms, "summary": r.head.summary,
                        "active": r.name == cfg.maps.active,
                    })
                })
                .collect();
            let store_path = store.path().display().to_string();
            print(&lines, json!({"store": store_path, "routes": json_routes}))
        }
        MapsCommand::Show { name, store: args } => {
            let (cfg, store) = open(&args)?;
            let route = store.show(&name)?;
            let versions = store.versions(&name)?;
            let problem = store.load(&name, None).err().map(|e| e.to_string());
            let mut lines = vec![format!(
                "{name} (route {}): head {}, {} version(s), {} bytes in all",
                route.route_id,
                route.head.version_id,
                versions.len(),
                route.total_bytes
            )];
            lines.extend(versions.iter().map(|v| {
                format!(
                    "  {} saved {} sha256 {} {} bytes",
                    v.version_id, v.saved_unix_ms, v.sha256, v.bytes
                )
            }));
            if let Some(p) = &problem {
                lines.push(format!("head is not intact: {p}"));
            }
            print(
                &lines,
                json!({
                    "store": store.path().display().to_string(), "name": name,
                    "route_id": route.route_id, "active": name == cfg.maps.active,
                    "head": route.head, "versions": versions,
                    "intact": problem.is_none(), "problem": problem,
                }),
            )
        }
        MapsCommand::Export {
            name,
            file,
            version,
            store: args,
        } => {
            let (_, store) = open(&args)?;
            let (blob, info) = store.blob(&name, version.as_deref())?;
            write_file(&file, &blob)?;
            print(
                &[format!(
                    "{name} version {} → {} ({} bytes)",
                    info.version_id,
                    file.display(),
                    blob.len()
                )],
                json!({
                    "store": store.path().display().to_string(), "name": name,
                    "version": info.version_id, "file": file.display().to_string(),
                    "bytes": blob.len(), "sha256": info.sha256,
                }),
            )
        }
        MapsCommand::Import { file, store: args } => {
            let bytes =
                std::fs::read(&file).with_context(|| format!("cannot read {}", file.display()))?;
            let (_, mut store) = open(&args)?;
            let outcome = store
                .import(&bytes)
                .with_context(|| format!("{}: not imported", file.display()))?;
            let v = &outcome.version;
            let name = store
                .list()?
                .into_iter()
                .find(|r| r.route_id == v.route_id)
                .map(|r| r.name)
                .unwrap_or_default();
            let what = if outcome.already_present {
                "already stored"
            } else {
                "imported"
            };
            print(
                &[format!(
                    "{}: {name} version {} {what}",
                    file.display(),
                    v.version_id
                )],
                json!({
                    "store": store.path().display().to_string(), "name": name,
                    "route_id": v.route_id, "version": v.version_id, "sha256": v.sha256,
                    "bytes": v.bytes, "already_present": outcome.already_present,
                    "pruned": outcome.pruned,
                }),
            )
        }
        MapsCommand::Delete {
            name,
            force,
            store: args,
        } => {
            let (cfg, mut store) = open(&args)?;
            if name == cfg.maps.active && !force {
                bail!(
                    "route {name:?} is the active route ([maps] active); --force deletes it anyway"
                );
            }
            let n = store.delete(&name)?;
            print(
                &[format!("{name}: deleted with {n} version(s)")],
                json!({"store": store.path().display().to_string(), "deleted": name, "versions": n}),
            )
        }
        MapsCommand::Rollback {
            name,
            version,
            store: args,
        } => {
            let (_, mut store) = open(&args)?;
            let r = store.rollback(&name, version.as_deref())?;
            print(
                &[format!(
                    "{name}: head {} (was {})",
                    r.head.version_id, r.previous_head
                )],
                json!({
                    "store": store.path().display().to_string(), "name": name,
                    "head": r.head.version_id, "previous_head": r.previous_head,
                    "sha256": r.head.sha256,
                }),
            )
        }
        MapsCommand::Synth {
            km,
            seed,
            name,
            keypoints,
            landmarks,
            turn_every,
            out,
            save_loop,
            store,
        } => {
            let d = SynthParams::default();
            let params = SynthParams {
                name,
                length_m: km * 1000.0,
                seed,
                keypoints: keypoints.unwrap_or(d.keypoints),
                landmarks_per_submap: landmarks.unwrap_or(d.landmarks_per_submap),
                turn_every_m: turn_every.unwrap_or(d.turn_every_m),
                ..d
            };
            synth(&params, out, save_loop, &store)
        }
    }
}

fn synth(
    params: &SynthParams,
    out: Option<PathBuf>,
    save_loop: Option<u64>,
    args: &StoreArgs,
) -> anyhow::Result<ExitCode> {
    let km = params.length_m / 1000.0;
    if !(km.is_finite() && km > 0.0 && params.turn_every_m > 0.0) {
        bail!("maps synth: --km and --turn-every must be > 0");
    }
    let mut map = route_map(params);
    if let Some(file) = out {
        let encoded = encode(&map)?;
        write_file(&file, &encoded.bytes)?;
        let bytes = encoded.bytes.len();
        return print(
            &[format!("{}: {km} km, {bytes} bytes", file.display())],
            json!({
                "file": file.display().to_string(), "bytes": bytes, "km": km,
                "kb_per_km": bytes as f64 / 1024.0 / km.max(1e-9),
                "sha256": encoded.sha256_hex(), "summary": map.summary(),
            }),
        );
    }
    let Some(count) = save_loop else {
        bail!("maps synth needs --out FILE or --save-loop COUNT");
    };
    let (_, mut store) = open(args)?;
    let stdout = std::io::stdout();
    let mut head = String::new();
    for _ in 0..count {
        map.parents = store
            .show(&map.name)
            .ok()
            .and_then(|r| r.head.version_id.parse::<VersionId>().ok())
            .into_iter()
            .collect();
        map.version_id = VersionId::generate();
        map.created_unix_ms = now_unix_ms();
        let encoded = encode(&map)?;
        head = encoded.sha256_hex();
        writeln!(stdout.lock(), "saving {head}")?;
        store.save_encoded(&map, &encoded)?;
        writeln!(stdout.lock(), "saved {head}")?;
    }
    print(
        &[],
        json!({"store": store.path().display().to_string(), "saved": count, "head": head}),
    )
}
