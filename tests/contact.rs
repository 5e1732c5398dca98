//! Penalty contact against closed forms (docs/theory.md §4): sphere–sphere impact, a string under a
//! sphere's weight, a sphere sliding along a thread across element ends, momentum and energy
//! through contact, and explicit against implicit as the step shrinks.

mod common;

use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::scene::{Integrator, Solver, parse_scene};
use snare::engine::state::State;
use snare::systems::integrate::stepper::Stepper;

fn set(st: &mut State, slot: u32, x: Vec3) {
    st.q[3 * slot as usize..3 * slot as usize + 3].copy_from_slice(&x.to_array());
}

/// Two 0.1 kg spheres (R = 0.15 m, p = 1e6 N/m) meet head-on at ±1 m/s. A linear penalty on
/// the reduced mass m/2 makes the contact a half period of `ω = √(2p/m)`: it lasts
/// `π/ω = 7.025e-4 s` (within 1 %; velocity Verlet at 1e-6 s resolves it to
/// 0.15 %), and with no damping they part at the speed they met (restitution 1 within 1e-3).
#[test]
fn head_on_sphere_impact_lasts_half_a_period_and_restores_the_speed() {
    let text = r#"Scene(
        name: "impact",
        debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 2, spacing: 0.35,
                                            layer_spacing: 1.0, distance: 0.0), radius: 0.15, mass: 0.1)),
        contact: ContactSpec(penalty: 1e6),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-6, duration: 0.03)),
    )"#;
    let mut sim = Simulation::from_ron_str(text, "impact").unwrap();
    let p = sim.state().particles.slots.clone();
    sim.parts_mut().0.v[3 * p[0] as usize] = 1.0;
    sim.parts_mut().0.v[3 * p[1] as usize] = -1.0;
    let (st, asm) = sim.parts_mut();
    let mut stepper = Stepper::new(Integrator::VelocityVerlet, st, asm).unwrap();
    let (dt, mut inside, mut first, mut last) = (1e-6, false, 0.0, 0.0);
    for step in 1..=30_000 {
        stepper.step(st, asm, dt).unwrap();
        let d = (State::slot(&st.q, p[0]) - State::slot(&st.q, p[1])).length();
        let now = d < 0.3;
        if now && !inside {
            first = step as f64 * dt;
        }
        if !now && inside {
            last = step as f64 * dt;
        }
        inside = now;
    }
    let duration = last - first;
    let expected = std::f64::consts::PI / (2.0 * 1e6 / 0.1f64).sqrt();
    println!("contact {duration:.4e} s, expected {expected:.4e} s");
    assert!((duration - expected).abs() < 0.01 * expected);
    let v = sim.state().v[3 * p[1] as usize];
    assert!((v - 1.0).abs() < 1e-3, "restitution {v}");
}

/// The same impact with normal damping (`contact.restitution`): the spheres part at `e` times
/// the speed they met (the linear spring–dashpot's closed form `e = exp(−πζ/√(1−ζ²))`; within
/// 1 %, measured 0.12 % at e = 0.5 and 0.29 % at 0.2 at 1e-6 s), the energy they lose is what
/// the audit says the dashpot dissipated (`∫ c ġ² dt`, within 1e-3; measured 1e-5: the dashpot
/// sees the end-of-step velocity predicted to O(h²)), its split closes to round-off, and the
/// dashpot lowers the explicit limit `snare check` prints by `√(1+ζ²) − ζ`.
#[test]
fn a_damped_head_on_impact_rebounds_with_the_set_restitution() {
    for e in [0.5, 0.2] {
        let text = format!(
            r#"Scene(
            name: "impact",
            debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 2, spacing: 0.35,
                                                layer_spacing: 1.0, distance: 0.0), radius: 0.15, mass: 0.1)),
            contact: ContactSpec(penalty: 1e6, restitution: {e}),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-6, duration: 0.03)),
        )"#
        );
        let mut sim = Simulation::from_ron_str(&text, "impact").unwrap();
        let p = sim.state().particles.slots.clone();
        sim.parts_mut().0.v[3 * p[0] as usize] = 1.0;
        sim.parts_mut().0.v[3 * p[1] as usize] = -1.0;
        let omega = (2.0 * 1e6 / 0.1f64).sqrt();
        let log = f64::ln(e);
        let zeta = -log / (std::f64::consts::PI.powi(2) + log * log).sqrt();
        let limit = sim.contact_step().unwrap().dt;
        let damped = 2.0 * ((1.0 + zeta * zeta).sqrt() - zeta) / omega;
        assert!(
            (limit - damped).abs() < 1e-12 * damped,
            "{limit} against {damped}"
        );
        let summary = sim.run().unwrap();
        let a = summary.audit.unwrap();
        let v = sim.state().v[3 * p[1] as usize];
        println!("e = {e}: rebound {v}, {a:?}");
        assert!((v / e - 1.0).abs() < 0.01, "restitution {v} against {e}");
        let lost = 0.1 * (1.0 - v * v);
        assert!((a.damping_dissipated_j - lost).abs() < 1e-3 * lost, "{a:?}");
        assert!(a.unattributed_j.abs() < 1e-9 * a.energy_scale_j, "{a:?}");
        assert!(a.relative_error.abs() < 1e-3, "{a:?}");
    }
}

