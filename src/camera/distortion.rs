//! Brown-Conrady lens model with 2 radial and 2 tangential terms (thesis eq. 4.33-4.34; the same
//! as OpenCV's `k1 k2 p1 p2`), applied to normalised image coordinates of landmarks only.

use nalgebra::{Matrix2, Vector2};

/// Distortion coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
}

impl Distortion {
    /// The thesis's measured wide-angle lens (eq. 4.33-4.34 example values).
    pub const THESIS: Distortion = Distortion {
        k1: -0.31307,
        k2: 0.09325,
        p1: -0.0002,
        p2: 0.0,
    };

    /// `x_d = x(1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2x²)`,
    /// `y_d = y(1 + k1 r² + k2 r⁴) + p1 (r² + 2y²) + 2 p2 x y`, `r² = x² + y²` (eq. 4.33-4.34).
    pub fn distort(&self, xn: Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        Vector2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// `∂x_d/∂x_n` (2x2), the distortion part of the projection Jacobian (eq. 4.36-4.41).
    pub fn d_distorted_d_normalised(&self, xn: Vector2<f64>) -> Matrix2<f64> {
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        // ∂radial/∂x = (2 k1 + 4 k2 r²)·x, likewise for y.
        let dr = 2.0 * self.k1 + 4.0 * self.k2 * r2;
        let dxd_dx = radial + x * dr * x + 2.0 * self.p1 * y + self.p2 * 6.0 * x;
        let dxd_dy = x * dr * y + 2.0 * self.p1 * x + self.p2 * 2.0 * y;
        let dyd_dx = y * dr * x + self.p1 * 2.0 * x + 2.0 * self.p2 * y;
        let dyd_dy = radial + y * dr * y + self.p1 * 6.0 * y + 2.0 * self.p2 * x;
        Matrix2::new(dxd_dx, dxd_dy, dyd_dx, dyd_dy)
    }

    /// Inverse of [`Distortion::distort`]: the thesis's fixed-point iteration
    /// `x ← (x_d − δ_t(x)) / (1 + k1 r² + k2 r⁴)` (eq. 4.72-4.73) from `x = x_d`, finished with
    /// Newton steps on `distort(x) − x_d` (the fixed point converges slowly at wide angles).
    /// Once within `tol` one more Newton step is taken and kept if it lowers the residual; Newton
    /// converges quadratically, so this squares the residual (a 1e-6 px tolerance ends at machine
    /// precision, which triangulation and its finite-difference tests rely on).
    /// Returns `None` if it does not converge to `tol` (normalised units).
    pub fn undistort(&self, xd: Vector2<f64>, tol: f64) -> Option<Vector2<f64>> {
        let mut x = xd;
        for _ in 0..8 {
            let (u, v) = (x.x, x.y);
            let r2 = u * u + v * v;
            let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
            if radial.abs() < 1e-6 {
                break;
            }
            let dx = 2.0 * self.p1 * u * v + self.p2 * (r2 + 2.0 * u * u);
            let dy = self.p1 * (r2 + 2.0 * v * v) + 2.0 * self.p2 * u * v;
            x = Vector2::new((xd.x - dx) / radial, (xd.y - dy) / radial);
        }
        for _ in 0..20 {
            let err = self.distort(x) - xd;
            if err.norm() < tol {
                return Some(self.polish(x, xd, err.norm()));
            }
            let j = self.d_distorted_d_normalised(x);
            x -= j.try_inverse()? * err;
        }
        ((self.distort(x) - xd).norm() < tol).then_some(x)
    }

    /// One Newton step from a converged `x`, kept only if the residual drops below `err_norm`.
    fn polish(&self, x: Vector2<f64>, xd: Vector2<f64>, err_norm: f64) -> Vector2<f64> {
        let Some(j_inv) = self.d_distorted_d_normalised(x).try_inverse() else {
            return x;
        };
        let next = x - j_inv * (self.distort(x) - xd);
        if (self.distort(next) - xd).norm() < err_norm {
            next
        } else {
            x
        }
    }
}
