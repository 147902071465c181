//! The low level's sub-map hand-over step (see [`crate::slam::highlevel::handover`]): when it is
//! due, which landmarks move, and the sub-map chain it extends.

use super::LowLevel;
use crate::slam::highlevel::handover::{compound_planar, planar_pose, Handover};
use crate::slam::lowlevel::estimate::LandmarkStatus;
use nalgebra::{Vector2, Vector3};

impl LowLevel {
    /// Starts a new sub-map once `submap_length_m` have been travelled in this one, or when
    /// the high level asked for one (see [`crate::slam::highlevel::handover`]): the landmarks
    /// visible now move, the others are dropped with their tracks; `statuses` and `matched`
    /// follow the tracks kept.
    pub(super) fn hand_over_when_due(
        &mut self,
        statuses: &mut Vec<LandmarkStatus>,
        matched: &mut Vec<Option<Vector2<f64>>>,
    ) -> Option<Handover> {
        let position = self.ekf.vehicle().p_submap_m;
        self.travelled_m += (position - self.last_position_m).norm();
        self.last_position_m = position;
        let due = self.cfg.submap_length_m > 0.0 && self.travelled_m >= self.cfg.submap_length_m;
        if !(due || self.handover_requested) {
            return None;
        }
        self.handover_requested = false;
        let keep: Vec<bool> = statuses
            .iter()
            .map(|s| *s != LandmarkStatus::NotVisible)
            .collect();
        let moved: Vec<_> = self
            .tracks
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(t, _)| t.id)
            .collect();
        let previous_landmarks_m: Vec<Vector3<f64>> = self
            .tracks
            .iter()
            .filter_map(|t| self.ekf.landmark(t.id))
            .collect();
        let (previous_from_new, pose_covariance_planar) =
            self.ekf.hand_over(&moved, self.cfg.handover_coupling);
        let new_from_previous = previous_from_new.inverse();
        let tracks = std::mem::take(&mut self.tracks);
        self.tracks = tracks
            .into_iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(mut t, _)| {
                t.submap_from_capture = new_from_previous * t.submap_from_capture;
                t.ray_capture_submap = new_from_previous.rotation * t.ray_capture_submap;
                t
            })
            .collect();
        let mut k = keep.iter();
        statuses.retain(|_| *k.next().unwrap_or(&false));
        let mut k = keep.iter();
        matched.retain(|_| *k.next().unwrap_or(&false));
        let (_, p_start) = compound_planar(
            &planar_pose(&self.start_from_submap),
            &self.start_covariance_planar,
            &planar_pose(&previous_from_new),
            &pose_covariance_planar,
        );
        self.start_from_submap *= previous_from_new;
        self.start_covariance_planar = p_start;
        self.submap += 1;
        self.travelled_m = 0.0;
        self.last_position_m = Vector3::zeros();
        Some(Handover {
            submap: self.submap,
            previous_from_new,
            pose_covariance_planar,
            moved: moved.len(),
            previous_landmarks_m,
        })
    }
}
