//! A drive's stored route map: the one it drives ([`crate::slam::estimator`]'s map
//! constraints) and learns (a new route, or a refreshed version of a stored one,
//! [`crate::maps::refresh`]), for `navgate replay` and the daemon.
//!
//! - A named route drives the head version of NAME (the config's `maps.active` when none is
//!   named); learning a route not yet stored needs the receiver (the map is georeferenced by
//!   the fused fixes).
//! - While a route is driven or learnt, the high level takes a SIFT fingerprint every
//!   `maps.sift_every_m` besides the turns'.
//! - The daemon saves a learnt map every `maps.save_every_km` as well as at the end: the map
//!   is made on the graph worker (which owns the graph) from a copy of the frame side, and
//!   saved by the `navgate-maps` thread ([`MapSaver`]), never on the frame loop.

use crate::config::{Config, StoreEnv};
use crate::geo::{LocalTangentPlane, Wgs84};
use crate::maps::convert::{Georef, MapMeta};
use crate::maps::format::{Origin, RouteId, RouteMap, VersionId};
use crate::maps::refresh::{refresh, DriveMatch, RefreshReport};
use crate::maps::store::{now_unix_ms, Store, StoreOptions, VersionInfo};
use crate::slam::estimator::RouteConfig;
use crate::slam::highlevel::topo::{SiftOutcome, Topo};
use crate::slam::highlevel::HighLevel;
use crate::slam::relocal::RelocConfig;
use crate::slam::{Estimator, EstimatorConfig};
use anyhow::{bail, Context};
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// A drive's route: its store, the stored map if any, and whether it learns.
pub struct RouteSession {
    pub name: String,
    pub learn: bool,
    store: Store,
    pub stored: Option<(Arc<RouteMap>, VersionInfo)>,
    section_length_m: f64,
    max_keypoints: usize,
    sift_every_m: f64,
    pub save_every_km: f64,
}

/// What a save stored.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Learnt {
    pub version: String,
    pub parents: Vec<String>,
    pub bytes: u64,
    pub already_present: bool,
    pub pruned: Vec<String>,
    pub summary: crate::maps::format::MapSummary,
    pub refresh: Option<RefreshReport>,
    /// Making the map (on the graph's side) and saving it (encode + one transaction), ms.
    pub make_ms: f64,
    pub save_ms: f64,
}

/// What a learnt map is made of besides the live state: the route's ids and the stored
/// version it refreshes.
#[derive(Debug, Clone)]
pub struct LearnPlan {
    pub name: String,
    pub route_id: RouteId,
    pub old: Option<Arc<RouteMap>>,
    pub section_length_m: f64,
    pub max_keypoints: usize,
}

/// The live world frame on the globe, once the fixes or a relocalisation placed it.
pub fn georef_of(estimator: &Estimator) -> Option<Georef> {
    let o = estimator.origin()?.origin();
    Some(Georef {
        origin: Origin {
            lat_deg: o.lat_deg,
            lon_deg: o.lon_deg,
            h_m: o.h_m,
        },
        enu_from_world: estimator.fusion()?.enu_from_world()?,
    })
}

/// Which live fingerprints the stored map matched, from the graph's outcomes.
pub fn drive_matches<'a>(sift: impl IntoIterator<Item = &'a SiftOutcome>) -> Vec<DriveMatch> {
    sift.into_iter()
        .filter(|o| o.map_query.is_some())
        .map(|o| DriveMatch {
            live_node: o.node.0,
            stored: o.map_matches.first().map(|m| (m.node, m.experience)),
        })
        .collect()
}

/// The map a drive learnt: its own (georeferenced by `georef`), merged into the stored
/// version when there is one ([`refresh`]).
pub fn learn_map(
    plan: &LearnPlan,
    front: &HighLevel,
    topo: &Topo,
    georef: Option<Georef>,
    matches: &[DriveMatch],
) -> anyhow::Result<(RouteMap, Option<RefreshReport>)> {
    if georef.is_none() {
        bail!("the drive was never placed on the globe (no fix fused, no relocalisation): nothing to learn");
    }
    let now = now_unix_ms();
    let meta = MapMeta {
        name: plan.name.clone(),
        route_id: plan.route_id,
        version_id: VersionId::generate(),
        parents: plan.old.iter().map(|m| m.version_id).collect(),
        created_unix_ms: now,
        georef,
        section_length_m: plan.section_length_m,
        max_keypoints: plan.max_keypoints,
    };
    let drive = RouteMap::from_highlevel(front, topo, meta)?;
    let Some(old) = &plan.old else {
        return Ok((drive, None));
    };
    let (map, report) = refresh(old, &drive, matches, now)?;
    Ok((map, Some(report)))
}

