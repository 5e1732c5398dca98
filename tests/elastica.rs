//! Large-deflection cantilever under a dead tip load against the elastica (Mattiasson 1981),
//! solved as the `scenes/cantilever.ron` scene with the load and mesh varied; and each bending
//! law's energy on a stretched circular arc against its closed form.
//!
//! Tolerance 0.5 % at 16 elements: the discretization error of 16 cubic
//! elements is ~1e-4, axial extensibility at EA/(EI/L²) = 1e6 adds ~P/EA = 1e-5; a wrong
//! bending or axial term moves the tip by percents.

use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::ancf::{AxialIntegration, AxialStrain, BendingLaw};
use snare::engine::math::GAUSS5;
use snare::engine::scene::{Scene, Section, Solver, parse_scene};

/// (λ = P L²/EI, w/L, u/L) from Mattiasson (1981), Table 1.
const ELASTICA: [(f64, f64, f64); 4] = [
    (1.0, 0.30172, 0.05643),
    (2.0, 0.49346, 0.16064),
    (5.0, 0.71379, 0.38763),
    (10.0, 0.81061, 0.55500),
];

fn base() -> Scene {
    let text = std::fs::read_to_string("scenes/cantilever.ron").unwrap();
    parse_scene(&text, "scenes/cantilever.ron").unwrap()
}

/// Tip (w/L, u/L) for load factor `lambda`, `n` elements and bending law `law`.
fn tip(lambda: f64, n: usize, law: BendingLaw) -> (f64, f64) {
    tip_of(
        lambda,
        n,
        (AxialStrain::Green, law),
        1e6,
        AxialIntegration::Full,
    )
}

/// Tip (w/L, u/L) of the cantilever with the strain measure and bending law `measures`, axial
/// stiffness `ea` (EI = L = 1, so `ea` is EA L²/EI) and the axial energy integrated by `rule`
/// (Newton to 1e-10 of the load).
fn tip_of(
    lambda: f64,
    n: usize,
    (strain, law): (AxialStrain, BendingLaw),
    ea: f64,
    rule: AxialIntegration,
) -> (f64, f64) {
    let mut s = base();
    s.threads[0].elements = n;
    s.thread.bending = law;
    s.thread.axial_strain = strain;
    s.thread.axial_integration = rule;
    s.thread.section = Section::Properties {
        ea,
        ei: 1.0,
        rho_a: 1.0,
        radius: 0.0,
    };
    if let Solver::Static(st) = &mut s.solver {
        (st.load_steps, st.tolerance) = (100, 1e-10);
    }
    s.loads[0].at.node = n;
    s.loads[0].force = Vec3::new(0.0, 0.0, -lambda); // EI = L = 1
    let mut sim = Simulation::from_scene(s).unwrap();
    let sum = sim.run().unwrap();
    let d = sum.loaded_nodes[0].displacement;
    (-d[2], -d[0])
}

/// The inextensible elastica's tip `(w/L, u/L)` under `λ = P L²/EI`, in closed form up to two
/// quadratures. With `θ(s)` the slope, `EI θ'' = −P cos θ`, `θ(0) = 0` and `θ'(L) = 0` give
/// `EI θ'²/2 = P (sin α − sin θ)` with `α` the tip slope, and with `sin α − sin θ = t²`
///
/// ```text
/// √(2λ) = ∫₀^√sinα 2 dt / √(1 − (sin α − t²)²)          (fixes α)
/// w/L = (1/√(2λ)) ∫₀^√sinα 2 (sin α − t²) dt / √(1 − (sin α − t²)²)
/// u/L = 1 − √(2 sin α / λ)                                (∫ cos θ ds in closed form)
/// ```
///
/// The integrands are smooth for `α < π/2`; 200 panels of 5-point Gauss give them to 1e-13
/// (at λ = 20, α = 1.533, the steepest), and bisection gives α to 1e-15. It reproduces
/// Mattiasson's table to its 5 digits (`the_closed_form_reproduces_mattiassons_table`).
fn elastica(lambda: f64) -> (f64, f64) {
    let integrals = |alpha: f64| {
        let sa = alpha.sin();
        let (top, panels) = (sa.sqrt(), 200);
        let (mut length, mut deflection) = (0.0, 0.0);
        for k in 0..panels {
            let h = top / panels as f64;
            for (&x, &w) in GAUSS5.points.iter().zip(&GAUSS5.weights) {
                let t = (k as f64 + x) * h;
                let c = sa - t * t;
                let f = 2.0 * w * h / (1.0 - c * c).sqrt();
                length += f;
                deflection += f * c;
            }
        }
        (length, deflection)
    };
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2 - 1e-12);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if integrals(mid).0 < (2.0 * lambda).sqrt() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let alpha = 0.5 * (lo + hi);
    let w = integrals(alpha).1 / (2.0 * lambda).sqrt();
    (w, 1.0 - (2.0 * alpha.sin() / lambda).sqrt())
}

