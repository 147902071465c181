//! A stored route refreshed by a drive on it: the next version ([`refresh`]).
//!
//! The drive's own map (its fingerprints placed on the map's plane by the fixes and the map's
//! constraints) and which of its SIFT fingerprints the stored map matched decide:
//! - **where the drive was**: each drive fingerprint belongs to the stored node nearest to it
//!   within `attach_radius_m`, and so to that node's section; farther ones are new places;
//! - **what matched**: a section's match rate on this drive is the fraction of its queried
//!   drive fingerprints that matched; the stored poses stay (the map is the reference the
//!   drives were placed by), the section's statistics are updated;
//! - **a place that no longer looks the same** (a fingerprint the map did not match: rebuilt
//!   facades, road works, other light): the drive's fingerprint joins its stored node as a new
//!   *experience* (its 3D points moved into the node's frame), so the next drive tries both;
//!   at most `max_experiences` per node, the oldest dropped first;
//! - **a section that failed**: a run of at least `min_failed_run` consecutive drive
//!   fingerprints the map did not match touches it (a rebuilt block is ~130 m: six or seven
//!   fingerprints; a parked bus hides one or two), or its rate is below `fail_rate`. Its
//!   drive fingerprints are new experiences (above); it keeps its old ones the first time (a
//!   parked bus must not throw a facade away); when it fails on two drives running
//!   ([`SectionStats::failed_in_row`]) the old ones are dropped and the drive's alone
//!   describe it (replaced);
//! - **what is new**: drive nodes far from every stored node are added with their
//!   fingerprints, their odometry edges, and an edge from the stored node nearest to where
//!   the drive left the stored route.

use super::format::{
    Edge, EdgeKind, ExperienceId, MapPose, NodeId, PoseCovariance, RouteMap, SectionId,
    SectionStats, SiftFingerprint, SiftKeypoint,
};
use super::validate::ValidateError;
use crate::slam::graph::Pose2;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// One query of a drive fingerprint against the stored map: the drive node it was taken at
/// and the stored `(node, experience)` it matched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveMatch {
    pub live_node: u32,
    pub stored: Option<(u32, u16)>,
}

/// The refresh's rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefreshConfig {
    pub attach_radius_m: f64,
    pub fail_rate: f64,
    pub min_failed_run: usize,
    /// A section's rate needs this many queried fingerprints.
    pub min_queries: usize,
    pub max_experiences: usize,
}

impl Default for RefreshConfig {
    fn default() -> Self {
        Self {
            attach_radius_m: 15.0,
            fail_rate: 0.5,
            min_failed_run: 3,
            min_queries: 2,
            max_experiences: 3,
        }
    }
}

/// What a refresh did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RefreshReport {
    pub queried: usize,
    pub matched: usize,
    pub sections_seen: usize,
    /// Each section seen: `[id, fingerprints queried, matched]`.
    pub section_counts: Vec<[u32; 3]>,
    /// Sections that failed on this drive (found changed): their drive fingerprints added.
    pub sections_failed: Vec<u32>,
    /// … and on the one before: their old experiences dropped.
    pub sections_replaced: Vec<u32>,
    /// Each failed section's extent on the map's plane, `[x_min, y_min, x_max, y_max]`, metres.
    pub failed_extents_m: Vec<[f64; 4]>,
    pub experiences_added: usize,
    pub experiences_dropped: usize,
    pub nodes_added: usize,
}

/// The next version of `old` after `drive` (module doc). `drive` is the drive's map on the
/// same plane (same origin), its node ids the drive's graph nodes; `matches` its queries.
pub fn refresh(
    old: &RouteMap,
    drive: &RouteMap,
    matches: &[DriveMatch],
    now_unix_ms: i64,
) -> Result<(RouteMap, RefreshReport), ValidateError> {
    refresh_with(old, drive, matches, now_unix_ms, &RefreshConfig::default())
}

