//! Strain energy densities per unit reference length, as functions of the invariants
//! `R = r_x·r_x`, `N = r_x·r_xx`, `Q = r_xx·r_xx` (see the module docs of [`super`]).
//!
//! Each law returns the density `ψ`, its gradient `(ψ_R, ψ_N, ψ_Q)` and its Hessian; the element
//! kernel applies the chain rule. The formulas (docs/theory.md §1):
//!
//! | law | `ψ` |
//! |---|---|
//! | axial, full | `EA/2 ε²`, `ε = (R-1)/2` (Green) or `ε = √R − 1` (engineering) |
//! | axial, slack | `EA/2 max(ε, 0)²` (tension only; its Jacobian is the tension branch) |
//! | bending, linear | `EI/2 Q` |
//! | bending, paper | `EI/2 (Q - N²/R)` (the seed's eq. 10: `r_xx` normal to the tangent) |
//! | bending, exact | `EI/2 (Q/R² - N²/R³) = EI/2 |r_x × r_xx|²/|r_x|⁶` |
//! | bending, material | `EI/2 (Q/R - N²/R²) = EI/2 |r_x × r_xx|²/|r_x|⁴` (Exudyn's cable) |

//!
//! The laws are generic over [`Number`] (one scalar, or four elements' lanes) and written with
//! the scalar factors on the right of each product (`eps * (0.5 * ea)`): IEEE products and
//! sums are commutative to the bit, so the order of the operations, not the operands, is
//! what has to be the same in both kernels.

use crate::math::{Number, Real};
use serde::{Deserialize, Serialize};

/// A density and its first and second derivatives with respect to `(R, N, Q)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Density<T = Real> {
    /// `ψ`, energy per unit reference length.
    pub psi: T,
    /// `(∂ψ/∂R, ∂ψ/∂N, ∂ψ/∂Q)`.
    pub d: [T; 3],
    /// The symmetric Hessian with respect to `(R, N, Q)`.
    pub dd: [[T; 3]; 3],
}

impl<T: Number> Density<T> {
    /// All zero.
    pub fn zero() -> Self {
        let z = T::splat(0.0);
        Density {
            psi: z,
            d: [z; 3],
            dd: [[z; 3]; 3],
        }
    }
}

impl Default for Density {
    fn default() -> Self {
        Density::zero()
    }
}

/// The axial constitutive law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxialLaw {
    /// Linear in Green strain, in tension and compression.
    #[default]
    Full,
    /// Tension only (`σ = E max(ε, 0)`): a thread cannot push. Makes a folded net stress-free.
    /// At `ε = 0` exactly the tangent is the tension branch (so Newton can start from rest).
    Slack,
}

/// The bending model: how much of the curvature the energy sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BendingLaw {
    /// No bending stiffness (a string). The bending kernel does not run.
    None,
    /// `κ² ≈ r_xx·r_xx`: a constant stiffness matrix, precomputed per element.
    Linear,
    /// `κ² = r_xx·r_xx - (r_x·r_xx)²/(r_x·r_x)`: the paper's model.
    Paper,
    /// `κ = |r_x × r_xx| / |r_x|³`: the exact curvature of the deformed centre line.
    #[default]
    Exact,
    /// `κ = |r_x × r_xx| / |r_x|²`: the tangent's turn per unit *reference* length (the exact
    /// curvature times the stretch `|r_x|`), the measure of Exudyn's cable.
    Material,
}

impl AxialStrain {
    /// The strain at `R = r_x·r_x`.
    pub fn at(self, r: Real) -> Real {
        match self {
            AxialStrain::Green => 0.5 * (r - 1.0),
            AxialStrain::Engineering => r.sqrt() - 1.0,
        }
    }

    /// `R` at the strain `eps` (the inverse of [`Self::at`]).
    pub fn stretch_squared(self, eps: Real) -> Real {
        match self {
            AxialStrain::Green => 2.0 * eps + 1.0,
            AxialStrain::Engineering => (eps + 1.0) * (eps + 1.0),
        }
    }

