//! Driving a stored route map: the frame side of the map's matches
//! ([`crate::slam::relocal`], found by the graph on each live SIFT fingerprint).
//!
//! A match of live node `q` gives `map_from_q` with covariance `C` on the map's plane, which
//! is the estimator's tangent plane (the map's origin is the estimator's). It becomes a
//! constraint like a fused fix (thesis §5.7): an anchor edge from the fixed node 0 with
//! `world_from_q = (enu_from_world)⁻¹ ∘ map_from_q`, `C_w = J·C·Jᵀ`, `J = diag(R(−θ), 1)`,
//! which MLR balances against the odometry (a loop closure against the map).
//!
//! - Placed (by fixes or an earlier match): the match is gated against the live estimate,
//!   `νᵀ(R·P·Rᵀ + C)⁻¹ν ≤ gate_chi2` on the position and `|ν_ψ| ≤ 3σ + heading_tol_rad`, `P`
//!   the current node's covariance (larger than `q`'s: the gate errs on the open side). Two
//!   refused matches that agree with each other say the live estimate is what is wrong: the
//!   second is taken (a re-localisation) — once no constraint was taken for
//!   `relocalise_after_m`: while the map holds the estimate, a tunnel's repeating lamps or a
//!   look-alike facade never move it. Without a constraint for `global_after_m`, the queries
//!   go over the whole route again and their matches are taken the same way. Before the
//!   first constraint, two agreeing matches that the fixes' placement refuses re-place the
//!   world frame by the map (a multipath jump among the first fixes tilts their fit). Besides, while the last constraint is within
//!   `relative_within_m`, the match must agree with it through the live odometry between the
//!   two nodes, `map_from_p ∘ (world_from_p)⁻¹ ∘ world_from_q`, within `relative_m +
//!   relative_fraction·s` and `relative_deg + relative_deg_per_m·s`: the odometry over tens
//!   of metres is far better than the node covariance says (it carries the fusion's floor),
//!   and a look-alike facade that the gate lets through is refused here.
//! - Where the live fingerprints are taken: once placed, as the vehicle passes a stored
//!   fingerprint's place (its along-track distance `(p_s − p)·f` turns non-positive, `f` the
//!   vehicle's forward axis, within `pass_lateral_m` across and `pass_heading_deg` in
//!   heading), so that the two views are taken from about the same spot; besides every
//!   `maps.sift_every_m` and at turns, as always.
//! - Not placed (a cold start without fixes, or no receiver): a live fingerprint every
//!   `unplaced_sift_every_m` (a stored one is then at most half that away along the road),
//!   each queried over the whole route; a match places the world frame, `enu_from_world = map_from_q ∘ (world_from_q)⁻¹`,
//!   only once a second match agrees with one of the recent ones not taken (within
//!   `relative_within_m` of travel) within `confirm_m + confirm_fraction·s` and
//!   `confirm_deg` (`s` the path between them; two views `confirm_separation_m` apart, of
//!   two stored nodes): one look-alike street never places it.

use super::Estimator;
use crate::slam::graph::Pose2;
use crate::slam::highlevel::topo::GraphJob;
use crate::slam::relocal::MapMatch;
use nalgebra::Vector2;

/// The estimator's use of a route map.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RouteConfig {
    /// χ²₂ gate of a match's position against the live estimate (99.9 %: 13.8).
    pub gate_chi2: f64,
    /// Heading tolerance beyond 3σ, radians.
    pub heading_tol_rad: f64,
    /// Two matches agree within this, metres, plus `confirm_fraction` of the path between.
    pub confirm_m: f64,
    pub confirm_fraction: f64,
    pub confirm_deg: f64,
    /// The relative check against the last constraint (module doc).
    pub relative_within_m: f64,
    pub relative_m: f64,
    pub relative_fraction: f64,
    pub relative_deg: f64,
    pub relative_deg_per_m: f64,
    /// Live fingerprints this often while not placed, metres.
    pub unplaced_sift_every_m: f64,
    /// Passing a stored fingerprint (module doc).
    pub pass_lateral_m: f64,
    pub pass_heading_deg: f64,
    /// Two matches confirm each other only as views at least this far apart, metres.
    pub confirm_separation_m: f64,
    /// A refused match overrides the placed estimate (a re-localisation) only once no
    /// constraint was taken for this many metres.
    pub relocalise_after_m: f64,
    /// Without a constraint for this many metres, the queries go over the whole route
    /// again (the estimate may have left the map's region).
    pub global_after_m: f64,
    /// The output's source is `map` while the last map constraint lies within this many
    /// metres of travel (and no fix was fused recently).
    pub map_within_m: f64,
}

