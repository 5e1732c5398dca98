//! Cubic Hermite shape functions of the cable element (docs/theory.md §1):
//!
//! ```text
//! S1 = 1 - 3ξ² + 2ξ³     S2 = l (ξ - 2ξ² + ξ³)     S3 = 3ξ² - 2ξ³     S4 = l (ξ³ - ξ²)
//! ```
//!
//! with `ξ = x / l`. `r = Σ S_k e_k`, `r_x = Σ S_k,x e_k`, `r_xx = Σ S_k,xx e_k`.

use super::Coords;
use crate::math::{Real, Vec3};

/// The four shape functions and their first and second derivatives with respect to the
/// reference arc length `x` (not `ξ`), at one point of an element of reference length `l`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// `S_k(ξ)`.
    pub s: [Real; 4],
    /// `∂S_k/∂x = (1/l) ∂S_k/∂ξ`.
    pub dx: [Real; 4],
    /// `∂²S_k/∂x² = (1/l²) ∂²S_k/∂ξ²`.
    pub dxx: [Real; 4],
}

impl Shape {
    /// Evaluate at local coordinate `xi ∈ [0, 1]` of an element of length `l`.
    pub fn at(xi: Real, l: Real) -> Self {
        let x2 = xi * xi;
        let x3 = x2 * xi;
        // One division (the narrowphase evaluates shapes at every closest-point iterate).
        let il = 1.0 / l;
        let il2 = il * il;
        Shape {
            s: [
                1.0 - 3.0 * x2 + 2.0 * x3,
                l * (xi - 2.0 * x2 + x3),
                3.0 * x2 - 2.0 * x3,
                l * (x3 - x2),
            ],
            dx: [
                (6.0 * x2 - 6.0 * xi) * il,
                1.0 - 4.0 * xi + 3.0 * x2,
                (6.0 * xi - 6.0 * x2) * il,
                3.0 * x2 - 2.0 * xi,
            ],
            dxx: [
                (12.0 * xi - 6.0) * il2,
                (6.0 * xi - 4.0) * il,
                (6.0 - 12.0 * xi) * il2,
                (6.0 * xi - 2.0) * il,
            ],
        }
    }

    /// `r(ξ)`.
    #[inline]
    pub fn position(&self, e: &Coords) -> Vec3 {
        combine(&self.s, e)
    }

    /// `r_x(ξ)`.
    #[inline]
    pub fn gradient(&self, e: &Coords) -> Vec3 {
        combine(&self.dx, e)
    }

    /// `r_xx(ξ)`.
    #[inline]
    pub fn curvature_vector(&self, e: &Coords) -> Vec3 {
        combine(&self.dxx, e)
    }
}

#[inline]
fn combine(c: &[Real; 4], e: &Coords) -> Vec3 {
    e[0] * c[0] + e[1] * c[1] + e[2] * c[2] + e[3] * c[3]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_nodal_values_and_derivatives() {
        let l = 0.7;
        let e = [
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(1.0, -0.5, 0.2),
            Vec3::new(0.6, 0.4, -0.1),
            Vec3::new(0.3, 0.9, 0.1),
        ];
        let a = Shape::at(0.0, l);
        let b = Shape::at(1.0, l);
        assert!((a.position(&e) - e[0]).length() < 1e-15);
        assert!((a.gradient(&e) - e[1]).length() < 1e-15);
        assert!((b.position(&e) - e[2]).length() < 1e-15);
        assert!((b.gradient(&e) - e[3]).length() < 1e-14);
    }

    /// `S_3 = 1 − S_1`: the kernels copy slot 2's force and stiffness from slot 0's
    /// (`element::OWN_SLOTS`), the same values as summing them while this holds exactly (`==`:
    /// a zero may differ in sign).
    #[test]
    fn second_position_derivatives_are_the_first_negated_exactly() {
        for &l in &[0.05, 0.37, 1.0 / 3.0] {
            for k in 0..=20 {
                let sh = Shape::at(k as Real / 20.0, l);
                assert_eq!(sh.dx[2], -sh.dx[0], "dx at {k}/20, l = {l}");
                assert_eq!(sh.dxx[2], -sh.dxx[0], "dxx at {k}/20, l = {l}");
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let l = 0.37;
        for &xi in &[0.1, 0.45, 0.8] {
            let h = 1e-6;
            let p = Shape::at(xi + h, l);
            let m = Shape::at(xi - h, l);
            let c = Shape::at(xi, l);
            for k in 0..4 {
                let dx = (p.s[k] - m.s[k]) / (2.0 * h * l);
                let dxx = (p.dx[k] - m.dx[k]) / (2.0 * h * l);
                assert!((dx - c.dx[k]).abs() < 1e-7, "dS{k}/dx at {xi}");
                assert!((dxx - c.dxx[k]).abs() < 1e-5, "d2S{k}/dx2 at {xi}");
            }
        }
    }
}
