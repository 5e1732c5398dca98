//! Static closed forms: a cable under an axial tip load (Green strain), and the mass matrix's
//! total mass and first moment.

use snare::Simulation;
use snare::engine::scene::parse_scene;

fn axial_scene(ea: f64, p: f64, n: usize, law: &str) -> String {
    format!(
        "Scene(name: \"axial\", thread: ThreadModel(section: properties(ea: {ea}, ei: 0.01, rho_a: 2.0), axial: {law}, bending: exact),
          threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (2.0, 0.0, 0.0), elements: {n})],
          supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)],
          loads: [PointLoad(at: NodeRef(thread: 0, node: {n}), force: ({p}, 0.0, 0.0))],
          solver: static(StaticSolver(load_steps: 4, tolerance: 1e-12)))"
    )
}

/// Uniform stretch `s`: the tip equilibrium `EA ε s = P`, `ε = (s² - 1)/2`, gives the cubic
/// `EA (s³ - s)/2 = P`; the elongation is `(s - 1) L`. Exact for any mesh (uniform strain is
/// in the cubic Hermite space), so the tolerance is round-off: 1e-10 of the elongation.
#[test]
fn axial_tip_load_matches_green_strain_closed_form() {
    let (ea, p, length) = (100.0, 15.0, 2.0);
    let mut s: f64 = 1.0;
    for _ in 0..50 {
        s -= (0.5 * ea * (s * s * s - s) - p) / (0.5 * ea * (3.0 * s * s - 1.0));
    }
    let exact = (s - 1.0) * length;
    for n in [1, 3, 8] {
        let mut sim = Simulation::from_ron_str(&axial_scene(ea, p, n, "full"), "axial").unwrap();
        let sum = sim.run().unwrap();
        let d = sum.loaded_nodes[0].displacement;
        assert!(
            (d[0] - exact).abs() < 1e-10 * exact,
            "{n} elements: {} vs {exact}",
            d[0]
        );
        assert!(d[1].abs() < 1e-12 && d[2].abs() < 1e-12);
        // The tension EA ε s the stretched thread carries is the load P.
        assert!((sum.max_tension_n - p).abs() < 1e-9 * p);
    }
}

/// The slack law against the full law on a uniformly stretched and a uniformly compressed
/// thread (positions and gradients scaled by `s` along x, so `ε = (s² − 1)/2` everywhere):
/// stretched, both store `EA ε² L/2` (to 1e-12) and meet the tip-load closed form as above;
/// compressed, the full law stores the same and pushes, the slack law stores nothing (exactly
/// 0) and exerts no force (below 1e-20 N: the bending force of the straight thread's round-off
/// curvature).
#[test]
fn slack_law_carries_tension_like_the_full_law_and_no_compression() {
    let (ea, length) = (100.0, 2.0);
    for law in ["full", "slack"] {
        let mut sim = Simulation::from_ron_str(&axial_scene(ea, 15.0, 4, law), law).unwrap();
        for stretch in [1.01, 0.99] {
            let mut st = sim.state().clone();
            for x in st.q.iter_mut().step_by(3) {
                *x *= stretch;
            }
            let mut r = vec![0.0; st.n_dofs()];
            let en = sim.parts_mut().1.residual(&st, 0.0, &mut r, None);
            let strain: f64 = 0.5 * (stretch * stretch - 1.0);
            let stored = 0.5 * ea * strain * strain * length;
            let force = r.iter().map(|f| f.abs()).fold(0.0, f64::max);
            println!(
                "{law}, s = {stretch}: U = {} (EA ε² L/2 = {stored}), |r| = {force}",
                en.axial
            );
            if law == "slack" && stretch < 1.0 {
                assert_eq!(en.axial, 0.0, "{law}: compression");
                assert!(force < 1e-20, "{law}: compression pushes {force}");
            } else {
                assert!(
                    (en.axial - stored).abs() < 1e-12 * stored,
                    "{law}, s = {stretch}"
                );
                assert!(
                    force > 0.1 * ea * strain.abs(),
                    "{law}, s = {stretch}: {force}"
                );
            }
        }
        let d = sim.run().unwrap().loaded_nodes[0].displacement[0];
        let mut s: f64 = 1.0;
        for _ in 0..50 {
            s -= (0.5 * ea * (s * s * s - s) - 15.0) / (0.5 * ea * (3.0 * s * s - 1.0));
        }
        assert!(
            (d - (s - 1.0) * length).abs() < 1e-10 * (s - 1.0) * length,
            "{law}: {d}"
        );
    }
}