    /// The tension `∂ψ/∂|r_x|` of the full law at strain `eps` and `R = |r_x|²`: `EA ε |r_x|`
    /// (Green) or `EA ε` (engineering).
    pub fn tension(self, ea: Real, eps: Real, r: Real) -> Real {
        match self {
            AxialStrain::Green => ea * eps * r.sqrt(),
            AxialStrain::Engineering => ea * eps,
        }
    }

    /// `(tension/EA)²` at `R`, from Green's strain `green = (R − 1)/2` (one square root an
    /// element for the largest tension, not one a point, under Green's strain).
    #[inline]
    pub fn tension_squared<T: Number>(self, green: T, r: T) -> T {
        match self {
            AxialStrain::Green => green * green * r,
            AxialStrain::Engineering => {
                let e = r.sqrt() - 1.0;
                e * e
            }
        }
    }
}

/// The axial strain measure `ε` of the axial energy `EA/2 ε²`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxialStrain {
    /// Green's strain `(|r_x|² − 1)/2`: a polynomial in the coordinates.
    #[default]
    Green,
    /// The engineering strain `|r_x| − 1`, the measure of Exudyn's cable. The two agree to
    /// first order; at a stretch `ε` Green's is `ε + ε²/2`.
    Engineering,
}

impl AxialLaw {
    /// The axial density for axial stiffness `ea` at `R = r_x·r_x` with the strain `strain`.
    /// Engineering: `ψ_R = EA/2 (1 − 1/√R)`, `ψ_RR = EA/(4 √R³)`.
    #[inline]
    pub fn density<T: Number>(self, strain: AxialStrain, ea: Real, r: T) -> Density<T> {
        let eps = (r - 1.0) * 0.5;
        let mut out = Density::zero();
        match strain {
            AxialStrain::Green => {
                out.psi = eps * (0.5 * ea) * eps;
                out.d[0] = eps * (0.5 * ea);
                out.dd[0][0] = T::splat(0.25 * ea);
            }
            AxialStrain::Engineering => {
                let s = r.sqrt();
                let (e, is) = (s - 1.0, T::splat(1.0) / s);
                out.psi = e * (0.5 * ea) * e;
                out.d[0] = (T::splat(1.0) - is) * (0.5 * ea);
                out.dd[0][0] = is * is * is * (0.25 * ea);
            }
        }
        // The sign of either strain is that of `R − 1`.
        if self == AxialLaw::Slack {
            out.psi = T::unless_negative(eps, out.psi);
            out.d[0] = T::unless_negative(eps, out.d[0]);
            out.dd[0][0] = T::unless_negative(eps, out.dd[0][0]);
        }
        out
    }
}

impl BendingLaw {
    /// The bending density for bending stiffness `ei` at the invariants `(r, n, q)`.
    #[inline]
    pub fn density<T: Number>(self, ei: Real, r: T, n: T, q: T) -> Density<T> {
        let h = 0.5 * ei;
        let (z, hh) = (T::splat(0.0), T::splat(h));
        match self {
            BendingLaw::None => Density::zero(),
            BendingLaw::Linear => Density {
                psi: q * h,
                d: [z, z, hh],
                dd: [[z; 3]; 3],
            },
            // One division per law, powers of `1/R` by products (the divisions were most of a
            // Gauss point's cost in the explicit element loop).
            BendingLaw::Paper => {
                let ir = T::splat(1.0) / r;
                let t = n * ir;
                let ti = t * ei * ir;
                Density {
                    psi: (q - n * t) * h,
                    d: [t * h * t, t * -ei, hh],
                    dd: [[t * -ei * t * ir, ti, z], [ti, ir * -ei, z], [z; 3]],
                }
            }
            BendingLaw::Exact => rational(2, ei, r, n, q),
            BendingLaw::Material => rational(1, ei, r, n, q),
        }
    }
}

