//! Generalized internal forces `Q = ∂U/∂e`, the tangent stiffness `K = ∂Q/∂e` and the damping
//! matrix `C = ∂Q/∂ė` of one cable element (PHYSICS.md §1).
//!
//! Chain rule over the invariants `(R, N, Q)`: with `u = (r_x, r_xx)`,
//!
//! ```text
//! ∂ψ/∂r_x  = 2ψ_R r_x + ψ_N r_xx           ∂ψ/∂r_xx = ψ_N r_x + 2ψ_Q r_xx
//! ∂²ψ/∂u²  = ψ_R ∇²R + ψ_N ∇²N + ψ_Q ∇²Q + Σ_kl ψ_kl ∇I_k ∇I_lᵀ
//! ```
//!
//! and `∂r_x/∂e_k = S_k,x I₃`, `∂r_xx/∂e_k = S_k,xx I₃`. Quadrature: 5-point Gauss, exact for the
//! axial energy (degree 8) and for the linear bending matrix.
//!
//! Kelvin–Voigt damping (`σ = E (ε + α ε̇)`, not in the paper): the viscous force density
//! `EA α ε̇ r_x` with `ε̇ = r_x · ṙ_x`, its position Jacobian `EA α (ε̇ I + r_x ṙ_xᵀ)` and its
//! velocity Jacobian `EA α r_x r_xᵀ`. Under the slack law it acts only where the thread is taut.

use super::{AxialLaw, BendingLaw, Coords, Shape};
use crate::math::{GAUSS5, Mat3, Real, Vec3, outer, scaled_identity};

/// The parameters of one element, with what can be precomputed from them.
#[derive(Debug, Clone, PartialEq)]
pub struct CableElement {
    /// Reference length `l` (m).
    pub length: Real,
    /// Axial stiffness `E A` (N).
    pub ea: Real,
    /// Bending stiffness `E I` (N m²).
    pub ei: Real,
    /// Kelvin–Voigt time constant `α` (s); 0 for none.
    pub damping: Real,
    /// Axial law.
    pub axial: AxialLaw,
    /// Bending law.
    pub bending: BendingLaw,
    /// The scalar factor `k` of the linear bending stiffness `K_b = k ⊗ I₃`,
    /// `k_km = EI l ∫ S_k,xx S_m,xx dξ`; zero unless `bending` is `Linear`.
    linear_bending: [[Real; 4]; 4],
    /// The shape functions at the 5 Gauss points (they depend only on `l`: evaluated once, not
    /// at every force evaluation, whose divisions by `l` and `l²` they were half the cost of).
    gauss: [Shape; 5],
}

impl CableElement {
    /// An element, precomputing the constant linear bending stiffness if that law is chosen.
    pub fn new(
        length: Real,
        ea: Real,
        ei: Real,
        damping: Real,
        axial: AxialLaw,
        bending: BendingLaw,
    ) -> Self {
        let mut linear_bending = [[0.0; 4]; 4];
        if bending == BendingLaw::Linear {
            for (&xi, &w) in GAUSS5.points.iter().zip(&GAUSS5.weights) {
                let sh = Shape::at(xi, length);
                for (k, row) in linear_bending.iter_mut().enumerate() {
                    for (m, v) in row.iter_mut().enumerate() {
                        *v += ei * length * w * sh.dxx[k] * sh.dxx[m];
                    }
                }
            }
        }
        CableElement {
            length,
            ea,
            ei,
            damping,
            axial,
            bending,
            linear_bending,
            gauss: GAUSS5.points.map(|xi| Shape::at(xi, length)),
        }
    }
}

impl CableElement {
    /// The axial force the deformed thread carries where its gradient is `r_x`: `EA ε |r_x|`
    /// (N, `∂ψ/∂|r_x|`), negative in compression under the full law, 0 where a slack thread is
    /// slack.
    pub fn tension(&self, rx: Vec3) -> Real {
        let r = rx.dot(rx);
        let eps = 0.5 * (r - 1.0);
        if self.axial == AxialLaw::Slack && eps <= 0.0 {
            0.0
        } else {
            self.ea * eps * r.sqrt()
        }
    }
}