impl Default for RouteConfig {
    fn default() -> Self {
        Self {
            gate_chi2: 13.8,
            heading_tol_rad: 0.05,
            confirm_m: 3.0,
            confirm_fraction: 0.03,
            confirm_deg: 3.0,
            relative_within_m: 200.0,
            relative_m: 1.0,
            relative_fraction: 0.05,
            relative_deg: 2.0,
            relative_deg_per_m: 0.05,
            unplaced_sift_every_m: 5.0,
            pass_lateral_m: 8.0,
            pass_heading_deg: 35.0,
            confirm_separation_m: 8.0,
            relocalise_after_m: 100.0,
            global_after_m: 150.0,
            map_within_m: 60.0,
        }
    }
}

/// Counters of the route map's use.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RouteStats {
    /// Live fingerprints queried against the map, and those it matched.
    pub queries: u64,
    pub matched: u64,
    /// Matches that became constraints; refused by the gate; waiting for confirmation.
    pub constraints: u64,
    pub refused: u64,
    pub unconfirmed: u64,
    /// Re-localisations: two agreeing matches against a refusing estimate.
    pub relocalised: u64,
    /// When and after how much travel a match first placed the world frame (cold start).
    pub placed_at_s: Option<f64>,
    pub placed_after_m: Option<f64>,
    /// Query time, ms: the largest.
    pub max_query_ms: f64,
}

/// What became of one match.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MatchOutcome {
    /// A constraint on the placed estimate.
    Constraint,
    /// It placed the world frame (with the earlier match it agreed with).
    Placed,
    /// Refused by the gate, kept as a candidate.
    Refused,
    /// Taken against a refusing estimate: it agreed with the refused one before.
    Relocalised,
    /// Not placed yet: waiting for a second match that agrees.
    Unconfirmed,
}

/// One match and what became of it (the replay's `map.csv`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MatchEvent {
    pub t_s: f64,
    pub live_node: usize,
    pub stored_node: u32,
    pub experience: u16,
    pub inliers: usize,
    pub global: bool,
    /// Position innovation against the live estimate, metres (NaN when not placed).
    pub innovation_m: f64,
    pub nis: f64,
    pub outcome: MatchOutcome,
}

/// Matches not taken that a later one may confirm.
const MAX_CANDIDATES: usize = 8;

/// Match events kept (the oldest dropped beyond).
pub const MAX_EVENTS: usize = 4096;

/// A match not taken: live node, stored node, the live node on the map's plane, implied
/// `map_from_world`, path length.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    live_node: usize,
    stored_node: u32,
    map_from_live: Pose2,
    map_from_world: Pose2,
    travelled_m: f64,
}

/// The estimator's route state.
#[derive(Debug, Clone, Default)]
pub(super) struct Route {
    pub cfg: RouteConfig,
    /// Each node's path length (from the graph's node requests).
    pub node_travelled_m: Vec<f64>,
    /// Recent matches not taken, newest last.
    candidates: std::collections::VecDeque<Candidate>,
    /// Path length of the last constrained node.
    pub last_constraint_m: Option<f64>,
    /// The last constrained node and its measured `map_from_node`.
    last: Option<(usize, Pose2)>,
    /// Anchors for the graph, sent with the next frame's jobs.
    pub pending: Vec<GraphJob>,
    pub stats: RouteStats,
    pub events: std::collections::VecDeque<MatchEvent>,
    /// The stored fingerprints' places on the map's plane.
    pub print_places: Vec<Pose2>,
    /// The stored place ahead of the vehicle at the last frame.
    ahead: Option<usize>,
    /// The high level's SIFT spacing once placed.
    pub placed_sift_every_m: f64,
}

