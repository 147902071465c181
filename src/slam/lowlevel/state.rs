//! The vehicle state `Xv = (X_rob, q_rob, v_rob, ω)` (thesis eq. 4.1-4.2) and the quaternion
//! algebra every Jacobian of the filter is built from.
//!
//! The filter stores the quaternion as four raw numbers `[w, x, y, z]`. Every function of the
//! state reads it through [`VehicleState::from_vector`], which divides by `|q|`, so the functions
//! the filter differentiates are `g(q / |q|)`; their exact Jacobians with respect to the raw
//! components are the ones of the unit-quaternion formulas times the normalisation Jacobian
//! `∂(q/|q|)/∂q = I − q·qᵀ` (at `|q| = 1`, which the filter maintains). They annihilate the
//! radial direction, so the filter never "measures" or "predicts" the quaternion's norm.

use nalgebra::{
    Isometry3, Matrix3, Matrix3x4, Matrix4, Matrix4x3, Quaternion, RowVector4, SVector,
    Translation3, UnitQuaternion, Vector3, Vector4,
};

/// Size of the vehicle block `Xv` (eq. 4.1).
pub const VEHICLE_DIM: usize = 13;
/// Size of the pose `Xp = (X_rob, q_rob)` (eq. 4.90).
pub const POSE_DIM: usize = 7;
/// Size of one landmark `Y_i` (eq. 4.3).
pub const LANDMARK_DIM: usize = 3;
/// Offset of `X_rob` (sub-map position, metres) in the state vector.
pub const POSITION: usize = 0;
/// Offset of `q_rob = [w, x, y, z]` (sub-map from vehicle).
pub const QUATERNION: usize = 3;
/// Offset of `v_rob` (sub-map frame, m/s).
pub const VELOCITY: usize = 7;
/// Offset of `ω` (vehicle frame, rad/s).
pub const ANGULAR_VELOCITY: usize = 10;

/// A landmark's stable name; the filter maps it to a slot of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LandmarkId(pub u32);

impl std::fmt::Display for LandmarkId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "L{}", self.0)
    }
}

/// `Xv` (eq. 4.1): position and velocity in the sub-map frame, orientation
/// `R(q_rob)` rotating vehicle-frame vectors into the sub-map frame, angular velocity in the
/// vehicle frame (so `q ← q ⊗ q(ω·Δt)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    pub p_submap_m: Vector3<f64>,
    pub q_submap_from_vehicle: UnitQuaternion<f64>,
    pub v_submap_mps: Vector3<f64>,
    pub w_vehicle_radps: Vector3<f64>,
}

impl VehicleState {
    /// At the sub-map origin, identity orientation, with the given velocities (the thesis starts
    /// with a small non-zero velocity, §4.9).
    pub fn at_origin(v_submap_mps: Vector3<f64>, w_vehicle_radps: Vector3<f64>) -> Self {
        Self {
            p_submap_m: Vector3::zeros(),
            q_submap_from_vehicle: UnitQuaternion::identity(),
            v_submap_mps,
            w_vehicle_radps,
        }
    }

    /// `[X(3), q(4: w, x, y, z), v(3), ω(3)]`.
    pub fn to_vector(&self) -> SVector<f64, VEHICLE_DIM> {
        let mut x = SVector::<f64, VEHICLE_DIM>::zeros();
        x.fixed_rows_mut::<3>(POSITION).copy_from(&self.p_submap_m);
        x.fixed_rows_mut::<4>(QUATERNION)
            .copy_from(&quaternion_to_wxyz(&self.q_submap_from_vehicle));
        x.fixed_rows_mut::<3>(VELOCITY)
            .copy_from(&self.v_submap_mps);
        x.fixed_rows_mut::<3>(ANGULAR_VELOCITY)
            .copy_from(&self.w_vehicle_radps);
        x
    }

    /// Reads `[X, q, v, ω]`, dividing `q` by its norm.
    pub fn from_vector(x: &SVector<f64, VEHICLE_DIM>) -> Self {
        Self::from_slice(x.as_slice())
    }