/// Regularized Coulomb friction (`contact.friction`) against its closed form: a 0.1 kg sphere
/// (R = 0.1 m) rests under g = 9.81 m/s² on a clamped straight thread inclined at θ, μ = 0.3,
/// slip velocity ε = 1 mm/s, starting at rest at the equilibrium overlap `m g cos θ/p`. At
/// `tan θ = μ/2` it sticks: it creeps at `v = ε tan θ/√(μ² − tan² θ)` (where `μ N v/√(v² + ε²)`
/// balances `m g sin θ`; within 1 %, against 0.73 m/s frictionless after 0.5 s). At
/// `tan θ = 2μ` it slides with `a = g (sin θ − μ cos θ)` (within 0.5 %: the regularization's
/// lag is `~ε/a`, 1e-3 of the speed reached), the audit's friction dissipation is `μ N` times
/// the distance slid (within 1 %), and the energy balance closes (1e-3 of its scale). Both
/// explicitly (velocity Verlet, 1e-5 s) and implicitly (Newmark, 1e-3 s, 300× the friction's
/// viscous time `m ε/(μ N)`: Newton through the friction's Jacobians).
#[test]
fn a_sphere_on_an_inclined_thread_sticks_below_the_friction_angle_and_slides_above_it() {
    let (mu, slip, g, m, radius, penalty) = (0.3, 1e-3, 9.81, 0.1, 0.1, 1e6);
    let steppers = [("velocity_verlet", 1e-5), ("newmark", 1e-3)];
    for ((integrator, dt), tan) in steppers
        .iter()
        .flat_map(|s| [0.5 * mu, 2.0 * mu].map(|t| (s, t)))
    {
        let theta = f64::atan(tan);
        let (c, s) = (theta.cos(), theta.sin());
        let text = format!(
            r#"Scene(
            name: "slope",
            thread: ThreadModel(section: properties(ea: 1e4, ei: 1.0, rho_a: 0.01, radius: 0.001)),
            threads: [ThreadSpec(start: ({:?}, 0.0, {:?}), end: ({:?}, 0.0, {:?}), elements: 1)],
            supports: [Support(at: NodeRef(thread: 0, node: 0), kind: clamped),
                       Support(at: NodeRef(thread: 0, node: 1), kind: clamped)],
            debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 1, spacing: 1.0,
                                                layer_spacing: 1.0, distance: 1.0), radius: {radius:?}, mass: {m:?})),
            contact: ContactSpec(penalty: {penalty:?}, friction: {mu:?}, slip_velocity: {slip:?}),
            gravity: uniform(g: (0.0, 0.0, {:?})),
            solver: dynamic(DynamicSolver(integrator: {integrator}, dt: {dt:?}, duration: 0.5)),
        )"#,
            -2.0 * c,
            2.0 * s,
            2.0 * c,
            -2.0 * s,
            -g
        );
        let mut sim = Simulation::from_ron_str(&text, "slope").unwrap();
        // Down the slope, and the thread's normal above it.
        let (along, normal) = (Vec3::new(c, 0.0, -s), Vec3::new(s, 0.0, c));
        let sphere = sim.state().particles.slots[0];
        let overlap = m * g * c / penalty;
        set(
            sim.parts_mut().0,
            sphere,
            normal * (radius + 0.001 - overlap),
        );
        let summary = sim.run().unwrap();
        let a = summary.audit.unwrap();
        let v = State::slot(&sim.state().v, sphere).dot(along);
        println!("{integrator}, tan θ = {tan}: v = {v:e} m/s, {a:?}");
        if tan < mu {
            let creep = slip * tan / (mu * mu - tan * tan).sqrt();
            assert!((v / creep - 1.0).abs() < 0.01, "creep {v} against {creep}");
        } else {
            let expected = g * (s - mu * c);
            assert!(
                (v / 0.5 / expected - 1.0).abs() < 5e-3,
                "{v} against {expected}"
            );
            let slid = State::slot(&sim.state().q, sphere).dot(along);
            let rubbed = mu * m * g * c * slid;
            assert!(
                (a.friction_dissipated_j / rubbed - 1.0).abs() < 0.01,
                "{a:?}"
            );
            assert!(a.relative_error.abs() < 1e-3, "{a:?}");
        }
    }
}

