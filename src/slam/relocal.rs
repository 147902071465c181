//! Relocalisation in a stored route map: a live SIFT fingerprint (thesis eq. 5.7) matched
//! against the map's, near a position when there is one (the receiver's, or the estimate once
//! placed), over the whole route when there is none ([`sketch`]).
//!
//! A candidate is checked as a loop is (§5.5 and beyond, [`super::highlevel::loop_closure`]):
//! Lowe's ratio matches, the line score, then the planar pose fit to the matched keypoints'
//! stereo 3D points, `c_from_q` with covariance `C_fit`. The match places the live node `q`
//! in the map's plane by coupling summation (eq. 5.1-5.3):
//! `map_from_q = map_from_c ⊕ c_from_q`, `P = J_a·P_c·J_aᵀ + J_b·C_fit·J_bᵀ`, `P_c` the stored
//! node's global covariance.
//!
//! Every experience of a place (a fingerprint set taken under other light) is a candidate of
//! its own; the matches go back most pose inliers first, one per stored place.

pub mod sketch;

use super::graph::Pose2;
use super::highlevel::handover::compound_planar_with_jacobians;
use super::highlevel::loop_closure::{fit_planar_pose, line_score, LoopConfig};
use crate::rng::SplitMix64;
use crate::vision::sift::{match_descriptors, SiftFeature};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use serde::Deserialize;
use sketch::SketchIndex;

/// How a live fingerprint is matched against a stored route.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RelocConfig {
    /// With a position: the stored fingerprints within `max(near_radius_m, near_sigma·σ)` of
    /// it are the candidates, metres.
    pub near_radius_m: f64,
    pub near_sigma: f64,
    /// At most this many of them, nearest first.
    pub near_candidates: usize,
    /// Without a position: the fingerprints with most sketch votes checked.
    pub global_candidates: usize,
    /// Matches returned, most pose inliers first.
    pub max_matches: usize,
    /// A sketch vote needs a nearest sketch within this many bits (of 128) …
    pub sketch_max_bits: u32,
    /// … and nearer than this fraction of the nearest in another fingerprint.
    pub sketch_ratio: f64,
    /// A candidate needs this many votes.
    pub sketch_min_votes: u32,
    /// Pose inliers of an accepted match with a position (the loop's `min_pose_inliers`
    /// applies too) and without one (a whole route of wrong places to choose from).
    pub min_inliers_near: usize,
    pub min_inliers_global: usize,
    /// The fit's covariance is floored at this σ, metres and radians: the stored node's
    /// 3D points were triangulated on another day, the fit's own σ (centimetres with 30
    /// inliers) is not what the two drives' stereo errors together allow.
    pub fit_floor_m: f64,
    pub fit_floor_rad: f64,
}

impl Default for RelocConfig {
    fn default() -> Self {
        Self {
            near_radius_m: 40.0,
            near_sigma: 3.0,
            near_candidates: 6,
            global_candidates: 12,
            max_matches: 4,
            sketch_max_bits: 40,
            sketch_ratio: 0.85,
            sketch_min_votes: 3,
            min_inliers_near: 8,
            min_inliers_global: 12,
            fit_floor_m: 0.15,
            fit_floor_rad: 0.005,
        }
    }
}

/// A stored node as the localiser sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPlace {
    /// The node's id in the map.
    pub node: u32,
    /// `map_from_node` on the map's plane (`x` east, `z` north when georeferenced).
    pub map_from_node: Pose2,
    /// Its global covariance.
    pub covariance: Matrix3<f64>,
    pub travelled_m: f64,
}

/// A stored fingerprint (one experience of one place).
#[derive(Debug, Clone)]
pub struct MapPrint {
    /// Index into the places.
    pub place: usize,
    pub experience: u16,
    pub features: Vec<SiftFeature>,
    /// The keypoints' stereo 3D points in the node's frame.
    pub points_m: Vec<Vector3<f64>>,
}

/// An accepted match of a live fingerprint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapMatch {
    /// The stored node and experience it matched.
    pub node: u32,
    pub experience: u16,
    /// The live node on the map's plane and its covariance.
    pub map_from_live: Pose2,
    pub covariance: Matrix3<f64>,
    pub matches: usize,
    pub inliers: usize,
    /// Found without a position (whole route).
    pub global: bool,
}

/// What one query tried.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RelocQuery {
    pub candidates: usize,
    pub best_inliers: usize,
    pub accepted: bool,
    pub global: bool,
    pub ms: f64,
}

/// A stored route's places and fingerprints, ready for queries.
#[derive(Debug, Clone)]
pub struct Localiser {
    places: Vec<MapPlace>,
    prints: Vec<MapPrint>,
    index: SketchIndex,
    cfg: RelocConfig,
    rng: SplitMix64,
}

impl Localiser {
    /// `prints[k].place` must index `places`.
    pub fn new(places: Vec<MapPlace>, prints: Vec<MapPrint>, cfg: RelocConfig) -> Self {
        let descriptors: Vec<Vec<[u8; 128]>> = prints
            .iter()
            .map(|p| p.features.iter().map(|f| f.descriptor).collect())
            .collect();
        let index = SketchIndex::new(descriptors.iter().map(Vec::as_slice));
        Self {
            places,
            prints,
            index,
            cfg,
            rng: SplitMix64::new(0x4e1, 1),
        }
    }

