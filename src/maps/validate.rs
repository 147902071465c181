//! [`RouteMap::validate`]: what a map must satisfy before it is stored or used — its format
//! version, its ids, every count (descriptor bytes per keypoint, patch bytes per side) and
//! every reference (edges, fingerprints and sub-maps name existing nodes, nodes existing
//! sections; no id twice), and every number finite (covariances positive semi-definite). The
//! first problem found is the error, named so that a refused import says what is wrong.

use super::format::{
    f32_from_bf16, ExperienceId, NodeId, PoseCovariance, QuantPatch, RouteMap, SectionId,
    DESCRIPTOR_BYTES, FORMAT_VERSION,
};
use crate::geo::Wgs84;
use std::collections::HashSet;

/// Most patches a landmark carries (left and right).
pub const MAX_PATCHES: usize = 2;
/// Longest route name.
pub const MAX_NAME_LEN: usize = 64;

/// The first problem of a map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidateError {
    #[error("format version {found} is not supported (this navgate reads version {supported})")]
    UnsupportedVersion { found: u16, supported: u16 },
    #[error("route name {name:?}: {reason}")]
    Name { name: String, reason: String },
    #[error("{what} {id} is not a version-7 UUID")]
    NotV7 { what: &'static str, id: String },
    #[error("parents: {0}")]
    Parents(String),
    #[error("the map has no node")]
    NoNodes,
    #[error("{what} appears twice")]
    Duplicate { what: String },
    #[error("{what} names {node}, which is not in the map")]
    UnknownNode { what: String, node: NodeId },
    #[error("node {node} names {section}, which has no statistics in the map")]
    UnknownSection { node: u32, section: SectionId },
    #[error("edge {edge} joins {node} to itself")]
    SelfEdge { edge: usize, node: NodeId },
    #[error("{what} is not finite ({value})")]
    NonFinite { what: String, value: f64 },
    #[error("{what}: {message}")]
    Count { what: String, message: String },
    #[error("{what} is not a covariance: {message}")]
    Covariance { what: String, message: String },
    #[error("{what} = {value} is outside {allowed}")]
    Range {
        what: String,
        value: f64,
        allowed: &'static str,
    },
    #[error("origin: {0}")]
    Origin(String),
    #[error("rig: {0}")]
    Rig(String),
}

/// A name a route may have in a store and on the command line: 1 to [`MAX_NAME_LEN`] ASCII
/// letters, digits, `-`, `_` or `.`, the first a letter or digit.
pub fn check_route_name(name: &str) -> Result<(), ValidateError> {
    let bad = |reason: &str| {
        Err(ValidateError::Name {
            name: name.to_string(),
            reason: reason.to_string(),
        })
    };
    if name.is_empty() || name.len() > MAX_NAME_LEN {
        return bad("must be 1 to 64 characters");
    }
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric()) {
        return bad("must start with a letter or a digit");
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    {
        return bad("allowed: ASCII letters, digits, '-', '_', '.'");
    }
    Ok(())
}

fn finite(what: impl FnOnce() -> String, value: f64) -> Result<(), ValidateError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ValidateError::NonFinite {
            what: what(),
            value,
        })
    }
}

fn finite_all(what: impl Fn() -> String, values: &[f64]) -> Result<(), ValidateError> {
    values.iter().try_for_each(|&v| finite(&what, v))
}

/// Finite, and its eigenvalues `≥ −10⁻⁶·(1 + max |Σᵢᵢ|)` (rounding of a singular one, such
/// as node 0's zero covariance, is allowed).
fn pose_covariance(what: impl Fn() -> String, c: &PoseCovariance) -> Result<(), ValidateError> {
    finite_all(&what, &c.0.map(f64::from))?;
    let m = c.to_matrix();
    let scale = 1.0 + m.diagonal().abs().max();
    let min = m.symmetric_eigen().eigenvalues.min();
    if min < -1e-6 * scale {
        return Err(ValidateError::Covariance {
            what: what(),
            message: format!("eigenvalue {min:.3e} < 0"),
        });
    }
    Ok(())
}

fn unique<T: std::hash::Hash + Eq>(
    seen: &mut HashSet<T>,
    key: T,
    what: impl FnOnce() -> String,
) -> Result<(), ValidateError> {
    if seen.insert(key) {
        Ok(())
    } else {
        Err(ValidateError::Duplicate { what: what() })
    }
}