pub fn refresh_with(
    old: &RouteMap,
    drive: &RouteMap,
    matches: &[DriveMatch],
    now_unix_ms: i64,
    cfg: &RefreshConfig,
) -> Result<(RouteMap, RefreshReport), ValidateError> {
    let mut map = old.clone();
    map.version_id = drive.version_id;
    map.parents = vec![old.version_id];
    map.created_unix_ms = now_unix_ms;
    let mut report = RefreshReport::default();
    let drive_pose: HashMap<u32, Pose2> = drive
        .nodes
        .iter()
        .map(|n| (n.id.0, Pose2::from(n.pose)))
        .collect();
    // The stored node each drive node belongs to (nearest within the radius).
    let nearest = |p: &Pose2| -> Option<usize> {
        old.nodes
            .iter()
            .enumerate()
            .map(|(k, n)| {
                (
                    k,
                    (Pose2::from(n.pose).translation() - p.translation()).norm(),
                )
            })
            .filter(|&(_, d)| d <= cfg.attach_radius_m)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    };
    let belongs: HashMap<u32, Option<usize>> =
        drive_pose.iter().map(|(&id, p)| (id, nearest(p))).collect();
    // Section rates.
    let mut per_section: BTreeMap<SectionId, (usize, usize)> = BTreeMap::new();
    for m in matches {
        let Some(Some(k)) = belongs.get(&m.live_node) else {
            continue;
        };
        let e = per_section.entry(old.nodes[*k].section).or_default();
        e.0 += 1;
        e.1 += usize::from(m.stored.is_some());
        report.queried += 1;
        report.matched += usize::from(m.stored.is_some());
    }
    let previous: HashMap<SectionId, SectionStats> =
        old.sections.iter().map(|s| (s.id, s.clone())).collect();
    // Runs of consecutive unmatched queries, in drive order.
    let mut in_run: BTreeSet<SectionId> = BTreeSet::new();
    let mut ordered: Vec<&DriveMatch> = matches.iter().collect();
    ordered.sort_by_key(|m| m.live_node);
    for run in ordered.split(|m| m.stored.is_some()) {
        if run.len() < cfg.min_failed_run {
            continue;
        }
        for m in run {
            if let Some(Some(k)) = belongs.get(&m.live_node) {
                in_run.insert(old.nodes[*k].section);
            }
        }
    }
    let mut failed = BTreeSet::new();
    let mut remapped = BTreeSet::new();
    for (id, &(queried, matched)) in &per_section {
        report.sections_seen += 1;
        report
            .section_counts
            .push([id.0, queried as u32, matched as u32]);
        let rate = matched as f64 / queried.max(1) as f64;
        let Some(stats) = map.sections.iter_mut().find(|s| s.id == *id) else {
            continue;
        };
        let was_failing = previous.get(id).is_some_and(|p| p.failed_in_row > 0);
        if in_run.contains(id) || (queried >= cfg.min_queries && rate < cfg.fail_rate) {
            failed.insert(*id);
            stats.failed_in_row += 1;
            if was_failing {
                remapped.insert(*id);
            }
        } else {
            stats.failed_in_row = 0;
        }
        stats.last_seen_unix_ms = now_unix_ms;
        stats.match_rate = rate as f32;
        stats.drives_seen += 1;
    }
    // Unmatched drive fingerprints on stored places: new experiences.
    let unmatched: BTreeSet<u32> = matches
        .iter()
        .filter(|m| m.stored.is_none())
        .map(|m| m.live_node)
        .collect();
    let mut added_by_node: BTreeMap<u32, Vec<ExperienceId>> = BTreeMap::new();
    for f in &drive.fingerprints {
        if !unmatched.contains(&f.node.0) {
            continue;
        }
        let Some(Some(k)) = belongs.get(&f.node.0) else {
            continue;
        };
        let node = &old.nodes[*k];
        let node_from_drive = Pose2::from(node.pose).between(&drive_pose[&f.node.0]);
        let experience = ExperienceId(
            map.fingerprints
                .iter()
                .filter(|g| g.node == node.id)
                .map(|g| g.experience.0 + 1)
                .max()
                .unwrap_or(0),
        );
        map.fingerprints.push(moved_print(
            f,
            node.id,
            experience,
            &node_from_drive,
            now_unix_ms,
        ));
        added_by_node.entry(node.id.0).or_default().push(experience);
        report.experiences_added += 1;
    }
    // Sections failed twice running: only this drive's experiences describe them.
    let section_of: HashMap<u32, SectionId> =
        old.nodes.iter().map(|n| (n.id.0, n.section)).collect();
    let before = map.fingerprints.len();
    map.fingerprints.retain(|f| {
        let in_remapped = section_of
            .get(&f.node.0)
            .is_some_and(|s| remapped.contains(s));
        let added_now = added_by_node
            .get(&f.node.0)
            .is_some_and(|e| e.contains(&f.experience));
        !in_remapped || added_now || !added_by_node.contains_key(&f.node.0)
    });
    // At most max_experiences per node, the oldest (smallest capture time) dropped first.
    let mut by_node: BTreeMap<u32, Vec<(i64, u16)>> = BTreeMap::new();
    for f in &map.fingerprints {
        by_node
            .entry(f.node.0)
            .or_default()
            .push((f.captured_unix_ms, f.experience.0));
    }
    let mut dropped: BTreeSet<(u32, u16)> = BTreeSet::new();
    for (node, mut e) in by_node {
        e.sort_unstable();
        let excess = e.len().saturating_sub(cfg.max_experiences);
        for &(_, x) in e.iter().take(excess) {
            dropped.insert((node, x));
        }
    }
    map.fingerprints
        .retain(|f| !dropped.contains(&(f.node.0, f.experience.0)));
    report.experiences_dropped = before - map.fingerprints.len();
    report.sections_failed = failed.iter().map(|s| s.0).collect();
    report.sections_replaced = remapped.iter().map(|s| s.0).collect();
    report.failed_extents_m = failed
        .iter()
        .map(|id| {
            old.nodes.iter().filter(|n| n.section == *id).fold(
                [f64::MAX, f64::MAX, f64::MIN, f64::MIN],
                |b, n| {
                    [
                        b[0].min(n.pose.x_m),
                        b[1].min(n.pose.y_m),
                        b[2].max(n.pose.x_m),
                        b[3].max(n.pose.y_m),
                    ]
                },
            )
        })
        .collect();
    add_new_places(&mut map, drive, &belongs, now_unix_ms, &mut report);
    map.validate()?;
    Ok((map, report))
}