/// Sphere–sphere friction in an oblique impact: two 0.1 kg spheres (R = 0.15 m, p = 1e6 N/m,
/// μ = 0.2) meet at a normal speed of ±1 m/s while sliding past each other at 1 m/s. The
/// normal impulse `J = 2 m_eff u_n` (elastic) brings a tangential one `μ J` while they slide,
/// so their relative slip drops by `2 μ u_n = 0.8 m/s` (within 1 %: the normal turns by
/// ~1e-3 rad as they slide), the normal speed is restored (1e-3), the momentum is kept to
/// round-off, and the kinetic energy lost is what the audit says the friction dissipated
/// (1e-3). The spheres carry no spin, so the friction turns their orbital angular momentum:
/// the audit reports no drift of it.
#[test]
fn an_oblique_sphere_impact_loses_the_coulomb_share_of_its_slip() {
    let text = r#"Scene(
        name: "oblique",
        debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 2, spacing: 0.35,
                                            layer_spacing: 1.0, distance: 0.0), radius: 0.15, mass: 0.1)),
        contact: ContactSpec(penalty: 1e6, friction: 0.2, slip_velocity: 1e-3),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-6, duration: 0.05)),
    )"#;
    let mut sim = Simulation::from_ron_str(text, "oblique").unwrap();
    let p = sim.state().particles.slots.clone();
    // Aligned along x when they meet, 0.025 s in.
    let x0 = State::slot(&sim.state().q, p[0]);
    for (k, sign) in [(0, 1.0), (1, -1.0)] {
        let at = Vec3::new(x0.x + 0.35 * k as f64, x0.y - 0.0125 * sign, x0.z);
        set(sim.parts_mut().0, p[k], at);
        let v = &mut sim.parts_mut().0.v[3 * p[k] as usize..][..2];
        v.copy_from_slice(&[sign, 0.5 * sign]);
    }
    let kinetic = |st: &State| 0.05 * (st.v.iter().map(|v| v * v).sum::<f64>());
    let before = kinetic(sim.state());
    let summary = sim.run().unwrap();
    let a = summary.audit.unwrap();
    let (v0, v1) = (
        State::slot(&sim.state().v, p[0]),
        State::slot(&sim.state().v, p[1]),
    );
    let (u, w) = (v0.x - v1.x, v0.y - v1.y);
    println!("after: normal {u}, slip {w}, {a:?}");
    assert!((u + 2.0).abs() < 2e-3, "normal {u}");
    assert!(((1.0 - w) / 0.8 - 1.0).abs() < 0.01, "slip {w}");
    assert!(
        (v0 + v1).length() < 1e-12,
        "momentum {}",
        (v0 + v1).length()
    );
    let lost = before - kinetic(sim.state());
    assert!((a.friction_dissipated_j / lost - 1.0).abs() < 1e-3, "{a:?}");
    assert!(
        a.angular_momentum_drift_n_m_s.is_none(),
        "not conserved without spin"
    );
}

/// The crossing watch: a 1 m net of 0.1 m cells (0.4 m of thread round each, less than a
/// 0.3 m sphere's circumference, 0.95 m) pulled by heavy corner bullets at 10 m/s through four
/// such spheres. With contact the net carries them (none crosses a cell); with contact
/// switched off (a penalty of 1e-9 N/m) all four pass through the cells, and the summary
/// counts and warns of them.
#[test]
fn a_sphere_through_a_cell_too_small_for_it_is_counted() {
    let run = |penalty: &str| {
        let text = format!(
            r#"Scene(
            name: "sweep",
            thread: ThreadModel(section: circular(young: 1e9, diameter: 0.002, density: 1440.0)),
            net: Some(NetSpec(size: (1.0, 1.0), mesh: 0.1,
                              bullets: Some(NetBullets(mass: 5.0, speed: 10.0, angle_deg: 0.0)))),
            debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 2, columns: 2, spacing: 0.35,
                                                layer_spacing: 1.0, distance: 0.3), radius: 0.15, mass: 0.1)),
            contact: ContactSpec(penalty: {penalty}),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 5e-6, duration: 0.12, output_every: 100)),
        )"#
        );
        let mut sim = Simulation::from_ron_str(&text, "sweep").unwrap();
        let summary = sim.run().unwrap();
        (summary.capture.unwrap().tunnelled, summary.warnings)
    };
    let (with, warnings) = run("1e4");
    assert_eq!(with, 0, "{warnings:?}");
    let (without, warnings) = run("1e-9");
    assert_eq!(without, 4);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("4 spheres crossed the net")),
        "{warnings:?}"
    );
}

