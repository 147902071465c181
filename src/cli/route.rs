//! `--route NAME [--learn] [--maps-store FILE]` of `navgate run`, `demo` and `replay`: the
//! stored route map a drive uses ([`crate::slam::estimator`]'s map constraints) and learns
//! (a new route, or a refreshed version of a stored one, [`crate::maps::refresh`]).
//!
//! - `--route NAME` drives the head version of NAME (the config's `maps.active` when no
//!   `--route` is given); with `--learn` a route not yet stored is learnt from this drive
//!   (which needs the receiver: the map is georeferenced by the fused fixes).
//! - While a route is driven or learnt, the high level takes a SIFT fingerprint every
//!   `maps.sift_every_m` besides the turns'.

use crate::config::{Config, StoreEnv};
use crate::geo::{LocalTangentPlane, Wgs84};
use crate::maps::convert::{Georef, MapMeta};
use crate::maps::format::{Origin, RouteId, RouteMap, VersionId};
use crate::maps::refresh::{refresh, DriveMatch};
use crate::maps::store::{now_unix_ms, SaveOutcome, Store, StoreOptions, VersionInfo};
use crate::slam::estimator::RouteConfig;
use crate::slam::highlevel::topo::{SiftOutcome, Topo};
use crate::slam::relocal::RelocConfig;
use crate::slam::{Estimator, EstimatorConfig};
use anyhow::{bail, Context};
use std::path::PathBuf;

/// The route flags.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RouteArgs {
    /// Drive this stored route map (default: the config's `maps.active`): relocalise in it and
    /// constrain the estimate by it, with or without the receiver.
    #[arg(long, value_name = "NAME")]
    pub route: Option<String>,
    /// Learn the route from this drive: a new route (needs the receiver), or a new version of
    /// a stored one refreshed by this drive; saved at the end (the daemon also every
    /// `maps.save_every_km`).
    #[arg(long, requires = "route")]
    pub learn: bool,
    /// The route map store (default: the config's `maps.store`).
    #[arg(long, value_name = "FILE")]
    pub maps_store: Option<PathBuf>,
}

/// A drive's route: its store, the stored map if any, and whether it learns.
pub struct RouteSession {
    pub name: String,
    pub learn: bool,
    store: Store,
    pub stored: Option<(RouteMap, VersionInfo)>,
    section_length_m: f64,
    sift_every_m: f64,
}

/// What a drive saved.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Learnt {
    pub version: String,
    pub parents: Vec<String>,
    pub bytes: u64,
    pub already_present: bool,
    pub pruned: Vec<String>,
    pub summary: crate::maps::format::MapSummary,
    pub refresh: Option<crate::maps::refresh::RefreshReport>,
    pub save_ms: f64,
}

