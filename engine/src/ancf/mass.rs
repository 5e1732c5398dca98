//! The constant consistent mass matrix `M_e = ρ A l ∫₀¹ Sᵀ S dξ` (docs/theory.md §1).
//!
//! Because `S = [S1 I₃, S2 I₃, S3 I₃, S4 I₃]`, `M_e = m ⊗ I₃` with a scalar 4×4 matrix `m`;
//! 4-point Gauss integrates `S_k S_m` (degree 6) exactly.

use super::Shape;
use crate::math::{GAUSS4, Real};

/// The scalar 4×4 factor `m` of `M_e = m ⊗ I₃` for line density `rho_a` and length `l`.
pub fn element_mass(rho_a: Real, l: Real) -> [[Real; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (&xi, &w) in GAUSS4.points.iter().zip(&GAUSS4.weights) {
        let sh = Shape::at(xi, l);
        for (k, row) in m.iter_mut().enumerate() {
            for (mm, v) in row.iter_mut().enumerate() {
                *v += rho_a * l * w * sh.s[k] * sh.s[mm];
            }
        }
    }
    m
}

/// The HRZ lumped (diagonal) mass (Hinton, Rock & Zienkiewicz 1976): the diagonal of `m`
/// scaled so the translational masses sum to the element's mass `ρ A l`: `ρAl/2` per node and
/// `ρAl · l²/78` per gradient slot (`(l²/105) · 35/26`). Diagonal, so an explicit step needs
/// no factorization; its effect on accuracy is measured in docs/tradeoff.md.
pub fn element_mass_lumped(rho_a: Real, l: Real) -> [Real; 4] {
    let m = element_mass(rho_a, l);
    let scale = rho_a * l / (m[0][0] + m[2][2]);
    [0, 1, 2, 3].map(|k| m[k][k] * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lumped_mass_keeps_the_total_and_the_hrz_ratios() {
        let (rho_a, l) = (1.3, 0.8);
        let d = element_mass_lumped(rho_a, l);
        assert!((d[0] + d[2] - rho_a * l).abs() < 1e-15);
        assert!((d[1] - rho_a * l * l * l / 78.0).abs() < 1e-15);
        assert!((d[1] - d[3]).abs() < 1e-15);
    }

    /// Closed form of the cubic Hermite consistent mass (e.g. Przemieniecki, or any FE text).
    #[test]
    fn matches_closed_form() {
        let (rho_a, l) = (1.3, 0.8);
        let c = rho_a * l;
        let exact = [
            [13.0 / 35.0, 11.0 * l / 210.0, 9.0 / 70.0, -13.0 * l / 420.0],
            [
                11.0 * l / 210.0,
                l * l / 105.0,
                13.0 * l / 420.0,
                -l * l / 140.0,
            ],
            [9.0 / 70.0, 13.0 * l / 420.0, 13.0 / 35.0, -11.0 * l / 210.0],
            [
                -13.0 * l / 420.0,
                -l * l / 140.0,
                -11.0 * l / 210.0,
                l * l / 105.0,
            ],
        ];
        let m = element_mass(rho_a, l);
        for k in 0..4 {
            for j in 0..4 {
                assert!((m[k][j] - c * exact[k][j]).abs() < 1e-15, "m[{k}][{j}]");
            }
        }
    }
}
