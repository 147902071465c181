use super::*;
use crate::maps::format::GpsAnchor;
use crate::maps::format::{
    Edge, EdgeKind, LandmarkCovariance, MapPose, PoseCovariance, RouteId, SectionId, VersionId,
};
use crate::maps::synthetic::{route_map, SynthParams};

/// 7 nodes, fingerprints at nodes 2, 4, 6 (two experiences each), 2 landmarks per sub-map.
fn small() -> RouteMap {
    route_map(&SynthParams {
        length_m: 60.0,
        turn_every_m: 20.0,
        keypoints: 3,
        experiences: 2,
        landmarks_per_submap: 2,
        section_length_m: 20.0,
        ..SynthParams::default()
    })
}

/// `broken(map)` must fail with an error whose text contains every one of `words`.
fn refused(what: &str, words: &[&str], broken: impl FnOnce(&mut RouteMap)) -> ValidateError {
    let mut m = small();
    broken(&mut m);
    let e = m.validate().expect_err(what);
    let text = e.to_string();
    for w in words {
        assert!(text.contains(w), "{what}: {text:?} does not name {w:?}");
    }
    e
}

#[test]
fn the_small_map_is_valid_and_has_every_part() {
    let m = small();
    m.validate().expect("valid");
    let s = m.summary();
    assert_eq!(s.nodes, 7);
    assert_eq!(s.fingerprints, 6);
    assert_eq!(s.experiences, 2);
    assert!(
        s.landmarks == 14 && s.sections >= 3 && s.anchored_nodes > 0,
        "{s:?}"
    );
}

#[test]
fn version_name_and_ids() {
    let e = refused("version", &["version 9"], |m| m.format_version = 9);
    assert!(matches!(
        e,
        ValidateError::UnsupportedVersion { found: 9, .. }
    ));
    refused("name", &["route name", "a b"], |m| m.name = "a b".into());
    refused("empty name", &["1 to 64"], |m| m.name.clear());
    refused("leading dash", &["start"], |m| m.name = "-x".into());
    let v4 = uuid::Uuid::from_bytes([0x11; 16]);
    refused("route id", &["route id", "version-7"], |m| {
        m.route_id = RouteId(v4)
    });
    refused("version id", &["version id"], |m| {
        m.version_id = VersionId(v4)
    });
    refused("parent self", &["parents", "itself"], |m| {
        m.parents = vec![m.version_id]
    });
    let p = VersionId::from_parts(1, [1; 10]);
    refused("parent twice", &["twice"], |m| m.parents = vec![p, p]);
}

#[test]
fn nodes_and_sections() {
    refused("no nodes", &["no node"], |m| m.nodes.clear());
    refused("node twice", &["node 3", "twice"], |m| {
        m.nodes[5].id = NodeId(3)
    });
    let e = refused("unknown section", &["node 2", "section 99"], |m| {
        m.nodes[2].section = SectionId(99)
    });
    assert!(matches!(e, ValidateError::UnknownSection { node: 2, .. }));
    refused("section twice", &["section", "twice"], |m| {
        let s = m.sections[0].clone();
        m.sections.push(s);
    });
    refused("match rate", &["match rate", "[0, 1]"], |m| {
        m.sections[1].match_rate = 1.5
    });
    refused("pose NaN", &["node 4 pose", "NaN"], |m| {
        m.nodes[4].pose.y_m = f64::NAN
    });
    refused("travelled", &["node 1 travelled_m"], |m| {
        m.nodes[1].travelled_m = f64::INFINITY
    });
    refused("covariance", &["node 0 covariance", "eigenvalue"], |m| {
        m.nodes[0].covariance = PoseCovariance::from_matrix(&nalgebra::Matrix3::from_diagonal(
            &nalgebra::Vector3::new(1.0, -1.0, 1.0),
        ))
    });
    refused("anchor", &["node 3 anchor covariance"], |m| {
        m.nodes[3].anchor = Some(GpsAnchor {
            pose: MapPose::default(),
            covariance: PoseCovariance([f32::NAN; 6]),
        })
    });
}

