//! Sub-map hand-over (thesis §5.1, eq. 5.4-5.6) and the coupling summation of planar poses
//! (eq. 5.1-5.3).
//!
//! At a hand-over the vehicle's pose becomes the origin of a new sub-map. With `R = R(q)` and
//! `X` the vehicle's pose in the old sub-map, the new state is
//!
//! `X' = 0, q' = 1, v' = Rᵀ·v, ω' = ω, Y'_i = Rᵀ·(Y_i − X)` for the landmarks moved,
//!
//! and `P' = G·P·Gᵀ` with `G = ∂x'/∂x`: the pose rows of `G` are zero, so the vehicle starts
//! with zero pose covariance and each moved landmark carries its uncertainty relative to the
//! vehicle (common-root coupling). The old pose `(X, q)` with its covariance is the edge from
//! the old sub-map's origin to the new one.
//!
//! Why it is in the high level although the low level calls it: the hand-over and the coupling
//! summation are the thesis's ch. 5 (§5.1, eq. 5.1-5.6), the hierarchy's seam between
//! sub-maps. The low level's step only decides when a sub-map ends
//! ([`crate::slam::lowlevel::step`]) and hands its filter over; the edges and the chained
//! covariances are what the high level builds its nodes, its loop search region
//! ([`super::topo`]) and the GPS fusion's prediction ([`crate::slam::fusion::frame`]) from.

use crate::slam::lowlevel::config::HandoverCoupling;
use crate::slam::lowlevel::ekf::Ekf;
use crate::slam::lowlevel::state::{
    d_rotate_transpose_d_quaternion, yaw_rad, LandmarkId, VehicleState, ANGULAR_VELOCITY,
    LANDMARK_DIM, POSITION, QUATERNION, VEHICLE_DIM, VELOCITY,
};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3};

/// The edge a hand-over leaves: where the new sub-map's origin is in the old one.
#[derive(Debug, Clone, PartialEq)]
pub struct Handover {
    /// Index of the new sub-map (the first sub-map is 0).
    pub submap: u32,
    /// The new origin in the old sub-map (the vehicle's pose there at the hand-over).
    pub previous_from_new: Isometry3<f64>,
    /// Covariance of the planar `(x, z, ψ)` of `previous_from_new` (m², m·rad, rad²).
    pub pose_covariance_planar: Matrix3<f64>,
    /// Landmarks moved into the new sub-map.
    pub moved: usize,
    /// Every landmark of the old sub-map at the hand-over, in its frame, metres (the map the
    /// high level keeps with the old sub-map's node).
    pub previous_landmarks_m: Vec<Vector3<f64>>,
}

impl Ekf {
    /// Starts a new sub-map at the vehicle (module doc): keeps the landmarks in `moved` (others
    /// are dropped), expressed in the vehicle frame. `coupling` says which covariances the
    /// moved landmarks keep. Returns the old sub-map's pose of the new origin and its planar
    /// covariance.
    pub fn hand_over(
        &mut self,
        moved: &[LandmarkId],
        coupling: HandoverCoupling,
    ) -> (Isometry3<f64>, Matrix3<f64>) {
        let vehicle = self.vehicle();
        let previous_from_new = vehicle.submap_from_vehicle();
        let pose_cov = self.vehicle_pose_covariance_planar();
        let slots: Vec<usize> = self
            .ids
            .iter()
            .enumerate()
            .filter(|(_, id)| moved.contains(id))
            .map(|(k, _)| k)
            .collect();
        let (x_new, g) = handover_map(&vehicle, &self.x, &slots);
        let mut p_new = &g * &self.p * g.transpose();
        if coupling == HandoverCoupling::Thesis {
            keep_landmark_blocks_only(&mut p_new);
        }
        p_new = (&p_new + p_new.transpose()) * 0.5;
        let rot_t = vehicle.rotation().transpose();
        self.first_y = slots
            .iter()
            .map(|&k| rot_t * (self.first_y[k] - vehicle.p_submap_m))
            .collect();
        self.ids = slots.iter().map(|&k| self.ids[k]).collect();
        self.x = x_new;
        self.p = p_new;
        (previous_from_new, pose_cov)
    }
}