/// A string (EA = 1e4 N, no bending) of two threads of 1 m knotted at the middle (each keeps
/// its own gradient, so the string may kink there), pinned at x = ±1.01 m, so pre-stretched,
/// with a 1 kg sphere (R = 0.1 m) resting on the knot under g = 9.81 m/s² (the string itself
/// nearly massless). A round load touches the V of the string at two points, where the arms are
/// tangent to the sphere (4.4 mm either side of the knot here): the closed form below. The
/// solve (Newton through the contact Jacobian) meets its sag and tension; the sphere touches
/// each thread once, inside its last element. The kink there is what a C¹ cubic cannot carry:
/// it rounds it over part of the element, which leaves the sphere's sag 3.6e-3, 2.5e-3, 0.9e-3
/// relative off at 2, 8, 32 elements per half. Tolerances at 8: sag 3e-3, tension 2e-3 (a
/// penalty force off by its factor would move the sag by the penetration, the tension by %).
#[test]
fn string_under_a_sphere_matches_the_closed_form() {
    let text = common::string_under_a_sphere(
        "properties(ea: 1e4, ei: 0.0, rho_a: 1e-9, radius: 0.001)",
        1.0,
        "solver: static(StaticSolver(load_steps: 10)),",
    );
    let mut sim = Simulation::from_ron_str(&text, "string").unwrap();
    let a = 1.01;
    let st = sim.parts_mut().0;
    // Stretch along x: positions and gradients alike.
    for s in 0..st.n_slots() {
        st.q[3 * s] *= a;
    }
    // The sphere just touching the knot from above.
    let sphere = st.particles.slots[0];
    set(st, sphere, Vec3::new(0.0, 0.0, 0.1 + 0.001 - 1e-4));
    let summary = sim.run().unwrap();
    // Where the sphere rests: its centre is R cos φ above the contact points.
    let centre = State::slot(&sim.state().q, sphere).z;
    let contacts = &sim.assembler().contact.as_ref().unwrap().thread_contacts;
    assert_eq!(contacts.len(), 2, "{contacts:?}");
    let (ea, w, reach) = (1e4, 9.81, 0.1 + 0.001 - contacts[0].gap.abs());
    // The closed form of a round load on a string: the sphere touches the V at ±x_c, where the
    // arms are tangent to it (x_c = R sin φ); between the contacts the string is straight, and
    // the tension T is one along it (no friction). For a trial sag δ of the contact points:
    // sin φ = δ/s₁, s₁ = √((a − x_c)² + δ²), λ = (s₁ + x_c)/l₀, T = EA λ (λ² − 1)/2, and the
    // sphere balances W = 2 T sin φ.
    let shape = |d: f64| {
        let mut xc = 0.0;
        for _ in 0..100 {
            let s1 = ((a - xc) * (a - xc) + d * d).sqrt();
            xc = reach * d / s1;
        }
        let s1 = ((a - xc) * (a - xc) + d * d).sqrt();
        let l = (s1 + xc) / 1.0;
        (ea * 0.5 * (l * l - 1.0) * l, d / s1)
    };
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..200 {
        let d = 0.5 * (lo + hi);
        let (t, sin) = shape(d);
        if 2.0 * t * sin < w {
            lo = d;
        } else {
            hi = d;
        }
    }
    let exact = 0.5 * (lo + hi);
    let tension = |d: f64| shape(d).0;
    let sin = shape(exact).1;
    let expected = -exact + reach * (1.0 - sin * sin).sqrt();
    let sag = reach - centre;
    println!(
        "sphere sag {sag:.8} m (closed form {:.8}), T = {} N ({} N)",
        reach - expected,
        summary.max_tension_n,
        tension(exact)
    );
    assert!((centre - expected).abs() < 3e-3 * (reach - expected));
    assert!((summary.max_tension_n - tension(exact)).abs() < 2e-3 * tension(exact));
}

/// A sphere dragged along a straight thread at a constant 1 cm overlap feels `p · 0.01` at
/// every point, across the nodes between elements included: no jump, no drop-out, no double
/// count (which would double it), to 1e-9 relative over 1801 positions.
#[test]
fn sliding_sphere_feels_a_continuous_force_across_element_ends() {
    let text = r#"Scene(
        name: "slide",
        thread: ThreadModel(section: properties(ea: 1e4, ei: 1.0, rho_a: 0.01, radius: 0.001)),
        threads: [ThreadSpec(start: (-1.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 4)],
        debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 1, spacing: 1.0,
                                            layer_spacing: 1.0, distance: 1.0), radius: 0.1, mass: 1.0)),
        contact: ContactSpec(penalty: 1e5),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-5)),
    )"#;
    let mut sim = Simulation::from_ron_str(text, "slide").unwrap();
    let sphere = sim.state().particles.slots[0] as usize;
    let mut r = vec![0.0; sim.state().n_dofs()];
    let expected = 1e5 * 0.01;
    let mut worst: f64 = 0.0;
    for k in 0..=1800 {
        let x = -0.9 + 1.8 * k as f64 / 1800.0;
        let mut st = sim.state().clone();
        set(
            &mut st,
            sphere as u32,
            Vec3::new(x, 0.0, 0.1 + 0.001 - 0.01),
        );
        sim.parts_mut().1.residual(&st, 1.0, &mut r, None);
        // r = ∂V/∂x: the push on the sphere is −r.
        let f = -Vec3::new(r[3 * sphere], r[3 * sphere + 1], r[3 * sphere + 2]);
        worst = worst.max((f - Vec3::new(0.0, 0.0, expected)).length() / expected);
    }
    assert!(worst < 1e-9, "worst relative deviation {worst:e}");
}

/// A 2 m straight thread of 16 elements (radius `rt`, `rho_a` `rho`) and a 1 kg sphere of
/// radius `rp`, touching by the distributed law (`k`, 64 points an element) with restitution
/// `e`: the simulation and the sphere's slot.
fn sphere_on_a_straight_thread(rt: f64, rp: f64, rho: f64, k: f64, e: f64) -> (Simulation, usize) {
    let text = format!(
        r#"Scene(
        name: "straight",
        thread: ThreadModel(section: properties(ea: 1e4, ei: 1.0, rho_a: {rho}, radius: {rt})),
        threads: [ThreadSpec(start: (-1.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 16)],
        debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 1, spacing: 1.0,
                                            layer_spacing: 1.0, distance: 1.0), radius: {rp}, mass: 1.0)),
        contact: ContactSpec(penalty: 1e5, restitution: {e},
                             thread: distributed(penalty: {k:e}, points: 64)),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-6, duration: 1e-6)),
    )"#
    );
    let sim = Simulation::from_ron_str(&text, "straight").unwrap();
    let sphere = sim.state().particles.slots[0] as usize;
    (sim, sphere)
}