impl RouteSession {
    /// The session the flags and the config ask for (none when no route is named and none is
    /// active).
    pub fn open(args: &RouteArgs, cfg: &Config) -> anyhow::Result<Option<Self>> {
        let name = match (&args.route, cfg.maps.active.as_str()) {
            (Some(n), _) => n.clone(),
            (None, "") => return Ok(None),
            (None, active) => active.to_string(),
        };
        crate::maps::validate::check_route_name(&name)
            .map_err(|e| anyhow::anyhow!("--route {name:?}: {e}"))?;
        let path = match &args.maps_store {
            Some(p) => p.clone(),
            None => cfg.maps.store_path(&StoreEnv::current())?,
        };
        let options = StoreOptions {
            keep_versions: cfg.maps.keep_versions as usize,
            ..StoreOptions::default()
        };
        let store = Store::open(&path, options)?;
        let stored = match store.load(&name, None) {
            Ok(m) => Some(m),
            Err(crate::maps::store::StoreError::NoRoute { .. }) if args.learn => None,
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
            learn: args.learn,
            store,
            stored,
            section_length_m: cfg.maps.section_length_m,
            sift_every_m: cfg.maps.sift_every_m,
        }))
    }

    /// The estimator's config for a route drive: a SIFT fingerprint every `sift_every_m`.
    pub fn configure(&self, est: &mut EstimatorConfig) {
        if est.fingerprints.sift_every_m <= 0.0 || est.fingerprints.sift_every_m > self.sift_every_m
        {
            est.fingerprints.sift_every_m = self.sift_every_m;
        }
    }

    /// Checks what learning needs before the drive starts.
    pub fn check_learn(&self, receiver: bool) -> anyhow::Result<()> {
        if self.learn && self.stored.is_none() && !receiver {
            bail!(
                "learning the new route {:?} needs the receiver (the map is georeferenced by the fused fixes): add --gps on",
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
            bail!("--route needs the high level (drop --loops off)");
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

    /// The map this drive learnt: the drive's own (georeferenced by the fusion's alignment),
    /// merged into the stored version when there is one.
    pub fn learnt_map(
        &self,
        estimator: &Estimator,
        topo: &Topo,
        sift: &[SiftOutcome],
    ) -> anyhow::Result<(RouteMap, Option<crate::maps::refresh::RefreshReport>)> {
        let front = estimator
            .high_level()
            .context("learning a route needs the high level")?;
        let georef = match (estimator.origin(), estimator.fusion().and_then(|f| f.enu_from_world())) {
            (Some(o), Some(enu_from_world)) => {
                let w = o.origin();
                Some(Georef {
                    origin: Origin {
                        lat_deg: w.lat_deg,
                        lon_deg: w.lon_deg,
                        h_m: w.h_m,
                    },
                    enu_from_world,
                })
            }
            _ => None,
        };
        if georef.is_none() {
            bail!("the drive was never placed on the globe (no fix fused, no relocalisation): nothing to learn");
        }
        let now = now_unix_ms();
        let meta = MapMeta {
            name: self.name.clone(),
            route_id: self
                .stored
                .as_ref()
                .map_or_else(RouteId::generate, |(m, _)| m.route_id),
            version_id: VersionId::generate(),
            parents: self
                .stored
                .as_ref()
                .map(|(m, _)| vec![m.version_id])
                .unwrap_or_default(),
            created_unix_ms: now,
            georef,
            section_length_m: self.section_length_m,
        };
        let drive = RouteMap::from_highlevel(front, topo, meta)?;
        let Some((old, _)) = &self.stored else {
            return Ok((drive, None));
        };
        let matches: Vec<DriveMatch> = sift
            .iter()
            .filter(|o| o.map_query.is_some())
            .map(|o| DriveMatch {
                live_node: o.node.0,
                stored: o.map_match.map(|m| (m.node, m.experience)),
            })
            .collect();
        let (map, report) = refresh(old, &drive, &matches, now)?;
        Ok((map, Some(report)))
    }

    /// Saves the learnt map (one transaction).
    pub fn save(&mut self, map: &RouteMap) -> anyhow::Result<(SaveOutcome, f64)> {
        let started = std::time::Instant::now();
        let outcome = self.store.save(map)?;
        Ok((outcome, started.elapsed().as_secs_f64() * 1e3))
    }

    /// Learns and saves: what `navgate replay` and the daemon do at the end of a drive.
    pub fn learn_and_save(
        &mut self,
        estimator: &Estimator,
        topo: &Topo,
        sift: &[SiftOutcome],
    ) -> anyhow::Result<Learnt> {
        let (map, refresh) = self.learnt_map(estimator, topo, sift)?;
        let (outcome, save_ms) = self.save(&map)?;
        Ok(Learnt {
            version: outcome.version.version_id.clone(),
            parents: outcome.version.parents.clone(),
            bytes: outcome.version.bytes,
            already_present: outcome.already_present,
            pruned: outcome.pruned,
            summary: map.summary(),
            refresh,
            save_ms,
        })
    }
}