/// What one element contributes. Reused across calls (no allocation: fixed-size arrays).
#[derive(Debug, Clone, PartialEq)]
pub struct ElementForces {
    /// Axial strain energy (J).
    pub axial_energy: Real,
    /// Bending strain energy (J).
    pub bending_energy: Real,
    /// Largest axial tension `EA ε |r_x|` at a Gauss point (N): the force the deformed thread
    /// carries (`∂U/∂|r_x|` per unit reference length); 0 if all slack or compressed.
    pub max_tension: Real,
    /// Power dissipated by the Kelvin–Voigt damping, `∫ EA α ε̇² dx` (W): the energy audit's
    /// dissipation rate.
    pub dissipation: Real,
    /// `Q = ∂U/∂e` plus the viscous force, per slot.
    pub force: [Vec3; 4],
    /// `K = ∂Q/∂e`, 3×3 blocks per slot pair (only filled when asked).
    pub stiffness: [[Mat3; 4]; 4],
    /// `C = ∂Q/∂ė`, 3×3 blocks per slot pair (only filled when asked and damped).
    pub damping: [[Mat3; 4]; 4],
}

/// All zero (written out: glam's `Mat3::default()` is the identity, not zero).
impl Default for ElementForces {
    fn default() -> Self {
        ElementForces {
            axial_energy: 0.0,
            bending_energy: 0.0,
            max_tension: 0.0,
            dissipation: 0.0,
            force: [Vec3::ZERO; 4],
            stiffness: [[Mat3::ZERO; 4]; 4],
            damping: [[Mat3::ZERO; 4]; 4],
        }
    }
}

impl ElementForces {
    /// Zero what an evaluation accumulates: the matrices only if they are to be filled (they
    /// are 2.3 kB, most of the cost of an explicit step's element loop if zeroed each time).
    fn clear(&mut self, jacobian: bool) {
        self.axial_energy = 0.0;
        self.bending_energy = 0.0;
        self.max_tension = 0.0;
        self.dissipation = 0.0;
        self.force = [Vec3::ZERO; 4];
        if jacobian {
            self.stiffness = [[Mat3::ZERO; 4]; 4];
            self.damping = [[Mat3::ZERO; 4]; 4];
        }
    }
}

/// Evaluate one element at coordinates `e` and velocities `edot` (needed only when damped).
/// With `jacobian` false only energies and forces are computed.
pub fn element_forces(
    el: &CableElement,
    e: &Coords,
    edot: Option<&Coords>,
    jacobian: bool,
    out: &mut ElementForces,
) {
    // Two compiled kernels: the residual-only one (explicit steps, modified Newton's
    // iterations) carries none of the Hessian's arithmetic or branches.
    if jacobian {
        kernel::<true>(el, e, edot, out)
    } else {
        kernel::<false>(el, e, edot, out)
    }
}