/// `(R, h, s_m)`: a sphere centre `h = R − δ` from a thread's axis (`R = R_P + R_T`) overlaps it
/// along `|s| < s_m = √(R² − h²)`.
fn penetrating_arc(reach: f64, delta: f64) -> (f64, f64, f64) {
    let h = reach - delta;
    (reach, h, (reach * reach - h * h).sqrt())
}

/// The distributed law (`contact.thread: distributed`) on a straight thread: a sphere whose
/// centre is `h = R − δ` from the axis (`R = R_P + R_T`) is pushed by `∫ k (R − d) h/d ds`
/// over the penetrating arc `|s| < s_m = √(R² − h²)`, `d = √(h² + s²)`: `F = 2 k h (R
/// asinh(s_m/h) − s_m)`, `≈ (4/3) k δ √(2Rδ)` for `δ ≪ R`. With 64 points per 0.125 m element
/// (1.95 mm apart; a 1 cm overlap's arc is 8.8 cm), the midpoint rule meets it within 2e-3
/// (its error at the arc's two kinks, ~4e-4) at every one of 1801 positions of a slide across
/// the element ends: a node counted twice, or a piece's weight `l/n` wrong, would be off by
/// a point's share or by the factor. Along the thread the force is the rule's ripple only.
#[test]
fn distributed_contact_meets_the_line_law_along_a_straight_thread() {
    let (k, rp, rt, delta): (f64, f64, f64, f64) = (1e7, 0.1, 0.001, 0.01);
    let (mut sim, sphere) = sphere_on_a_straight_thread(rt, rp, 0.01, k, 1.0);
    let mut r = vec![0.0; sim.state().n_dofs()];
    let (reach, h, sm) = penetrating_arc(rp + rt, delta);
    let expected = 2.0 * k * h * (reach * (sm / h).asinh() - sm);
    let (mut worst, mut along): (f64, f64) = (0.0, 0.0);
    for i in 0..=1800 {
        let x = -0.9 + 1.8 * i as f64 / 1800.0;
        let mut st = sim.state().clone();
        set(&mut st, sphere as u32, Vec3::new(x, 0.0, h));
        sim.parts_mut().1.residual(&st, 1.0, &mut r, None);
        let f = -Vec3::new(r[3 * sphere], r[3 * sphere + 1], r[3 * sphere + 2]);
        worst = worst.max((f.z - expected).abs() / expected);
        along = along.max(f.x.abs() / expected);
        assert_eq!(f.y, 0.0);
    }
    println!("F = {expected:.6e} N: worst {worst:.2e}, along the thread {along:.2e}");
    assert!(worst < 2e-3, "worst relative deviation {worst:e}");
    assert!(along < 1e-3, "along the thread {along:e}");
}

/// The distributed contact's dashpots (`contact.restitution`) on a straight thread: a sphere
/// pressing it at `h = R − δ` from the axis with velocity `v` towards it feels, beside the
/// spring, the midpoint rule of the dashpot density `2ζ √(k ρ)` (`ρ` the thread's mass per
/// length, each point carrying `m_T/n` of its element: every piece of thread rebounds from a
/// heavy sphere with `e`) over the penetrating arc: `F = 2ζ √(k ρ) v ∫ (h/d)² ds = 2ζ √(k ρ) v
/// 2h atan(s_m/h)` (the sphere's mass, 1 kg against a point's 2e-5 kg, moves it by 1e-5).
/// The density jumps from `(h/R)²` to 0 where the arc ends, so the rule is off by at most
/// `Δ (h/R)²/∫` at a position (`Δ` the points' spacing: 1.9e-2 here; measured 1.7e-2) and
/// within 2e-3 on average over 201 positions across the element ends; with all of `m_T` at
/// every point it would be `√64 = 8` times that.
#[test]
fn distributed_dashpots_sum_to_the_restitutions_density() {
    let (k, rp, rt, delta, rho, e, v): (f64, f64, f64, f64, f64, f64, f64) =
        (1e7, 0.1, 0.001, 0.01, 0.01, 0.5, 0.3);
    let (mut sim, sphere) = sphere_on_a_straight_thread(rt, rp, rho, k, e);
    let n = sim.state().n_dofs();
    let (mut still, mut moving) = (vec![0.0; n], vec![0.0; n]);
    let (reach, h, sm) = penetrating_arc(rp + rt, delta);
    let log = e.ln();
    let zeta = -log / (std::f64::consts::PI.powi(2) + log * log).sqrt();
    let expected = 2.0 * zeta * (k * rho).sqrt() * v * 2.0 * h * (sm / h).atan();
    let bound = 0.125 / 64.0 * (h / reach).powi(2) / (2.0 * h * (sm / h).atan());
    let (mut worst, mut mean): (f64, f64) = (0.0, 0.0);
    for i in 0..=200 {
        let x = -0.6 + 1.2 * i as f64 / 200.0;
        let mut st = sim.state().clone();
        set(&mut st, sphere as u32, Vec3::new(x, 0.0, h));
        sim.parts_mut().1.residual(&st, 1.0, &mut still, None);
        st.v[3 * sphere + 2] = -v;
        sim.parts_mut().1.residual(&st, 1.0, &mut moving, None);
        // The dashpot resists the approach: it pushes the sphere up (`r` is minus the force).
        let f = still[3 * sphere + 2] - moving[3 * sphere + 2];
        worst = worst.max((f - expected).abs() / expected);
        mean += (f / expected - 1.0) / 201.0;
    }
    println!("F = {expected:.6e} N: worst {worst:.2e} (bound {bound:.2e}), mean {mean:.2e}");
    assert!(
        worst < bound,
        "worst relative deviation {worst:e} against {bound:e}"
    );
    assert!(mean.abs() < 2e-3, "mean relative deviation {mean:e}");
}

