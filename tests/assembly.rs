//! The assembled global residual and its Jacobians against finite differences, on two threads
//! crossing at a shared knot, with a bullet (lumped mass), a strong central gravity field (its
//! Jacobian is comparable to the stiffness here, so an error in it shows), Kelvin–Voigt
//! damping, a dead load and a clamp: every force the engine has, through the sparse assembly.

use snare::Simulation;
use snare::engine::state::State;
use snare::systems::contact::ContactSystem;

const SCENE: &str = r#"Scene(
    name: "cross",
    thread: ThreadModel(
        section: circular(young: 1e9, diameter: 0.01, density: 1440.0),
        axial: full, bending: exact, damping: 0.01,
    ),
    threads: [
        ThreadSpec(start: (-1.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 2),
        ThreadSpec(start: (0.0, -1.0, 0.0), end: (0.0, 1.0, 0.0), elements: 4),
    ],
    supports: [Support(at: NodeRef(thread: 0, node: 0), kind: clamped)],
    loads: [PointLoad(at: NodeRef(thread: 1, node: 4), force: (0.0, 0.0, -3.0))],
    bullets: [BulletSpec(at: NodeRef(thread: 0, node: 2), mass: 0.5)],
    gravity: central(mu: 20.0, center: (0.0, 0.3, -1.5)),
    solver: static(StaticSolver()),
)"#;

#[test]
fn crossing_threads_share_the_knot_position_but_not_its_gradients() {
    let sim = Simulation::from_ron_str(SCENE, "cross").unwrap();
    // Thread 0: 3 nodes, thread 1: 5 nodes, one shared: 7 positions; 8 gradients.
    assert_eq!(sim.state().n_slots(), 7 + 8);
    assert_eq!(
        sim.state().thread_nodes[0][1],
        sim.state().thread_nodes[1][2]
    );
}

#[test]
fn global_jacobians_match_finite_differences() {
    check_jacobians(SCENE, |_| {}, |_, _| {});
}

/// The same through the mass–spring model (springs, lumped masses, pinned instead of clamped).
#[test]
fn mass_spring_global_jacobians_match_finite_differences() {
    let scene = SCENE
        .replace("damping: 0.01,", "damping: 0.01, model: mass_spring,")
        .replace("kind: clamped", "kind: pinned");
    let sim = Simulation::from_ron_str(&scene, "cross").unwrap();
    assert_eq!(sim.state().n_slots(), 7, "positions only");
    assert_eq!(sim.state().springs.slots.len(), 6);
    check_jacobians(&scene, |_| {}, |_, _| {});
}

/// The same in the Hill frame, undamped, so the damping matrix is the Coriolis term's alone
/// (`2 M ⊗ [Ω]×`, skew), with the lumped mass as well as the consistent one.
#[test]
fn hill_frame_jacobians_match_finite_differences() {
    let hill = SCENE
        .replace("damping: 0.01", "damping: 0.0")
        .replace(
            "gravity: central(mu: 20.0, center: (0.0, 0.3, -1.5)),",
            "gravity: hill(mu: 2000.0, radius: 1.5),",
        )
        .replace(
            "solver: static(StaticSolver()),",
            "solver: dynamic(DynamicSolver(integrator: newmark, dt: 1e-3, duration: 1e-3)),",
        );
    check_jacobians(&hill, |_| {}, |_, _| {});
    let lumped = hill.replace("duration: 1e-3)", "duration: 1e-3, mass: lumped)");
    check_jacobians(&lumped, |_| {}, |_, _| {});
}

/// The same with a tether from a 3 kg chaser to the loaded knot, taut on its elastic branch
/// and, with a brake below its tension, sliding (a dynamic scene: a tether's reel has a
/// history).
#[test]
fn tether_jacobians_match_finite_differences() {
    let dynamic = SCENE.replace(
        "solver: static(StaticSolver()),",
        "solver: dynamic(DynamicSolver(integrator: newmark, dt: 1e-3, duration: 1e-3)),",
    );
    for brake in ["None", "Some(50.0)"] {
        let tethered = dynamic.replace(
            "    gravity:",
            &format!(
                "    tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.5, 0.5, 1.0), \
                 mass: Some(3.0)), knot: node((thread: 1, node: 4)), ea: 1e3, paid_out: 1.0, \
                 brake: {brake})),\n    gravity:"
            ),
        );
        check_jacobians(&tethered, |_| {}, |_, _| {});
    }
}

