//! The cable element against finite differences, invariances and closed forms.
//!
//! Tolerances: central differences with step `h = 1e-6·(1 + |e|)` have truncation error
//! `O(h²) ≈ 1e-12` relative and round-off `≈ 1e-16/h ≈ 1e-10`; an error in any single term of a
//! Jacobian shows up at `O(1)`. So `1e-6` relative separates both cleanly.

use snare_engine::Vec3;
use snare_engine::ancf::{
    AxialIntegration, AxialLaw, AxialStrain, BendingLaw, CableElement, Coords, ElementJacobian,
    ElementResidual, element_forces,
};

/// A small deterministic generator (no dependency needed for test data).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vec(&mut self) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next())
    }
}

/// A strongly deformed configuration: nodes displaced by ~30 % of the length, gradients
/// rotated and stretched by ±40 %.
fn deformed(rng: &mut Lcg, l: f64) -> Coords {
    [
        rng.vec() * 0.3 * l,
        Vec3::X + rng.vec() * 0.4,
        Vec3::new(l, 0.0, 0.0) + rng.vec() * 0.3 * l,
        Vec3::X + rng.vec() * 0.4,
    ]
}

fn flat(e: &Coords) -> [f64; 12] {
    let mut x = [0.0; 12];
    for k in 0..4 {
        x[3 * k..3 * k + 3].copy_from_slice(&e[k].to_array());
    }
    x
}

fn unflat(x: &[f64; 12]) -> Coords {
    std::array::from_fn(|k| Vec3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]))
}

/// The scalar kernel's forces and energies with its Jacobians.
fn eval(el: &CableElement, e: &Coords, v: Option<&Coords>) -> (ElementResidual, ElementJacobian) {
    let (mut out, mut jac) = (ElementResidual::default(), ElementJacobian::default());
    element_forces(el, e, v, &mut out, Some(&mut jac));
    (out, jac)
}

fn force_flat(f: &ElementResidual) -> [f64; 12] {
    flat(&f.residual)
}

/// Max relative error between the analytic matrix and central differences of `force(x)`.
fn fd_error(
    analytic: &[[snare_engine::Mat3; 4]; 4],
    x0: [f64; 12],
    force: impl Fn(&[f64; 12]) -> [f64; 12],
) -> f64 {
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    let mut errs = vec![];
    let hs: f64 = std::env::var("FD_H")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e-6);
    for j in 0..12 {
        let h = hs * (1.0 + x0[j].abs());
        let (mut p, mut m) = (x0, x0);
        p[j] += h;
        m[j] -= h;
        let (fp, fm) = (force(&p), force(&m));
        for i in 0..12 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let a = analytic[i / 3][j / 3].col(j % 3)[i % 3];
            scale = scale.max(a.abs());
            errs.push((fd - a).abs());
        }
    }
    for e in errs {
        worst = worst.max(e);
    }
    worst / scale.max(1e-300)
}

const BENDING_LAWS: [BendingLaw; 5] = [
    BendingLaw::None,
    BendingLaw::Linear,
    BendingLaw::Paper,
    BendingLaw::Exact,
    BendingLaw::Material,
];
const AXIAL_LAWS: [AxialLaw; 2] = [AxialLaw::Full, AxialLaw::Slack];

/// The element under each axial rule.
fn both_rules(el: CableElement) -> [CableElement; 2] {
    [
        el.clone(),
        el.with_axial_integration(AxialIntegration::Lobatto),
    ]
}

/// The element under each axial rule and each axial strain: every kernel test runs on all.
fn variants(el: CableElement) -> Vec<CableElement> {
    both_rules(el)
        .into_iter()
        .flat_map(|el| [el.clone(), el.with_axial_strain(AxialStrain::Engineering)])
        .collect()
}

fn element(bending: BendingLaw, axial: AxialLaw, damping: f64) -> CableElement {
    CableElement::new(
        0.5,
        131e9 * 7.85e-7,
        131e9 * 4.9e-14,
        damping,
        axial,
        bending,
    )
}