fn patch(what: impl Fn() -> String, p: &QuantPatch) -> Result<(), ValidateError> {
    let count = |message: String| {
        Err(ValidateError::Count {
            what: what(),
            message,
        })
    };
    if p.size % 2 == 0 || u32::from(p.size) > crate::vision::patch::MAX_PATCH_SIZE {
        return count(format!("patch size {} is not odd in [1, 63]", p.size));
    }
    let expected = QuantPatch::expected_bytes(p.size);
    if p.nibbles.len() != expected {
        return count(format!(
            "a {0}x{0} patch needs {expected} bytes, has {1}",
            p.size,
            p.nibbles.len()
        ));
    }
    if p.lo > p.hi {
        return count(format!("grey range {}..{} is reversed", p.lo, p.hi));
    }
    Ok(())
}

impl RouteMap {
    /// Checks the map (module doc); the error names the first problem.
    pub fn validate(&self) -> Result<(), ValidateError> {
        if self.format_version != FORMAT_VERSION {
            return Err(ValidateError::UnsupportedVersion {
                found: self.format_version,
                supported: FORMAT_VERSION,
            });
        }
        check_route_name(&self.name)?;
        self.check_ids()?;
        self.check_rig_and_origin()?;
        let nodes = self.check_nodes()?;
        self.check_edges(&nodes)?;
        self.check_fingerprints(&nodes)?;
        self.check_submaps(&nodes)
    }

    fn check_ids(&self) -> Result<(), ValidateError> {
        let not_v7 = |what, id: String| Err(ValidateError::NotV7 { what, id });
        if !self.route_id.is_v7() {
            return not_v7("route id", self.route_id.to_string());
        }
        if !self.version_id.is_v7() {
            return not_v7("version id", self.version_id.to_string());
        }
        let mut seen = HashSet::new();
        for p in &self.parents {
            if !p.is_v7() {
                return not_v7("parent", p.to_string());
            }
            if *p == self.version_id {
                return Err(ValidateError::Parents(format!("{p} is the version itself")));
            }
            if !seen.insert(*p) {
                return Err(ValidateError::Parents(format!("{p} appears twice")));
            }
        }
        Ok(())
    }

    fn check_rig_and_origin(&self) -> Result<(), ValidateError> {
        if let Some(o) = self.origin {
            Wgs84::new(o.lat_deg, o.lon_deg, o.h_m)
                .validate()
                .map_err(|e| ValidateError::Origin(e.to_string()))?;
        }
        let rig = &self.rig;
        for (side, c) in [("left", &rig.left), ("right", &rig.right)] {
            let d = c.distortion;
            let numbers = [c.fx, c.fy, c.cx, c.cy, d.k1, d.k2, d.p1, d.p2];
            if c.width == 0 || c.height == 0 {
                return Err(ValidateError::Rig(format!(
                    "{side} image is {}x{}",
                    c.width, c.height
                )));
            }
            if numbers.iter().any(|v| !v.is_finite()) || c.fx <= 0.0 || c.fy <= 0.0 {
                return Err(ValidateError::Rig(format!(
                    "{side} camera: focal lengths must be finite and > 0, the rest finite"
                )));
            }
        }
        let extrinsics = rig
            .right_from_left_r
            .iter()
            .chain(rig.right_from_left_t.iter());
        if extrinsics.clone().any(|v| !v.is_finite()) || rig.baseline_m() <= 0.0 {
            return Err(ValidateError::Rig(
                "right-from-left must be finite with a baseline > 0".into(),
            ));
        }
        Ok(())
    }

    fn check_nodes(&self) -> Result<HashSet<NodeId>, ValidateError> {
        if self.nodes.is_empty() {
            return Err(ValidateError::NoNodes);
        }
        let mut sections = HashSet::new();
        for s in &self.sections {
            unique(&mut sections, s.id, || s.id.to_string())?;
            let rate = f64::from(s.match_rate);
            if !(0.0..=1.0).contains(&rate) {
                return Err(ValidateError::Range {
                    what: format!("{} match rate", s.id),
                    value: rate,
                    allowed: "[0, 1]",
                });
            }
        }
        let mut nodes = HashSet::new();
        for n in &self.nodes {
            unique(&mut nodes, n.id, || n.id.to_string())?;
            let p = n.pose;
            finite_all(|| format!("{} pose", n.id), &[p.x_m, p.y_m, p.theta_rad])?;
            finite(|| format!("{} travelled_m", n.id), n.travelled_m)?;
            pose_covariance(|| format!("{} covariance", n.id), &n.covariance)?;
            if !sections.contains(&n.section) {
                return Err(ValidateError::UnknownSection {
                    node: n.id.0,
                    section: n.section,
                });
            }
            if let Some(a) = &n.anchor {
                let q = a.pose;
                finite_all(
                    || format!("{} anchor pose", n.id),
                    &[q.x_m, q.y_m, q.theta_rad],
                )?;
                pose_covariance(|| format!("{} anchor covariance", n.id), &a.covariance)?;
            }
        }
        Ok(nodes)
    }