#[test]
fn the_closed_form_reproduces_mattiassons_table() {
    for &(lambda, w, u) in &ELASTICA {
        let (wc, uc) = elastica(lambda);
        // The table's 5 digits: half a unit of the last.
        assert!(
            (wc - w).abs() <= 5e-6 && (uc - u).abs() <= 5e-6,
            "λ={lambda}: closed form ({wc:.7}, {uc:.7}), table ({w}, {u})"
        );
    }
}

/// Membrane locking and the Lobatto rule that frees a coarse thread of it, against the closed
/// form at 2, 4 and 8 elements, `EA L²/EI` = 1e6 and 1e7 (`docs/elastica.md`'s locking table:
/// `cargo test --release --test elastica locking -- --nocapture`). Measured at 4 elements, the
/// largest relative error of w/L and u/L:
///
/// - full rule: 1.6e-2 (λ = 1) to 4.2e-2 (λ = 20) at 1e6, and 2.0e-2 to 1.0e-1 at 1e7: it grows
///   with the axial stiffness, the mark of locking;
/// - Lobatto: 8.7e-5 (λ = 1) to 5.1e-3 (λ = 20), the same at both stiffnesses to 3e-5 (the
///   thread's stretch `P/EA`); at 8 elements 5.5e-6 to 4.8e-4.
///
/// Asserted: Lobatto at 4 elements within 1.5e-4 at λ = 1 and 7e-3 at every λ, at least 5× closer
/// than the full rule at every λ and stiffness, within 5e-5 of itself across the stiffnesses,
/// and within 6e-4 at 8 elements; the full rule's error at λ = 20 at least 1.5× larger at 1e7
/// than at 1e6. A lost Lobatto point, a wrong weight or the full rule in its place fails these.
#[test]
fn the_lobatto_rule_frees_a_coarse_cantilever_of_locking() {
    println!("| EA L²/EI | λ | axial rule | elements | w/L | u/L | err w | err u |");
    println!("|---|---|---|---|---|---|---|---|");
    let error = |lambda: f64, n: usize, ea: f64, rule: AxialIntegration| {
        let (w, u) = elastica(lambda);
        let (wn, un) = tip_of(lambda, n, (AxialStrain::Green, BendingLaw::Exact), ea, rule);
        let (ew, eu) = ((wn - w) / w, (un - u) / u);
        println!(
            "| {ea:.0e} | {lambda} | {rule:?} | {n} | {wn:.6} | {un:.6} | {ew:.2e} | {eu:.2e} |"
        );
        (ew.abs().max(eu.abs()), wn)
    };
    let (mut full_at_20, mut lobatto_w) = (vec![], vec![]);
    for ea in [1e6, 1e7] {
        for lambda in [1.0, 3.0, 7.0, 10.0, 15.0, 20.0] {
            let (full, _) = error(lambda, 4, ea, AxialIntegration::Full);
            let (lobatto, w) = error(lambda, 4, ea, AxialIntegration::Lobatto);
            let (fine, _) = error(lambda, 8, ea, AxialIntegration::Lobatto);
            let bound = if lambda == 1.0 { 1.5e-4 } else { 7e-3 };
            assert!(
                lobatto < bound,
                "λ={lambda} EA={ea:e}: Lobatto at 4 elements {lobatto:e}"
            );
            assert!(
                5.0 * lobatto < full,
                "λ={lambda} EA={ea:e}: {lobatto:e}, full {full:e}"
            );
            assert!(
                fine < 6e-4,
                "λ={lambda} EA={ea:e}: Lobatto at 8 elements {fine:e}"
            );
            lobatto_w.push(w);
            if lambda == 20.0 {
                full_at_20.push(full);
            }
        }
    }
    let (soft, stiff) = lobatto_w.split_at(lobatto_w.len() / 2);
    for (a, b) in soft.iter().zip(stiff) {
        assert!(
            (a - b).abs() < 5e-5 * a,
            "Lobatto w/L {a} at 1e6, {b} at 1e7"
        );
    }
    assert!(
        full_at_20[1] > 1.5 * full_at_20[0],
        "full rule at λ = 20: {full_at_20:?}"
    );
}

