//! The ANCF gradient-deficient beam ("cable") element, docs/theory.md §1.
//!
//! An element has 12 nodal coordinates `e = [r_i, r'_i, r_j, r'_j]`, stored as four 3-vector
//! *slots*. The interpolation `r(ξ) = Σ_k S_k(ξ) e_k` is cubic Hermite ([`shape`]).
//!
//! Every strain energy density used here is a function of three invariants of the local
//! derivatives `r_x = ∂r/∂x` and `r_xx = ∂²r/∂x²`:
//!
//! ```text
//! R = r_x·r_x     N = r_x·r_xx     Q = r_xx·r_xx
//! ```
//!
//! (the axial Green strain is `ε = (R-1)/2`; the three bending curvatures are `Q`, `Q - N²/R`
//! and `|r_x × r_xx|²/|r_x|⁶ = (RQ - N²)/R³`). So one kernel ([`element`]) turns the first and
//! second derivatives of a density with respect to `(R, N, Q)` ([`strain`]) into the exact
//! generalized force and the exact tangent stiffness by the chain rule — no finite differences,
//! no per-law hand expansion of 12×12 matrices, and one place to get right.

pub mod element;
pub mod mass;
pub mod shape;
pub mod strain;

pub use element::{
    AxialIntegration, CableElement, ElementJacobian, ElementResidual, LANES,
    element_discrete_gradient, element_forces, element_forces_lanes,
};
pub use mass::element_mass;
pub use shape::Shape;
pub use strain::{AxialLaw, AxialStrain, BendingLaw, DiscreteGradient};

use crate::math::Vec3;

/// The 12 nodal coordinates of one element as four slots `[r_i, r'_i, r_j, r'_j]`.
pub type Coords = [Vec3; 4];