impl RouteSession {
    /// The session asked for: the route named (else the config's `maps.active`; none when
    /// neither), learnt or driven, in `store` (else the config's `maps.store`).
    pub fn open(
        route: Option<&str>,
        learn: bool,
        store: Option<&std::path::Path>,
        cfg: &Config,
    ) -> anyhow::Result<Option<Self>> {
        let name = match (route, cfg.maps.active.as_str()) {
            (Some(n), _) => n.to_string(),
            (None, "") => return Ok(None),
            (None, active) => active.to_string(),
        };
        crate::maps::validate::check_route_name(&name)
            .map_err(|e| anyhow::anyhow!("--route {name:?}: {e}"))?;
        let path = match store {
            Some(p) => p.to_path_buf(),
            None => cfg.maps.store_path(&StoreEnv::current())?,
        };
        let options = StoreOptions {
            keep_versions: cfg.maps.keep_versions as usize,
            ..StoreOptions::default()
        };
        let store = Store::open(&path, options)?;
        let stored = match store.load(&name, None) {
            Ok((m, v)) => Some((Arc::new(m), v)),
            Err(crate::maps::store::StoreError::NoRoute { .. }) if learn => None,
            Err(crate::maps::store::StoreError::NoRoute { .. }) => bail!(
                "no route {name:?} in {}: learn it first with --route {name} --learn",
                path.display()
            ),
            Err(e) => return Err(e.into()),
        };
        if let Some((map, _)) = &stored {
            if map.origin.is_none() {
                bail!("route {name:?} has no georeference (it was made without fixes): learn it again with the receiver");
            }
        }
        Ok(Some(Self {
            name,
            learn,
            store,
            stored,
            section_length_m: cfg.maps.section_length_m,
            max_keypoints: cfg.maps.keypoints_per_fingerprint as usize,
            sift_every_m: cfg.maps.sift_every_m,
            save_every_km: cfg.maps.save_every_km,
        }))
    }

    /// The estimator's config for a route drive: a SIFT fingerprint every `sift_every_m`.
    pub fn configure(&self, est: &mut EstimatorConfig) {
        let every = est.fingerprints.sift_every_m;
        if every <= 0.0 || every > self.sift_every_m {
            est.fingerprints.sift_every_m = self.sift_every_m;
        }
    }

    /// Checks what learning needs before the drive starts.
    pub fn check_learn(&self, receiver: bool) -> anyhow::Result<()> {
        if self.learn && self.stored.is_none() && !receiver {
            bail!(
                "learning the new route {:?} needs the receiver (the map is georeferenced by the fused fixes)",
                self.name
            );
        }
        Ok(())
    }

    /// Puts the stored map to use: the estimator's origin and constraints, the graph's
    /// localiser.
    pub fn attach(&self, estimator: &mut Estimator, topo: Option<&mut Topo>) -> anyhow::Result<()> {
        let Some((map, _)) = &self.stored else {
            return Ok(());
        };
        let Some(topo) = topo else {
            bail!("a route map needs the high level");
        };
        let o = map.origin.context("a stored route without georeference")?;
        let origin = LocalTangentPlane::new(Wgs84::new(o.lat_deg, o.lon_deg, o.h_m))
            .map_err(|e| anyhow::anyhow!("route {:?}: its origin: {e}", self.name))?;
        let localiser = map.localiser(RelocConfig::default());
        let places = localiser.print_places();
        estimator.use_route_map(origin, RouteConfig::default(), places)?;
        topo.set_localiser(localiser);
        Ok(())
    }

    pub fn plan(&self) -> LearnPlan {
        LearnPlan {
            name: self.name.clone(),
            route_id: self
                .stored
                .as_ref()
                .map_or_else(RouteId::generate, |(m, _)| m.route_id),
            old: self.stored.as_ref().map(|(m, _)| m.clone()),
            section_length_m: self.section_length_m,
            max_keypoints: self.max_keypoints,
        }
    }