/// The density `EI/2 (Q/Rᵃ − N²/Rᵃ⁺¹) = EI/2 |r_x × r_xx|²/|r_x|²⁽ᵃ⁺¹⁾` (`a = 2`: the exact
/// curvature; `a = 1`: the material one) with its derivatives, with `p_k = R⁻ᵏ`:
///
/// ```text
/// ψ_R = EI/2 (−a Q p_{a+1} + (a+1) N² p_{a+2})   ψ_N = −EI N p_{a+1}   ψ_Q = EI/2 p_a
/// ψ_RR = EI/2 (a(a+1) Q p_{a+2} − (a+1)(a+2) N² p_{a+3})   ψ_RN = EI (a+1) N p_{a+2}
/// ψ_RQ = −a EI/2 p_{a+1}   ψ_NN = −EI p_{a+1}   ψ_NQ = ψ_QQ = 0
/// ```
///
/// One division, the powers of `1/R` by products.
#[inline]
fn rational<T: Number>(a: usize, ei: Real, r: T, n: T, q: T) -> Density<T> {
    let (h, z) = (0.5 * ei, T::splat(0.0));
    let mut p = [T::splat(1.0); 6];
    p[1] = T::splat(1.0) / r;
    for k in 2..=a + 3 {
        p[k] = p[k - 1] * p[1];
    }
    let (a0, a1, a2) = (a as Real, (a + 1) as Real, (a + 2) as Real);
    let nn = n * n;
    let q_rr = q * (a0 * a1) * p[a + 2] - nn * (a1 * a2) * p[a + 3];
    let n_rr = n * (2.0 * a1) * p[a + 2];
    let (rq, n2) = (p[a + 1] * (-a0 * h), p[a + 1] * -ei);
    Density {
        psi: (q * p[a] - nn * p[a + 1]) * h,
        d: [
            (q * -a0 * p[a + 1] + nn * a1 * p[a + 2]) * h,
            n * -ei * p[a + 1],
            p[a] * h,
        ],
        dd: [[q_rr * h, n_rr * h, rq], [n_rr * h, n2, z], [rq, z, z]],
    }
}

/// A discrete gradient of a density between two states of the invariants, `I₀ = (R₀, N₀, Q₀)`
/// and `I₁`: derivatives `d` with `d·(I₁ − I₀) = ψ(I₁) − ψ(I₀)` exactly, symmetric in the two
/// states and equal to `∇ψ` where they meet (so a step built on it is second order), and the
/// symmetric matrix `h` its Newton matrix uses for `2 ∂d/∂I₁` (docs/theory.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteGradient {
    /// `(d_R, d_N, d_Q)`.
    pub d: [Real; 3],
    /// The Newton matrix's Hessian with respect to `(R, N, Q)`.
    pub h: [[Real; 3]; 3],
}

impl AxialLaw {
    /// The discrete gradient of the axial density between `R = r0` and `R = r1`: the
    /// difference quotient `(ψ(R₁) − ψ(R₀))/(R₁ − R₀)`, which for two taut (or two full-law)
    /// states is `EA/4 ((R₀ + R₁)/2 − 1)`, the derivative at the mean, and across the slack
    /// law's kink the secant; `h = 2 ∂d/∂R₁`, exact.
    ///
    /// The engineering strain's, with `s = √R`: `d = EA/2 (1 − 2/(s₀ + s₁))` and
    /// `h = EA/((s₀ + s₁)² s₁)`.
    pub fn discrete_gradient(
        self,
        strain: AxialStrain,
        ea: Real,
        r0: Real,
        r1: Real,
    ) -> DiscreteGradient {
        let (t0, t1) = (r0 > 1.0, r1 > 1.0);
        let mut out = DiscreteGradient {
            d: [0.0; 3],
            h: [[0.0; 3]; 3],
        };
        if self == AxialLaw::Full || (t0 && t1) {
            match strain {
                AxialStrain::Green => {
                    out.d[0] = 0.125 * ea * (r0 + r1 - 2.0);
                    out.h[0][0] = 0.25 * ea;
                }
                AxialStrain::Engineering => {
                    let (s0, s1) = (r0.sqrt(), r1.sqrt());
                    let sum = s0 + s1;
                    out.d[0] = 0.5 * ea * (1.0 - 2.0 / sum);
                    out.h[0][0] = ea / (sum * sum * s1);
                }
            }
        } else if t0 != t1 {
            // One side slack (ψ = 0 there, and |R₁ − R₀| ≥ |R_taut − 1| > 0).
            let psi = |r| self.density(strain, ea, r);
            let (psi0, psi1) = (psi(r0).psi, psi(r1).psi);
            let d = (psi1 - psi0) / (r1 - r0);
            let slope1 = psi(r1).d[0];
            out.d[0] = d;
            out.h[0][0] = 2.0 * (slope1 - d) / (r1 - r0);
        }
        out
    }
}

