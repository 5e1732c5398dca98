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
//! and `∂r_x/∂e_k = S_k,x I₃`, `∂r_xx/∂e_k = S_k,xx I₃`. Quadrature: 5-point Gauss for the
//! bending energy and the linear bending matrix; for the axial energy 5-point Gauss as well,
//! exact for `ε²` (degree 8), or the 3-point Lobatto rule ([`AxialIntegration`]), which frees a
//! coarse element of membrane locking (docs/theory.md §1).
//!
//! Kelvin–Voigt damping (`σ = E (ε + α ε̇)`, not in the paper): the viscous force density
//! `EA α ε̇ r_x` with `ε̇ = r_x · ṙ_x`, its position Jacobian `EA α (ε̇ I + r_x ṙ_xᵀ)` and its
//! velocity Jacobian `EA α r_x r_xᵀ`. Under the slack law it acts only where the thread is taut.
//!
//! Two kernels: the residual ([`element_forces_lanes`], four elements in SIMD lanes) and the
//! Jacobian (one element in scalars, its forces included), the same operations in the same
//! order for what both compute; the strain laws ([`super::strain`]) are written once for both.

use super::{AxialLaw, AxialStrain, BendingLaw, Coords, Shape};
use crate::math::{GAUSS5, Gauss, LOBATTO3, Lanes, Mat3, Real, Vec3, outer, scaled_identity};
use serde::{Deserialize, Serialize};

/// How the axial energy `∫ EA/2 ε² dx` of an element is integrated (docs/theory.md §1).
///
/// With the compatible strain a bent element must stretch: `ε = (r_x·r_x − 1)/2` is quartic in
/// `ξ`, and an element bent into an arc can make it vanish at only some points, so the axial
/// energy resists bending (membrane locking: a coarse thread is too stiff). A 3-point rule asks
/// `ε = 0` at three points only, which the element can meet while it bends; and since the
/// strain of an axial motion is quadratic in `ξ`, it cannot vanish at three points unless it
/// vanishes everywhere, so no motion but the rigid ones is left without stiffness
/// (`engine/tests/ancf_element.rs` checks the eigenvalues of a free element). The points must
/// include the element's ends: there the strain depends only on the node's gradient, which the
/// neighbouring element shares, so `n` elements ask `2n + 1` conditions of the thread, not
/// `3n`, and leave it the freedom to bend. Three Gauss points, none shared, lock almost as
/// much as the full rule (docs/elastica.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxialIntegration {
    /// 5-point Gauss, exact for the compatible strain.
    #[default]
    Full,
    /// 3-point Gauss–Lobatto (the ends and the middle, Simpson's rule): free of membrane
    /// locking. The reduced rule of Exudyn's cable.
    Lobatto,
}

/// One quadrature point of an element and what is integrated there.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    /// The shape functions there.
    shape: Shape,
    /// Its weight times the element's length.
    scale: Real,
    /// Whether the axial energy (and the Kelvin–Voigt force) is sampled there.
    axial: bool,
    /// Whether the nonlinear bending energy is sampled there.
    bending: bool,
}

/// The most points an element integrates over: 5 bending and 3 Lobatto axial ones.
const MAX_POINTS: usize = 8;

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
    /// How the axial energy is integrated.
    pub axial_integration: AxialIntegration,
    /// The axial strain measure.
    pub axial_strain: AxialStrain,
    /// The scalar factor `k` of the linear bending stiffness `K_b = k ⊗ I₃`,
    /// `k_km = EI l ∫ S_k,xx S_m,xx dξ`; zero unless `bending` is `Linear`.
    linear_bending: [[Real; 4]; 4],
    /// The quadrature points, `points[..n_points]` (their shape functions depend only on `l`:
    /// evaluated once, not at every force evaluation, whose divisions by `l` and `l²` they were
    /// half the cost of). With the full axial rule the axial and bending energies share the 5
    /// Gauss points; with the Lobatto rule the bending has its 5 and the axial its 3.
    points: [Point; MAX_POINTS],
    n_points: usize,
}