/// With Exudyn's measures (the engineering strain and the material curvature) the 64-element
/// cantilever at λ = 10, `EA L²/EI` = 1e6, gives Exudyn's tip: (0.81061688, 0.55499434) from
/// its `ObjectANCFCable2D` (PyPI `exudyn` 1.13.6, `benches/compare/measures_vs_exudyn.py`,
/// where the two codes agree to 1e-8). snare's own measures land 5.6e-6 away, so the test
/// tells the measures apart; the bound, 5e-8, is the reference's 8 digits and Newton's
/// tolerance.
#[test]
fn exudyns_measures_give_exudyns_elastica() {
    let exudyn = (0.81061688, 0.55499434);
    let full = AxialIntegration::Full;
    let (w, u) = tip_of(
        10.0,
        64,
        (AxialStrain::Engineering, BendingLaw::Material),
        1e6,
        full,
    );
    assert!(
        (w - exudyn.0).abs() < 5e-8 && (u - exudyn.1).abs() < 5e-8,
        "({w:.9}, {u:.9}) against Exudyn's {exudyn:?}"
    );
    let (w, _) = tip_of(10.0, 64, (AxialStrain::Green, BendingLaw::Exact), 1e6, full);
    assert!((w - exudyn.0).abs() > 1e-6, "snare's own measures: {w:.9}");
}

#[test]
fn sixteen_elements_match_the_elastica_for_every_bending_law() {
    for law in [BendingLaw::Exact, BendingLaw::Paper, BendingLaw::Linear] {
        for &(lambda, w, u) in &ELASTICA {
            let (wn, un) = tip(lambda, 16, law);
            let (ew, eu) = ((wn - w).abs() / w, (un - u).abs() / u);
            assert!(
                ew < 5e-3 && eu < 5e-3,
                "{law:?} λ={lambda}: w/L {wn:.5} (ref {w}), u/L {un:.5} (ref {u})"
            );
        }
    }
}

#[test]
fn convergence_table() {
    println!("| law | λ | elements | w/L | u/L | err w | err u |");
    println!("|---|---|---|---|---|---|---|");
    for law in [BendingLaw::Exact, BendingLaw::Paper, BendingLaw::Linear] {
        for &(lambda, w, u) in &ELASTICA {
            let mut last = f64::INFINITY;
            for n in [2, 4, 8, 16, 32] {
                let (wn, un) = tip(lambda, n, law);
                let (ew, eu) = ((wn - w).abs() / w, (un - u).abs() / u);
                println!("| {law:?} | {lambda} | {n} | {wn:.5} | {un:.5} | {ew:.2e} | {eu:.2e} |");
                last = ew.max(eu);
            }
            // 32 elements: the table's 5-digit reference values are the limit.
            assert!(last < 2e-3, "{law:?} λ={lambda} at 32 elements: {last:e}");
        }
    }
}

/// The same cantilever loaded by a bullet of mass m under uniform gravity g (massless thread):
/// the lumped-mass gravity path must reproduce the dead-load elastica, m g = P (λ = 10).
#[test]
fn tip_bullet_under_uniform_gravity_equals_the_dead_load() {
    let text = std::fs::read_to_string("scenes/cantilever.ron")
        .unwrap()
        .replace("rho_a: 1.0", "rho_a: 1e-12")
        .replace(
            "loads: [",
            "bullets: [BulletSpec(at: NodeRef(thread: 0, node: 16), mass: 2.0)],\n    gravity: uniform(g: (0.0, 0.0, -5.0)),\n    loads: [",
        )
        .replace("(0.0, 0.0, -10.0)", "(0.0, 0.0, 0.0)");
    let mut sim = Simulation::from_scene(parse_scene(&text, "bullet").unwrap()).unwrap();
    let d = sim.run().unwrap().loaded_nodes[0].displacement;
    let (w, u) = (-d[2], -d[0]);
    assert!(
        (w - 0.81061).abs() < 5e-3 * 0.81061 && (u - 0.55500).abs() < 5e-3 * 0.555,
        "w/L {w}, u/L {u}"
    );
}

