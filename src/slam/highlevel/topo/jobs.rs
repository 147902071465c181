//! The graph's work as values: what the frame side asks of [`Topo`] and what it answers, so
//! that the graph can run on a worker thread (the daemon, `navgate replay`) or inline (tests)
//! with the same code.

use super::{Odometry, SiftOutcome, Topo};
use crate::slam::graph::Pose2;
use crate::slam::highlevel::fingerprint::FingerprintId;
use crate::vision::GrayImage;
use nalgebra::Matrix3;

/// One job for the graph (nodes come every ~10 m, SIFT fingerprints at turns, anchors with
/// each fused fix).
#[derive(Debug, Clone)]
pub enum GraphJob {
    /// A new node after a hand-over, `travelled_m` from the start.
    Node {
        node: FingerprintId,
        odometry: Odometry,
        travelled_m: f64,
    },
    /// Node `node`'s SIFT fingerprint from this stereo pair, then a loop query and, with a
    /// route map, a query of the map near `map_from_world ∘ world_from_node` (over the whole
    /// route when the live frame is not placed in the map's).
    Sift {
        node: FingerprintId,
        left: GrayImage,
        right: GrayImage,
        map_from_world: Option<Pose2>,
    },
    /// A GPS fix fused into `node`: an edge from the fixed node 0.
    Anchor {
        node: FingerprintId,
        world_from_node: Pose2,
        covariance: Matrix3<f64>,
    },
}

impl GraphJob {
    /// Whether the job may be dropped when the graph lags (a SIFT fingerprint only: a node or
    /// an anchor missing would break the graph's chain).
    pub fn droppable(&self) -> bool {
        matches!(self, GraphJob::Sift { .. })
    }
}

/// What the graph answers: a SIFT fingerprint's outcome (with MLR's first step after a loop),
/// or a further step's correction while a loop or an anchor converges.
#[derive(Debug, Clone)]
pub enum GraphNews {
    Sift(SiftOutcome),
    /// `world_from_node` of every node after one more MLR step.
    Refined(Vec<Pose2>),
}

impl Topo {
    /// Does one job; a SIFT fingerprint answers with its outcome.
    pub fn run_job(&mut self, job: GraphJob) -> Option<GraphNews> {
        match job {
            GraphJob::Node {
                node,
                odometry,
                travelled_m,
            } => {
                let added = self.add_node(&odometry, travelled_m);
                debug_assert_eq!(added, node.index(), "nodes arrive in order");
                None
            }
            GraphJob::Sift {
                node,
                left,
                right,
                map_from_world,
            } => {
                self.map_from_world = map_from_world;
                Some(GraphNews::Sift(self.add_sift(node.index(), &left, &right)))
            }
            GraphJob::Anchor {
                node,
                world_from_node,
                covariance,
            } => {
                self.add_anchor(node.index(), world_from_node, &covariance);
                None
            }
        }
    }

    /// One more MLR step while a correction converges (see [`Topo::refine`]): what a worker
    /// does when it has no job.
    pub fn idle_step(&mut self) -> Option<GraphNews> {
        self.refine().map(GraphNews::Refined)
    }
}