impl CableElement {
    /// An element with the full axial integration, precomputing the constant linear bending
    /// stiffness if that law is chosen.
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
        let mut el = CableElement {
            length,
            ea,
            ei,
            damping,
            axial,
            bending,
            axial_integration: AxialIntegration::Full,
            axial_strain: AxialStrain::Green,
            linear_bending,
            points: [Point {
                shape: Shape::at(0.0, length),
                scale: 0.0,
                axial: false,
                bending: false,
            }; MAX_POINTS],
            n_points: 0,
        };
        el.place_points();
        el
    }

    /// The same element with the axial strain measured by `strain`.
    pub fn with_axial_strain(mut self, strain: AxialStrain) -> Self {
        self.axial_strain = strain;
        self
    }

    /// The same element with the axial energy integrated by `rule`.
    pub fn with_axial_integration(mut self, rule: AxialIntegration) -> Self {
        self.axial_integration = rule;
        self.place_points();
        self
    }

    /// Lay out the quadrature points: the 5 Gauss points carry the nonlinear bending energy and,
    /// under the full rule, the axial energy; the Lobatto rule adds its own 3 axial points. Points
    /// with nothing to integrate (bending ones under the linear or no bending law) are left out.
    fn place_points(&mut self) {
        let bending = !matches!(self.bending, BendingLaw::None | BendingLaw::Linear);
        let rule = |g: Gauss<5>| g.points.into_iter().zip(g.weights);
        let mut layout: Vec<(Real, Real, bool, bool)> = Vec::with_capacity(MAX_POINTS);
        if self.axial_integration == AxialIntegration::Full {
            layout.extend(rule(GAUSS5).map(|(xi, w)| (xi, w, true, bending)));
        } else {
            if bending {
                layout.extend(rule(GAUSS5).map(|(xi, w)| (xi, w, false, true)));
            }
            let axial = LOBATTO3.points.into_iter().zip(LOBATTO3.weights);
            layout.extend(axial.map(|(xi, w)| (xi, w, true, false)));
        }
        for (point, &(xi, w, axial, bending)) in self.points.iter_mut().zip(&layout) {
            *point = Point {
                shape: Shape::at(xi, self.length),
                scale: w * self.length,
                axial,
                bending,
            };
        }
        self.n_points = layout.len();
    }

    fn points(&self) -> &[Point] {
        &self.points[..self.n_points]
    }
}

impl CableElement {
    /// The axial force the deformed thread carries where its gradient is `r_x` (N,
    /// `∂ψ/∂|r_x|`): `EA ε |r_x|` under Green's strain, `EA ε` under the engineering strain;
    /// negative in compression under the full law, 0 where a slack thread is slack.
    pub fn tension(&self, rx: Vec3) -> Real {
        let r = rx.dot(rx);
        self.tension_of_strain(self.axial_strain.at(r), r)
    }

    /// The tension at strain `eps` and `R = |r_x|²`, 0 where a slack thread is slack.
    fn tension_of_strain(&self, eps: Real, r: Real) -> Real {
        if self.axial == AxialLaw::Slack && eps <= 0.0 {
            0.0
        } else {
            self.axial_strain.tension(self.ea, eps, r)
        }
    }

    /// The element's axial strain (its [`AxialStrain`]) at `xi ∈ [0, 1]` of coordinates `e`, as
    /// its axial rule defines it: the compatible strain under the full rule; under the Lobatto
    /// rule, which sees the strain only at its three points (the cubic stretches between them
    /// at no cost), linear between the values there.
    pub fn strain_at(&self, e: &Coords, xi: Real) -> Real {
        let strain = |xi: Real| {
            let rx = Shape::at(xi, self.length).gradient(e);
            self.axial_strain.at(rx.dot(rx))
        };
        match self.axial_integration {
            AxialIntegration::Full => strain(xi),
            AxialIntegration::Lobatto => {
                let (a, b) = if xi <= 0.5 { (0.0, 0.5) } else { (0.5, 1.0) };
                let w = (xi - a) / (b - a);
                strain(a) + w * (strain(b) - strain(a))
            }
        }
    }