    /// As [`Self::from_vector`] from the first 13 numbers of `x` (panics if shorter).
    pub fn from_slice(x: &[f64]) -> Self {
        let v3 = |o: usize| Vector3::new(x[o], x[o + 1], x[o + 2]);
        let q = Vector4::new(
            x[QUATERNION],
            x[QUATERNION + 1],
            x[QUATERNION + 2],
            x[QUATERNION + 3],
        );
        Self {
            p_submap_m: v3(POSITION),
            q_submap_from_vehicle: quaternion_from_wxyz(&q),
            v_submap_mps: v3(VELOCITY),
            w_vehicle_radps: v3(ANGULAR_VELOCITY),
        }
    }

    /// `T = [R(q) | X]`: maps vehicle-frame points into the sub-map frame.
    pub fn submap_from_vehicle(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.p_submap_m),
            self.q_submap_from_vehicle,
        )
    }

    /// `R(q)` (eq. 4.92).
    pub fn rotation(&self) -> Matrix3<f64> {
        self.q_submap_from_vehicle.to_rotation_matrix().into_inner()
    }

    /// The quaternion as `[w, x, y, z]`.
    pub fn q_wxyz(&self) -> Vector4<f64> {
        quaternion_to_wxyz(&self.q_submap_from_vehicle)
    }
}

/// `[w, x, y, z]` of a unit quaternion.
pub fn quaternion_to_wxyz(q: &UnitQuaternion<f64>) -> Vector4<f64> {
    Vector4::new(q.w, q.i, q.j, q.k)
}

/// `q / |q|` from `[w, x, y, z]`; the identity for a zero or non-finite norm.
pub fn quaternion_from_wxyz(q: &Vector4<f64>) -> UnitQuaternion<f64> {
    let norm = q.norm();
    if !(norm.is_finite() && norm > 0.0) {
        return UnitQuaternion::identity();
    }
    UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]) / norm)
}

/// `M_L(a)` with `a ⊗ b = M_L(a)·b` (Hamilton product, `[w, x, y, z]`).
pub fn left_product_matrix(a: &Vector4<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (a[0], a[1], a[2], a[3]);
    Matrix4::new(w, -x, -y, -z, x, w, -z, y, y, z, w, -x, z, -y, x, w)
}

/// `M_R(b)` with `a ⊗ b = M_R(b)·a`.
pub fn right_product_matrix(b: &Vector4<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (b[0], b[1], b[2], b[3]);
    Matrix4::new(w, -x, -y, -z, x, w, z, -y, y, -z, w, x, z, y, -x, w)
}

/// `I − q·qᵀ`: the Jacobian of `q/|q|` at a unit `q`.
pub fn normalisation_jacobian(q: &Vector4<f64>) -> Matrix4<f64> {
    Matrix4::identity() - q * q.transpose()
}

/// `q(θ) = [cos(|θ|/2), sin(|θ|/2)·θ/|θ|]` (the rotation vector as a quaternion, eq. 4.15) and
/// its exact Jacobian `∂q/∂θ` (4x3):
/// `∂w/∂θ = −s/2·θᵀ`, `∂r/∂θ = s·I + c·θ·θᵀ` with `s = sin(a/2)/a`,
/// `c = (cos(a/2)/2 − s)/a²`, `a = |θ|`. Near `a = 0` both use their Taylor series
/// (`s = 1/2 − a²/48 + a⁴/3840 − a⁶/645120`, `c = −1/24 + a²/960 − a⁴/107520`), exact to
/// rounding below `a = 10⁻²`.
pub fn quaternion_from_rotation_vector(theta: &Vector3<f64>) -> (Vector4<f64>, Matrix4x3<f64>) {
    let a2 = theta.norm_squared();
    let a = a2.sqrt();
    let (s, c, cos_half) = if a < 1e-2 {
        let a4 = a2 * a2;
        (
            0.5 - a2 / 48.0 + a4 / 3840.0 - a4 * a2 / 645_120.0,
            -1.0 / 24.0 + a2 / 960.0 - a4 / 107_520.0,
            1.0 - a2 / 8.0 + a4 / 384.0 - a4 * a2 / 46_080.0,
        )
    } else {
        let (sin_half, cos_half) = (0.5 * a).sin_cos();
        let s = sin_half / a;
        (s, (0.5 * cos_half - s) / a2, cos_half)
    };
    let q = Vector4::new(cos_half, s * theta.x, s * theta.y, s * theta.z);
    let mut j = Matrix4x3::zeros();
    j.set_row(0, &(-0.5 * s * theta.transpose()));
    j.fixed_rows_mut::<3>(1)
        .copy_from(&(Matrix3::identity() * s + theta * theta.transpose() * c));
    (q, j)
}

