//! Generalized internal forces `Q = ∂U/∂e`, the tangent stiffness `K = ∂Q/∂e` and the damping
//! matrix `C = ∂Q/∂ė` of one cable element (docs/theory.md §1).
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
//!
//! Two kernels: the residual ([`element_forces_lanes`], four elements in SIMD lanes) and the
//! Jacobian (one element in scalars, its forces included), the same operations in the same
//! order for what both compute; the strain laws ([`super::strain`]) are written once for both.

use super::{AxialLaw, BendingLaw, Coords, Shape};
use crate::math::{GAUSS5, Lanes, Mat3, Real, Vec3, outer, scaled_identity};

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

/// What one element contributes to the residual. Reused across calls (no allocation:
/// fixed-size arrays); 320 bytes, so an assembler's per-element outputs stay compact (the
/// Jacobian blocks, 7 times as large, are [`ElementJacobian`]s, kept only where asked for).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ElementResidual {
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
    /// The element's residual per slot: the generalized internal force `Q = ∂U/∂e` plus the
    /// viscous force (the physical force on the slot is `−residual`).
    pub residual: [Vec3; 4],
    /// The axial part of `residual`, `∂U_a/∂e` (the energy audit's work per mechanism: the
    /// bending part is `residual − axial − viscous`).
    pub axial: [Vec3; 4],
    /// The Kelvin–Voigt part of `residual` (zero undamped).
    pub viscous: [Vec3; 4],
}

/// What one element contributes to the Jacobians.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementJacobian {
    /// `K = ∂Q/∂e`, 3×3 blocks per slot pair.
    pub stiffness: [[Mat3; 4]; 4],
    /// `C = ∂Q/∂ė`, 3×3 blocks per slot pair (zero unless damped).
    pub damping: [[Mat3; 4]; 4],
}

/// All zero (written out: glam's `Mat3::default()` is the identity, not zero).
impl Default for ElementJacobian {
    fn default() -> Self {
        ElementJacobian {
            stiffness: [[Mat3::ZERO; 4]; 4],
            damping: [[Mat3::ZERO; 4]; 4],
        }
    }
}

/// Evaluate one element at coordinates `e` and velocities `edot` (needed only when damped).
/// Without `jacobian` only energies and forces are computed, by [`element_forces_lanes`] (one
/// lane of four used); with it the scalar kernel computes them with the Hessian.
pub fn element_forces(
    el: &CableElement,
    e: &Coords,
    edot: Option<&Coords>,
    out: &mut ElementResidual,
    jacobian: Option<&mut ElementJacobian>,
) {
    if let Some(jac) = jacobian {
        with_jacobian(el, e, edot, out, jac)
    } else {
        let edot = edot.map(std::slice::from_ref);
        element_forces_lanes(el, std::slice::from_ref(e), edot, std::slice::from_mut(out));
    }
}

/// How many elements [`element_forces_lanes`] evaluates at once.
pub const LANES: usize = 4;