    /// Learns and saves at the end of a replay (one transaction).
    pub fn learn_and_save(
        &mut self,
        estimator: &Estimator,
        topo: &Topo,
        sift: &[SiftOutcome],
    ) -> anyhow::Result<Learnt> {
        let front = estimator
            .high_level()
            .context("learning a route needs the high level")?;
        let started = Instant::now();
        let (map, refresh) = learn_map(
            &self.plan(),
            front,
            topo,
            georef_of(estimator),
            &drive_matches(sift),
        )?;
        let make_ms = started.elapsed().as_secs_f64() * 1e3;
        save(&mut self.store, &map, refresh, None, make_ms)
    }

    /// The saver thread for the daemon's saves; the session's store moves to it.
    pub fn into_saver(self) -> anyhow::Result<MapSaver> {
        MapSaver::spawn(self.store)
    }
}

fn save(
    store: &mut Store,
    map: &RouteMap,
    refresh: Option<RefreshReport>,
    replaces: Option<&VersionId>,
    make_ms: f64,
) -> anyhow::Result<Learnt> {
    let started = Instant::now();
    let outcome = store.save_checkpoint(map, replaces)?;
    Ok(Learnt {
        version: outcome.version.version_id.clone(),
        parents: outcome.version.parents.clone(),
        bytes: outcome.version.bytes,
        already_present: outcome.already_present,
        pruned: outcome.pruned,
        summary: map.summary(),
        refresh,
        make_ms,
        save_ms: started.elapsed().as_secs_f64() * 1e3,
    })
}

/// A learnt map to save, and how long it took to make.
pub struct SaveJob {
    pub map: RouteMap,
    pub refresh: Option<RefreshReport>,
    pub make_ms: f64,
}

/// The `navgate-maps` thread: saves the drive's maps as they come, each replacing the
/// drive's previous checkpoint ([`Store::save_checkpoint`]), so a drive leaves one version.
pub struct MapSaver {
    tx: Option<SyncSender<SaveJob>>,
    handle: Option<std::thread::JoinHandle<()>>,
    pub saved: Arc<Mutex<Vec<Result<Learnt, String>>>>,
}

impl MapSaver {
    fn spawn(mut store: Store) -> anyhow::Result<Self> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<SaveJob>(1);
        let saved: Arc<Mutex<Vec<Result<Learnt, String>>>> = Arc::default();
        let out = saved.clone();
        let handle = std::thread::Builder::new()
            .name("navgate-maps".into())
            .spawn(move || {
                let mut last: Option<VersionId> = None;
                for job in rx {
                    let r = save(&mut store, &job.map, job.refresh, last.as_ref(), job.make_ms);
                    match &r {
                        Ok(l) => {
                            last = Some(job.map.version_id);
                            tracing::info!(route = %job.map.name, version = %l.version, bytes = l.bytes, make_ms = l.make_ms, save_ms = l.save_ms, "route map saved");
                        }
                        Err(e) => tracing::warn!(route = %job.map.name, "route map not saved: {e:#}"),
                    }
                    if let Ok(mut v) = out.lock() {
                        v.push(r.map_err(|e| format!("{e:#}")));
                    }
                }
            })?;
        Ok(Self {
            tx: Some(tx),
            handle: Some(handle),
            saved,
        })
    }

    /// A map to save; `false` (not queued) while the previous one is still being saved.
    pub fn offer(&self, job: SaveJob) -> bool {
        self.tx.as_ref().is_some_and(|tx| tx.try_send(job).is_ok())
    }

    /// A sender for the graph worker's side.
    pub fn sender(&self) -> Option<SyncSender<SaveJob>> {
        self.tx.clone()
    }

    /// Saves `job` (waiting for the one before), then stops the thread; every save's result.
    pub fn finish(mut self, job: Option<SaveJob>) -> Vec<Result<Learnt, String>> {
        if let (Some(tx), Some(job)) = (self.tx.take(), job) {
            let _ = tx.send(job);
        }
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        self.saved.lock().map(|v| v.clone()).unwrap_or_default()
    }
}