/// [`SCENE`] with three spheres, pressed into it by [`press_spheres`].
fn contact_scene(thread_contact: &str) -> String {
    SCENE
        .replace(
            "solver: static(StaticSolver()),",
            "solver: dynamic(DynamicSolver(integrator: newmark, dt: 1e-3, duration: 1e-3)),",
        )
        .replace(
            "gravity:",
            &format!(
                "debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 3, \
                 spacing: 0.5, layer_spacing: 1.0, distance: 3.0), radius: 0.15, mass: 0.2)), \
                 contact: ContactSpec(penalty: 1e4{thread_contact}), gravity:"
            ),
        )
}

/// A sphere pressed into the middle of thread 1's second element, one onto thread 0's free
/// end node, and a third overlapping the second.
fn press_spheres(st: &mut State) {
    let p = &st.particles.slots;
    let set = |q: &mut Vec<f64>, s: u32, x: [f64; 3]| {
        q[3 * s as usize..3 * s as usize + 3].copy_from_slice(&x)
    };
    // Thread 1 runs along y from −1 to 1 (4 elements): its second element spans [−0.5, 0].
    set(&mut st.q, p[0], [0.02, -0.27, 0.12]);
    // Thread 0's far end (node 2) is at (1, 0, 0).
    set(&mut st.q, p[1], [1.1, 0.05, 0.08]);
    set(&mut st.q, p[2], [1.2, 0.25, 0.1]);
}

/// Contact in the Newton matrix: [`press_spheres`]' interior closest point (whose motion the
/// Jacobian must carry), end node and sphere–sphere pair.
#[test]
fn contact_jacobians_match_finite_differences() {
    check_jacobians(&contact_scene(""), press_spheres, |contact, st| {
        let threads = &contact.thread_contacts;
        let spheres: Vec<_> = contact.sphere_contacts(st).collect();
        assert_eq!(threads.len(), 2, "{threads:?}");
        assert!(
            threads.iter().any(|c| c.xi > 0.0 && c.xi < 1.0),
            "an interior contact"
        );
        assert!(
            threads.iter().any(|c| c.xi == 1.0),
            "a contact at the end node"
        );
        assert_eq!(spheres.len(), 1);
    });
}

/// The same with the distributed thread contact: each penetrating point of the midpoint rule
/// a fixed point of the element (no closest-point motion term); two spheres press several
/// points each.
#[test]
fn distributed_contact_jacobians_match_finite_differences() {
    let scene = contact_scene(", thread: distributed(penalty: 1e6, points: 32)");
    check_jacobians(&scene, press_spheres, |contact, st| {
        let threads = &contact.thread_contacts;
        let of = |p: u32| threads.iter().filter(|c| c.particle == p).count();
        assert!(of(1) >= 2 && of(2) >= 2, "{threads:?}");
        assert!(threads.iter().all(|c| !c.closest && c.stiffness > 0.0));
        assert_eq!(contact.sphere_contacts(st).count(), 1);
    });
}

/// Both with normal damping (restitution 0.3), with friction (μ 0.4, slip velocity 0.5 m/s,
/// of the order of the state's slip, where the law bends most) and with both: each contact's
/// dashpot and friction in the damping matrix and their position Jacobians (the normal's turn,
/// the normal force's change, and at the interior closest point its motion) in the stiffness,
/// at a moving state.
#[test]
fn damped_contact_jacobians_match_finite_differences() {
    let dissipative = [
        ", restitution: 0.3",
        ", friction: 0.4, slip_velocity: 0.5",
        ", restitution: 0.3, friction: 0.4, slip_velocity: 0.5",
    ];
    let threads = ["", ", thread: distributed(penalty: 1e6, points: 32)"];
    for (thread, forces) in threads.iter().flat_map(|t| dissipative.map(|d| (t, d))) {
        let scene = contact_scene(&format!("{thread}{forces}"));
        check_jacobians(&scene, press_spheres, |contact, st| {
            assert!(contact.damping.is_some());
            assert!(!contact.thread_contacts.is_empty());
            assert_eq!(contact.sphere_contacts(st).count(), 1);
        });
    }
}

