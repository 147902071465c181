//! A stored route map's constraints seen by the frame side: the world frame placed by a
//! relocalisation (instead of the first fixes), and the node covariance a map constraint
//! brings down.

use super::GpsFusion;
use crate::slam::graph::Pose2;
use nalgebra::{Matrix3, Vector3};

impl GpsFusion {
    /// Places the world frame on the tangent plane by a route map's relocalisation (the map's
    /// plane is the tangent plane of the estimator's origin), unless the fixes already did.
    pub fn align_from_map(&mut self, enu_from_world: Pose2, t_s: f64) -> bool {
        if self.enu_from_world.is_some() {
            return false;
        }
        self.enu_from_world = Some(enu_from_world);
        self.stats.aligned_at_s = Some(t_s);
        true
    }

    /// Re-places the world frame by a route map (its first confirmed matches disagree with
    /// the fixes' alignment: a multipath jump among the first fixes tilts the fit, the map's
    /// fingerprints do not). The anchors already in the graph keep their old placement; MLR
    /// weighs them against the map's from here on.
    pub fn realign_from_map(&mut self, enu_from_world: Pose2, t_s: f64) {
        self.enu_from_world = Some(enu_from_world);
        self.stats.aligned_at_s = Some(t_s);
    }

    /// A map constraint on a node `travelled_since_m` behind the current one, with covariance
    /// `C` (world frame): the current node's covariance becomes `C` grown by the odometry's
    /// floor over that path, `C + diag((f·d)², (f·d)², (f_ψ·d)²)` (the same floor
    /// [`GpsFusion::on_estimate`] gives each sub-map), when that is smaller than what the
    /// chain since the last fix gives.
    pub fn on_map_constraint(&mut self, covariance_world: &Matrix3<f64>, travelled_since_m: f64) {
        let d = travelled_since_m.max(0.0);
        let f = self.cfg.odometry_sigma_fraction * d;
        let f_psi = self.cfg.odometry_yaw_sigma_rad_per_m * d;
        let grown =
            covariance_world + Matrix3::from_diagonal(&Vector3::new(f * f, f * f, f_psi * f_psi));
        if self.node_cov == Matrix3::zeros() || grown.trace() < self.node_cov.trace() {
            self.node_cov = grown;
        }
    }

    /// The current node's covariance in the world frame (zero before the alignment).
    pub fn node_covariance(&self) -> &Matrix3<f64> {
        &self.node_cov
    }
}