/// `x' = g(x)` and `G = ∂g/∂x` of the hand-over (module doc) keeping landmark `slots`.
fn handover_map(
    vehicle: &VehicleState,
    x: &DVector<f64>,
    slots: &[usize],
) -> (DVector<f64>, DMatrix<f64>) {
    let n_new = VEHICLE_DIM + LANDMARK_DIM * slots.len();
    let rot_t = vehicle.rotation().transpose();
    let q = vehicle.q_wxyz();
    let mut x_new = DVector::zeros(n_new);
    let mut g = DMatrix::zeros(n_new, x.len());
    x_new[QUATERNION] = 1.0;
    x_new
        .fixed_rows_mut::<3>(VELOCITY)
        .copy_from(&(rot_t * vehicle.v_submap_mps));
    g.fixed_view_mut::<3, 3>(VELOCITY, VELOCITY)
        .copy_from(&rot_t);
    g.fixed_view_mut::<3, 4>(VELOCITY, QUATERNION)
        .copy_from(&d_rotate_transpose_d_quaternion(&q, &vehicle.v_submap_mps));
    x_new
        .fixed_rows_mut::<3>(ANGULAR_VELOCITY)
        .copy_from(&vehicle.w_vehicle_radps);
    g.fixed_view_mut::<3, 3>(ANGULAR_VELOCITY, ANGULAR_VELOCITY)
        .fill_with_identity();
    for (j, &k) in slots.iter().enumerate() {
        let (o_new, o_old) = (
            VEHICLE_DIM + LANDMARK_DIM * j,
            VEHICLE_DIM + LANDMARK_DIM * k,
        );
        let ray = x.fixed_rows::<3>(o_old) - vehicle.p_submap_m;
        x_new.fixed_rows_mut::<3>(o_new).copy_from(&(rot_t * ray));
        g.fixed_view_mut::<3, 3>(o_new, POSITION)
            .copy_from(&(-rot_t));
        g.fixed_view_mut::<3, 4>(o_new, QUATERNION)
            .copy_from(&d_rotate_transpose_d_quaternion(&q, &ray));
        g.fixed_view_mut::<3, 3>(o_new, o_old).copy_from(&rot_t);
    }
    (x_new, g)
}

/// The thesis's coupling (eq. 5.4-5.6): each moved landmark keeps its own 3x3 block and the
/// velocities theirs; every cross-covariance between them is zeroed (they are "treated as
/// mutually uncorrelated"). A block-diagonal part of a PSD matrix is PSD.
fn keep_landmark_blocks_only(p: &mut DMatrix<f64>) {
    let n = p.nrows();
    let block = |i: usize| {
        if i < VEHICLE_DIM {
            0
        } else {
            1 + (i - VEHICLE_DIM) / LANDMARK_DIM
        }
    };
    for c in 0..n {
        for r in 0..n {
            if block(r) != block(c) {
                p[(r, c)] = 0.0;
            }
        }
    }
}

/// A planar pose `(x, z, ψ)`: a point `a` of the pose's frame is `t + R(ψ)·a` in the outer
/// frame, `R(ψ) = [[cos ψ, −sin ψ], [sin ψ, cos ψ]]` on `(x, z)` (ψ as in
/// [`crate::slam::lowlevel::state::yaw_rad`], positive to the left).
pub fn planar_pose(pose: &Isometry3<f64>) -> Vector3<f64> {
    let t = pose.translation.vector;
    Vector3::new(t.x, t.z, yaw_rad(&pose.rotation))
}

/// Coupling summation (eq. 5.1-5.3): `c = a ⊕ b`, `t_c = t_a + R(ψ_a)·t_b`, `ψ_c = ψ_a + ψ_b`,
/// and `P_c = J_a·P_a·J_aᵀ + J_b·P_b·J_bᵀ` for independent `a` and `b`.
pub fn compound_planar(
    a: &Vector3<f64>,
    p_a: &Matrix3<f64>,
    b: &Vector3<f64>,
    p_b: &Matrix3<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let (c, j_a, j_b) = compound_planar_with_jacobians(a, b);
    (c, j_a * p_a * j_a.transpose() + j_b * p_b * j_b.transpose())
}

/// `a ⊕ b` and its Jacobians `∂/∂a`, `∂/∂b`.
pub fn compound_planar_with_jacobians(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let (s, c) = a.z.sin_cos();
    let out = Vector3::new(a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.z + b.z);
    let j_a = Matrix3::new(
        1.0,
        0.0,
        -s * b.x - c * b.y,
        0.0,
        1.0,
        c * b.x - s * b.y,
        0.0,
        0.0,
        1.0,
    );
    let j_b = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    (out, j_a, j_b)
}

#[cfg(test)]
mod tests;
