//! The mass–spring thread model (the model the paper argues against, kept to compare with):
//! point masses at the nodes, an axial spring between consecutive nodes of a thread.
//!
//! With `d = x_j − x_i`, `L = |d|`, `n = d/L`, rest length `l`, stiffness `k = EA/l` and
//! Kelvin–Voigt rate `c = EA α / l`:
//!
//! ```text
//! T = k (L − l) + c n·(v_j − v_i)      (T = 0 where a slack spring has L < l)
//! f_j = −T n = −f_i                    (internal force on node j: r_j = +T n)
//! U = k (L − l)² / 2
//! ∂(T n)/∂x_j = k n nᵀ + (T/L)(I − n nᵀ) + (c/L) n (v_j − v_i)ᵀ (I − n nᵀ)
//! ∂(T n)/∂v_j = c n nᵀ
//! ```
//!
//! The blocks for `i` follow by sign (`K_ii = K_jj = −K_ij`). Engineering strain
//! `L/l − 1` agrees with the cable's Green strain to first order.

use crate::ancf::AxialLaw;
use crate::math::{Mat3, Real, Vec3, outer};

/// One spring's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    /// Rest length `l` (m).
    pub rest: Real,
    /// Axial stiffness `EA` (N).
    pub ea: Real,
    /// Kelvin–Voigt time constant `α` (s).
    pub damping: Real,
    /// `slack`: tension only.
    pub axial: AxialLaw,
}

/// What one spring contributes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringForces {
    /// Strain energy (J).
    pub energy: Real,
    /// Tension `T` (N), negative in compression under the full law.
    pub tension: Real,
    /// Power dissipated by the damper, `c (n·(v_j − v_i))²` (W).
    pub dissipation: Real,
    /// `r_j = T n` (and `r_i = −T n`).
    pub force: Vec3,
    /// `∂r_j/∂x_j` (= `K_ii`, `−K_ij`).
    pub stiffness: Mat3,
    /// `∂r_j/∂v_j` (= `C_ii`, `−C_ij`).
    pub damping: Mat3,
}

impl Spring {
    /// Forces and Jacobians between `xi`, `xj` moving at `vi`, `vj`.
    pub fn forces(&self, xi: Vec3, xj: Vec3, vi: Vec3, vj: Vec3) -> SpringForces {
        let d = xj - xi;
        let len = d.length();
        let zero = SpringForces {
            energy: 0.0,
            tension: 0.0,
            dissipation: 0.0,
            force: Vec3::ZERO,
            stiffness: Mat3::ZERO,
            damping: Mat3::ZERO,
        };
        if len == 0.0 || (self.axial == AxialLaw::Slack && len < self.rest) {
            return zero;
        }
        let n = d / len;
        let k = self.ea / self.rest;
        let c = k * self.damping;
        let dv = vj - vi;
        let stretch = len - self.rest;
        let tension = k * stretch + c * n.dot(dv);
        let transverse = Mat3::IDENTITY - outer(n, n);
        let stiffness =
            outer(n, n) * k + transverse * (tension / len) + outer(n, transverse * dv) * (c / len);
        SpringForces {
            energy: 0.5 * k * stretch * stretch,
            tension,
            dissipation: c * n.dot(dv).powi(2),
            force: n * tension,
            stiffness,
            damping: outer(n, n) * c,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both Jacobians against central differences of the force, taut and damped.
    #[test]
    fn jacobians_match_finite_differences() {
        let s = Spring {
            rest: 0.5,
            ea: 1e3,
            damping: 0.01,
            axial: AxialLaw::Slack,
        };
        let (xi, vi) = (Vec3::new(0.1, -0.2, 0.05), Vec3::new(0.3, 0.1, -0.2));
        let (xj, vj) = (Vec3::new(0.55, 0.1, 0.2), Vec3::new(-0.4, 0.5, 0.1));
        let f = s.forces(xi, xj, vi, vj);
        assert!(f.tension > 0.0);
        let h = 1e-7;
        for a in 0..3 {
            let mut e = Vec3::ZERO;
            e[a] = h;
            let dk = (s.forces(xi, xj + e, vi, vj).force - s.forces(xi, xj - e, vi, vj).force)
                / (2.0 * h);
            let dc = (s.forces(xi, xj, vi, vj + e).force - s.forces(xi, xj, vi, vj - e).force)
                / (2.0 * h);
            assert!(
                (dk - f.stiffness.col(a)).length() < 1e-6 * f.stiffness.col(a).length().max(1.0)
            );
            assert!((dc - f.damping.col(a)).length() < 1e-6 * f.damping.col(a).length().max(1.0));
            // The force derives from the energy (undamped).
            let still = Spring { damping: 0.0, ..s };
            let du = (still.forces(xi, xj + e, vi, vj).energy
                - still.forces(xi, xj - e, vi, vj).energy)
                / (2.0 * h);
            assert!((du - still.forces(xi, xj, vi, vj).force[a]).abs() < 1e-5);
        }
    }

    #[test]
    fn slack_springs_carry_no_compression_and_full_ones_do() {
        let (xi, xj) = (Vec3::ZERO, Vec3::new(0.4, 0.0, 0.0));
        let mut s = Spring {
            rest: 0.5,
            ea: 1e3,
            damping: 0.0,
            axial: AxialLaw::Slack,
        };
        assert_eq!(s.forces(xi, xj, Vec3::ZERO, Vec3::ZERO).tension, 0.0);
        s.axial = AxialLaw::Full;
        let t = s.forces(xi, xj, Vec3::ZERO, Vec3::ZERO).tension;
        assert!((t - 1e3 / 0.5 * (0.4 - 0.5)).abs() < 1e-12);
    }
}