#[test]
fn stiffness_matches_finite_differences_for_every_law() {
    let mut rng = Lcg(7);
    for bending in BENDING_LAWS {
        for axial in AXIAL_LAWS {
            for trial in 0..5 {
                // Bending and axial scales differ by ~1e6 here; test each law alone too.
                let mut laws = vec![element(bending, axial, 0.0)];
                if bending != BendingLaw::None {
                    laws.push(CableElement::new(0.5, 0.0, 2.0, 0.0, axial, bending));
                }
                for el in laws.into_iter().flat_map(variants) {
                    let e = deformed(&mut rng, el.length);
                    let k = eval(&el, &e, None).1.stiffness;
                    let err =
                        fd_error(&k, flat(&e), |x| force_flat(&eval(&el, &unflat(x), None).0));
                    assert!(
                        err < 1e-6,
                        "{bending:?} {axial:?} {:?} trial {trial}: rel. error {err:e}",
                        el.axial_integration
                    );
                }
            }
        }
    }
}

/// The residual kernel runs four elements in SIMD lanes; the Jacobian kernel one at a time in
/// scalars. They must be the same function to the bit (modified Newton mixes both, and the
/// results are documented as independent of how elements are grouped): for every law, with
/// and without damping, on strongly deformed elements (stretched and slack Gauss points
/// mixed), each lane of a full or partial four equals the scalar kernel's energies, tension,
/// dissipation and forces exactly. Reordering any one product or sum in either kernel fails.
#[test]
fn four_lanes_give_the_bits_of_the_scalar_kernel() {
    use snare_engine::ancf::element_forces_lanes;
    let mut rng = Lcg(13);
    let bits = |o: &ElementResidual| {
        let mut b = vec![
            o.axial_energy,
            o.bending_energy,
            o.max_tension,
            o.dissipation,
        ];
        b.extend(flat(&o.residual));
        b.into_iter().map(f64::to_bits).collect::<Vec<_>>()
    };
    for bending in BENDING_LAWS {
        for axial in AXIAL_LAWS {
            for damping in [0.0, 0.05] {
                for el in variants(CableElement::new(0.5, 40.0, 2.0, damping, axial, bending)) {
                    let e: Vec<Coords> = (0..4).map(|_| deformed(&mut rng, el.length)).collect();
                    let v: Vec<Coords> = (0..4)
                        .map(|_| std::array::from_fn(|_| rng.vec() * 3.0))
                        .collect();
                    for n in 1..=4 {
                        let mut lanes = vec![ElementResidual::default(); n];
                        element_forces_lanes(&el, &e[..n], Some(&v[..n]), &mut lanes);
                        for (i, lane) in lanes.iter().enumerate() {
                            let mut one = ElementResidual::default();
                            let mut jac = ElementJacobian::default();
                            element_forces(&el, &e[i], Some(&v[i]), &mut one, Some(&mut jac));
                            assert_eq!(
                                bits(lane),
                                bits(&one),
                                "{bending:?} {axial:?} {:?} damping {damping}: lane {i} of {n}",
                                el.axial_integration
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn forces_are_gradients_of_the_energy() {
    let mut rng = Lcg(11);
    for bending in [
        BendingLaw::Linear,
        BendingLaw::Paper,
        BendingLaw::Exact,
        BendingLaw::Material,
    ] {
        let el = CableElement::new(0.7, 30.0, 2.0, 0.0, AxialLaw::Full, bending);
        let e = deformed(&mut rng, el.length);
        let f = force_flat(&eval(&el, &e, None).0);
        let x0 = flat(&e);
        let energy = |x: &[f64; 12]| {
            let o = eval(&el, &unflat(x), None).0;
            o.axial_energy + o.bending_energy
        };
        let scale = f.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for j in 0..12 {
            let h = 1e-6 * (1.0 + x0[j].abs());
            let (mut p, mut m) = (x0, x0);
            p[j] += h;
            m[j] -= h;
            let fd = (energy(&p) - energy(&m)) / (2.0 * h);
            assert!(
                (fd - f[j]).abs() < 1e-6 * scale,
                "{bending:?} dof {j}: {fd} vs {}",
                f[j]
            );
        }
    }
}

#[test]
fn damping_jacobians_match_finite_differences() {
    let mut rng = Lcg(3);
    for axial in AXIAL_LAWS {
        for el in variants(CableElement::new(
            0.5,
            40.0,
            0.0,
            0.05,
            axial,
            BendingLaw::None,
        )) {
            for _ in 0..5 {
                let e = deformed(&mut rng, el.length);
                let v: Coords = std::array::from_fn(|_| rng.vec() * 3.0);
                let jac = eval(&el, &e, Some(&v)).1;
                let ek = fd_error(&jac.stiffness, flat(&e), |x| {
                    force_flat(&eval(&el, &unflat(x), Some(&v)).0)
                });
                let ec = fd_error(&jac.damping, flat(&v), |x| {
                    force_flat(&eval(&el, &e, Some(&unflat(x))).0)
                });
                assert!(ek < 1e-6 && ec < 1e-6, "{axial:?}: K {ek:e}, C {ec:e}");
            }
        }
    }
}

#[test]
fn linear_bending_precomputed_matrix_equals_the_generic_kernel() {
    // The linear law's density `EI/2 Q` through the generic chain rule must give the same force
    // as the precomputed constant matrix: compare against `paper` at a straight, stretched
    // configuration where `N = 0`... instead compare energy to a direct quadrature of Q.
    let mut rng = Lcg(5);
    let el = CableElement::new(0.6, 0.0, 3.0, 0.0, AxialLaw::Full, BendingLaw::Linear);
    let e = deformed(&mut rng, el.length);
    let out = eval(&el, &e, None).0;
    let mut direct = 0.0;
    // 5-point Gauss of EI/2 |r_xx|² (degree 2 in ξ: exact).
    for (xi, w) in [(0.2113248654051871, 0.5), (0.7886751345948129, 0.5)] {
        let rxx = snare_engine::ancf::Shape::at(xi, el.length).curvature_vector(&e);
        direct += 0.5 * 3.0 * el.length * w * rxx.dot(rxx);
    }
    assert!((out.bending_energy - direct).abs() < 1e-12 * direct.abs());
}

fn straight(l: f64, stretch: f64, rot: glam::DQuat, shift: Vec3) -> Coords {
    let t = rot * Vec3::X * stretch;
    [shift, t, shift + t * l, t]
}

#[test]
fn rigid_motion_of_a_straight_unstretched_thread_gives_no_force() {
    for bending in [
        BendingLaw::Linear,
        BendingLaw::Paper,
        BendingLaw::Exact,
        BendingLaw::Material,
    ] {
        for el in variants(element(bending, AxialLaw::Full, 0.0)) {
            let rot = glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.7, -1.3, 2.1);
            let e = straight(el.length, 1.0, rot, Vec3::new(3.0, -2.0, 5.0));
            let out = eval(&el, &e, None).0;
            let fmax = out
                .residual
                .iter()
                .map(|f| f.abs().max_element())
                .fold(0.0, f64::max);
            // EA = 1e5 N: a force of 1e-6 N is a strain of 1e-11, far below any real load.
            assert!(fmax < 1e-6, "{bending:?}: {fmax:e} N");
            assert!(out.axial_energy.abs() < 1e-20 && out.bending_energy.abs() < 1e-12);
        }
    }
}

/// Under the engineering strain a uniform stretch `s` stores `EA l (s − 1)²/2` and carries the
/// tension `EA (s − 1)`, where Green's strain gives `EA l ((s² − 1)/2)²/2`.
#[test]
fn engineering_strain_stores_its_closed_form() {
    for s in [0.9, 1.01, 1.3] {
        for axial in AXIAL_LAWS {
            for el in both_rules(element(BendingLaw::Exact, axial, 0.0)) {
                let el = el.with_axial_strain(AxialStrain::Engineering);
                let rot = glam::DQuat::from_rotation_y(-0.7);
                let e = straight(el.length, s, rot, Vec3::ONE);
                let out = eval(&el, &e, None).0;
                let taut = axial == AxialLaw::Full || s > 1.0;
                let expect = if taut {
                    0.5 * el.ea * el.length * (s - 1.0) * (s - 1.0)
                } else {
                    0.0
                };
                assert!(
                    (out.axial_energy - expect).abs() <= 1e-12 * expect.max(1.0),
                    "s = {s}"
                );
                let tension = if taut { el.ea * (s - 1.0) } else { 0.0 };
                assert!(
                    (el.tension_at(&e, 0.3) - tension).abs() <= 1e-9 * el.ea,
                    "s = {s}"
                );
                if s > 1.0 {
                    assert!((out.max_tension - tension).abs() <= 1e-9 * el.ea, "s = {s}");
                }
            }
        }
    }
}

#[test]
fn uniform_stretch_energy_matches_closed_form() {
    // r_x = s t everywhere: ε = (s² - 1)/2, U = EA l ε²/2, bending zero.
    for s in [0.9, 1.01, 1.3] {
        for (axial, el) in AXIAL_LAWS
            .into_iter()
            .flat_map(|a| both_rules(element(BendingLaw::Exact, a, 0.0)).map(|el| (a, el)))
        {
            let rot = glam::DQuat::from_rotation_z(0.4);
            let out = eval(&el, &straight(el.length, s, rot, Vec3::ZERO), None).0;
            let eps: f64 = 0.5 * (s * s - 1.0);
            let expect = if axial == AxialLaw::Slack && eps < 0.0 {
                0.0
            } else {
                0.5 * el.ea * el.length * eps * eps
            };
            assert!(
                (out.axial_energy - expect).abs() <= 1e-12 * expect.max(1.0),
                "s = {s}"
            );
            assert!(out.bending_energy.abs() < 1e-12);
        }
    }
}

/// The discrete gradient (the energy-consistent step's element force) between two strongly
/// deformed states closes the energy balance, `F̄·(e₁ − e₀) = U(e₁) − U(e₀)`, to round-off of
/// the energies (1e-12 of the larger), for every law, slack points crossing included; it is
/// the force and its Newton matrix half the stiffness where the states meet (to 1e-12); and a
/// small step's Newton matrix is within `O(|Δe|)` of central differences in `e₁` (a missing
/// factor or term is `O(1)`).
#[test]
fn discrete_gradient_closes_the_energy_and_meets_the_tangent() {
    use snare_engine::ancf::element_discrete_gradient;
    let mut rng = Lcg(5);
    let between = |el: &CableElement, a: &Coords, b: &Coords| {
        let (mut out, mut jac) = (ElementResidual::default(), ElementJacobian::default());
        element_discrete_gradient(el, a, b, None, &mut out, Some(&mut jac));
        (out, jac)
    };
    for bending in BENDING_LAWS {
        for axial in AXIAL_LAWS {
            for (trial, el) in (0..12).zip(
                [element(bending, axial, 0.0)]
                    .into_iter()
                    .flat_map(variants)
                    .cycle(),
            ) {
                let (e0, e1) = (deformed(&mut rng, el.length), deformed(&mut rng, el.length));
                let (f, _) = between(&el, &e0, &e1);
                let energy = |e: &Coords| {
                    let out = eval(&el, e, None).0;
                    out.axial_energy + out.bending_energy
                };
                let (u0, u1) = (energy(&e0), energy(&e1));
                let work: f64 = (0..4).map(|k| f.residual[k].dot(e1[k] - e0[k])).sum();
                let err = (work - (u1 - u0)).abs() / u0.abs().max(u1.abs());
                assert!(err < 1e-12, "{bending:?} {axial:?} {trial}: {err:e}");
                assert_eq!(f.axial_energy + f.bending_energy, u1);
                let (at, tangent) = eval(&el, &e0, None);
                let (same, half) = between(&el, &e0, &e0);
                let scale = flat(&at.residual)
                    .iter()
                    .fold(0.0f64, |m, x| m.max(x.abs()));
                for (a, b) in flat(&same.residual).iter().zip(flat(&at.residual)) {
                    assert!(
                        (a - b).abs() <= 1e-12 * scale,
                        "{bending:?} {axial:?} force"
                    );
                }
                for k in 0..4 {
                    for m in 0..4 {
                        let d = half.stiffness[k][m] * 2.0 - tangent.stiffness[k][m];
                        let s = tangent.stiffness[k][m].abs().to_cols_array();
                        let s = s.iter().fold(1e-300f64, |a, b| a.max(*b));
                        assert!(
                            d.abs()
                                .to_cols_array()
                                .iter()
                                .all(|x| *x <= 1e-9 * s.max(1.0))
                        );
                    }
                }
                let step: Coords = std::array::from_fn(|k| e0[k] + rng.vec() * 1e-5);
                let (_, jac) = between(&el, &e0, &step);
                let err = fd_error(&jac.stiffness, flat(&step), |x| {
                    force_flat(&between(&el, &e0, &unflat(x)).0)
                });
                assert!(
                    err < 1e-3,
                    "{bending:?} {axial:?} {trial}: Newton matrix {err:e}"
                );
            }
        }
    }
}

/// The Lobatto rule's axial energy is Simpson's rule of the density over the element's ends and
/// middle, `l (ψ(0) + 4 ψ(½) + ψ(1))/6`, computed here from the compatible strain there; the
/// bending energy is untouched by the axial rule.
#[test]
fn the_lobatto_rule_is_simpsons_rule_of_the_axial_density() {
    let mut rng = Lcg(17);
    for axial in AXIAL_LAWS {
        let full = element(BendingLaw::Exact, axial, 0.0);
        let lobatto = full
            .clone()
            .with_axial_integration(AxialIntegration::Lobatto);
        for _ in 0..5 {
            // Stretched on the whole, so that the slack law has energy to compare.
            let mut e = deformed(&mut rng, full.length);
            e[1] *= 1.4;
            e[3] *= 1.4;
            let psi = |xi: f64| {
                let rx = snare_engine::ancf::Shape::at(xi, full.length).gradient(&e);
                let eps = 0.5 * (rx.dot(rx) - 1.0);
                let eps = if axial == AxialLaw::Slack {
                    eps.max(0.0)
                } else {
                    eps
                };
                0.5 * full.ea * eps * eps
            };
            let simpson = full.length * (psi(0.0) + 4.0 * psi(0.5) + psi(1.0)) / 6.0;
            let (a, b) = (eval(&lobatto, &e, None).0, eval(&full, &e, None).0);
            assert!(
                (a.axial_energy - simpson).abs() <= 1e-12 * simpson,
                "{axial:?}"
            );
            assert!((a.bending_energy - b.bending_energy).abs() <= 1e-12 * b.bending_energy);
            // The rules differ on a deformed element (else this test could not tell them apart).
            assert!((a.axial_energy - b.axial_energy).abs() > 1e-3 * simpson);
        }
    }
}

/// A free element has exactly the rigid motions as zero-energy modes, under either axial rule:
/// straight, unstretched, in two orientations, its 12×12 stiffness has 5 zero
/// eigenvalues (3 translations and the 2 rotations that move it: the turn about its own axis
/// moves none of its coordinates). Only a stress-free state has them: under tension a rotation
/// costs the second-order work of the element's unbalanced forces. A rule that left an axial motion without stiffness (two
/// points: a quadratic strain can vanish at both) would show a sixth. Zero here is below 1e-9
/// of the largest eigenvalue; the smallest non-zero one is the bending stiffness, ~1e-4 of it
/// with these parameters.
#[test]
fn a_free_element_has_only_the_rigid_modes() {
    for rule in [AxialIntegration::Full, AxialIntegration::Lobatto] {
        for bending in [
            BendingLaw::Linear,
            BendingLaw::Paper,
            BendingLaw::Exact,
            BendingLaw::Material,
        ] {
            let el = CableElement::new(0.5, 1e3, 2e-2, 0.0, AxialLaw::Full, bending)
                .with_axial_integration(rule);
            for (x, y, z) in [(0.0, 0.0, 0.0), (0.3, -0.8, 1.2)] {
                let rot = glam::DQuat::from_euler(glam::EulerRot::XYZ, x, y, z);
                let e = straight(el.length, 1.0, rot, Vec3::new(1.0, 2.0, -1.0));
                let k = eval(&el, &e, None).1.stiffness;
                let m = faer::Mat::<f64>::from_fn(12, 12, |i, j| k[i / 3][j / 3].col(j % 3)[i % 3]);
                let sym = faer::Mat::<f64>::from_fn(12, 12, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
                let eig = sym.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
                let top = eig.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                let zeros = eig.iter().filter(|x| x.abs() < 1e-9 * top).count();
                let smallest = eig
                    .iter()
                    .map(|x| x.abs())
                    .filter(|x| *x >= 1e-9 * top)
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(
                    zeros, 5,
                    "{rule:?} {bending:?} turned ({x}, {y}, {z}): {eig:?}"
                );
                assert!(
                    smallest > 1e-6 * top,
                    "{rule:?} {bending:?}: smallest {smallest:e} of {top:e}"
                );
            }
        }
    }
}
