//! Extreme-value scenes: each ends in a valid result or a clear error — never a
//! panic, never a NaN in an output. (The net at rest, shooting speed 0, once tripped the
//! blow-up guard on −1e-49 J of round-off: it must simply run.)

mod common;

use snare::Simulation;
use snare::engine::state::State;

/// A short net-and-debris scene with the given replacements applied to its text.
fn scene(replace: &[(&str, &str)]) -> String {
    let mut text = r#"Scene(
        name: "extreme",
        thread: ThreadModel(section: circular(young: 131e9, diameter: 0.001, density: 1440.0), axial: slack, bending: paper),
        net: Some(NetSpec(size: (2.0, 2.0), mesh: 0.5, elements_per_cell: 1,
                          fold: compact(scale: 0.3),
                          bullets: Some(NetBullets(mass: 0.3, speed: 21.0, angle_deg: 30.0)))),
        debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 2, columns: 2, spacing: 0.35,
                                            layer_spacing: 0.45, distance: 0.5))),
        contact: ContactSpec(penalty: 1e6),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: DT, duration: 0.02, output_every: 10)),
    )"#
    .replace("DT", "5e-6");
    for (a, b) in replace {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    text
}

/// What a scene came to: a finished run, a stopped run, or a refused scene (with its message).
enum Outcome {
    /// A finished run's warnings.
    Ran(Vec<String>),
    Stopped(String),
    Refused(String),
}

fn outcome(text: &str) -> Outcome {
    let mut sim = match Simulation::from_ron_str(text, "extreme") {
        Ok(sim) => sim,
        Err(e) => return Outcome::Refused(format!("{e:#}")),
    };
    let result = sim.run();
    for row in &sim.series().rows {
        assert!(
            row.iter().all(|v| v.is_finite()),
            "non-finite output row {row:?}"
        );
    }
    match result {
        Ok(summary) => {
            let json = summary.to_json();
            assert!(!json.contains("NaN") && !json.contains("inf"), "{json}");
            Outcome::Ran(summary.warnings)
        }
        Err(snare::Error::Run(f)) => Outcome::Stopped(f.message),
        Err(e) => Outcome::Refused(format!("{e:#}")),
    }
}

/// What a case must come to: a run that finishes (with no warning, or one naming the text), or
/// a scene refused before it runs with a message naming the text.
#[derive(Debug, Clone, Copy)]
enum Expect<'a> {
    Runs(Option<&'a str>),
    Refused(&'a str),
}

/// `(what, text replacements, what it must come to)`.
type Case<'a> = (&'a str, &'a [(&'a str, &'a str)], Expect<'a>);

#[test]
fn extreme_scenes_end_in_a_result_or_a_clear_error() {
    use Expect::{Refused, Runs};
    let cases: &[Case] = &[
        (
            "penalty 1e12 N/m",
            &[("penalty: 1e6", "penalty: 1e12")],
            Refused("contact.penalty = 1e12 N/m"),
        ),
        (
            "thread diameter 1e-6 m",
            &[("diameter: 0.001", "diameter: 1e-6")],
            Refused("explicit stability limit of penalty contact"),
        ),
        (
            "thread diameter 0.1 m",
            &[("diameter: 0.001", "diameter: 0.1")],
            Runs(None),
        ),
        ("E = 1e3 Pa", &[("young: 131e9", "young: 1e3")], Runs(None)),
        (
            "E = 1e13 Pa",
            &[("young: 131e9", "young: 1e13")],
            Refused("Use solver.dt <="),
        ),
        (
            "shooting speed 0",
            &[("speed: 21.0", "speed: 0.0")],
            Runs(None),
        ),
        (
            "shooting speed 2 km/s",
            &[("speed: 21.0", "speed: 2000.0")],
            Runs(Some("tunnelling risk")),
        ),
        (
            "one element per thread",
            &[("mesh: 0.5", "mesh: 2.0")],
            Runs(None),
        ),
        (
            "coincident particles",
            &[("spacing: 0.35", "spacing: 0.0")],
            Refused("debris.cloud.spacing"),
        ),
        (
            "a particle starting inside the net",
            &[("distance: 0.5", "distance: 0.0")],
            Refused("starts touching thread"),
        ),
        (
            "zero-mass bullets",
            &[("mass: 0.3", "mass: 0.0")],
            Refused("net.bullets.mass"),
        ),
        ("NaN step", &[("dt: 5e-6", "dt: NaN")], Refused("solver.dt")),
        (
            "negative radius",
            &[("cloud:", "radius: -0.1, cloud:")],
            Refused("debris.radius"),
        ),
    ];
    for (what, replace, expect) in cases {
        match (outcome(&scene(replace)), *expect) {
            (Outcome::Ran(warnings), Runs(warns)) => {
                println!("{what}: ran {warnings:?}");
                match warns {
                    None => assert!(warnings.is_empty(), "{what}: {warnings:?}"),
                    Some(w) => assert!(
                        warnings.iter().any(|m| m.contains(w)),
                        "{what}: a warning must name {w:?}: {warnings:?}"
                    ),
                }
            }
            (Outcome::Refused(m), Refused(names)) => {
                println!("{what}: {m}");
                assert!(
                    m.contains(names),
                    "{what}: the message must name {names:?}: {m}"
                );
            }
            (Outcome::Ran(w), e) => panic!("{what}: ran ({w:?}), expected {e:?}"),
            (Outcome::Stopped(m) | Outcome::Refused(m), e) => {
                panic!("{what}: {m}, expected {e:?}")
            }
        }
    }
}

