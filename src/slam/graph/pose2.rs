//! Planar poses `(x, z, θ)` (thesis eq. 5.15-5.17) and their SE(2) algebra.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use std::f64::consts::{PI, TAU};

/// A pose in the ground plane: position `(x, z)` in metres, heading `theta` in radians about the
/// vertical axis; `world_from_node` when it is a node's estimate, `i_from_j` when a measurement.
/// g2o, TORO and iSAM files call the second coordinate `y`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    pub x: f64,
    pub z: f64,
    pub theta: f64,
}

/// `a` wrapped to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// `R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]]`.
/// A planar pose covariance carried through a rotation of the plane by `θ`: `J·C·Jᵀ`,
/// `J = diag(R(θ), 1)`.
pub fn rotated_covariance(c: &Matrix3<f64>, theta: f64) -> Matrix3<f64> {
    let (s, co) = theta.sin_cos();
    let j = Matrix3::new(co, -s, 0.0, s, co, 0.0, 0.0, 0.0, 1.0);
    j * c * j.transpose()
}

pub fn rotation(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

impl Pose2 {
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        z: 0.0,
        theta: 0.0,
    };

    pub fn new(x: f64, z: f64, theta: f64) -> Self {
        Self { x, z, theta }
    }

    /// `(x, z)` in metres.
    pub fn translation(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.z)
    }

    /// `R(θ)`.
    pub fn rotation(&self) -> Matrix2<f64> {
        rotation(self.theta)
    }

    /// `a ∘ b = (t_a + R_a·t_b, wrap(θ_a + θ_b))`.
    pub fn compose(&self, b: &Pose2) -> Pose2 {
        let t = self.translation() + self.rotation() * b.translation();
        Pose2::new(t.x, t.y, wrap_angle(self.theta + b.theta))
    }

    /// `a⁻¹ = (−R_aᵀ·t_a, −θ_a)`.
    pub fn inverse(&self) -> Pose2 {
        let t = -(self.rotation().transpose() * self.translation());
        Pose2::new(t.x, t.y, wrap_angle(-self.theta))
    }

    /// `a⁻¹ ∘ b`: `b` seen from `a` (`a_from_b` given `world_from_a`, `world_from_b`).
    pub fn between(&self, b: &Pose2) -> Pose2 {
        let t = self.rotation().transpose() * (b.translation() - self.translation());
        Pose2::new(t.x, t.y, wrap_angle(b.theta - self.theta))
    }

    /// `t2v`: `(x, z, θ)`.
    pub fn to_vector(&self) -> Vector3<f64> {
        Vector3::new(self.x, self.z, self.theta)
    }

    /// `v2t`, angle kept as given.
    pub fn from_vector(v: &Vector3<f64>) -> Pose2 {
        Pose2::new(v.x, v.y, v.z)
    }

    /// The additive update of the parameters: `(x + δx, z + δz, wrap(θ + δθ))`.
    pub fn plus(&self, d: &Vector3<f64>) -> Pose2 {
        Pose2::new(self.x + d.x, self.z + d.y, wrap_angle(self.theta + d.z))
    }
}