#[test]
fn edges_name_existing_nodes() {
    let e = refused("edge to", &["edge 2", "node 70"], |m| {
        m.edges[2].to = NodeId(70)
    });
    assert!(matches!(
        e,
        ValidateError::UnknownNode {
            node: NodeId(70),
            ..
        }
    ));
    refused("edge from", &["edge 0", "node 71"], |m| {
        m.edges[0].from = NodeId(71)
    });
    refused("self edge", &["edge 1", "itself"], |m| {
        m.edges[1].to = m.edges[1].from
    });
    refused("edge pose", &["edge 3 relative pose"], |m| {
        m.edges[3].relative.theta_rad = f64::NAN
    });
    refused("edge covariance", &["edge 4 covariance"], |m| {
        m.edges[4].covariance.0[5] = -1.0
    });
    let mut m = small();
    m.edges.push(Edge {
        from: NodeId(0),
        to: NodeId(6),
        kind: EdgeKind::Loop,
        relative: MapPose::default(),
        covariance: PoseCovariance::diagonal(1.0, 1.0, 0.1),
    });
    m.validate()
        .expect("a loop edge between existing nodes is fine");
}

#[test]
fn fingerprints_name_existing_nodes_and_hold_their_counts() {
    refused(
        "fingerprint node",
        &["fingerprint of node 40", "not in the map"],
        |m| m.fingerprints[0].node = NodeId(40),
    );
    refused(
        "fingerprint twice",
        &["fingerprint of node 2", "twice"],
        |m| m.fingerprints[1].experience = m.fingerprints[0].experience,
    );
    let e = refused("descriptors", &["3 keypoints need 192", "191"], |m| {
        m.fingerprints[2].descriptors.pop();
    });
    assert!(matches!(e, ValidateError::Count { .. }));
    refused("keypoint", &["keypoint 1", "inf"], |m| {
        m.fingerprints[3].keypoints[1].point_m[2] = f32::INFINITY
    });
}

#[test]
fn submaps_and_landmarks() {
    refused("sub-map node", &["sub-map of node 55"], |m| {
        m.submaps[1].node = NodeId(55)
    });
    refused("sub-map twice", &["sub-map of node 0", "twice"], |m| {
        m.submaps[1].node = NodeId(0)
    });
    let e = refused("landmark twice", &["landmark 1", "twice"], |m| {
        m.submaps[3].landmarks[0].id = m.submaps[0].landmarks[0].id
    });
    assert!(matches!(e, ValidateError::Duplicate { .. }));
    refused("landmark position", &["position", "NaN"], |m| {
        m.submaps[2].landmarks[1].position_m[0] = f32::NAN
    });
    refused("landmark covariance", &["covariance"], |m| {
        m.submaps[2].landmarks[0].covariance = Some(LandmarkCovariance {
            cholesky_bf16: [0x7f80; 6],
        })
    });
    refused("initial pose", &["initial pose"], |m| {
        if let Some(p) = &mut m.submaps[0].landmarks[0].init_pose {
            p.rotation[1] = f32::NAN;
        }
    });
    refused("patch bytes", &["patch 1", "needs 61 bytes, has 60"], |m| {
        m.submaps[4].landmarks[1].patches[1].nibbles.pop();
    });
    refused("patch size", &["patch 0", "not odd"], |m| {
        m.submaps[4].landmarks[0].patches[0].size = 10
    });
    refused("patch range", &["reversed"], |m| {
        let p = &mut m.submaps[4].landmarks[0].patches[0];
        (p.lo, p.hi) = (200, 100);
    });
    refused("three patches", &["3 patches", "at most 2"], |m| {
        let p = m.submaps[5].landmarks[0].patches[0].clone();
        m.submaps[5].landmarks[0].patches.push(p);
    });
}

#[test]
fn origin_and_rig() {
    refused("latitude", &["origin", "91"], |m| {
        if let Some(o) = &mut m.origin {
            o.lat_deg = 91.0;
        }
    });
    refused("focal", &["rig", "left"], |m| m.rig.left.fx = 0.0);
    refused("size", &["rig", "right image is 0x240"], |m| {
        m.rig.right.width = 0
    });
    refused("baseline", &["rig", "baseline"], |m| {
        m.rig.right_from_left_t = nalgebra::Vector3::zeros()
    });
}
