//! A stored route map as the relocaliser's input ([`crate::slam::relocal`]): each node a
//! place (`map_from_node`, its global covariance, its path length), each fingerprint of each
//! experience a print of its node's place, keypoints back as SIFT features (the response,
//! which the map does not keep, as 0: matching does not use it).

use super::format::RouteMap;
use crate::slam::graph::Pose2;
use crate::slam::relocal::{Localiser, MapPlace, MapPrint, RelocConfig};
use crate::vision::sift::SiftFeature;
use nalgebra::{Vector2, Vector3};
use std::collections::HashMap;

impl RouteMap {
    /// The map's places and prints (a validated map: every fingerprint's node exists).
    pub fn localiser(&self, cfg: RelocConfig) -> Localiser {
        let places: Vec<MapPlace> = self
            .nodes
            .iter()
            .map(|n| MapPlace {
                node: n.id.0,
                map_from_node: Pose2::from(n.pose),
                covariance: n.covariance.to_matrix(),
                travelled_m: n.travelled_m,
            })
            .collect();
        let place_of: HashMap<u32, usize> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(k, n)| (n.id.0, k))
            .collect();
        let prints = self
            .fingerprints
            .iter()
            .filter_map(|f| {
                let place = *place_of.get(&f.node.0)?;
                let features = f
                    .keypoints
                    .iter()
                    .enumerate()
                    .filter_map(|(k, kp)| {
                        let descriptor = f.descriptor(k)?;
                        Some(SiftFeature {
                            px: Vector2::new(f64::from(kp.px[0]), f64::from(kp.px[1])),
                            scale_px: kp.scale_px,
                            orientation_rad: kp.orientation_rad,
                            response: 0.0,
                            octave: i32::from(kp.octave),
                            descriptor,
                        })
                    })
                    .collect();
                let points_m = f
                    .keypoints
                    .iter()
                    .map(|kp| Vector3::from(kp.point_m.map(f64::from)))
                    .collect();
                Some(MapPrint {
                    place,
                    experience: f.experience.0,
                    features,
                    points_m,
                })
            })
            .collect();
        Localiser::new(places, prints, cfg)
    }
}