fn check_jacobians(
    scene: &str,
    prepare: impl Fn(&mut State),
    contacts: impl Fn(&ContactSystem, &State),
) {
    let mut sim = Simulation::from_ron_str(scene, "cross").unwrap();
    let (state, asm) = sim.parts_mut();
    prepare(state);
    // A strongly deformed, moving state.
    let n = state.n_dofs();
    for i in 0..n {
        let x = (i as f64 * 0.7).sin();
        if !state.fixed[i] {
            state.q[i] += 0.2 * x;
            state.v[i] = 3.0 * (i as f64 * 1.3).cos();
        }
    }
    let state = &*state;
    asm.ensure_contact_pattern(state);
    let mut k = asm.matrix();
    let mut c = asm.matrix();
    let mut r = vec![0.0; n];
    asm.residual(
        state,
        1.0,
        &mut r,
        Some(snare::systems::assembly::Jacobians {
            stiffness: &mut k,
            damping: Some(&mut c),
            contact: true,
        }),
    );
    // The residual alone (the element kernel's four lanes, split where the kind changes:
    // this scene's two threads have elements of 1 m and 0.5 m) is the residual evaluated with
    // the Jacobians (the scalar kernel, one element at a time), to the bit.
    let mut alone = vec![0.0; n];
    asm.residual(state, 1.0, &mut alone, None);
    let bits = |r: &[f64]| r.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&alone), bits(&r));
    let dense = |vals: &[f64]| {
        let mut m = vec![vec![0.0; n]; n];
        let p = &asm.pattern;
        for (row, col, idx) in p.entries() {
            m[row][col] = vals[idx];
        }
        m
    };
    if let Some(contact) = &asm.contact {
        contacts(contact, state);
    }
    let (kd, cd) = (dense(&k), dense(&c));
    let mut st = state.clone();
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    let (mut worst_k, mut worst_c, mut scale_k, mut scale_c) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for j in (0..n).filter(|&j| !state.fixed[j]) {
        for (buf, worst, scale, m) in [
            (0, &mut worst_k, &mut scale_k, &kd),
            (1, &mut worst_c, &mut scale_c, &cd),
        ] {
            let x0 = if buf == 0 { st.q[j] } else { st.v[j] };
            let h = 1e-6 * (1.0 + x0.abs());
            let set = |st: &mut State, x: f64| {
                if buf == 0 { st.q[j] = x } else { st.v[j] = x }
            };
            set(&mut st, x0 + h);
            asm.residual(&st, 1.0, &mut rp, None);
            set(&mut st, x0 - h);
            asm.residual(&st, 1.0, &mut rm, None);
            set(&mut st, x0);
            for i in (0..n).filter(|&i| !state.fixed[i]) {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                *worst = worst.max((fd - m[i][j]).abs());
                *scale = scale.max(m[i][j].abs());
            }
        }
    }
    assert!(
        worst_k / scale_k < 1e-6,
        "K: relative error {:e}",
        worst_k / scale_k
    );
    assert!(
        worst_c / scale_c < 1e-6,
        "C: relative error {:e}",
        worst_c / scale_c
    );
}

/// The Newton solver factors a symmetric positive definite matrix by Cholesky, a nonsymmetric
/// one (viscous damping's position Jacobian) and an indefinite symmetric one by LU, and each
/// solve leaves a residual at round-off ([`check_solve`]).
#[test]
fn newton_solver_picks_cholesky_only_for_symmetric_positive_definite_matrices() {
    use snare::systems::solve::linear::NewtonSolver;
    for (damping, mass_factor, cholesky) in
        [(0.0, 4e6, true), (0.01, 4e6, false), (0.0, -4e6, false)]
    {
        let scene = SCENE.replace("damping: 0.01,", &format!("damping: {damping},"));
        let mut sim = Simulation::from_ron_str(&scene, "cross").unwrap();
        let s = newton_matrix(&mut sim, mass_factor);
        let mut solver = NewtonSolver::new(&sim.assembler().pattern);
        solver.factor(&s).unwrap();
        assert_eq!(
            solver.is_cholesky(),
            cholesky,
            "damping {damping}, mass × {mass_factor}"
        );
        check_solve(&sim.assembler().pattern, &s, |x| solver.solve(x));
    }
}