/// `1ₓᵀ M 1ₓ = ρA L` (a translation field) and `1ₓᵀ M q = ∫ ρA x dx = ρA L²/2` for a straight
/// thread along x from the origin: the consistent mass reproduces mass and first moment exactly;
/// its `m ⊗ I₃` product equals the general one.
#[test]
fn mass_matrix_total_mass_and_first_moment() {
    let text = axial_scene(100.0, 0.0, 5, "full").replace(
        "supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)],",
        "",
    );
    let scene = parse_scene(&text, "m").unwrap();
    let sim = Simulation::from_scene(scene).unwrap();
    let st = sim.state();
    let m = sim.assembler().mass(st);
    let n = st.n_dofs();
    let mut unit = vec![0.0; n];
    for (s, kind) in st.slot_kind.iter().enumerate() {
        if *kind == snare::engine::state::SlotKind::Position {
            unit[3 * s] = 1.0;
        }
    }
    let mut mu = vec![0.0; n];
    sim.assembler().pattern.mul(&m, &unit, &mut mu);
    let total: f64 = mu.iter().zip(&unit).map(|(a, b)| a * b).sum();
    let first: f64 = mu.iter().zip(&st.q).map(|(a, b)| a * b).sum();
    let (rho_a, length) = (2.0, 2.0);
    assert!((total - rho_a * length).abs() < 1e-13);
    assert!((first - rho_a * length * length / 2.0).abs() < 1e-13);
    // The m ⊗ I₃ product the steppers use is the full product (it skips only exact zeros).
    let x: Vec<f64> = (0..n).map(|i| (1.7 * i as f64).sin()).collect();
    let (mut full, mut kron) = (vec![0.0; n], vec![0.0; n]);
    sim.assembler().pattern.mul(&m, &x, &mut full);
    let slots = sim.assembler().pattern.scalar_part(&m);
    sim.assembler().pattern.mul_mass(&slots, &x, &mut kron);
    for (a, b) in full.iter().zip(&kron) {
        assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0), "{a} vs {b}");
    }
}

/// A mass–spring thread hanging from a pin under uniform gravity: each spring carries the
/// weight of the nodes below it, so the top spring's tension is `g ρA (L − l/2)` (the pinned
/// node's half-element mass rests on the pin), to the solver tolerance. (Unstretched and
/// straight, a string has no transverse stiffness and Newton's matrix is singular, so the chain
/// starts 0.1 % stretched.)
#[test]
fn hanging_mass_spring_thread_carries_the_weight_below() {
    let text = r#"Scene(
        name: "hanging_chain",
        thread: ThreadModel(section: properties(ea: 1e4, ei: 0.0, rho_a: 0.2), model: mass_spring),
        threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (0.0, 0.0, -2.0), elements: 10)],
        supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)],
        gravity: uniform(g: (0.0, 0.0, -9.81)),
        solver: static(StaticSolver(load_steps: 2)),
    )"#;
    let mut sim = snare::Simulation::from_ron_str(text, "hanging_chain").unwrap();
    // Start pre-stretched: a straight string without tension has no transverse stiffness.
    sim.parts_mut().0.q.iter_mut().for_each(|x| *x *= 1.001);
    let s = sim.run().unwrap();
    let expected = 9.81 * 0.2 * (2.0 - 0.1);
    assert!(
        (s.max_tension_n - expected).abs() < 1e-8 * expected,
        "{} vs {expected}",
        s.max_tension_n
    );
}

/// Without any load the clamped cantilever is already in equilibrium: solved at once (a zero
/// load's residual scale was `MIN_POSITIVE`, so round-off read as a relative residual of
/// 1e298 and the solve failed). A thread with no support has no static equilibrium: the error
/// says so, where it said "relative residual NaN" or named only faer's pivot.
#[test]
fn a_zero_load_is_solved_at_once_and_an_unsupported_thread_is_named() {
    let text = std::fs::read_to_string("scenes/cantilever.ron").unwrap();
    let unloaded = text.replace("force: (0.0, 0.0, -10.0)", "force: (0.0, 0.0, 0.0)");
    let mut sim = snare::Simulation::from_ron_str(&unloaded, "unloaded").unwrap();
    let s = sim.run().unwrap();
    assert_eq!(s.status, snare::simulation::RunStatus::Complete);
    let tip_slot = *sim.state().thread_nodes[0].last().unwrap();
    let tip = snare::engine::state::State::slot(&sim.state().q, tip_slot);
    assert!(
        (tip - snare::engine::Vec3::new(1.0, 0.0, 0.0)).length() < 1e-12,
        "{tip}"
    );
    let free = text.replace(
        "Support(at: NodeRef(thread: 0, node: 0), kind: clamped),",
        "",
    );
    let mut sim = snare::Simulation::from_ron_str(&free, "free").unwrap();
    let err = format!("{:#}", sim.run().unwrap_err());
    assert!(err.contains("support every thread"), "{err}");
}

/// The stop flag (what Ctrl-C and SIGTERM set) ends a static solve before its next Newton
/// iteration: the run returns `interrupted` with the iterate reached (it went on to the end,
/// and a second signal exited with nothing written); run again, it solves to equilibrium.
#[test]
fn a_static_solve_stops_when_asked() {
    let text = std::fs::read_to_string("scenes/cantilever.ron").unwrap();
    let mut sim = Simulation::from_ron_str(&text, "cantilever").unwrap();
    sim.stop_flag()
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let s = sim.run().unwrap();
    assert_eq!(s.status, snare::simulation::RunStatus::Interrupted);
    assert_eq!(s.steps, 0, "no iteration after the stop");
    sim.stop_flag()
        .store(false, std::sync::atomic::Ordering::Relaxed);
    assert_eq!(
        sim.run().unwrap().status,
        snare::simulation::RunStatus::Complete
    );
}
