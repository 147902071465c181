//! What one frame's fusion asks of the high level, applied by the high level's owner (the
//! estimator): the fusion reads the high level and never writes it.

use crate::slam::graph::Pose2;
use crate::slam::highlevel::frame::{scaled, GraphRequest, HighLevel, HighLevelFrame};
use crate::slam::highlevel::handover::planar_pose;
use crate::slam::lowlevel::estimate::LocalEstimate;
use nalgebra::Matrix3;

/// What one frame's fusion asks of the high level ([`super::GpsFusion::on_estimate`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[must_use = "the fusion's step changes nothing until applied"]
pub struct FusionStep {
    /// Added to the new node's odometry covariance, and to its edge in the graph.
    pub odometry_floor: Option<Matrix3<f64>>,
    /// Metres of world per metre of vision odometry, from now on.
    pub odometry_scale: Option<f64>,
    /// The new node's fused world pose and covariance.
    pub anchor: Option<(Pose2, Matrix3<f64>)>,
    /// The position restarted from a refused fix, and why (nothing for the high level to do:
    /// the anchor carries the new pose; the caller reports it).
    pub reset: Option<super::FusionReset>,
}

impl FusionStep {
    /// Applies the step to the frame's high level: the floor on the node's odometry request,
    /// the new scale, the anchor (the node placed, later ones re-chained, the request for the
    /// graph) and the vehicle re-placed through the anchored node,
    /// `world_from_vehicle = world_from_node ∘ s·node_from_vehicle`.
    pub fn apply(self, e: &LocalEstimate, front: &mut HighLevel, frame: &mut HighLevelFrame) {
        if let Some(floor) = self.odometry_floor {
            for r in &mut frame.requests {
                if let GraphRequest::Node { node, odometry, .. } = r {
                    if *node == frame.node {
                        odometry.covariance += floor;
                    }
                }
            }
        }
        if let Some(scale) = self.odometry_scale {
            front.set_odometry_scale(scale);
        }
        if let Some((pose, cov)) = self.anchor {
            frame.requests.push(front.anchor(frame.node, pose, cov));
            let local = Pose2::from_vector(&planar_pose(&e.submap_from_vehicle));
            frame.world_from_vehicle = pose.compose(&scaled(local, front.odometry_scale()));
        }
    }
}