/// The block LDLᵀ factorization on a whole net (`scenes/paper_deploy.ron`: 144 elements, knots
/// closing loops of the mesh, so the factor fills in beyond the pattern and the left-looking
/// lists carry columns across many rows), at a large implicit step (`1/β' = 4e3 s⁻²`, where
/// the stiffness weighs against the mass): a residual at round-off ([`check_solve`]).
#[test]
fn block_ldl_solves_a_nets_newton_matrix() {
    use snare::systems::solve::linear::NewtonSolver;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_deploy.ron");
    let mut sim = Simulation::from_file(&path).unwrap();
    let s = newton_matrix(&mut sim, 4e3);
    let mut solver = NewtonSolver::new(&sim.assembler().pattern);
    solver.factor(&s).unwrap();
    assert!(solver.is_cholesky());
    check_solve(&sim.assembler().pattern, &s, |x| solver.solve(x));
}

/// `M/β' + K` of an implicit step with `1/β' = mass_factor` (4e6 s⁻² at h = 1e-3 s; negative:
/// an indefinite matrix), the fixed DOFs' rows and columns the identity's, at a deformed and
/// moving state of `sim`.
fn newton_matrix(sim: &mut Simulation, mass_factor: f64) -> Vec<f64> {
    let (state, asm) = sim.parts_mut();
    let n = state.n_dofs();
    for i in (0..n).filter(|&i| !state.fixed[i]) {
        state.q[i] += 1e-3 * (i as f64 * 0.7).sin();
        state.v[i] = 3.0 * (i as f64 * 1.3).cos();
    }
    let (mut k, mut r) = (asm.matrix(), vec![0.0; n]);
    let jac = snare::systems::assembly::Jacobians {
        stiffness: &mut k,
        damping: None,
        contact: true,
    };
    asm.residual(state, 1.0, &mut r, Some(jac));
    let m = asm.mass(state);
    let mut s: Vec<f64> = m.iter().zip(&k).map(|(m, k)| mass_factor * m + k).collect();
    asm.pattern.apply_fixed(&mut s, 1.0);
    s
}

/// `x = A⁻¹ b` by `solve` for `b_i = cos(2.3 i)`, checked to leave a residual at round-off,
/// `|A x − b| ≤ 1e-12 |A|∞ |x|∞` (a wrong triangle, a transposed entry or a permutation error
/// is off by O(1)); returns `(b, x)`.
fn check_solve(
    pattern: &snare::systems::assembly::pattern::BlockPattern,
    a: &[f64],
    solve: impl FnOnce(&mut [f64]),
) -> (Vec<f64>, Vec<f64>) {
    let n = pattern.dim();
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 2.3).cos()).collect();
    let mut x = b.clone();
    solve(&mut x);
    let mut ax = vec![0.0; n];
    pattern.mul(a, &x, &mut ax);
    let a_max = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let x_max = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (i, (l, r)) in ax.iter().zip(&b).enumerate() {
        assert!(
            (l - r).abs() <= 1e-12 * a_max * x_max,
            "DOF {i}: {l} vs {r}"
        );
    }
    (b, x)
}

/// The consistent mass solve (the slot-level Cholesky factor and its own triangular solves, on
/// two threads sharing a knot, a bullet and a clamp) leaves a residual at round-off
/// ([`check_solve`]); the explicit stepper's `−M⁻¹ r` is the same solve, negated.
#[test]
fn consistent_mass_solve_inverts_the_mass_matrix() {
    use snare::systems::solve::linear::MassSolver;
    let sim = Simulation::from_ron_str(SCENE, "cross").unwrap();
    let asm = sim.assembler();
    let m = asm.mass(sim.state());
    let mut solver = MassSolver::new(&asm.pattern, &asm.pattern.scalar_part(&m), false).unwrap();
    assert!(matches!(solver, MassSolver::Cholesky(_)));
    let (b, x) = check_solve(&asm.pattern, &m, |x| solver.solve(x));
    let mut negated = vec![0.0; b.len()];
    solver.solve_negated(&b, &mut negated);
    assert!(negated.iter().zip(&x).all(|(a, b)| *a == -b));
}