/// The paper's 4 m capture to 0.5 s at the paper's step, 1e-5 s (`scenes/paper_capture_4m.ron`,
/// docs/paper_capture.md).
/// With the paper's point contact, a 0.5 m element bent around a 0.3 m sphere penetrates it at
/// a second point unseen until that one becomes the nearer: contact injects 132 J by 0.5 s
/// (of 530 J; the audit's `W_c + ΔV_contact`). With the distributed contact (`k = 1e7` N/m²),
/// which pushes wherever the thread penetrates, it injects −0.43 J: bounds 50 J and 2 J.
#[test]
fn distributed_contact_stops_the_capture_injecting_energy() {
    let scene = std::fs::read_to_string("scenes/paper_capture_4m.ron")
        .unwrap()
        .replace("duration: 1.2", "duration: 0.5")
        .replace("dt: 4e-6", "dt: 1e-5");
    let injected = |contact: &str| {
        let text = scene.replace(
            "contact: ContactSpec(penalty: 1e6, margin: 0.1, thread: distributed(penalty: 1e7, points: 16)),",
            &format!("contact: ContactSpec(penalty: 1e6, margin: 0.1{contact}),"),
        );
        let mut sim = Simulation::from_ron_str(&text, "capture").unwrap();
        let audit = sim.run().unwrap().audit.unwrap();
        println!("{contact:?}: {audit:?}");
        audit.contact_injected_j
    };
    let point = injected("");
    let distributed = injected(", thread: distributed(penalty: 1e7)");
    assert!(point > 50.0, "the point contact's injection: {point} J");
    assert!(distributed.abs() < 2.0, "{distributed} J");
}

/// `scenes/throw.ron`: a thread thrown at 5 m/s into three spheres at rest.
fn throw() -> String {
    std::fs::read_to_string("scenes/throw.ron").unwrap()
}

/// A thread thrown at 5 m/s into three spheres at rest, no other force: contact is internal,
/// so the total momentum (thread and spheres) is conserved to round-off (1e-12 relative:
/// action equals reaction in every contact), the spheres take a share of it, and the energy
/// (kinetic + strain + penalty) is kept to 1e-3 of the kinetic energy by velocity Verlet.
#[test]
fn contact_conserves_momentum_and_energy() {
    let mut sim = parse_scene(&throw(), "throw")
        .map(Simulation::from_scene)
        .unwrap()
        .unwrap();
    let p0 = sim.momenta().0;
    let summary = sim.run().unwrap();
    let audit = summary.audit.unwrap();
    println!("{audit:#?}");
    // The summary's audit closes: what Verlet's discrete impacts inject, and its whole error,
    // are below 1e-3 of the kinetic energy (measured 1.8e-5 J and 6.9e-6 J of 5.7e-2 J); the
    // momentum drift is round-off.
    let ke = summary.audit.unwrap().energy_scale_j;
    assert!(audit.contact_injected_j.abs() < 1e-3 * ke, "{audit:?}");
    assert!(audit.integrator_error_j.abs() < 1e-3 * ke, "{audit:?}");
    assert!(audit.linear_momentum_drift_n_s.unwrap() < 1e-12 * p0.length());
    assert!(summary.warnings.is_empty(), "{:?}", summary.warnings);
    // The thread travels 0.5 m, ten times the half skin: its pairs are searched again and
    // again, the spheres' (at rest until hit) far less often.
    let searches = summary.pair_searches.unwrap();
    assert!(searches.element_sphere >= 10, "{searches:?}");
    assert!(
        searches.sphere_sphere < searches.element_sphere,
        "{searches:?}"
    );
    let p1 = sim.momenta().0;
    assert!((p1 - p0).length() < 1e-12 * p0.length(), "{p0} -> {p1}");
    let sphere_speed = sim
        .state()
        .particles
        .slots
        .iter()
        .map(|&s| State::slot(&sim.state().v, s).z)
        .fold(0.0, f64::max);
    assert!(sphere_speed > 1.0, "the spheres were hit: {sphere_speed}");
    let total: Vec<f64> = sim.series().rows.iter().map(|r| r[5]).collect();
    let ke0 = sim.series().rows[0][1];
    let worst = total
        .iter()
        .map(|e| (e - total[0]).abs())
        .fold(0.0, f64::max);
    println!("energy error {worst:.3e} J of {ke0:.3e} J");
    assert!(worst < 1e-3 * ke0);
}