fn kernel<const JACOBIAN: bool>(
    el: &CableElement,
    e: &Coords,
    edot: Option<&Coords>,
    out: &mut ElementForces,
) {
    let jacobian = JACOBIAN;
    out.clear(jacobian);
    let l = el.length;
    let nonlinear_bending = matches!(el.bending, BendingLaw::Paper | BendingLaw::Exact);
    let mut stretch: Real = 0.0;
    for (sh, &w) in el.gauss.iter().zip(&GAUSS5.weights) {
        let rx = sh.gradient(e);
        let r = rx.dot(rx);
        let eps = 0.5 * (r - 1.0);
        let taut = el.axial == AxialLaw::Full || eps > 0.0;
        let scale = w * l;
        let axial = el.axial.density(el.ea, r);
        out.axial_energy += scale * axial.psi;
        // The largest tension `EA ε √R` is where `ε² R` is largest among the stretched points
        // (one square root an element, after the loop, instead of one a point).
        if eps > 0.0 && eps * eps * r > stretch {
            stretch = eps * eps * r;
        }
        let mut dens = axial;
        let mut rxx = Vec3::ZERO;
        if nonlinear_bending {
            rxx = sh.curvature_vector(e);
            let b = el.bending.density(el.ei, r, rx.dot(rxx), rxx.dot(rxx));
            out.bending_energy += scale * b.psi;
            add_density(&mut dens, &b);
        }
        let g1 = rx * (2.0 * dens.d[0]) + rxx * dens.d[1];
        let g2 = rx * dens.d[1] + rxx * (2.0 * dens.d[2]);
        add_gradient(&mut out.force, sh, scale, g1, g2);
        if jacobian {
            let grads = [(rx * 2.0, Vec3::ZERO), (rxx, rx), (Vec3::ZERO, rxx * 2.0)];
            let mut h11 = scaled_identity(2.0 * dens.d[0]);
            let mut h12 = scaled_identity(dens.d[1]);
            let mut h22 = scaled_identity(2.0 * dens.d[2]);
            for (a, ga) in grads.iter().enumerate() {
                for (b, gb) in grads.iter().enumerate() {
                    let c = dens.dd[a][b];
                    if c != 0.0 {
                        h11 += outer(ga.0, gb.0) * c;
                        h12 += outer(ga.0, gb.1) * c;
                        h22 += outer(ga.1, gb.1) * c;
                    }
                }
            }
            add_hessian(
                &mut out.stiffness,
                sh,
                scale,
                h11,
                h12,
                h12.transpose(),
                h22,
            );
        }
        if let (true, Some(v)) = (el.damping > 0.0 && taut, edot) {
            let vx = sh.gradient(v);
            let c = el.ea * el.damping;
            let rate = rx.dot(vx);
            out.dissipation += scale * c * rate * rate;
            add_gradient(&mut out.force, sh, scale, rx * (c * rate), Vec3::ZERO);
            if jacobian {
                let z = Mat3::ZERO;
                let hk = (scaled_identity(rate) + outer(rx, vx)) * c;
                add_hessian(&mut out.stiffness, sh, scale, hk, z, z, z);
                add_hessian(&mut out.damping, sh, scale, outer(rx, rx) * c, z, z, z);
            }
        }
    }
    out.max_tension = el.ea * stretch.sqrt();
    if el.bending == BendingLaw::Linear {
        for k in 0..4 {
            for m in 0..4 {
                let c = el.linear_bending[k][m];
                out.force[k] += e[m] * c;
                out.bending_energy += 0.5 * c * e[k].dot(e[m]);
                if jacobian {
                    out.stiffness[k][m] += scaled_identity(c);
                }
            }
        }
    }
}

#[inline]
fn add_density(acc: &mut Density, b: &Density) {
    acc.psi += b.psi;
    for i in 0..3 {
        acc.d[i] += b.d[i];
        for j in 0..3 {
            acc.dd[i][j] += b.dd[i][j];
        }
    }
}

use super::strain::Density;

/// `f_k += scale (S_k,x g1 + S_k,xx g2)`.
#[inline]
fn add_gradient(f: &mut [Vec3; 4], sh: &Shape, scale: Real, g1: Vec3, g2: Vec3) {
    for (k, fk) in f.iter_mut().enumerate() {
        *fk += (g1 * sh.dx[k] + g2 * sh.dxx[k]) * scale;
    }
}

/// `K_km += scale (S_k,x S_m,x H11 + S_k,x S_m,xx H12 + S_k,xx S_m,x H21 + S_k,xx S_m,xx H22)`.
fn add_hessian(
    k: &mut [[Mat3; 4]; 4],
    sh: &Shape,
    scale: Real,
    h11: Mat3,
    h12: Mat3,
    h21: Mat3,
    h22: Mat3,
) {
    for (a, row) in k.iter_mut().enumerate() {
        let (xa, xxa) = (sh.dx[a] * scale, sh.dxx[a] * scale);
        for (b, kab) in row.iter_mut().enumerate() {
            let (xb, xxb) = (sh.dx[b], sh.dxx[b]);
            *kab += h11 * (xa * xb) + h12 * (xa * xxb) + h21 * (xxa * xb) + h22 * (xxa * xxb);
        }
    }
}
