//! The main tether (`tether`): a tethered mass's pendulum frequency, the brake's dissipation
//! against the work of its tension, a reel motor winding in a spinning mass, and a tethered
//! pair's libration in the Hill frame.

use snare::Simulation;
use snare::systems::metrics::audit::EnergyAudit;

/// A scene whose only moving body is the chaser: it hangs on its tether from a knot held at
/// the origin (a short thread clamped at both ends), `rest` holding the tether, gravity and
/// the solver.
fn chaser_on_a_held_knot(chaser: &str, tether: &str, rest: &str) -> String {
    format!(
        r#"Scene(
        name: "tether",
        thread: ThreadModel(section: properties(ea: 1e3, ei: 1e-4, rho_a: 1e-3, radius: 1e-3)),
        threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (0.1, 0.0, 0.0), elements: 1)],
        supports: [
            Support(at: NodeRef(thread: 0, node: 0), kind: clamped),
            Support(at: NodeRef(thread: 0, node: 1), kind: clamped),
        ],
        tether: Some(TetherSpec(chaser: ChaserSpec({chaser}), knot: node((thread: 0, node: 0)), {tether})),
        {rest}
    )"#
    )
}

/// Run `scene`, calling `each` with the chaser's position and velocity at every sample;
/// returns the audit.
fn run(scene: &str, mut each: impl FnMut(f64, [f64; 3], [f64; 3], &[f64])) -> EnergyAudit {
    let mut sim = Simulation::from_ron_str(scene, "tether").unwrap();
    let summary = sim
        .run_with(&mut |s| {
            let c = s.state.tether.as_ref().unwrap().slots[0] as usize;
            let at = |x: &[f64]| [x[3 * c], x[3 * c + 1], x[3 * c + 2]];
            each(s.state.time, at(&s.state.q), at(&s.state.v), s.row);
        })
        .unwrap();
    // The summary and its brief say where the tether ended.
    let t = sim.tether().unwrap();
    assert_eq!(summary.tether_paid_out_m, Some(t.paid_out));
    assert_eq!(summary.tether_tension_n, Some(t.tension));
    assert!(
        summary
            .brief()
            .contains(&format!("{:.4} m paid out", t.paid_out))
    );
    summary.audit.unwrap()
}

/// A 2 kg chaser on 1 m of tether (EA = 1e6 N) under g = 9.81 m/s², released at rest 0.05 rad
/// from the vertical at its stretched length `ℓ (1 + m g/EA)`. Its period over five swings
/// (zero crossings, interpolated between samples of 1 ms) is the pendulum's of that length,
/// `2π √(L/g) (1 + θ₀²/16 + 11 θ₀⁴/3072)`, to 1e-6: the stretch alone moves it 1e-5 and the
/// amplitude 1.6e-4, so both are resolved.
#[test]
fn a_tethered_mass_swings_at_the_pendulum_frequency() {
    let (m, g, ea, l, th) = (2.0f64, 9.81f64, 1e6f64, 1.0f64, 0.05f64);
    let len = l * (1.0 + m * g / ea);
    let (x, z) = (len * th.sin(), -len * th.cos());
    let scene = chaser_on_a_held_knot(
        &format!("position: ({x:e}, 0.0, {z:e}), mass: Some({m})"),
        &format!("ea: {ea:e}, paid_out: {l}"),
        "gravity: uniform(g: (0.0, 0.0, -9.81)),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-4, duration: 11.0, output_every: 10)),",
    );
    // Read back before the run: the chaser where it was put, the line stretched by m g.
    let t = Simulation::from_ron_str(&scene, "tether")
        .unwrap()
        .tether()
        .unwrap();
    assert_eq!((t.chaser.x, t.chaser.z, t.paid_out), (x, z, l));
    assert!((t.length - len).abs() < 1e-12 && (t.tension - m * g).abs() < 1e-6 * m * g);
    let mut crossings = vec![];
    let mut last = (0.0, x);
    run(&scene, |t, q, _, _| {
        if last.1 > 0.0 && q[0] <= 0.0 || last.1 < 0.0 && q[0] >= 0.0 {
            crossings.push(last.0 + (t - last.0) * last.1 / (last.1 - q[0]));
        }
        last = (t, q[0]);
    });
    assert!(crossings.len() >= 11, "{crossings:?}");
    let period = (crossings[10] - crossings[0]) / 5.0;
    let exact = 2.0
        * std::f64::consts::PI
        * (len / g).sqrt()
        * (1.0 + th * th / 16.0 + 11.0 * th.powi(4) / 3072.0);
    let unstretched = exact * (l / len).sqrt();
    println!("period {period:.9} s, closed form {exact:.9} s, unstretched {unstretched:.9} s");
    assert!((period / exact - 1.0).abs() < 1e-6);
    assert!((period / unstretched - 1.0).abs() > 5e-6);
}