    /// The axial force ([`Self::tension`]'s) at `xi` with the strain of [`Self::strain_at`] (so
    /// the pointwise [`Self::tension`] under the full rule).
    pub fn tension_at(&self, e: &Coords, xi: Real) -> Real {
        match self.axial_integration {
            AxialIntegration::Full => self.tension(Shape::at(xi, self.length).gradient(e)),
            AxialIntegration::Lobatto => {
                let eps = self.strain_at(e, xi);
                self.tension_of_strain(eps, self.axial_strain.stretch_squared(eps))
            }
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
    /// Largest axial tension ([`CableElement::tension`]) at an axial quadrature point (N): the
    /// force the deformed thread carries (`∂U/∂|r_x|` per unit reference length); 0 if all
    /// slack or compressed.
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
    let (mut axial_g1, mut viscous_g1) = ([[z; 3]; MAX_POINTS], [[z; 3]; MAX_POINTS]);
    for (p, pt) in el.points().iter().enumerate() {
        let (sh, scale) = (&pt.shape, pt.scale);
        let rx = combine(&x, &sh.dx);
        let r = dot(&rx, &rx);
        let eps = (r - 1.0) * 0.5;
        let mut d = [z; 3];
        if pt.axial {
            let axial = el.axial.density(el.axial_strain, el.ea, r);
            axial_energy += axial.psi * scale;
            let s2 = el.axial_strain.tension_squared(eps, r);
            stretch = (eps.simd_gt(z) & s2.simd_gt(stretch)).select(s2, stretch);
            d = axial.d;
            axial_g1[p] = std::array::from_fn(|c| rx[c] * (d[0] * 2.0));
        }
        let mut rxx = [z; 3];
        if pt.bending {
            rxx = combine(&x, &sh.dxx);
            let b = el
                .bending
                .density(el.ei, r, dot(&rx, &rxx), dot(&rxx, &rxx));
            bending_energy += b.psi * scale;
            d = if pt.axial {
                std::array::from_fn(|i| d[i] + b.d[i])
            } else {
                b.d
            };
        }
        let g1: [Lanes; 3] = std::array::from_fn(|c| rx[c] * (d[0] * 2.0) + rxx[c] * d[1]);
        let g2: [Lanes; 3] = std::array::from_fn(|c| rx[c] * d[1] + rxx[c] * (d[2] * 2.0));
        add_gradient_lanes(&mut force, sh, scale, &g1, &g2);
        if let (true, Some(v)) = (pt.axial, &v) {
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
    for (p, pt) in el.points().iter().enumerate().filter(|(_, pt)| pt.axial) {
        add_gradient_lanes(&mut axial_force, &pt.shape, pt.scale, &axial_g1[p], &[z; 3]);
        if v.is_some() {
            add_gradient_lanes(&mut viscous, &pt.shape, pt.scale, &viscous_g1[p], &[z; 3]);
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
    let mut stretch: Real = 0.0;
    for pt in el.points() {
        let (sh, scale) = (&pt.shape, pt.scale);
        let rx = sh.gradient(e);
        let r = rx.dot(rx);
        let eps = 0.5 * (r - 1.0);
        let mut dens = Density::default();
        if pt.axial {
            let axial = el.axial.density(el.axial_strain, el.ea, r);
            add_axial(
                el,
                out,
                &mut stretch,
                (sh, scale),
                (axial.psi, r),
                rx * axial.d[0],
            );
            dens = axial;
        }
        let mut rxx = Vec3::ZERO;
        if pt.bending {
            rxx = sh.curvature_vector(e);
            let b = el.bending.density(el.ei, r, rx.dot(rxx), rxx.dot(rxx));
            out.bending_energy += scale * b.psi;
            add_density(&mut dens, &b);
        }
        let g1 = rx * (2.0 * dens.d[0]) + rxx * dens.d[1];
        let g2 = rx * dens.d[1] + rxx * (2.0 * dens.d[2]);
        add_gradient(&mut out.residual, sh, scale, g1, g2);
        add_density_hessian(&mut jac.stiffness, sh, scale, rx, rxx, &dens.d, &dens.dd);
        let taut = el.axial == AxialLaw::Full || eps > 0.0;
        if let (true, Some(v)) = (pt.axial && el.damping > 0.0 && taut, edot) {
            add_viscous(el, out, Some(jac), sh, (scale, scale), rx, sh.gradient(v));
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
    let em: Coords = std::array::from_fn(|k| (e0[k] + e1[k]) * 0.5);
    let mut stretch: Real = 0.0;
    for pt in el.points() {
        let (sh, scale) = (&pt.shape, pt.scale);
        let (rx0, rx1, rx) = (sh.gradient(e0), sh.gradient(e1), sh.gradient(&em));
        let (r0, r1) = (rx0.dot(rx0), rx1.dot(rx1));
        let (mut d, mut h) = ([0.0; 3], [[0.0; 3]; 3]);
        if pt.axial {
            let psi1 = el.axial.density(el.axial_strain, el.ea, r1).psi;
            let axial = el.axial.discrete_gradient(el.axial_strain, el.ea, r0, r1);
            add_axial(
                el,
                out,
                &mut stretch,
                (sh, scale),
                (psi1, r1),
                rx * axial.d[0],
            );
            (d, h) = (axial.d, axial.h);
        }
        let mut rxx = Vec3::ZERO;
        if pt.bending {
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
            add_density_hessian(&mut j.stiffness, sh, half, rx, rxx, &d, &h);
        }
        let taut = el.axial == AxialLaw::Full || rx.dot(rx) > 1.0;
        if let (true, Some(v)) = (pt.axial && el.damping > 0.0 && taut, edot) {
            add_viscous(
                el,
                out,
                jac.as_deref_mut(),
                sh,
                (scale, half),
                rx,
                sh.gradient(v),
            );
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

/// One axial point's outputs: its energy (density `psi` at `R = r`), the largest tension's
/// square so far in `stretch` (one square root an element, after the loop, instead of one a
/// point), and its axial force `2 d_R r_x` given as `half = d_R r_x`.
fn add_axial(
    el: &CableElement,
    out: &mut ElementResidual,
    stretch: &mut Real,
    (sh, scale): (&Shape, Real),
    (psi, r): (Real, Real),
    half: Vec3,
) {
    out.axial_energy += scale * psi;
    let eps = 0.5 * (r - 1.0);
    let s2 = el.axial_strain.tension_squared(eps, r);
    if eps > 0.0 && s2 > *stretch {
        *stretch = s2;
    }
    add_gradient(&mut out.axial, sh, scale, half * 2.0, Vec3::ZERO);
}

/// The Hessian of one point's density in `e`, `scale ∂²ψ/∂e²` with the derivatives `d` and
/// the Hessian `h` of `ψ` in `(R, N, Q)` (the module docs' chain rule), added to `k`.
fn add_density_hessian(
    k: &mut [[Mat3; 4]; 4],
    sh: &Shape,
    scale: Real,
    rx: Vec3,
    rxx: Vec3,
    d: &[Real; 3],
    h: &[[Real; 3]; 3],
) {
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
    add_hessian(k, sh, scale, h11, h12, h12.transpose(), h22);
}

/// The Kelvin–Voigt force `EA α ε̇ r_x` at one point of a taut thread, `ε̇ = r_x·v_x`, with its
/// dissipation, weighted by `scale`; and, if `jac` is given, its position Jacobian
/// `EA α (ε̇ I + r_x v_xᵀ)` weighted by `stiffness_scale` and its velocity Jacobian
/// `EA α r_x r_xᵀ` by `scale`.
fn add_viscous(
    el: &CableElement,
    out: &mut ElementResidual,
    jac: Option<&mut ElementJacobian>,
    sh: &Shape,
    (scale, stiffness_scale): (Real, Real),
    rx: Vec3,
    vx: Vec3,
) {
    let c = el.ea * el.damping;
    let rate = rx.dot(vx);
    out.dissipation += scale * c * rate * rate;
    add_gradient(&mut out.residual, sh, scale, rx * (c * rate), Vec3::ZERO);
    add_gradient(&mut out.viscous, sh, scale, rx * (c * rate), Vec3::ZERO);
    if let Some(j) = jac {
        let z = Mat3::ZERO;
        let hk = (scaled_identity(rate) + outer(rx, vx)) * c;
        add_hessian(&mut j.stiffness, sh, stiffness_scale, hk, z, z, z);
        add_hessian(&mut j.damping, sh, scale, outer(rx, rx) * c, z, z, z);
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