    pub fn places(&self) -> &[MapPlace] {
        &self.places
    }

    pub fn prints(&self) -> usize {
        self.prints.len()
    }

    /// The places that have a fingerprint, once each, in place order.
    pub fn print_places(&self) -> Vec<Pose2> {
        let mut with: Vec<usize> = self.prints.iter().map(|p| p.place).collect();
        with.sort_unstable();
        with.dedup();
        with.into_iter()
            .map(|k| self.places[k].map_from_node)
            .collect()
    }

    pub fn config(&self) -> &RelocConfig {
        &self.cfg
    }

    /// The matches of the live fingerprint (`features`, their 3D points in the live node's
    /// frame), most pose inliers first (at most `max_matches`, one per stored place), near
    /// `prior` (the live node's map-plane position and its covariance) or over the whole
    /// route.
    #[allow(clippy::too_many_arguments)]
    pub fn query(
        &mut self,
        features: &[SiftFeature],
        points_m: &[Vector3<f64>],
        prior: Option<(Vector2<f64>, Matrix2<f64>)>,
        loops: &LoopConfig,
        width_px: f64,
        f_px: f64,
        baseline_m: f64,
    ) -> (Vec<MapMatch>, RelocQuery) {
        let started = std::time::Instant::now();
        let candidates = match prior {
            Some((at, cov)) => self.near(&at, &cov),
            None => {
                let q: Vec<[u8; 128]> = features.iter().map(|f| f.descriptor).collect();
                let c = &self.cfg;
                self.index
                    .candidates(
                        &q,
                        c.global_candidates,
                        c.sketch_max_bits,
                        c.sketch_ratio,
                        c.sketch_min_votes,
                    )
                    .into_iter()
                    .map(|(p, _)| p)
                    .collect()
            }
        };
        let global = prior.is_none();
        let min_inliers = if global {
            self.cfg.min_inliers_global
        } else {
            self.cfg.min_inliers_near
        }
        .max(loops.min_pose_inliers);
        let mut report = RelocQuery {
            candidates: candidates.len(),
            global,
            ..RelocQuery::default()
        };
        let mut found: Vec<MapMatch> = Vec::new();
        for p in candidates {
            let print = &self.prints[p];
            let matches = match_descriptors(features, &print.features, loops.match_ratio);
            let px: Vec<(Vector2<f64>, Vector2<f64>)> = matches
                .iter()
                .map(|&(i, j, _)| (features[i].px, print.features[j].px))
                .collect();
            let line = line_score(&px, width_px, loops, &mut self.rng);
            if line.score < loops.min_score {
                continue;
            }
            let pairs: Vec<(Vector3<f64>, Vector3<f64>)> = line
                .inliers
                .iter()
                .map(|&k| (print.points_m[matches[k].1], points_m[matches[k].0]))
                .collect();
            let Some(fit) = fit_planar_pose(&pairs, f_px, baseline_m, loops, &mut self.rng) else {
                continue;
            };
            report.best_inliers = report.best_inliers.max(fit.inliers.len());
            if fit.inliers.len() < min_inliers {
                continue;
            }
            let place = &self.places[print.place];
            let mut c_fit = fit.covariance;
            let (fm, fr) = (self.cfg.fit_floor_m, self.cfg.fit_floor_rad);
            c_fit[(0, 0)] = c_fit[(0, 0)].max(fm * fm);
            c_fit[(1, 1)] = c_fit[(1, 1)].max(fm * fm);
            c_fit[(2, 2)] = c_fit[(2, 2)].max(fr * fr);
            let (x, j_a, j_b) =
                compound_planar_with_jacobians(&place.map_from_node.to_vector(), &fit.c_from_q);
            let cov = j_a * place.covariance * j_a.transpose() + j_b * c_fit * j_b.transpose();
            let m = MapMatch {
                node: place.node,
                experience: print.experience,
                map_from_live: Pose2::from_vector(&x),
                covariance: (cov + cov.transpose()) * 0.5,
                matches: matches.len(),
                inliers: fit.inliers.len(),
                global,
            };
            // One per stored place (its experiences are views of the same spot).
            match found.iter_mut().find(|f| f.node == m.node) {
                Some(f) if f.inliers < m.inliers => *f = m,
                Some(_) => {}
                None => found.push(m),
            }
        }
        found.sort_by_key(|m| std::cmp::Reverse(m.inliers));
        found.truncate(self.cfg.max_matches);
        report.accepted = !found.is_empty();
        report.ms = started.elapsed().as_secs_f64() * 1e3;
        (found, report)
    }

    /// The fingerprints whose place lies within the region of `at`, nearest first.
    fn near(&self, at: &Vector2<f64>, cov: &Matrix2<f64>) -> Vec<usize> {
        let sigma = cov.trace().max(0.0).sqrt();
        let radius = self.cfg.near_radius_m.max(self.cfg.near_sigma * sigma);
        let mut near: Vec<(f64, usize)> = self
            .prints
            .iter()
            .enumerate()
            .filter_map(|(k, p)| {
                let d = (self.places[p.place].map_from_node.translation() - at).norm();
                (d <= radius).then_some((d, k))
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near.truncate(self.cfg.near_candidates);
        near.into_iter().map(|(_, k)| k).collect()
    }
}

#[cfg(test)]
mod tests;
