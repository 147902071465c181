use super::*;
use crate::maps::format::VersionId;
use crate::maps::synthetic::{route_map, SynthParams};

/// A 1 km stored map with a fingerprint every 50 m, and a drive over it: the same nodes,
/// renumbered (the drive's graph has its own ids), 1 m to the side.
fn setup() -> (RouteMap, RouteMap) {
    let old = route_map(&SynthParams {
        turn_every_m: 50.0,
        keypoints: 40,
        ..SynthParams::default()
    });
    let mut drive = old.clone();
    drive.version_id = VersionId::from_parts(1_760_000_000_000, [7; 10]);
    drive.parents.clear();
    for n in &mut drive.nodes {
        n.id = NodeId(n.id.0 + 1000);
        n.pose.x_m += 1.0;
    }
    for e in &mut drive.edges {
        e.from = NodeId(e.from.0 + 1000);
        e.to = NodeId(e.to.0 + 1000);
    }
    for f in &mut drive.fingerprints {
        f.node = NodeId(f.node.0 + 1000);
        f.captured_unix_ms = 1_760_000_000_000;
    }
    for s in &mut drive.submaps {
        s.node = NodeId(s.node.0 + 1000);
    }
    (old, drive)
}

/// The drive as made on `day` (each drive is a new version).
fn on_day(drive: &RouteMap, day: u8) -> RouteMap {
    let mut d = drive.clone();
    d.version_id = VersionId::from_parts(1_760_000_000_000 + u64::from(day), [day; 10]);
    d
}

/// Every drive fingerprint queried; those of nodes in `failing` sections unmatched.
fn matches(old: &RouteMap, drive: &RouteMap, failing: &[u32]) -> Vec<DriveMatch> {
    drive
        .fingerprints
        .iter()
        .map(|f| {
            let stored = old
                .nodes
                .iter()
                .find(|n| n.id.0 + 1000 == f.node.0)
                .expect("as set up");
            DriveMatch {
                live_node: f.node.0,
                stored: (!failing.contains(&stored.section.0)).then_some((stored.id.0, 0)),
            }
        })
        .collect()
}

fn experiences_in(map: &RouteMap, section: u32) -> Vec<(u32, u16)> {
    let mut v: Vec<(u32, u16)> = map
        .fingerprints
        .iter()
        .filter(|f| {
            map.nodes
                .iter()
                .any(|n| n.id == f.node && n.section.0 == section)
        })
        .map(|f| (f.node.0, f.experience.0))
        .collect();
    v.sort_unstable();
    v
}

#[test]
fn a_section_that_fails_once_keeps_its_old_experiences_beside_the_new() {
    let (old, drive) = setup();
    let before = experiences_in(&old, 3);
    assert!(!before.is_empty());
    let (v2, report) = refresh(&old, &drive, &matches(&old, &drive, &[3]), 1).expect("as set up");
    assert_eq!(report.sections_failed, vec![3]);
    assert!(report.sections_replaced.is_empty());
    assert_eq!(report.experiences_added, before.len());
    assert_eq!(report.nodes_added, 0);
    let after = experiences_in(&v2, 3);
    assert_eq!(after.len(), 2 * before.len(), "{after:?}");
    for (node, _) in &before {
        assert!(after.contains(&(*node, 0)) && after.contains(&(*node, 1)));
    }
    // Other sections untouched; the statistics say what happened.
    assert_eq!(experiences_in(&v2, 4), experiences_in(&old, 4));
    let s3 = v2.sections.iter().find(|s| s.id.0 == 3).expect("as set up");
    assert_eq!(s3.match_rate, 0.0);
    assert_eq!(s3.drives_seen, 2);
    assert_eq!(v2.parents, vec![old.version_id]);
    assert_eq!(v2.nodes, old.nodes, "the stored poses are the reference");
}

#[test]
fn a_section_that_fails_twice_running_is_remapped_from_the_new_drive() {
    let (old, drive) = setup();
    let (v2, _) = refresh(&old, &drive, &matches(&old, &drive, &[3]), 1).expect("as set up");
    let drive = on_day(&drive, 2);
    let (v3, report) = refresh(&v2, &drive, &matches(&v2, &drive, &[3]), 2).expect("as set up");
    assert_eq!(report.sections_replaced, vec![3]);
    let after = experiences_in(&v3, 3);
    // Only this drive's experience (2) of each node is left.
    assert!(after.iter().all(|&(_, e)| e == 2), "{after:?}");
    assert_eq!(after.len(), experiences_in(&old, 3).len());
    // Its points are in the stored node's frame: the drive was 1 m to the side, the
    // stored node's heading decides the direction, the size is 1 m.
    let node = after[0].0;
    let a = v3
        .fingerprints
        .iter()
        .find(|f| f.node.0 == node && f.experience.0 == 0)
        .or_else(|| old.fingerprints.iter().find(|f| f.node.0 == node))
        .expect("as set up");
    let b = v3
        .fingerprints
        .iter()
        .find(|f| f.node.0 == node && f.experience.0 == 2)
        .expect("as set up");
    let d = |k: usize| {
        let (p, q) = (a.keypoints[k].point_m, b.keypoints[k].point_m);
        ((p[0] - q[0]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    assert!((d(0) - 1.0).abs() < 1e-3 && (d(5) - 1.0).abs() < 1e-3);
}

#[test]
fn a_matching_drive_changes_only_the_statistics_and_new_places_are_added() {
    let (old, mut drive) = setup();
    // The drive's last 100 m go somewhere new, 500 m away.
    let last = drive.nodes.len() - 10;
    for n in &mut drive.nodes[last..] {
        n.pose.y_m += 500.0;
    }
    let (v2, report) = refresh(&old, &drive, &matches(&old, &drive, &[]), 1).expect("as set up");
    assert!(report.sections_failed.is_empty());
    assert_eq!(report.experiences_added, 0);
    assert_eq!(report.nodes_added, 10);
    assert_eq!(v2.nodes.len(), old.nodes.len() + 10);
    assert_eq!(v2.sections.len(), old.sections.len() + 1);
    // The new run hangs off the stored node the drive left the route at.
    let link = v2
        .edges
        .iter()
        .filter(|e| {
            let known = |id: NodeId| old.nodes.iter().any(|n| n.id == id);
            e.kind == EdgeKind::Loop && known(e.from) && !known(e.to)
        })
        .count();
    assert_eq!(link, 1);
    v2.validate().expect("as set up");
}

#[test]
fn experiences_are_capped_per_node_oldest_first() {
    let (old, drive) = setup();
    let mut map = old.clone();
    for day in 1..=4 {
        let drive = on_day(&drive, day as u8);
        map = refresh(&map, &drive, &matches(&map, &drive, &[3, 5]), day)
            .expect("as set up")
            .0;
    }
    let per_node: BTreeMap<u32, usize> =
        map.fingerprints.iter().fold(BTreeMap::new(), |mut m, f| {
            *m.entry(f.node.0).or_default() += 1;
            m
        });
    assert!(per_node
        .values()
        .all(|&n| n <= RefreshConfig::default().max_experiences));
}