impl Route {
    pub fn new(cfg: RouteConfig) -> Self {
        Self {
            cfg,
            node_travelled_m: vec![0.0],
            ..Self::default()
        }
    }

    /// Whether candidate `a` confirms `b` (another view of another stored node, at least
    /// `confirm_separation_m` of travel apart): `b`'s place predicted from `a`'s through
    /// the live odometry between them, `map_from_a ∘ (world_from_a)⁻¹ ∘ world_from_b`, within
    /// the tolerances of `b`'s (the two implied `map_from_world` would differ by the lever
    /// arm of any heading error from the world origin, hundreds of metres away).
    fn agrees(&self, a: &Candidate, b: &Candidate, world_from_node: &[Pose2]) -> bool {
        let s = (b.travelled_m - a.travelled_m).abs();
        let tol = self.cfg.confirm_m + self.cfg.confirm_fraction * s;
        let (Some(wa), Some(wb)) = (
            world_from_node.get(a.live_node),
            world_from_node.get(b.live_node),
        ) else {
            return false;
        };
        let x = a.map_from_live.compose(&wa.between(wb));
        let y = &b.map_from_live;
        s >= self.cfg.confirm_separation_m
            && a.stored_node != b.stored_node
            && (x.translation() - y.translation()).norm() <= tol
            && crate::slam::graph::wrap_angle(x.theta - y.theta)
                .abs()
                .to_degrees()
                <= self.cfg.confirm_deg
    }
}

use crate::slam::graph::pose2::rotated_covariance as rotated;

impl Route {
    /// Whether the next queries should go over the whole route (module doc).
    pub fn lost(&self, now_m: f64) -> bool {
        self.last_constraint_m
            .is_some_and(|l| now_m - l > self.cfg.global_after_m)
    }

    /// Whether the vehicle at `map_from_vehicle` has just passed the stored place it was
    /// heading for (module doc).
    pub fn passed_print(&mut self, map_from_vehicle: &Pose2) -> bool {
        let p = map_from_vehicle.translation();
        let forward = map_from_vehicle.rotation() * Vector2::new(0.0, 1.0);
        let (lat, head) = (
            self.cfg.pass_lateral_m,
            self.cfg.pass_heading_deg.to_radians(),
        );
        let mut ahead: Option<(usize, f64)> = None;
        let mut passed = false;
        for (k, place) in self.print_places.iter().enumerate() {
            let d = place.translation() - p;
            let along = d.dot(&forward);
            let across = (d - forward * along).norm();
            let turn = crate::slam::graph::wrap_angle(place.theta - map_from_vehicle.theta);
            if across > lat || turn.abs() > head || along.abs() > 40.0 {
                continue;
            }
            if along > 0.0 {
                if ahead.is_none_or(|(_, a)| along < a) {
                    ahead = Some((k, along));
                }
            } else if self.ahead == Some(k) {
                passed = true;
            }
        }
        self.ahead = ahead.map(|(k, _)| k);
        passed
    }

    /// Whether a recent match not taken agrees with `implied` (module doc).
    fn confirms(&self, b: &Candidate, world_from_node: &[Pose2]) -> bool {
        self.candidates
            .iter()
            .any(|a| self.agrees(a, b, world_from_node))
    }

    /// Keeps a match not taken among the recent ones (those within `relative_within_m` of
    /// travel, at most `MAX_CANDIDATES`).
    fn remember(&mut self, c: Candidate) {
        let within = self.cfg.relative_within_m;
        self.candidates
            .retain(|old| c.travelled_m - old.travelled_m <= within);
        if self.candidates.len() == MAX_CANDIDATES {
            self.candidates.pop_front();
        }
        self.candidates.push_back(c);
    }

