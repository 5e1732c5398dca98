//! Extreme-value scenes: each ends in a valid result or a clear error — never a
//! panic, never a NaN in an output. (The net at rest, shooting speed 0, once tripped the
//! blow-up guard on −1e-49 J of round-off: it must simply run.)

use snare::Simulation;
use snare::simulation::RunFailed;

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
    Ran,
    Stopped(String),
    Refused(String),
}

fn outcome(text: &str) -> Outcome {
    let mut sim = match Simulation::from_ron_str(text, "extreme") {
        Ok(sim) => sim,
        Err(e) => return Outcome::Refused(format!("{e:#}")),
    };
    let result = sim.run();
    for row in &sim.series.rows {
        assert!(
            row.iter().all(|v| v.is_finite()),
            "non-finite output row {row:?}"
        );
    }
    match result {
        Ok(summary) => {
            let json = summary.to_json();
            assert!(!json.contains("NaN") && !json.contains("inf"), "{json}");
            Outcome::Ran
        }
        Err(e) => match e.downcast::<RunFailed>() {
            Ok(f) => Outcome::Stopped(f.message),
            Err(e) => Outcome::Refused(format!("{e:#}")),
        },
    }
}

/// `(what, text replacements, what the message must name if refused or stopped)`.
type Case<'a> = (&'a str, &'a [(&'a str, &'a str)], &'a str);

#[test]
fn extreme_scenes_end_in_a_result_or_a_clear_error() {
    let cases: &[Case] = &[
        (
            "penalty 1e12 N/m",
            &[("penalty: 1e6", "penalty: 1e12")],
            "dt",
        ),
        (
            "thread diameter 1e-6 m",
            &[("diameter: 0.001", "diameter: 1e-6")],
            "dt",
        ),
        (
            "thread diameter 0.1 m",
            &[("diameter: 0.001", "diameter: 0.1")],
            "dt",
        ),
        ("E = 1e3 Pa", &[("young: 131e9", "young: 1e3")], "dt"),
        (
            "E = 1e13 Pa",
            &[("young: 131e9", "young: 1e13")],
            "solver.dt",
        ),
        (
            "shooting speed 0",
            &[("speed: 21.0", "speed: 0.0")],
            "never stopped",
        ),
        (
            "shooting speed 2 km/s",
            &[("speed: 21.0", "speed: 2000.0")],
            "dt",
        ),
        (
            "one element per thread",
            &[("mesh: 0.5", "mesh: 2.0")],
            "dt",
        ),
        (
            "coincident particles",
            &[("spacing: 0.35", "spacing: 0.0")],
            "debris.cloud.spacing",
        ),
        (
            "a particle starting inside the net",
            &[("distance: 0.5", "distance: 0.0")],
            "starts touching thread",
        ),
        (
            "zero-mass bullets",
            &[("mass: 0.3", "mass: 0.0")],
            "net.bullets.mass",
        ),
        ("NaN step", &[("dt: 5e-6", "dt: NaN")], "solver.dt"),
        (
            "negative radius",
            &[("cloud:", "radius: -0.1, cloud:")],
            "debris.radius",
        ),
    ];
    for (what, replace, names) in cases {
        match outcome(&scene(replace)) {
            Outcome::Ran => println!("{what}: ran"),
            Outcome::Stopped(m) | Outcome::Refused(m) => {
                println!("{what}: {m}");
                assert!(
                    m.contains(names),
                    "{what}: the message must name {names:?}: {m}"
                );
            }
        }
    }
}

/// 1,000 elements per thread: built, estimated and stepped (a few steps), finite.
#[test]
fn a_thousand_elements_per_thread_runs() {
    let text = r#"Scene(
        name: "long",
        threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (10.0, 0.0, 0.0), elements: 1000, velocity: (0.0, 1.0, 0.0))],
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-7, duration: 1e-6)),
    )"#;
    match outcome(text) {
        Outcome::Ran => {}
        Outcome::Stopped(m) | Outcome::Refused(m) => panic!("{m}"),
    }
}