impl BendingLaw {
    /// The discrete gradient of the bending density between the invariants `a = (R₀, N₀, Q₀)`
    /// and `b = (R₁, N₁, Q₁)`. Each law is a sum of terms `c N^p Q^m / R^k` (`p + m ≤ 2`,
    /// linear in `Q`, quadratic in `N`), and for each the two orderings of the coordinate
    /// increments, averaged, have closed forms without a division by an increment:
    ///
    /// ```text
    /// Q/R:    d_Q = ½ (R₀⁻¹ + R₁⁻¹)           d_R = −½ (Q₀ + Q₁)/(R₀ R₁)
    /// Q/R²:   d_Q = ½ (R₀⁻² + R₁⁻²)           d_R = −½ (Q₀ + Q₁)(R₀ + R₁)/(R₀² R₁²)
    /// N²/R:   d_N = ½ (N₀ + N₁)(R₀⁻¹ + R₁⁻¹)  d_R = −½ (N₀² + N₁²)/(R₀ R₁)
    /// N²/R²:  d_N = ½ (N₀ + N₁)(R₀⁻² + R₁⁻²)  d_R = −½ (N₀² + N₁²)(R₀ + R₁)/(R₀² R₁²)
    /// N²/R³:  d_N = ½ (N₀ + N₁)(R₀⁻³ + R₁⁻³)  d_R = −½ (N₀² + N₁²)(R₀² + R₀R₁ + R₁²)/(R₀³ R₁³)
    /// ```
    ///
    /// `h` is the law's Hessian at the mean invariants (the Newton matrix's approximation).
    pub fn discrete_gradient(self, ei: Real, a: [Real; 3], b: [Real; 3]) -> DiscreteGradient {
        let c = 0.5 * ei;
        let [r0, n0, q0] = a;
        let [r1, n1, q1] = b;
        let (sn, nn) = (0.5 * (n0 + n1), 0.5 * (n0 * n0 + n1 * n1));
        let d = match self {
            BendingLaw::None => [0.0; 3],
            BendingLaw::Linear => [0.0, 0.0, c],
            BendingLaw::Paper => {
                let (i0, i1) = (1.0 / r0, 1.0 / r1);
                [c * nn * i0 * i1, -c * sn * (i0 + i1), c]
            }
            BendingLaw::Exact => {
                let (i0, i1) = (1.0 / r0, 1.0 / r1);
                let (i02, i12) = (i0 * i0, i1 * i1);
                let (i03, i13) = (i02 * i0, i12 * i1);
                let q_r = -0.5 * (q0 + q1) * (r0 + r1) * i02 * i12;
                let n_r = -nn * (r0 * r0 + r0 * r1 + r1 * r1) * i03 * i13;
                [
                    c * (q_r - n_r),
                    -c * 2.0 * sn * (i03 + i13) * 0.5,
                    c * 0.5 * (i02 + i12),
                ]
            }
            BendingLaw::Material => {
                let (i0, i1) = (1.0 / r0, 1.0 / r1);
                let (i02, i12) = (i0 * i0, i1 * i1);
                let q_r = -0.5 * (q0 + q1) * i0 * i1;
                let n_r = -nn * (r0 + r1) * i02 * i12;
                [c * (q_r - n_r), -c * sn * (i02 + i12), c * 0.5 * (i0 + i1)]
            }
        };
        let mean = self.density(ei, 0.5 * (r0 + r1), sn, 0.5 * (q0 + q1));
        DiscreteGradient { d, h: mean.dd }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STRAINS: [AxialStrain; 2] = [AxialStrain::Green, AxialStrain::Engineering];
    const BENDING: [BendingLaw; 4] = [
        BendingLaw::Linear,
        BendingLaw::Paper,
        BendingLaw::Exact,
        BendingLaw::Material,
    ];

    fn check_derivatives(f: impl Fn([Real; 3]) -> Density, x: [Real; 3]) {
        let base = f(x);
        for i in 0..3 {
            let h = 1e-6 * (1.0 + x[i].abs());
            let mut p = x;
            let mut m = x;
            p[i] += h;
            m[i] -= h;
            let (fp, fm) = (f(p), f(m));
            let d = (fp.psi - fm.psi) / (2.0 * h);
            assert!((d - base.d[i]).abs() <= 1e-7 * (1.0 + d.abs()), "d[{i}]");
            for j in 0..3 {
                let dd = (fp.d[j] - fm.d[j]) / (2.0 * h);
                assert!(
                    (dd - base.dd[i][j]).abs() <= 1e-6 * (1.0 + dd.abs()),
                    "dd[{i}][{j}]: {dd} vs {}",
                    base.dd[i][j]
                );
            }
        }
    }

    #[test]
    fn densities_have_consistent_derivatives() {
        let x = [1.3, 0.4, 2.1];
        for strain in STRAINS {
            check_derivatives(|v| AxialLaw::Full.density(strain, 2.0, v[0]), x);
            check_derivatives(|v| AxialLaw::Slack.density(strain, 2.0, v[0]), x);
        }
        for law in BENDING {
            check_derivatives(|v| law.density(0.7, v[0], v[1], v[2]), x);
        }
    }

    /// `d·(I₁ − I₀) = ψ(I₁) − ψ(I₀)` to round-off, `d → ∇ψ` as the states meet, and the
    /// axial `h` is `2 ∂d/∂R₁` (central differences).
    #[test]
    fn discrete_gradients_close_the_energy_and_meet_the_gradient() {
        let states = [
            [1.3, 0.4, 2.1],
            [0.02, -0.3, 7.0],
            [0.9, 0.05, 0.3],
            [1.0004, 0.0, 1.0],
        ];
        for a in states {
            for b in states {
                for law in BENDING {
                    let g = law.discrete_gradient(0.7, a, b);
                    let dpsi = law.density(0.7, b[0], b[1], b[2]).psi
                        - law.density(0.7, a[0], a[1], a[2]).psi;
                    let work: Real = (0..3).map(|i| g.d[i] * (b[i] - a[i])).sum();
                    assert!((work - dpsi).abs() <= 1e-12 * (1.0 + dpsi.abs()), "{law:?}");
                }
                for (law, strain) in [AxialLaw::Full, AxialLaw::Slack]
                    .into_iter()
                    .flat_map(|l| STRAINS.map(|s| (l, s)))
                {
                    let g = law.discrete_gradient(strain, 2.0, a[0], b[0]);
                    let psi = |r| law.density(strain, 2.0, r).psi;
                    let dpsi = psi(b[0]) - psi(a[0]);
                    assert!(
                        (g.d[0] * (b[0] - a[0]) - dpsi).abs() <= 1e-14,
                        "{law:?} {strain:?}"
                    );
                    if (b[0] - a[0]).abs() > 1e-3 {
                        let e = 1e-7;
                        let dd = (law.discrete_gradient(strain, 2.0, a[0], b[0] + e).d[0]
                            - law.discrete_gradient(strain, 2.0, a[0], b[0] - e).d[0])
                            / (2.0 * e);
                        assert!((2.0 * dd - g.h[0][0]).abs() <= 1e-6, "{law:?} {strain:?} h");
                    }
                }
            }
            for law in BENDING {
                let (g, grad) = (
                    law.discrete_gradient(0.7, a, a),
                    law.density(0.7, a[0], a[1], a[2]),
                );
                for i in 0..3 {
                    assert!((g.d[i] - grad.d[i]).abs() <= 1e-12 * (1.0 + grad.d[i].abs()));
                }
            }
        }
    }

    #[test]
    fn slack_carries_no_compression() {
        for strain in STRAINS {
            assert_eq!(
                AxialLaw::Slack.density(strain, 5.0, 0.8),
                Density::default()
            );
            assert!(AxialLaw::Full.density(strain, 5.0, 0.8).psi > 0.0);
        }
    }
}