    fn check_edges(&self, nodes: &HashSet<NodeId>) -> Result<(), ValidateError> {
        for (k, e) in self.edges.iter().enumerate() {
            for node in [e.from, e.to] {
                if !nodes.contains(&node) {
                    return Err(ValidateError::UnknownNode {
                        what: format!("edge {k}"),
                        node,
                    });
                }
            }
            if e.from == e.to {
                return Err(ValidateError::SelfEdge {
                    edge: k,
                    node: e.from,
                });
            }
            let r = e.relative;
            finite_all(
                || format!("edge {k} relative pose"),
                &[r.x_m, r.y_m, r.theta_rad],
            )?;
            pose_covariance(|| format!("edge {k} covariance"), &e.covariance)?;
        }
        Ok(())
    }

    fn check_fingerprints(&self, nodes: &HashSet<NodeId>) -> Result<(), ValidateError> {
        let mut seen: HashSet<(NodeId, ExperienceId)> = HashSet::new();
        for f in &self.fingerprints {
            let name = || format!("fingerprint of {} ({})", f.node, f.experience);
            if !nodes.contains(&f.node) {
                return Err(ValidateError::UnknownNode {
                    what: name(),
                    node: f.node,
                });
            }
            unique(&mut seen, (f.node, f.experience), name)?;
            let expected = f.keypoints.len() * DESCRIPTOR_BYTES;
            if f.descriptors.len() != expected {
                return Err(ValidateError::Count {
                    what: name(),
                    message: format!(
                        "{} keypoints need {expected} descriptor bytes, it has {}",
                        f.keypoints.len(),
                        f.descriptors.len()
                    ),
                });
            }
            for (k, p) in f.keypoints.iter().enumerate() {
                let v = [p.px[0], p.px[1], p.scale_px, p.orientation_rad];
                let v = v.iter().chain(&p.point_m).map(|&x| f64::from(x));
                let values: Vec<f64> = v.collect();
                finite_all(|| format!("{} keypoint {k}", name()), &values)?;
            }
        }
        Ok(())
    }

    fn check_submaps(&self, nodes: &HashSet<NodeId>) -> Result<(), ValidateError> {
        let mut submaps = HashSet::new();
        let mut landmarks = HashSet::new();
        for s in &self.submaps {
            let name = || format!("sub-map of {}", s.node);
            if !nodes.contains(&s.node) {
                return Err(ValidateError::UnknownNode {
                    what: name(),
                    node: s.node,
                });
            }
            unique(&mut submaps, s.node, name)?;
            for l in &s.landmarks {
                let what = || format!("{} ({})", l.id, name());
                unique(&mut landmarks, l.id, what)?;
                finite_all(
                    || format!("{} position", what()),
                    &l.position_m.map(f64::from),
                )?;
                if let Some(c) = &l.covariance {
                    let v = c.cholesky_bf16.map(|h| f64::from(f32_from_bf16(h)));
                    finite_all(|| format!("{} covariance", what()), &v)?;
                }
                if let Some(p) = &l.init_pose {
                    let v = p
                        .position_m
                        .iter()
                        .chain(&p.rotation)
                        .map(|&x| f64::from(x));
                    let values: Vec<f64> = v.collect();
                    finite_all(|| format!("{} initial pose", what()), &values)?;
                }
                if l.patches.len() > MAX_PATCHES {
                    return Err(ValidateError::Count {
                        what: what(),
                        message: format!("{} patches, at most {MAX_PATCHES}", l.patches.len()),
                    });
                }
                for (k, p) in l.patches.iter().enumerate() {
                    patch(|| format!("{} patch {k}", what()), p)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