    fn event(&mut self, e: MatchEvent) {
        if self.events.len() == MAX_EVENTS {
            self.events.pop_front();
        }
        self.events.push_back(e);
    }
}

impl Estimator {
    /// The route map's match events, oldest first.
    pub fn map_events(&self) -> impl Iterator<Item = &MatchEvent> {
        self.route.iter().flat_map(|r| r.events.iter())
    }

    /// The matches of live node `q`, most pose inliers first: the first the gates take
    /// becomes the constraint; those not taken are kept as candidates (a tunnel's aliased
    /// view may have more inliers than the true one).
    pub(super) fn on_map_matches(&mut self, q: usize, matches: &[MapMatch]) {
        if let Some(route) = self.route.as_mut() {
            route.stats.matched += u64::from(!matches.is_empty());
        }
        let Some((first, others)) = matches.split_first() else {
            return;
        };
        if self.on_map_match(q, first) {
            return;
        }
        // The others only as candidates: a second view that confirms one of them places a
        // cold start or re-localises a lost estimate; taken as constraints they let a
        // tunnel's aliased views pull a placed estimate (measured: docs/route-map-driving.md).
        if !self.placed_or_lost(q) {
            return;
        }
        let (Some(high), Some(route)) = (self.high.as_ref(), self.route.as_mut()) else {
            return;
        };
        let Some(world_q) = high.front.world_from_node().get(q).copied() else {
            return;
        };
        let travelled_m = route.node_travelled_m.get(q).copied().unwrap_or(0.0);
        for m in others {
            route.remember(Candidate {
                live_node: q,
                map_from_live: m.map_from_live,
                stored_node: m.node,
                map_from_world: m.map_from_live.compose(&world_q.inverse()),
                travelled_m,
            });
        }
    }

    /// Whether the others of a query are worth keeping: not placed yet, or no constraint
    /// for `relocalise_after_m`.
    fn placed_or_lost(&self, q: usize) -> bool {
        let (Some(high), Some(route)) = (self.high.as_ref(), self.route.as_ref()) else {
            return false;
        };
        let placed = high
            .fusion
            .as_ref()
            .is_some_and(|f| f.enu_from_world().is_some());
        let travelled_q = route.node_travelled_m.get(q).copied().unwrap_or(0.0);
        !placed
            || route
                .last_constraint_m
                .is_none_or(|l| travelled_q - l > route.cfg.relocalise_after_m)
    }

