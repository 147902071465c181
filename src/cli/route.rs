//! `--route NAME [--learn] [--maps-store FILE]` of `navgate run`, `demo` and `replay` (the
//! session itself: [`crate::pipeline::route`]).

use crate::config::Config;
use crate::pipeline::route::RouteSession;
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

impl RouteArgs {
    /// The session these flags and the config ask for.
    pub fn open(&self, cfg: &Config) -> anyhow::Result<Option<RouteSession>> {
        RouteSession::open(
            self.route.as_deref(),
            self.learn,
            self.maps_store.as_deref(),
            cfg,
        )
    }
}