/// A softer throw (one heavier sphere, a softer penalty so the contact lasts ~20 ms) with
/// Newmark, Newton through the contact Jacobian and the pattern extended as contacts appear,
/// converges to the explicit answer as the step shrinks: the sphere's final velocity along the
/// throw differs from a Verlet reference (2e-6 s) by less at each halving (measured 1.1e-1,
/// 4.9e-3, 7.7e-4 m/s at 4e-4, 2e-4, 1e-4 s), and by < 2e-3 m/s (0.04 % of the throw) at the
/// finest. (The sideways velocity is symmetry-breaking noise of ~5e-4 m/s in every run.)
#[test]
fn implicit_contact_converges_to_the_explicit_answer() {
    let soft = throw()
        .replace("young: 1e9, diameter: 0.002", "young: 1e8, diameter: 0.005")
        .replace("columns: 3", "columns: 1")
        .replace("mass: 0.01", "mass: 0.05")
        .replace("penalty: 1e4", "penalty: 1e3")
        .replace("duration: 0.1", "duration: 0.08");
    let speed = |integrator: Integrator, dt: f64| {
        let mut scene = parse_scene(&soft, "soft").unwrap();
        if let Solver::Dynamic(d) = &mut scene.solver {
            d.integrator = integrator;
            d.dt = dt;
        }
        let mut sim = Simulation::from_scene(scene).unwrap();
        sim.run().unwrap();
        State::slot(&sim.state().v, sim.state().particles.slots[0]).z
    };
    let reference = speed(Integrator::VelocityVerlet, 2e-6);
    assert!(reference > 1.0, "the sphere was hit: {reference}");
    let mut last = f64::INFINITY;
    for dt in [4e-4, 2e-4, 1e-4] {
        let err = (speed(Integrator::Newmark, dt) - reference).abs();
        println!("Newmark dt = {dt:e}: velocity error {err:.3e} m/s");
        assert!(err < last, "{err} after {last}");
        last = err;
    }
    assert!(last < 2e-3, "{last}");
}

/// A thread thrown at 5 km/s moves 5 cm per 1e-5 s step, more than a quarter of the contact
/// size (thread radius + sphere radius, 0.151 m): the run says so in its summary; the 5 m/s
/// throw does not.
#[test]
fn a_step_that_could_tunnel_is_reported() {
    let fast = throw()
        .replace("velocity: (0.0, 0.0, 5.0)", "velocity: (0.0, 0.0, 5000.0)")
        .replace("duration: 0.1", "duration: 2e-4");
    let mut sim = Simulation::from_ron_str(&fast, "fast").unwrap();
    let summary = sim.run().unwrap();
    assert!(
        summary
            .warnings
            .iter()
            .any(|w| w.contains("tunnelling risk")),
        "{:?}",
        summary.warnings
    );
    let mut calm = Simulation::from_ron_str(&throw(), "throw").unwrap();
    assert!(calm.run().unwrap().warnings.is_empty());
}

/// The capture test on a known envelope: the paper's net bent into a bowl
/// (`z = 1.5 (ρ²/8 − 1)` over its 4 m × 4 m plane, rim at the corners), closed by the lid over
/// its edge. Spheres in the bowl are captured, spheres above the rim or outside are not, and a
/// sphere just under the lid but outside the rim is not either (the lid is a fan to the edge,
/// not a convex hull).
#[test]
fn winding_number_counts_what_the_bent_net_encloses() {
    let text = std::fs::read_to_string("scenes/paper_capture.ron").unwrap();
    let mut sim = Simulation::from_ron_str(&text, "scenes/paper_capture.ron").unwrap();
    let st = sim.parts_mut().0;
    let first_particle = st.particles.slots[0] as usize;
    for s in 0..first_particle {
        if st.slot_kind[s] == snare::engine::state::SlotKind::Position {
            let x = State::slot(&st.q_reference, s as u32);
            let rho2 = x.x * x.x + x.y * x.y;
            set(st, s as u32, Vec3::new(x.x, x.y, 1.5 * (rho2 / 8.0 - 1.0)));
        }
    }
    let spots = [
        (Vec3::new(0.0, 0.0, -1.0), true),
        (Vec3::new(0.8, -0.5, -0.9), true),
        (Vec3::new(1.2, 1.2, -0.5), true),
        (Vec3::new(0.0, 0.0, 0.5), false),
        (Vec3::new(0.0, 0.0, -1.8), false),
        (Vec3::new(2.5, 0.0, -0.2), false),
    ];
    let slots = st.particles.slots.clone();
    for (k, (x, _)) in spots.iter().enumerate() {
        set(st, slots[k], *x);
    }
    for &s in &slots[spots.len()..] {
        set(st, s, Vec3::new(0.0, 0.0, 10.0));
    }
    let expected = spots.iter().filter(|s| s.1).count();
    let captured = sim.captured_now().unwrap().iter().filter(|&&c| c).count();
    assert_eq!(captured, expected);
}