/// A 2 kg chaser leaving a held knot at 10 m/s on 1 m of taut tether (EA = 1e4 N) against a
/// 50 N brake. The brake's dissipation is the work of its tension over the line it gave,
/// `P (1 + P/(2EA)) Δℓ` (to 1e-10, the round-off of summing 40,000 slips), and the chaser stops where its kinetic energy has gone into
/// that work and the line's strain, `½ m v² = P (1 + ε/2)(ℓ_f − ℓ_0) + P ε ℓ_f/2` with
/// `ε = P/EA`: the paid-out length and the farthest reach `ℓ_f (1 + ε)` to 1e-5. The balance
/// closes to 1e-6 with the brake credited.
#[test]
fn the_brake_dissipates_the_work_of_its_tension() {
    let (m, v0, ea, p, l0) = (2.0, 10.0, 1e4, 50.0, 1.0);
    let scene = chaser_on_a_held_knot(
        &format!("position: ({l0}, 0.0, 0.0), velocity: ({v0}, 0.0, 0.0), mass: Some({m})"),
        &format!("ea: {ea:e}, paid_out: {l0}, brake: Some({p})"),
        "solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 0.5, output_every: 10)),",
    );
    let (mut reach, mut paid) = (0.0f64, 0.0);
    let audit = run(&scene, |_, q, _, row| {
        reach = reach.max(q[0]);
        paid = row[row.len() - 1];
    });
    println!("{audit:#?}");
    let eps = p / ea;
    let work = p * (1.0 + eps / 2.0);
    let lf = (0.5 * m * v0 * v0 + work * l0) / (work + 0.5 * p * eps);
    println!("paid out {paid:.9} m (closed form {lf:.9}), reach {reach:.9} m");
    let gap = audit.brake_dissipated_j / (work * (paid - l0)) - 1.0;
    println!("dissipation against the tension's work: {gap:e}");
    assert!(gap.abs() < 1e-10);
    assert!((paid / lf - 1.0).abs() < 1e-5);
    assert!((reach / (lf * (1.0 + eps)) - 1.0).abs() < 1e-5);
    assert!(
        audit.relative_error.abs() < 1e-6,
        "{}",
        audit.relative_error
    );
    assert!(audit.brake_dissipated_j > 0.98 * 0.5 * m * v0 * v0);
}

/// A 1 kg chaser circling a held knot at 2 m/s on a locked reel, wound in at 0.5 m/s from
/// 0.1 s. The tether's pull is central, so the angular momentum about the knot stays (to
/// 1e-10 relative, the round-off of 1e5 steps) while the speed grows as `1/r`; the motor's
/// work is the energy gained, and the balance that credits it closes to 1e-5.
#[test]
fn a_reel_winding_in_a_spinning_mass_keeps_its_angular_momentum() {
    let (m, v0, ea) = (1.0, 2.0, 1e5);
    let rest = 1.0 / (1.0 + m * v0 * v0 / ea);
    let scene = chaser_on_a_held_knot(
        &format!("position: (1.0, 0.0, 0.0), velocity: (0.0, {v0}, 0.0), mass: Some({m})"),
        &format!("ea: {ea:e}, paid_out: {rest:e}, rate: -0.5, start: 0.1"),
        "solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1.0, output_every: 100)),",
    );
    let h0 = m * v0;
    let (mut worst, mut last) = (0.0f64, ([0.0; 3], [0.0; 3]));
    let audit = run(&scene, |_, q, v, _| {
        worst = worst.max((m * (q[0] * v[1] - q[1] * v[0]) / h0 - 1.0).abs());
        last = (q, v);
    });
    println!("{audit:#?}");
    let (q, v) = last;
    let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
    let ke = 0.5 * m * (v[0] * v[0] + v[1] * v[1]);
    println!("angular momentum drift {worst:e}, r {r:.6} m, kinetic energy {ke:.6} J");
    assert!(worst < 1e-10, "{worst}");
    assert!(r < 0.6 && ke > 0.5 * m * v0 * v0 / (0.6 * 0.6));
    assert!(audit.reel_work_j > 0.9 * (ke - 0.5 * m * v0 * v0));
    assert!(
        audit.relative_error.abs() < 1e-5,
        "{}",
        audit.relative_error
    );
    assert_eq!(audit.brake_dissipated_j, 0.0);
}