/// Each bending law's energy on a stretched circular arc against its closed form. The thread
/// (length L = 2 m, EI = 1) is laid on the circle of radius R = 0.7 m with the stretch
/// `g(x) = |r_x| = a + 2bx` growing from 1 to 1.1 along it: `r(x) = R (sin φ, 1 − cos φ, 0)`,
/// `φ = (a x + b x²)/R`, so `r_xx = 2b t + (g²/R) n`. The laws' curvatures are then
/// `κ² = 4b² + g⁴/R²` (linear), `g⁴/R²` (paper: the part normal to the tangent),
/// `κ = 1/R` (exact) and `κ = g/R` (material: the turn per reference length), and
/// `U_b = (EI/2) ∫ κ² dx`. Nodes and gradients are set on the curve; the
/// Hermite interpolation's energy error falls as the fourth power of the element length
/// (measured 1.8e-6, 1.1e-7, 6.9e-9 for linear at 16, 32, 64 elements; at least 10× a
/// halving is asserted) to below 1e-7 at 64 elements, where linear and paper differ by 1e-3
/// (the `4b²` term) and a wrong power of R (0.7) or of the stretch (up to 1.46 in g⁴) by tens of
/// percent.
#[test]
fn each_bending_law_meets_its_closed_form_on_a_stretched_arc() {
    let (length, radius, a) = (2.0, 0.7, 1.0);
    let b = 0.1 / (2.0 * length);
    let g = |x: f64| a + 2.0 * b * x;
    let phi = |x: f64| (a * x + b * x * x) / radius;
    let point = |x: f64| Vec3::new(phi(x).sin(), 1.0 - phi(x).cos(), 0.0) * radius;
    let gradient = |x: f64| Vec3::new(phi(x).cos(), phi(x).sin(), 0.0) * g(x);
    // ∫ g⁴ dx = [g⁵/(10 b)] from 0 to L.
    let g4 = (g(length).powi(5) - g(0.0).powi(5)) / (10.0 * b);
    // ∫ g² dx = [g³/(6 b)] from 0 to L.
    let g2 = (g(length).powi(3) - g(0.0).powi(3)) / (6.0 * b);
    let r2 = radius * radius;
    for (law, exact) in [
        ("linear", 0.5 * (4.0 * b * b * length + g4 / r2)),
        ("paper", 0.5 * g4 / r2),
        ("exact", 0.5 * length / r2),
        ("material", 0.5 * g2 / r2),
    ] {
        let mut errors = vec![];
        for n in [16, 32, 64] {
            let text = format!(
                r#"Scene(
                name: "arc",
                thread: ThreadModel(section: properties(ea: 1e3, ei: 1.0, rho_a: 1.0), bending: {law}),
                threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: ({length:?}, 0.0, 0.0), elements: {n})],
                solver: static(StaticSolver()),
            )"#
            );
            let mut sim = Simulation::from_ron_str(&text, "arc").unwrap();
            let st = sim.parts_mut().0;
            let l = length / n as f64;
            for (e, slots) in st.elements.slots.clone().iter().enumerate() {
                for (node, x) in [(0, e as f64 * l), (2, (e + 1) as f64 * l)] {
                    for (slot, value) in [(slots[node], point(x)), (slots[node + 1], gradient(x))] {
                        let i = 3 * slot as usize;
                        st.q[i..i + 3].copy_from_slice(&value.to_array());
                    }
                }
            }
            let mut r = vec![0.0; sim.state().n_dofs()];
            let en = {
                let (st, asm) = sim.parts_mut();
                asm.residual(st, 0.0, &mut r, None)
            };
            errors.push((en.bending - exact).abs() / exact);
        }
        println!("{law}: U_b closed form {exact:.6} J, relative errors at 16/32/64: {errors:?}");
        assert!(errors[2] < 1e-7, "{law}: {errors:?}");
        assert!(
            errors.windows(2).all(|e| e[1] < 0.1 * e[0]),
            "{law} converges: {errors:?}"
        );
    }
}