/// The broadphase keeps its two candidate lists apart: the thread moving through the spheres
/// (0.02 m an update against a 0.05 m half skin) searches the element–sphere pairs again every
/// few updates and never the sphere pairs, a sphere moving past the half skin searches the
/// sphere pairs; after every update both lists hold every pair whose exact boxes overlap (a
/// fresh search with no skin), so no contact can be missed.
#[test]
fn the_pair_lists_are_searched_apart_and_stay_supersets() {
    use snare::engine::state::SlotKind;
    use snare::systems::contact::broadphase::Broadphase;
    let sim = parse_scene(&throw(), "throw")
        .map(Simulation::from_scene)
        .unwrap()
        .unwrap();
    let mut st = sim.state().clone();
    let mut b = Broadphase::new(&st, 0.1);
    let spheres = st.particle_dofs();
    let contains = |all: &[(u32, u32)], some: &[(u32, u32)]| some.iter().all(|p| all.contains(p));
    let mut exact_pairs = 0;
    for _ in 0..20 {
        for s in 0..spheres.start / 3 {
            if st.slot_kind[s] == SlotKind::Position {
                st.q[3 * s + 2] += 0.02;
            }
        }
        b.update(&st);
        let exact = Broadphase::new(&st, 0.0);
        assert!(contains(&b.element_sphere, &exact.element_sphere));
        assert!(contains(&b.sphere_sphere, &exact.sphere_sphere));
        exact_pairs += exact.element_sphere.len();
    }
    assert!(exact_pairs > 0, "the thread passed through the spheres");
    assert!(
        b.element_searches >= 6,
        "{} element searches",
        b.element_searches
    );
    assert_eq!(b.sphere_searches, 1, "the spheres did not move");
    st.q[spheres.start] += 0.06;
    b.update(&st);
    assert_eq!(b.sphere_searches, 2);
    let exact = Broadphase::new(&st, 0.0);
    assert!(contains(&b.sphere_sphere, &exact.sphere_sphere));
    assert!(contains(&b.element_sphere, &exact.element_sphere));
}

/// The narrowphase keeps, per candidate pair, the clearance its boxes proved, and tests the
/// pair again only once its element's travel and the spheres' motion could have used it up
/// (`Candidate::until` in `systems/src/contact.rs`): an exact bound, so the contacts are
/// those a narrowphase with nothing kept finds. The paper's capture scene from 0.25 to 0.45 s
/// (the net, slack threads whipping, sweeping through the cloud to its peak capture): after
/// every 10th step the running system's thread contacts equal, to the bit, those of a contact
/// system built fresh at that state.
#[test]
fn kept_clearances_miss_no_contact() {
    use snare::systems::contact::ContactSystem;
    let text = std::fs::read_to_string("scenes/paper_capture.ron").unwrap();
    let mut sim = Simulation::from_ron_str(&text, "capture").unwrap();
    let (dt, mut st) = (1e-5, sim.state().clone());
    let asm = sim.parts_mut().1;
    let mut stepper = Stepper::new(Integrator::VelocityVerlet, &st, asm).unwrap();
    let (mut compared, mut touching) = (0, 0);
    for step in 1..=45_000 {
        stepper.step(&mut st, asm, dt).unwrap();
        if step < 25_000 {
            continue;
        }
        let running = asm.contact.as_ref().unwrap();
        let mut fresh = ContactSystem::new(&st, running.penalty, 0.1);
        fresh.thread_model = running.thread_model;
        fresh.detect(&st);
        assert_eq!(
            running.thread_contacts, fresh.thread_contacts,
            "step {step}"
        );
        compared += 1;
        touching += running.thread_contacts.len();
    }
    println!("{compared} states compared, {touching} thread contacts in them");
    assert!(
        touching > 1500,
        "the net went through the cloud: {touching}"
    );
}

/// The same bound on a controlled approach, with a skin of 1 m so no search renews the pairs
/// (each keeps its bound the whole way): from the throw scene's start, a sphere moved onto the
/// resting thread 0.5 mm a detection (the bound must take the spheres' motion), and the thread
/// moved onto the resting spheres (its elements' travel): at every detection the contacts are
/// a fresh system's, and each approach ends in contact. (Dropping the spheres' motion from
/// the bound, halving the travel or taking 1.5× the proved clearance each fails it.)
#[test]
fn kept_clearances_follow_a_moving_sphere_and_a_moving_thread() {
    use snare::engine::state::SlotKind;
    use snare::systems::contact::ContactSystem;
    let sim = Simulation::from_ron_str(&throw(), "throw").unwrap();
    let start = sim.state();
    let sphere = 3 * start.particles.slots[1] as usize + 2;
    let thread: Vec<usize> = (0..start.particle_dofs().start / 3)
        .filter(|&s| start.slot_kind[s] == SlotKind::Position)
        .map(|s| 3 * s + 2)
        .collect();
    for (moving, dz) in [(vec![sphere], -5e-4), (thread, 5e-4)] {
        let mut st = start.clone();
        let mut running = ContactSystem::new(&st, 1e4, 1.0);
        let mut touching = 0;
        for _ in 0..160 {
            moving.iter().for_each(|&i| st.q[i] += dz);
            running.detect(&st);
            let mut fresh = ContactSystem::new(&st, 1e4, 1.0);
            fresh.detect(&st);
            assert_eq!(running.thread_contacts, fresh.thread_contacts);
            touching += usize::from(!running.thread_contacts.is_empty());
        }
        assert!(touching > 20, "{touching} detections in contact");
        assert_eq!(
            running.broadphase.element_searches, 1,
            "a search renewed the pairs"
        );
    }
}