    /// One match of live node `q` (module doc): whether it was taken.
    fn on_map_match(&mut self, q: usize, m: &MapMatch) -> bool {
        let t_s = self.last_t_s;
        let (Some(high), Some(route)) = (self.high.as_mut(), self.route.as_mut()) else {
            return false;
        };
        let Some(fusion) = high.fusion.as_mut() else {
            return false;
        };
        let Some(world_q) = high.front.world_from_node().get(q).copied() else {
            return false;
        };
        let travelled_q = route.node_travelled_m.get(q).copied().unwrap_or(0.0);
        let now_m = high.front.travelled_m();
        let implied = m.map_from_live.compose(&world_q.inverse());
        let candidate = Candidate {
            live_node: q,
            map_from_live: m.map_from_live,
            stored_node: m.node,
            map_from_world: implied,
            travelled_m: travelled_q,
        };
        let mut event = MatchEvent {
            t_s,
            live_node: q,
            stored_node: m.node,
            experience: m.experience,
            inliers: m.inliers,
            global: m.global,
            innovation_m: f64::NAN,
            nis: f64::NAN,
            outcome: MatchOutcome::Constraint,
        };
        let enu_from_world = match fusion.enu_from_world() {
            None => {
                if !route.confirms(&candidate, high.front.world_from_node()) {
                    route.remember(candidate);
                    route.stats.unconfirmed += 1;
                    event.outcome = MatchOutcome::Unconfirmed;
                    route.event(event);
                    return false;
                }
                event.outcome = MatchOutcome::Placed;
                fusion.align_from_map(implied, t_s);
                route.stats.placed_at_s = Some(t_s);
                route.stats.placed_after_m = Some(now_m);
                implied
            }
            Some(t) => {
                let predicted = t.compose(&world_q);
                let p = fusion.node_covariance();
                let r = t.rotation();
                let s = r * p.fixed_view::<2, 2>(0, 0) * r.transpose()
                    + m.covariance.fixed_view::<2, 2>(0, 0);
                let nu: Vector2<f64> = m.map_from_live.translation() - predicted.translation();
                let nis = s.try_inverse().map_or(f64::INFINITY, |i| nu.dot(&(i * nu)));
                let nu_psi =
                    crate::slam::graph::wrap_angle(m.map_from_live.theta - predicted.theta);
                let psi_tol = 3.0 * (p[(2, 2)] + m.covariance[(2, 2)]).max(0.0).sqrt()
                    + route.cfg.heading_tol_rad;
                event.innovation_m = nu.norm();
                event.nis = nis;
                let relative_ok = route.last.is_none_or(|(p, map_from_p)| {
                    let front = high.front.world_from_node();
                    let s = travelled_q - route.node_travelled_m.get(p).copied().unwrap_or(0.0);
                    let cfg = &route.cfg;
                    if s.abs() > cfg.relative_within_m || p >= front.len() {
                        return true;
                    }
                    let expected = map_from_p.compose(&front[p].between(&world_q));
                    let d = (expected.translation() - m.map_from_live.translation()).norm();
                    let dpsi =
                        crate::slam::graph::wrap_angle(expected.theta - m.map_from_live.theta);
                    d <= cfg.relative_m + cfg.relative_fraction * s.abs()
                        && dpsi.abs().to_degrees()
                            <= cfg.relative_deg + cfg.relative_deg_per_m * s.abs()
                });
                // A whole-route match (the estimate went without constraints for a while) that
                // agrees with the estimate is taken as a near one would be.
                let gated = nis <= route.cfg.gate_chi2 && nu_psi.abs() <= psi_tol;
                if !(gated && relative_ok) {
                    route.stats.refused += 1;
                    let stale = route
                        .last_constraint_m
                        .is_none_or(|l| travelled_q - l > route.cfg.relocalise_after_m);
                    if route.stats.constraints == 0
                        && route.confirms(&candidate, high.front.world_from_node())
                    {
                        // The fixes placed the frame; the map's first confirmed view says
                        // otherwise: the map wins (module doc).
                        fusion.realign_from_map(implied, t_s);
                        event.outcome = MatchOutcome::Placed;
                        route.stats.placed_at_s = Some(t_s);
                        route.stats.placed_after_m = Some(now_m);
                        implied
                    } else if stale && route.confirms(&candidate, high.front.world_from_node()) {
                        route.stats.relocalised += 1;
                        event.outcome = MatchOutcome::Relocalised;
                        t
                    } else {
                        route.remember(candidate);
                        event.outcome = MatchOutcome::Refused;
                        route.event(event);
                        return false;
                    }
                } else {
                    t
                }
            }
        };
        route.candidates.clear();
        let world_from_enu = enu_from_world.inverse();
        let covariance = rotated(&m.covariance, world_from_enu.theta);
        route.pending.push(GraphJob::Anchor {
            node: crate::slam::highlevel::fingerprint::FingerprintId::from_index(q),
            world_from_node: world_from_enu.compose(&m.map_from_live),
            covariance,
        });
        fusion.on_map_constraint(&covariance, now_m - travelled_q);
        route.last_constraint_m = Some(travelled_q);
        route.last = Some((q, m.map_from_live));
        route.stats.constraints += 1;
        route.event(event);
        true
    }
}
