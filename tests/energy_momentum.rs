//! The energy–momentum step (docs/theory.md §7): energy and both momenta conserved at steps far
//! beyond the explicit limit, through the slack law's kink; second order; contact energy to
//! its quadrature's error.

use snare::Simulation;
use snare::engine::scene::{Integrator, Solver, parse_scene};
use snare::engine::state::SlotKind;

/// A free 1 m Kevlar-like thread (slack axial law, the given bending law), compressed to 80 %
/// of its length (slack) and spinning at 40 rad/s about its centre: it flies out taut, rings
/// axially and goes slack again, crossing the kink at every Gauss point many times.
fn spinning(bending: &str, integrator: &str, dt: f64, duration: f64) -> Simulation {
    let text = format!(
        r#"Scene(
        name: "spin",
        thread: ThreadModel(section: circular(young: 1e9, diameter: 0.001, density: 1440.0),
                            axial: slack, bending: {bending}),
        threads: [ThreadSpec(start: (-0.5, 0.0, 0.0), end: (0.5, 0.0, 0.0), elements: 8)],
        solver: dynamic(DynamicSolver(integrator: {integrator}, dt: {dt}, duration: {duration},
                                      force_step: true)),
    )"#
    );
    let mut sim = Simulation::from_ron_str(&text, "spin").unwrap();
    let (st, _) = sim.parts_mut();
    let omega = 40.0;
    for s in 0..st.n_slots() {
        let at = 3 * s;
        match st.slot_kind[s] {
            SlotKind::Position => {
                let x = 0.8 * st.q[at];
                st.q[at] = x;
                st.v[at + 1] = omega * x;
            }
            SlotKind::Gradient => {
                st.q[at] *= 0.8;
                st.v[at + 1] = omega * st.q[at];
            }
        }
    }
    sim
}

/// At 10× the explicit critical step the step conserves the energy to 1e-7 of its scale and
/// both momenta to 1e-9 of theirs, for every bending law (measured: energy 2–4e-9, what
/// Newton's residual tolerance 1e-6 leaves over 635 steps; momenta 1e-17 and 1e-14). A wrong
/// secant across the kink or a force off the midpoint breaks the balance at ~1e-3 or more.
/// Newmark at the same step is not conservative (measured: its energy guard stops the run).
#[test]
fn a_spinning_slack_thread_keeps_its_energy_and_momenta_at_ten_times_the_critical_step() {
    let critical = spinning("paper", "velocity_verlet", 1e-6, 1e-3)
        .critical()
        .unwrap()
        .dt;
    let dt = 10.0 * critical;
    for bending in ["none", "linear", "paper", "exact"] {
        let mut sim = spinning(bending, "energy_momentum", dt, 0.2);
        let summary = sim.run().unwrap();
        let a = summary.audit.unwrap();
        println!("{bending}: dt {dt:e}, {a:?}");
        let strain = (sim.series().rows.iter())
            .map(|r| r[2])
            .fold(0.0f64, f64::max);
        assert!(
            strain > 1e-3 * a.energy_scale_j,
            "{bending}: the thread goes taut"
        );
        assert!(a.relative_error.abs() < 1e-7, "{bending}: {a:?}");
        let momentum = 0.8 * 40.0 * 0.25 * 1440.0 * 7.85e-7 * 2.0;
        assert!(a.linear_momentum_drift_n_s.unwrap() < 1e-9 * momentum);
        assert!(a.angular_momentum_drift_n_m_s.unwrap() < 1e-9 * momentum);
    }
    let mut newmark = spinning("paper", "newmark", dt, 0.2);
    let gained = match newmark.run() {
        Ok(s) => s.audit.unwrap().relative_error,
        Err(_) => f64::INFINITY,
    };
    println!("Newmark: {gained:e}");
    assert!(gained > 1e-6, "Newmark at the same step: {gained:e}");
}

/// Second order: on the swinging cable pendulum (gravity, a pinned end, the exact bending law)
/// the tip's position after 0.3 s at h, h/2, h/4 (h = 1e-3 s) against velocity Verlet at 2e-6 s
/// shrinks ~4× a halving (bound: at least 3×), and the energy stays within 1e-9 of the swing's.
#[test]
fn the_energy_momentum_step_converges_at_second_order() {
    let text = std::fs::read_to_string("scenes/pendulum.ron").unwrap();
    let tip = |integrator: Integrator, dt: f64| {
        let mut scene = parse_scene(&text, "pendulum").unwrap();
        if let Solver::Dynamic(d) = &mut scene.solver {
            (d.integrator, d.dt, d.duration, d.output_every) = (integrator, dt, 0.3, 1);
        }
        let mut sim = Simulation::from_scene(scene).unwrap();
        let a = sim.run().unwrap().audit.unwrap();
        let st = sim.state();
        let last = *st.thread_nodes[0].last().unwrap() as usize;
        (State3::at(&st.q, last), a.relative_error)
    };
    let (reference, _) = tip(Integrator::VelocityVerlet, 2e-6);
    let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
        .iter()
        .map(|&dt| {
            let (x, energy) = tip(Integrator::EnergyMomentum, dt);
            assert!(energy.abs() < 1e-9, "dt {dt}: energy {energy:e}");
            x.distance(reference)
        })
        .collect();
    println!("tip errors {errors:?}");
    assert!(
        errors[0] > 1e-6,
        "the coarse step is visibly off: {errors:?}"
    );
    for w in errors.windows(2) {
        assert!(w[0] > 3.0 * w[1], "{errors:?}");
    }
}

struct State3;
impl State3 {
    fn at(q: &[f64], slot: usize) -> snare::engine::Vec3 {
        snare::engine::Vec3::new(q[3 * slot], q[3 * slot + 1], q[3 * slot + 2])
    }
}