/// 1,000 elements per thread (the paper's thread, 1 cm elements): built, its critical step
/// estimated at the chain's `2/(9.6 c/l)` (within 25 %, as in `tests/stability.rs`), and
/// stepped: a straight thread moving sideways at 1 m/s stays a rigid translation (every
/// velocity 1 m/s along y to 1e-8: the round-off of coordinates up to 10 m, ~2e-15 m, is a
/// strain of 2e-13 on 1 cm, 2e-8 N at `EA ≈ 1e5 N` on a 1.1e-5 kg node, 2e-9 m/s in 1e-6 s;
/// and every node 1e-6 m over after ten steps of 1e-7 s, to 1e-12).
#[test]
fn a_thousand_elements_per_thread_runs() {
    let text = r#"Scene(
        name: "long",
        thread: ThreadModel(section: circular(young: 131e9, diameter: 0.001, density: 1440.0)),
        threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (10.0, 0.0, 0.0), elements: 1000, velocity: (0.0, 1.0, 0.0))],
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-7, duration: 1e-6)),
    )"#;
    let mut sim = Simulation::from_ron_str(text, "long").unwrap();
    let dt = sim.critical().unwrap().dt;
    let rule = 2.0 / (9.6 * (131e9f64 / 1440.0).sqrt() / 0.01);
    assert!((dt / rule - 1.0).abs() < 0.25, "{dt:e} against {rule:e}");
    let y0: Vec<f64> = sim.state().q.iter().skip(1).step_by(3).copied().collect();
    let summary = sim.run().unwrap();
    assert_eq!(summary.steps, 10);
    let st = sim.state();
    for s in st.thread_slots(snare::engine::state::SlotKind::Position) {
        let (v, y) = (State::slot(&st.v, s), State::slot(&st.q, s).y);
        assert!(
            (v - snare::engine::Vec3::Y).length() < 1e-8,
            "slot {s}: {v}"
        );
        assert!((y - y0[s as usize] - 1e-6).abs() < 1e-12, "slot {s}: {y}");
    }
}

/// A scene whose Newton converges only at sub-steps far below its step stops with a diagnosis
/// instead of grinding on: the every-option net on an orbit of 2 m radius under the Earth's
/// `μ` (a gravity gradient `μ/r³` of 5e13 s⁻², a period near 1e-6 s against a step of 1e-4 s)
/// under the energy–momentum step. At the default limit its first step took 2,400 sub-steps
/// and 3 minutes; with `max_substeps: 30` it stops within its first step, naming the limit.
#[test]
fn a_step_that_would_grind_through_sub_steps_stops_at_the_limit() {
    let text = common::every_option_scene()
        .replace("generalized_alpha(rho_inf: 0.5)", "energy_momentum")
        .replace("radius: 7e6", "radius: 2.0")
        .replace("newton: full)", "newton: full, max_substeps: 30)");
    assert!(text.contains("max_substeps: 30") && text.contains("radius: 2.0"));
    match outcome(&text) {
        Outcome::Stopped(m) => {
            assert!(
                m.contains("more than 30 sub-steps") && m.contains("solver.max_substeps"),
                "{m}"
            );
            assert!(m.contains("t = 0.000000e0 s"), "within the first step: {m}");
        }
        Outcome::Ran(w) => panic!("ran to the end: {w:?}"),
        Outcome::Refused(m) => panic!("refused: {m}"),
    }
}