/// Energies and forces (no Jacobian) of up to four elements of one kind at once, element `i`
/// at coordinates `e[i]` and velocities `edot[i]` into `out[i]` (`e`, `edot` and `out` of one
/// length, 1 to 4; missing lanes repeat the last element and are dropped). This is the
/// residual of explicit steps and of modified Newton's iterations. Lane by lane it does the
/// scalar Jacobian kernel's operations for the forces and energies ([`element_forces`] with
/// `jacobian`), in the same order, so the bits are the same as one element at a time
/// (`engine/tests/ancf_element.rs` checks it). Where the scalar kernel branches (a slack
/// point, the largest tension) a lane selects, which also spares a slack net the branch
/// mispredictions of its points flipping between slack and taut. With the gather inlined, the
/// element stage of the paper's capture scene is ~32 % shorter, of the Exudyn cantilever ~40 %
/// (docs/performance.md).
pub fn element_forces_lanes(
    el: &CableElement,
    e: &[Coords],
    edot: Option<&[Coords]>,
    out: &mut [ElementResidual],
) {
    let n = out.len();
    assert!((1..=LANES).contains(&n) && e.len() == n && edot.is_none_or(|v| v.len() == n));
    // Loops, not nested `array::from_fn`, which the compiler left as calls here.
    let lanes = |c: &[Coords]| {
        let mut x = [[Lanes::ZERO; 3]; 4];
        for (k, xk) in x.iter_mut().enumerate() {
            for (d, xkd) in xk.iter_mut().enumerate() {
                let mut lane = [0.0; LANES];
                for (i, l) in lane.iter_mut().enumerate() {
                    *l = c[i.min(n - 1)][k][d];
                }
                *xkd = Lanes::new(lane);
            }
        }
        x
    };
    let combine = |x: &[[Lanes; 3]; 4], s: &[Real; 4]| -> [Lanes; 3] {
        std::array::from_fn(|d| x[0][d] * s[0] + x[1][d] * s[1] + x[2][d] * s[2] + x[3][d] * s[3])
    };
    let dot = |a: &[Lanes; 3], b: &[Lanes; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let x = lanes(e);
    let v = edot.filter(|_| el.damping > 0.0).map(lanes);
    let z = Lanes::ZERO;
    let (mut axial_energy, mut bending_energy, mut stretch, mut dissipation) = (z, z, z, z);
    let mut force = [[z; 3]; 4];
    // The axial and viscous parts of each Gauss point's `g1`, summed into their own forces
    // after the loop: accumulated inside it they took registers the force needed (the
    // element stage of the capture 1.8× longer).
    let (mut axial_g1, mut viscous_g1) = ([[z; 3]; 5], [[z; 3]; 5]);
    let nonlinear_bending = matches!(el.bending, BendingLaw::Paper | BendingLaw::Exact);
    for (p, (sh, &w)) in el.gauss.iter().zip(&GAUSS5.weights).enumerate() {
        let rx = combine(&x, &sh.dx);
        let r = dot(&rx, &rx);
        let eps = (r - 1.0) * 0.5;
        let scale = w * el.length;
        let axial = el.axial.density(el.ea, r);
        axial_energy += axial.psi * scale;
        let s2 = eps * eps * r;
        stretch = (eps.simd_gt(z) & s2.simd_gt(stretch)).select(s2, stretch);
        let mut d = axial.d;
        axial_g1[p] = std::array::from_fn(|c| rx[c] * (d[0] * 2.0));
        let mut rxx = [z; 3];
        if nonlinear_bending {
            rxx = combine(&x, &sh.dxx);
            let b = el
                .bending
                .density(el.ei, r, dot(&rx, &rxx), dot(&rxx, &rxx));
            bending_energy += b.psi * scale;
            d = std::array::from_fn(|i| d[i] + b.d[i]);
        }
        let g1: [Lanes; 3] = std::array::from_fn(|c| rx[c] * (d[0] * 2.0) + rxx[c] * d[1]);
        let g2: [Lanes; 3] = std::array::from_fn(|c| rx[c] * d[1] + rxx[c] * (d[2] * 2.0));
        add_gradient_lanes(&mut force, sh, scale, &g1, &g2);
        if let Some(v) = &v {
            let c = el.ea * el.damping;
            let rate = dot(&rx, &combine(v, &sh.dx));
            // Kelvin–Voigt acts where the thread is taut (everywhere under the full law).
            let rate = match el.axial {
                AxialLaw::Full => rate,
                AxialLaw::Slack => eps.simd_gt(z).select(rate, z),
            };
            dissipation += rate * (scale * c) * rate;
            let g1: [Lanes; 3] = std::array::from_fn(|k| rx[k] * (rate * c));
            add_gradient_lanes(&mut force, sh, scale, &g1, &[z; 3]);
            viscous_g1[p] = g1;
        }
    }
    let parts = if v.is_some() { 3 } else { 2 };
    let (mut axial_force, mut viscous) = ([[z; 3]; 4], [[z; 3]; 4]);
    for (p, (sh, &w)) in el.gauss.iter().zip(&GAUSS5.weights).enumerate() {
        add_gradient_lanes(&mut axial_force, sh, w * el.length, &axial_g1[p], &[z; 3]);
        if v.is_some() {
            add_gradient_lanes(&mut viscous, sh, w * el.length, &viscous_g1[p], &[z; 3]);
        }
    }
    for f in [&mut force, &mut axial_force, &mut viscous]
        .into_iter()
        .take(parts)
    {
        f[2] = f[0].map(|f| -f);
    }
    let (axial_energy, bending_energy) = (axial_energy.to_array(), bending_energy.to_array());
    let (stretch, dissipation) = (stretch.to_array(), dissipation.to_array());
    // Loops into arrays (closures over `map` were left as calls); the viscous part only
    // where there is one.
    let mut lane_force = [[[[0.0; LANES]; 3]; 4]; 3];
    for (to, from) in (lane_force.iter_mut().zip([&force, &axial_force, &viscous])).take(parts) {
        for (to, from) in to.iter_mut().zip(from) {
            for (to, from) in to.iter_mut().zip(from) {
                *to = from.to_array();
            }
        }
    }
    for (i, (out, e)) in out.iter_mut().zip(e).enumerate() {
        out.axial_energy = axial_energy[i];
        out.bending_energy = bending_energy[i];
        out.max_tension = el.ea * stretch[i].sqrt();
        out.dissipation = dissipation[i];
        out.viscous = [Vec3::ZERO; 4];
        for (to, lf) in [&mut out.residual, &mut out.axial, &mut out.viscous]
            .into_iter()
            .zip(&lane_force)
            .take(parts)
        {
            for (f, lf) in to.iter_mut().zip(lf) {
                *f = Vec3::new(lf[0][i], lf[1][i], lf[2][i]);
            }
        }
        add_linear_bending(el, e, out, None);
    }
}

/// `f_k += scale (S_k,x g1 + S_k,xx g2)` in every lane, `f` by slot then component, but for
/// `f_2` (`f_2 = −f_0`, set after the Gauss points: [`OWN_SLOTS`]).
#[inline]
fn add_gradient_lanes(
    f: &mut [[Lanes; 3]; 4],
    sh: &Shape,
    scale: Real,
    g1: &[Lanes; 3],
    g2: &[Lanes; 3],
) {
    for k in OWN_SLOTS {
        for (c, fkc) in f[k].iter_mut().enumerate() {
            *fkc += (g1[c] * sh.dx[k] + g2[c] * sh.dxx[k]) * scale;
        }
    }
}

/// The slots whose forces and stiffness blocks the kernels sum over the Gauss points: all but
/// the second position's. `S_3 = 1 − S_1`, and `Shape::at` writes `S_3`'s derivatives as
/// `S_1`'s with the operands of each subtraction swapped, so they are `S_1`'s negated exactly
/// (IEEE rounding is symmetric in sign); then every product and sum of slot 2 is slot 0's
/// negated, and `f_2 = −f_0`, `K_2m = −K_0m`, `K_k2 = −K_k0`, `K_22 = K_00` to the bit but
/// for the sign of a zero (translation invariance), copied instead of summed: a quarter of the
/// force sums and 7 of the 16 stiffness blocks a Gauss point (the Exudyn cantilever's element
/// stage −10 %, the implicit deployment's −25 %; the capture, cantilever and deployment
/// outputs unchanged to the bit).
const OWN_SLOTS: [usize; 3] = [0, 1, 3];

/// Row and column 2 of `k` from row and column 0 ([`OWN_SLOTS`]).
fn mirror_second_position(k: &mut [[Mat3; 4]; 4]) {
    for a in OWN_SLOTS {
        k[a][2] = -k[a][0];
        k[2][a] = -k[0][a];
    }
    k[2][2] = k[0][0];
}

/// The linear bending law's constant stiffness (`Q = r_xx·r_xx`): its force, energy and (if
/// `jacobian` is given) stiffness, added after the Gauss points.
fn add_linear_bending(
    el: &CableElement,
    e: &Coords,
    out: &mut ElementResidual,
    mut jacobian: Option<&mut ElementJacobian>,
) {
    if el.bending != BendingLaw::Linear {
        return;
    }
    for k in 0..4 {
        for m in 0..4 {
            let c = el.linear_bending[k][m];
            out.residual[k] += e[m] * c;
            out.bending_energy += 0.5 * c * e[k].dot(e[m]);
            if let Some(j) = jacobian.as_deref_mut() {
                j.stiffness[k][m] += scaled_identity(c);
            }
        }
    }
}

/// Energies, forces, the stiffness `K` and the damping matrix `C` of one element (the
/// implicit steppers' Jacobian evaluations).
fn with_jacobian(
    el: &CableElement,
    e: &Coords,
    edot: Option<&Coords>,
    out: &mut ElementResidual,
    jac: &mut ElementJacobian,
) {
    *out = ElementResidual::default();
    *jac = ElementJacobian::default();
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
        add_gradient(
            &mut out.axial,
            sh,
            scale,
            rx * (2.0 * axial.d[0]),
            Vec3::ZERO,
        );
        let mut rxx = Vec3::ZERO;
        if nonlinear_bending {
            rxx = sh.curvature_vector(e);
            let b = el.bending.density(el.ei, r, rx.dot(rxx), rxx.dot(rxx));
            out.bending_energy += scale * b.psi;
            add_density(&mut dens, &b);
        }
        let g1 = rx * (2.0 * dens.d[0]) + rxx * dens.d[1];
        let g2 = rx * dens.d[1] + rxx * (2.0 * dens.d[2]);
        add_gradient(&mut out.residual, sh, scale, g1, g2);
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
            &mut jac.stiffness,
            sh,
            scale,
            h11,
            h12,
            h12.transpose(),
            h22,
        );
        if let (true, Some(v)) = (el.damping > 0.0 && taut, edot) {
            let vx = sh.gradient(v);
            let c = el.ea * el.damping;
            let rate = rx.dot(vx);
            out.dissipation += scale * c * rate * rate;
            add_gradient(&mut out.residual, sh, scale, rx * (c * rate), Vec3::ZERO);
            add_gradient(&mut out.viscous, sh, scale, rx * (c * rate), Vec3::ZERO);
            let z = Mat3::ZERO;
            let hk = (scaled_identity(rate) + outer(rx, vx)) * c;
            add_hessian(&mut jac.stiffness, sh, scale, hk, z, z, z);
            add_hessian(&mut jac.damping, sh, scale, outer(rx, rx) * c, z, z, z);
        }
    }
    for f in [&mut out.residual, &mut out.axial, &mut out.viscous] {
        f[2] = -f[0];
    }
    mirror_second_position(&mut jac.stiffness);
    mirror_second_position(&mut jac.damping);
    out.max_tension = el.ea * stretch.sqrt();
    add_linear_bending(el, e, out, Some(jac));
}