/// `∂(R(q)·v)/∂q` (3x4) for a unit `q`, through the normalisation: with eq. 4.92 written as
/// `R(q)·v = (w² − rᵀr)·v + 2(rᵀv)·r + 2w·(r × v)`, `r = (x, y, z)`,
/// `∂/∂w = 2w·v + 2r × v`, `∂/∂r = −2v·rᵀ + 2r·vᵀ + 2(rᵀv)·I − 2w·[v]×`, then times `I − q·qᵀ`.
pub fn d_rotate_d_quaternion(q: &Vector4<f64>, v: &Vector3<f64>) -> Matrix3x4<f64> {
    rotate_jacobian(q, v, 1.0)
}

/// `∂(R(q)ᵀ·v)/∂q` (3x4) for a unit `q`, through the normalisation: as
/// [`d_rotate_d_quaternion`] with `w → −w` in the cross-product terms
/// (`R(q)ᵀ = R(q*)`).
pub fn d_rotate_transpose_d_quaternion(q: &Vector4<f64>, v: &Vector3<f64>) -> Matrix3x4<f64> {
    rotate_jacobian(q, v, -1.0)
}

fn rotate_jacobian(q: &Vector4<f64>, v: &Vector3<f64>, sign: f64) -> Matrix3x4<f64> {
    let w = q[0];
    let r = Vector3::new(q[1], q[2], q[3]);
    let d_w = 2.0 * w * v + 2.0 * sign * r.cross(v);
    let d_r =
        -2.0 * v * r.transpose() + 2.0 * r * v.transpose() + Matrix3::identity() * (2.0 * r.dot(v))
            - v.cross_matrix() * (2.0 * sign * w);
    let mut j = Matrix3x4::zeros();
    j.set_column(0, &d_w);
    j.fixed_columns_mut::<3>(1).copy_from(&d_r);
    j * normalisation_jacobian(q)
}

/// Heading about the vertical axis up = −y: `ψ = atan2(−f_x, f_z)` with `f = R(q)·e_z` the
/// forward axis; positive turns left (counter-clockwise seen from above).
pub fn yaw_rad(q: &UnitQuaternion<f64>) -> f64 {
    let f = q * Vector3::z();
    (-f.x).atan2(f.z)
}

/// `∂ψ/∂q` (1x4, through the normalisation) of [`yaw_rad`].
pub fn d_yaw_d_quaternion(q: &Vector4<f64>) -> RowVector4<f64> {
    let f = quaternion_from_wxyz(q) * Vector3::z();
    let denom = f.x * f.x + f.z * f.z;
    if denom <= f64::MIN_POSITIVE {
        return RowVector4::zeros();
    }
    // ψ = atan2(−f_x, f_z): ∂ψ/∂f = (−f_z, 0, f_x) / (f_x² + f_z²).
    let d_psi_d_f = nalgebra::RowVector3::new(-f.z, 0.0, f.x) / denom;
    d_psi_d_f * d_rotate_d_quaternion(q, &Vector3::z())
}

#[cfg(test)]
mod tests;