/// The drive fingerprint `f` as experience `experience` of stored node `node`: its 3D points
/// `p' = t + R(ψ)·p` on the `(x, z)` plane (`y` kept), `(t, ψ) = node_from_drive`.
fn moved_print(
    f: &SiftFingerprint,
    node: NodeId,
    experience: ExperienceId,
    node_from_drive: &Pose2,
    now_unix_ms: i64,
) -> SiftFingerprint {
    let (s, c) = node_from_drive.theta.sin_cos();
    let keypoints = f
        .keypoints
        .iter()
        .map(|k| {
            let [x, y, z] = k.point_m.map(f64::from);
            let xn = node_from_drive.x + c * x - s * z;
            let zn = node_from_drive.z + s * x + c * z;
            SiftKeypoint {
                point_m: [xn as f32, y as f32, zn as f32],
                ..k.clone()
            }
        })
        .collect();
    SiftFingerprint {
        node,
        experience,
        captured_unix_ms: if f.captured_unix_ms > 0 {
            f.captured_unix_ms
        } else {
            now_unix_ms
        },
        keypoints,
        descriptors: f.descriptors.clone(),
    }
}

/// Drive nodes on no stored place, with their fingerprints, odometry edges and one edge from
/// the stored place the drive left the route at (module doc).
fn add_new_places(
    map: &mut RouteMap,
    drive: &RouteMap,
    belongs: &HashMap<u32, Option<usize>>,
    now_unix_ms: i64,
    report: &mut RefreshReport,
) {
    let old_nodes = map.nodes.clone();
    let mut next_node = old_nodes.iter().map(|n| n.id.0 + 1).max().unwrap_or(0);
    let mut next_section = map.sections.iter().map(|s| s.id.0 + 1).max().unwrap_or(0);
    let mut renamed: HashMap<u32, NodeId> = HashMap::new();
    let mut last_on_route: Option<usize> = None;
    // The section of the run of new places being added (one section per run).
    let mut run: Option<SectionId> = None;
    for n in &drive.nodes {
        match belongs.get(&n.id.0) {
            Some(Some(k)) => {
                last_on_route = Some(*k);
                run = None;
            }
            _ => {
                let id = NodeId(next_node);
                next_node += 1;
                let starts_run = run.is_none();
                let section = *run.get_or_insert_with(|| {
                    next_section += 1;
                    SectionId(next_section - 1)
                });
                if starts_run {
                    map.sections.push(SectionStats {
                        id: section,
                        last_seen_unix_ms: now_unix_ms,
                        match_rate: 1.0,
                        drives_seen: 1,
                        failed_in_row: 0,
                    });
                }
                let mut node = n.clone();
                node.id = id;
                node.section = section;
                // From the stored place it left the route at.
                if let (Some(k), true) = (last_on_route, starts_run) {
                    let from = &old_nodes[k];
                    let rel = Pose2::from(from.pose).between(&Pose2::from(n.pose));
                    let c = from.covariance.to_matrix() + n.covariance.to_matrix();
                    map.edges.push(Edge {
                        from: from.id,
                        to: id,
                        kind: EdgeKind::Loop,
                        relative: MapPose::from(rel),
                        covariance: PoseCovariance::from_matrix(&c),
                    });
                }
                renamed.insert(n.id.0, id);
                map.nodes.push(node);
                report.nodes_added += 1;
            }
        }
    }
    for e in &drive.edges {
        if let (Some(&from), Some(&to)) = (renamed.get(&e.from.0), renamed.get(&e.to.0)) {
            map.edges.push(Edge {
                from,
                to,
                ..e.clone()
            });
        }
    }
    for f in &drive.fingerprints {
        if let Some(&node) = renamed.get(&f.node.0) {
            map.fingerprints.push(SiftFingerprint { node, ..f.clone() });
        }
    }
    let mut next_landmark = map
        .submaps
        .iter()
        .flat_map(|s| s.landmarks.iter().map(|l| l.id.0 + 1))
        .max()
        .unwrap_or(1);
    for s in &drive.submaps {
        if let Some(&node) = renamed.get(&s.node.0) {
            let mut s = s.clone();
            s.node = node;
            for l in &mut s.landmarks {
                l.id = super::format::LandmarkId(next_landmark);
                next_landmark += 1;
            }
            map.submaps.push(s);
        }
    }
}

#[cfg(test)]
mod tests;