/// The element's discrete gradient between coordinates `e0` and `e1`, for the energy-consistent
/// midpoint step (docs/theory.md §7): the force `F̄` with `F̄·(e₁ − e₀) = U(e₁) − U(e₀)`
/// exactly. The invariants are quadratic in `e`, so with `e_m = (e₀ + e₁)/2`,
/// `I(e₁) − I(e₀) = ∇I(e_m)·(e₁ − e₀)`, and at every Gauss point
///
/// ```text
/// F̄ = Σ_k d_k ∇I_k(e_m)       (d the laws' discrete gradients, strain::DiscreteGradient)
/// ```
///
/// integrates to the energy difference. The Kelvin–Voigt force is taken at `e_m` with the
/// velocities `edot` (the step's mean velocity). `out` holds the forces, the energies at `e1`
/// and the dissipation rate at the midpoint; `jac`, if given, the Newton matrix's `∂F̄/∂e₁`,
/// approximated by `½` the tangent at `e_m` built on `d` and `h` (exact as the step shrinks,
/// and symmetric, so Cholesky solves it), and `∂F̄/∂ė` at `e_m`.
pub fn element_discrete_gradient(
    el: &CableElement,
    e0: &Coords,
    e1: &Coords,
    edot: Option<&Coords>,
    out: &mut ElementResidual,
    mut jac: Option<&mut ElementJacobian>,
) {
    *out = ElementResidual::default();
    if let Some(j) = jac.as_deref_mut() {
        *j = ElementJacobian::default();
    }
    let l = el.length;
    let em: Coords = std::array::from_fn(|k| (e0[k] + e1[k]) * 0.5);
    let nonlinear_bending = matches!(el.bending, BendingLaw::Paper | BendingLaw::Exact);
    let mut stretch: Real = 0.0;
    for (sh, &w) in el.gauss.iter().zip(&GAUSS5.weights) {
        let scale = w * l;
        let (rx0, rx1, rx) = (sh.gradient(e0), sh.gradient(e1), sh.gradient(&em));
        let (r0, r1) = (rx0.dot(rx0), rx1.dot(rx1));
        let eps1 = 0.5 * (r1 - 1.0);
        out.axial_energy += scale * el.axial.density(el.ea, r1).psi;
        if eps1 > 0.0 && eps1 * eps1 * r1 > stretch {
            stretch = eps1 * eps1 * r1;
        }
        let axial = el.axial.discrete_gradient(el.ea, r0, r1);
        add_gradient(
            &mut out.axial,
            sh,
            scale,
            rx * (2.0 * axial.d[0]),
            Vec3::ZERO,
        );
        let (mut d, mut h) = (axial.d, axial.h);
        let mut rxx = Vec3::ZERO;
        if nonlinear_bending {
            let (rxx0, rxx1) = (sh.curvature_vector(e0), sh.curvature_vector(e1));
            rxx = sh.curvature_vector(&em);
            let a = [r0, rx0.dot(rxx0), rxx0.dot(rxx0)];
            let b = [r1, rx1.dot(rxx1), rxx1.dot(rxx1)];
            out.bending_energy += scale * el.bending.density(el.ei, b[0], b[1], b[2]).psi;
            let g = el.bending.discrete_gradient(el.ei, a, b);
            for i in 0..3 {
                d[i] += g.d[i];
                for j in 0..3 {
                    h[i][j] += g.h[i][j];
                }
            }
        }
        let g1 = rx * (2.0 * d[0]) + rxx * d[1];
        let g2 = rx * d[1] + rxx * (2.0 * d[2]);
        add_gradient(&mut out.residual, sh, scale, g1, g2);
        let half = 0.5 * scale;
        if let Some(j) = jac.as_deref_mut() {
            let grads = [(rx * 2.0, Vec3::ZERO), (rxx, rx), (Vec3::ZERO, rxx * 2.0)];
            let mut h11 = scaled_identity(2.0 * d[0]);
            let mut h12 = scaled_identity(d[1]);
            let mut h22 = scaled_identity(2.0 * d[2]);
            for (a, ga) in grads.iter().enumerate() {
                for (b, gb) in grads.iter().enumerate() {
                    let c = h[a][b];
                    if c != 0.0 {
                        h11 += outer(ga.0, gb.0) * c;
                        h12 += outer(ga.0, gb.1) * c;
                        h22 += outer(ga.1, gb.1) * c;
                    }
                }
            }
            add_hessian(&mut j.stiffness, sh, half, h11, h12, h12.transpose(), h22);
        }
        let taut = el.axial == AxialLaw::Full || rx.dot(rx) > 1.0;
        if let (true, Some(v)) = (el.damping > 0.0 && taut, edot) {
            let vx = sh.gradient(v);
            let c = el.ea * el.damping;
            let rate = rx.dot(vx);
            out.dissipation += scale * c * rate * rate;
            add_gradient(&mut out.residual, sh, scale, rx * (c * rate), Vec3::ZERO);
            add_gradient(&mut out.viscous, sh, scale, rx * (c * rate), Vec3::ZERO);
            if let Some(j) = jac.as_deref_mut() {
                let z = Mat3::ZERO;
                let hk = (scaled_identity(rate) + outer(rx, vx)) * c;
                add_hessian(&mut j.stiffness, sh, half, hk, z, z, z);
                add_hessian(&mut j.damping, sh, scale, outer(rx, rx) * c, z, z, z);
            }
        }
    }
    for f in [&mut out.residual, &mut out.axial, &mut out.viscous] {
        f[2] = -f[0];
    }
    if let Some(j) = jac.as_deref_mut() {
        mirror_second_position(&mut j.stiffness);
        mirror_second_position(&mut j.damping);
    }
    out.max_tension = el.ea * stretch.sqrt();
    if el.bending == BendingLaw::Linear {
        // A quadratic energy: its gradient at the midpoint is its discrete gradient.
        for k in 0..4 {
            for m in 0..4 {
                let c = el.linear_bending[k][m];
                out.residual[k] += em[m] * c;
                out.bending_energy += 0.5 * c * e1[k].dot(e1[m]);
                if let Some(j) = jac.as_deref_mut() {
                    j.stiffness[k][m] += scaled_identity(0.5 * c);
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

/// `f_k += scale (S_k,x g1 + S_k,xx g2)`, but for `f_2` ([`OWN_SLOTS`]).
#[inline]
fn add_gradient(f: &mut [Vec3; 4], sh: &Shape, scale: Real, g1: Vec3, g2: Vec3) {
    for k in OWN_SLOTS {
        f[k] += (g1 * sh.dx[k] + g2 * sh.dxx[k]) * scale;
    }
}

/// `K_km += scale (S_k,x S_m,x H11 + S_k,x S_m,xx H12 + S_k,xx S_m,x H21 + S_k,xx S_m,xx H22)`,
/// as `K_km += P_k S_m,x + Q_k S_m,xx` with `P_k = scale (S_k,x H11 + S_k,xx H21)` and
/// `Q_k = scale (S_k,x H12 + S_k,xx H22)` formed once per row (88 scaled or summed 3×3 blocks
/// a Gauss point instead of 128), for rows and columns [`OWN_SLOTS`] (the rest copied after the
/// Gauss points: 54 blocks).
fn add_hessian(
    k: &mut [[Mat3; 4]; 4],
    sh: &Shape,
    scale: Real,
    h11: Mat3,
    h12: Mat3,
    h21: Mat3,
    h22: Mat3,
) {
    for a in OWN_SLOTS {
        let (xa, xxa) = (sh.dx[a] * scale, sh.dxx[a] * scale);
        let (p, q) = (h11 * xa + h21 * xxa, h12 * xa + h22 * xxa);
        for b in OWN_SLOTS {
            k[a][b] += p * sh.dx[b] + q * sh.dxx[b];
        }
    }
}