/// A 2 kg chaser and a 1 kg bullet on 1 m of tether in the Hill frame (n = 1 rad/s), their
/// centre of mass at the frame's origin, the line tilted 0.05 rad from the radial in the
/// orbit's plane. The gravity gradient holds the pair along the radial and it librates about
/// it at `√3 n` whatever its masses and length, with `φ̈ = −(3/2) n² sin 2φ`: the period over
/// three swings is `2π/(√3 n) (1 + φ₀²/4)` to 1e-5, which resolves the amplitude's 6.3e-4.
/// (The line's compliance couples the libration with the axial mode `ω_a = √(EA/(ℓ μ))` and
/// moves the period by about `(√3 n/ω_a)²`: 1.3e-4 measured at EA = 1e4 N, so the line here
/// is 1e6 N, where it is 2e-6.)
#[test]
fn a_tethered_pair_librates_about_the_radial_at_root_three_n() {
    let (m1, m2, len, phi) = (2.0f64, 1.0f64, 1.0f64, 0.05f64);
    let (ea, n) = (1e6f64, 1.0f64);
    let reduced = m1 * m2 / (m1 + m2);
    let rest = len / (1.0 + 3.0 * n * n * reduced * len * phi.cos().powi(2) / ea);
    let dir = [phi.cos(), phi.sin()];
    let (b, c) = (m1 / (m1 + m2) * len, -m2 / (m1 + m2) * len);
    let scene = format!(
        r#"Scene(
        name: "libration",
        thread: ThreadModel(section: properties(ea: 1e3, ei: 1e-6, rho_a: 1e-6, radius: 1e-3)),
        threads: [ThreadSpec(start: ({bx:e}, {by:e}, 0.0), end: ({ex:e}, {by:e}, 0.0), elements: 1)],
        bullets: [BulletSpec(at: NodeRef(thread: 0, node: 0), mass: {m2})],
        tether: Some(TetherSpec(chaser: ChaserSpec(position: ({cx:e}, {cy:e}, 0.0), mass: Some({m1})),
            knot: node((thread: 0, node: 0)), ea: {ea:e}, paid_out: {rest:e})),
        gravity: hill(mu: 1e6, radius: 100.0),
        solver: dynamic(DynamicSolver(integrator: generalized_alpha(rho_inf: 0.5), dt: 1e-3, duration: 12.5, output_every: 1)),
    )"#,
        bx = b * dir[0],
        by = b * dir[1],
        ex = b * dir[0] + 0.01,
        cx = c * dir[0],
        cy = c * dir[1],
    );
    let mut sim = Simulation::from_ron_str(&scene, "libration").unwrap();
    let mut crossings = vec![];
    let mut last = (0.0, phi);
    sim.run_with(&mut |s| {
        let [a, k] = s.state.tether.as_ref().unwrap().slots.map(|x| x as usize);
        let (q, t) = (&s.state.q, s.state.time);
        let angle = (q[3 * k + 1] - q[3 * a + 1]).atan2(q[3 * k] - q[3 * a]);
        if last.1 > 0.0 && angle <= 0.0 || last.1 < 0.0 && angle >= 0.0 {
            crossings.push(last.0 + (t - last.0) * last.1 / (last.1 - angle));
        }
        last = (t, angle);
    })
    .unwrap();
    assert!(crossings.len() >= 7, "{crossings:?}");
    let period = (crossings[6] - crossings[0]) / 3.0;
    let exact = 2.0 * std::f64::consts::PI / (3.0f64.sqrt() * n) * (1.0 + phi * phi / 4.0);
    println!("libration period {period:.9} s, closed form {exact:.9} s");
    assert!((period / exact - 1.0).abs() < 1e-5);
}
