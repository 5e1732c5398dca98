//! Bad scenes give clear errors: syntax errors name file, line and column and show the line;
//! meaning errors name the field path, the value and the allowed range; `snare check` exits 2.

use snare::Simulation;
use snare::engine::scene::{SceneError, parse_scene};
use std::process::Command;

const GOOD: &str = include_str!("../scenes/cantilever.ron");

fn err(text: &str) -> SceneError {
    parse_scene(text, "bad.ron").expect_err("scene should be rejected")
}

#[test]
fn the_shipped_scene_is_valid() {
    parse_scene(GOOD, "scenes/cantilever.ron").unwrap();
}

#[test]
fn syntax_error_names_file_line_and_column() {
    let text = GOOD.replace("elements: 16)", "elements: 16,,)");
    let line = text.lines().position(|l| l.contains(",,)")).unwrap() + 1;
    match err(&text) {
        SceneError::Syntax {
            file,
            line: l,
            column,
            ..
        } => {
            assert_eq!(file, "bad.ron");
            assert_eq!(l, line);
            assert!(column > 1);
        }
        e => panic!("expected a syntax error, got {e}"),
    }
    let msg = err(&text).to_string();
    assert!(msg.starts_with(&format!("bad.ron:{line}:")), "{msg}");
    assert!(
        msg.contains(",,)") && msg.contains('^'),
        "the line and a caret are shown: {msg}"
    );
}

#[test]
fn unknown_field_and_unknown_variant_are_errors() {
    let msg = err(&GOOD.replace("elements: 16)", "elements: 16, colour: 3)")).to_string();
    assert!(msg.contains("colour"), "{msg}");
    let msg = err(&GOOD.replace("bending: exact", "bending: wobbly")).to_string();
    assert!(
        msg.contains("wobbly") && msg.contains("exact"),
        "names the choices: {msg}"
    );
}

#[test]
fn meaning_errors_name_path_value_and_range() {
    let deploy = include_str!("../scenes/paper_deploy.ron");
    let cases = [
        // A duration shorter than one step ran one whole step and said "complete".
        (
            deploy.replace("dt: 4e-6, duration: 0.6", "dt: 0.01, duration: 0.001"),
            "solver.duration",
            "shorter than one step (solver.dt = 0.01 s)",
        ),
        // Elements shorter than 1 µm: a net of 5e-301 m cells failed its mass factorization
        // with a pivot error that named no field.
        (
            deploy
                .replace("size: (4.0, 4.0)", "size: (4e-300, 4e-300)")
                .replace("mesh: 0.5", "mesh: 5e-301"),
            "net.mesh: 5e-301 m cells of 1 elements",
            "shorter than the allowed 1e-6 m",
        ),
        (
            GOOD.replace(
                "end: (1.0, 0.0, 0.0), elements: 16",
                "end: (1e-8, 0.0, 0.0), elements: 100",
            ),
            "threads[0].elements: 100 elements over 1e-8 m",
            "shorter than the allowed 1e-6 m",
        ),
        // A fold that collapses the net to a point: its first sample was NaN.
        (
            deploy.replace("compact(scale: 0.1)", "compact(scale: 1e-300)"),
            "net.fold.scale",
            "[0.001, 1)",
        ),
        (
            GOOD.replace("elements: 16)", "elements: 0)"),
            "threads[0].elements",
            "[1, 100000]",
        ),
        (
            GOOD.replace("ei: 1.0", "ei: -1.0"),
            "thread.section.ei",
            "[0e0, 1e15]",
        ),
        (
            GOOD.replace("ea: 1e6", "ea: NaN"),
            "thread.section.ea",
            "NaN",
        ),
        (
            GOOD.replace("node: 16)", "node: 17)"),
            "loads[0].at.node",
            "[0, 16]",
        ),
        (
            GOOD.replace("thread: 0, node: 0", "thread: 3, node: 0"),
            "supports[0].at.thread",
            "names no thread",
        ),
        (
            GOOD.replace("end: (1.0, 0.0, 0.0)", "end: (0.0, 0.0, 0.0)"),
            "threads[0].end",
            "length",
        ),
        (
            GOOD.replace("load_steps: 20", "load_steps: 0"),
            "solver.load_steps",
            "[1, 100000]",
        ),
        (
            GOOD.replace("(0.0, 0.0, -10.0)", "(0.0, 0.0, inf)"),
            "loads[0].force",
            "finite",
        ),
        // A mass per length that would underflow the mass matrix, given or derived; a huge
        // value shown in exponent form, not as 301 digits.
        (
            GOOD.replace("rho_a: 1.0", "rho_a: 1e-300"),
            "thread.section.rho_a: 1e-300",
            "[1e-15, 1e6]",
        ),
        (
            GOOD.replace(
                "properties(ea: 1e6, ei: 1.0, rho_a: 1.0)",
                "circular(young: 1e9, diameter: 1e-200, density: 1440.0)",
            ),
            "thread.section: density 1440 kg/m³ and diameter 1e-200 m",
            "below the allowed 1e-15 kg/m",
        ),
        (
            GOOD.replace("ea: 1e6", "ea: 1e300"),
            "thread.section.ea: 1e300 is",
            "(0e0, 1e15]",
        ),
        (
            GOOD.replace(
                "solver:",
                "contact: ContactSpec(thread: distributed(penalty: 0.0)), solver:",
            ),
            "contact.thread.penalty: 0 is",
            "(0e0, 1e15]",
        ),
        (
            GOOD.replace(
                "solver:",
                "contact: ContactSpec(thread: distributed(penalty: 1e7, points: 0)), solver:",
            ),
            "contact.thread.points: 0 is",
            "[1, 64]",
        ),
        (
            GOOD.replace("solver:", "contact: ContactSpec(restitution: 1.5), solver:"),
            "contact.restitution: 1.5 is",
            "(0e0, 1e0]",
        ),
        (
            GOOD.replace("solver:", "contact: ContactSpec(restitution: 0.0), solver:"),
            "contact.restitution: 0 is",
            "(0e0, 1e0]",
        ),
        (
            GOOD.replace(
                "solver:",
                "contact: ContactSpec(self_contact: Some(SelfContactSpec(penalty: -1.0))), solver:",
            ),
            "contact.self_contact.penalty: -1 is",
            "(0e0, 1e13]",
        ),
        (
            std::fs::read_to_string("scenes/paper_capture_corner_units.ron")
                .unwrap()
                .replace("duration: 0.94)", "duration: 0.94, hold: Some(1.5))"),
            "net.bullets.thrust.hold: 1.5 is",
            "(0e0, 1e0]",
        ),
        // Rigid bodies: a hull with no volume, and an implicit step their rotation lacks.
        (
            std::fs::read_to_string("scenes/net_cylinder.ron").unwrap().replace(
                "cylinder(half_height: 0.8, radius: 0.4)",
                "convex_hull(points: [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0)])",
            ),
            "rigid.bodies[0].shape: the shape has no volume",
            "one plane",
        ),
        (
            std::fs::read_to_string("scenes/net_cylinder.ron")
                .unwrap()
                .replace("integrator: velocity_verlet", "integrator: newmark"),
            "solver: rigid bodies step with",
            "velocity_verlet or symplectic_euler only",
        ),
        (
            std::fs::read_to_string("scenes/net_cylinder.ron")
                .unwrap()
                .replace("density: 49.7", "density: 0.0"),
            "rigid.bodies[0].density: 0 is",
            "(0e0, 1e5]",
        ),
        // Mass–spring threads have no elements to touch each other.
        (
            GOOD.replace("bending: exact,", "bending: exact, model: mass_spring,")
                .replace("kind: clamped", "kind: pinned")
                .replace(
                    "solver:",
                    "contact: ContactSpec(self_contact: Some(SelfContactSpec())), solver:",
                ),
            "contact.self_contact: threads touch each other as ancf elements only",
            "thread.model: ancf",
        ),
        // A mass–spring net has no contact with spheres: refused, not run through the cloud.
        (
            GOOD.replace("bending: exact,", "bending: exact, model: mass_spring,")
                .replace("kind: clamped", "kind: pinned")
                .replace(
                    "solver:",
                    "debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 1, \
                     spacing: 1.0, layer_spacing: 1.0, distance: 5.0))), solver:",
                ),
            "thread.model: mass_spring threads have no contact with spheres",
            "use ancf, or no debris",
        ),
        // An axial rule for springs, which have no quadrature: refused, not ignored.
        (
            GOOD.replace(
                "bending: exact,",
                "bending: exact, model: mass_spring, axial_integration: lobatto,",
            )
            .replace("kind: clamped", "kind: pinned"),
            "thread.axial_integration: applies to ancf elements",
            "use full",
        ),
        (
            GOOD.replace(
                "bending: exact,",
                "bending: exact, model: mass_spring, axial_strain: engineering,",
            )
            .replace("kind: clamped", "kind: pinned"),
            "thread.axial_strain: applies to ancf elements",
            "use green",
        ),
        (
            deploy.replace(
                "angle_deg: 30.0)",
                "angle_deg: 30.0, thrust: Some(Thrust(force: 5.0, angle_deg: 200.0, duration: 0.0)))",
            ),
            "net.bullets.thrust.angle_deg: 200 is outside the allowed range [0e0, 1.8e2]",
            "",
        ),
        (
            deploy.replace(
                "angle_deg: 30.0)",
                "angle_deg: 30.0, thrust: Some(Thrust(force: 5.0, angle_deg: 90.0, duration: 0.0)))",
            ),
            "net.bullets.thrust.duration: 0 is outside the allowed range (0e0, 1e6]",
            "",
        ),
        (
            deploy
                .replace(
                    "angle_deg: 30.0)",
                    "angle_deg: 30.0, thrust: Some(Thrust(force: 5.0, angle_deg: 90.0, duration: 1.0)))",
                )
                .replace(
                    "dynamic(DynamicSolver(integrator: velocity_verlet, dt: 4e-6, duration: 0.6, output_every: 250))",
                    "static(StaticSolver())",
                ),
            "net.bullets.thrust: corner units burn over time",
            "use loads",
        ),
        // The drawstring: its rings, its string and its winch.
        (
            GOOD.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 1.0, pull: 1.0)), solver:",
            ),
            "drawstring.rings: rim runs round a net's edge and the scene has no net",
            "name the rings' nodes",
        ),
        (
            GOOD.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(rings: nodes([NodeRef(thread: 0, node: 1), NodeRef(thread: 0, node: 3)]), ea: 1e3, closed_length: 1.0, pull: 1.0)), solver:",
            ),
            "drawstring.rings: 2 rings make no loop",
            "at least 3 nodes",
        ),
        (
            GOOD.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(rings: nodes([NodeRef(thread: 0, node: 1), NodeRef(thread: 0, node: 3), NodeRef(thread: 0, node: 1)]), ea: 1e3, closed_length: 1.0, pull: 1.0)), solver:",
            ),
            "drawstring.rings[2]: names the same node (or knot) as drawstring.rings[0]",
            "a ring is named once",
        ),
        (
            GOOD.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(rings: nodes([NodeRef(thread: 0, node: 1), NodeRef(thread: 0, node: 3), NodeRef(thread: 0, node: 99)]), ea: 1e3, closed_length: 1.0, pull: 1.0)), solver:",
            ),
            "drawstring.rings[2].node: 99",
            "[0, 16]",
        ),
        (
            GOOD.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(ea: -1.0, closed_length: 1.0, pull: 1.0, start: 0.5)), net: Some(NetSpec(size: (1.0, 1.0), mesh: 0.5)), solver:",
            ),
            "drawstring.ea: -1 is outside the allowed range (0e0, 1e12]",
            "drawstring.start: 0.5 s: a static scene has no time",
        ),
        (
            deploy.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 1.0, pull: 1.0)), solver:",
            ),
            "drawstring.ramp: 0 is outside the allowed range (0e0, 1e6]",
            "",
        ),
        // The winch's trigger: an event needs time, and what it watches.
        (
            GOOD.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(rings: nodes([NodeRef(thread: 0, node: 1), NodeRef(thread: 0, node: 3), NodeRef(thread: 0, node: 5)]), ea: 1e3, closed_length: 1.0, pull: 1.0, trigger: area_peak)), solver:",
            ),
            "drawstring.trigger: a static scene has no events to start the winch",
            "use time",
        ),
        (
            deploy.replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 1.0, pull: 1.0, ramp: 0.01, trigger: first_contact)), solver:",
            ),
            "drawstring.trigger: first_contact waits for a thread to touch a sphere and the scene has no debris",
            "use time or area_peak",
        ),
        (
            include_str!("../scenes/throw.ron").replace(
                "solver:",
                "drawstring: Some(DrawstringSpec(rings: nodes([NodeRef(thread: 0, node: 1), NodeRef(thread: 0, node: 3), NodeRef(thread: 0, node: 5)]), ea: 1e3, closed_length: 1.0, pull: 1.0, ramp: 0.01, trigger: area_peak)), solver:",
            ),
            "drawstring.trigger: area_peak watches a net's area and the scene has no net",
            "use time",
        ),
        // The tether: dynamic scenes only, its knot, its chaser, its reel.
        (
            GOOD.replace("solver:", "tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.0, 0.0, -0.5)), ea: 1e3, paid_out: 0.5)), solver:"),
            "tether: a tether's reel pays out over time and a static scene has none",
            "tether.knot: centre is a net's middle knot and the scene has no net",
        ),
        (
            deploy
                .replace("size: (4.0, 4.0)", "size: (3.5, 3.5)")
                .replace("solver:", "tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.0, 0.0, -0.5)), ea: 1e3, paid_out: 0.5)), solver:"),
            "tether.knot: the net has 7 × 7 cells",
            "name the node",
        ),
        (
            deploy.replace("solver:", "tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.0, 0.0, -0.5), velocity: (0.0, 0.0, -1.0)), ea: 1e3, paid_out: 0.5)), solver:"),
            "tether.chaser.velocity: a chaser without a mass is held in place",
            "give it a mass, or no velocity",
        ),
        (
            deploy.replace("solver:", "tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.0, 0.0, -0.5)), ea: 1e3, paid_out: 0.5, rate: -1.0)), solver:"),
            "tether.rate: -1 m/s from 0 s reels the 0.5 m paid out in completely before the run ends at 0.6 s",
            "-0.8333",
        ),
        (
            deploy.replace("solver:", "tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.0, 0.0, -0.5)), ea: -1.0, paid_out: 0.5, brake: Some(0.0))), solver:"),
            "tether.ea: -1 is outside the allowed range (0e0, 1e12]",
            "tether.brake: 0 is outside the allowed range (0e0, 1e9]",
        ),
    ];
    for (text, path, range) in cases {
        let msg = err(&text).to_string();
        assert!(
            msg.contains(path) && msg.contains(range),
            "expected `{path}` and `{range}` in: {msg}"
        );
    }
}

#[test]
fn every_problem_is_reported_at_once() {
    let text = GOOD
        .replace("elements: 16)", "elements: 0)")
        .replace("ei: 1.0", "ei: -1.0");
    match err(&text) {
        SceneError::Invalid { errors, .. } => assert!(errors.len() >= 2),
        e => panic!("{e}"),
    }
}

#[test]
fn check_command_exits_2_on_an_invalid_scene_and_0_on_a_valid_one() {
    let dir = std::env::temp_dir().join(format!("snare-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, GOOD.replace("elements: 16)", "elements: 0)")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["check"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.ron") && stderr.contains("threads[0].elements"),
        "{stderr}"
    );
    // An endless file is not read to the end (`/dev/zero` grew to gigabytes in seconds).
    let zero = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["check", "/dev/zero"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&zero.stderr);
    assert_eq!(zero.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("longer than 16777216 bytes"), "{stderr}");
    // `run` refuses it the same way (not exit 1, a blow-up's code).
    let run = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("out"))
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("threads[0].elements"), "{stderr}");
    let ok = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["check", "scenes/cantilever.ron"])
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    std::fs::remove_dir_all(&dir).ok();
}

/// An output folder that cannot be written is an error before the run, not after it (the
/// run's results would be lost): here a "folder" inside a plain file. A missing scene file is
/// named with its cause, once.
#[test]
fn an_unwritable_output_folder_or_a_missing_scene_fails_at_once() {
    let dir = std::env::temp_dir().join(format!("snare-unwritable-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["run", "scenes/pendulum.ron", "--quiet", "--out"])
        .arg(file.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("creating the output folder"), "{stderr}");
    assert!(
        out.stdout.is_empty(),
        "it ran: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let missing = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["check"])
        .arg(dir.join("missing.ron"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("missing.ron: cannot read"), "{stderr}");
    assert_eq!(stderr.matches("(os error").count(), 1, "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_command_writes_summary_and_timeseries() {
    let dir = std::env::temp_dir().join(format!("snare-run-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["run", "scenes/cantilever.ron", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "scene",
        "integrator",
        "steps",
        "sim_time_s",
        "wall_time_s",
        "systems",
        "loaded_nodes",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    let w = -summary["loaded_nodes"][0]["displacement"][2]
        .as_f64()
        .unwrap();
    assert!((w - 0.81061).abs() < 5e-3 * 0.81061, "tip w/L {w}");
    assert!(dir.join("timeseries.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// An explicit step above the critical estimate is a meaning error `snare check` reports (exit
/// 2, naming the field and the estimate); forced with `force_step: true`, `snare run` stops at
/// the blow-up with a diagnosis, exits 1, and leaves a summary with the failure and a finite
/// time series of the part that ran.
#[test]
fn explicit_step_above_critical_is_refused_and_forced_blow_up_leaves_valid_outputs() {
    let dir = std::env::temp_dir().join(format!("snare-crit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pendulum = std::fs::read_to_string("scenes/pendulum.ron").unwrap();
    let fast = pendulum.replace("dt: 2e-5", "dt: 1e-3");
    let scene = dir.join("fast.ron");
    std::fs::write(&scene, &fast).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_snare"))
        .arg("check")
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    for needle in [
        "fast.ron",
        "solver.dt = 1e-3 s",
        "critical step is about 3.1",
        "force_step",
    ] {
        assert!(stderr.contains(needle), "missing {needle:?} in {stderr}");
    }

    std::fs::write(
        &scene,
        fast.replace("output_every: 500", "output_every: 1, force_step: true"),
    )
    .unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_snare"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("run stopped at t = "), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let failure = summary["failure"].as_str().expect("failure recorded");
    assert!(failure.contains("worst element"), "{failure}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(!rows.is_empty());
    for row in rows {
        for cell in row.split(',') {
            let v: f64 = cell.parse().unwrap();
            assert!(v.is_finite(), "{row}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A debris cloud read from CSV (`id,x,y,z,vx,vy,vz,radius,mass`), the path relative to the
/// scene file: the spheres come as written; a bad row is an error naming the file and the line.
#[test]
fn csv_cloud_loads_relative_to_the_scene_and_bad_rows_name_their_line() {
    let dir = std::env::temp_dir().join(format!("snare-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("cloud_scene.ron");
    std::fs::write(
        &scene,
        r#"Scene(
            debris: Some(DebrisSpec(cloud: csv(path: "cloud.csv"))),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-4)),
        )"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("cloud.csv"),
        "id,x,y,z,vx,vy,vz,radius,mass\n30,0,0,0,1,0,0,0.1,0.2\n10,0.5,0,0,-1,0,0,0.15,0.3\n20,0,2,0,0,0,0,0.05,0.01\n",
    )
    .unwrap();
    let sim = snare::Simulation::from_file(&scene).unwrap();
    let st = sim.state();
    assert_eq!(st.particles.radius, vec![0.1, 0.15, 0.05]);
    // The file's ids, in the file's order.
    assert_eq!(st.particles.id, vec![30, 10, 20]);
    let s1 = st.particles.slots[1] as usize;
    assert_eq!(&st.q[3 * s1..3 * s1 + 3], &[0.5, 0.0, 0.0]);
    assert_eq!(st.v[3 * s1], -1.0);
    assert_eq!(st.lumped_mass[s1], 0.3);

    // A cloud file that must be refused: the error, with the scene's context.
    let refused = |csv: &str| {
        std::fs::write(dir.join("cloud.csv"), csv).unwrap();
        format!("{:#}", snare::Simulation::from_file(&scene).err().unwrap())
    };
    let header = "id,x,y,z,vx,vy,vz,radius,mass\n";
    let err = refused(&format!(
        "{header}1,0,0,0,0,0,0,0.1,0.2\n2,1,0,0,0,0,0,-0.1,0.2\n"
    ));
    assert!(
        err.contains("debris.cloud.path")
            && err.contains("cloud.csv:3")
            && err.contains("radius -0.1"),
        "{err}"
    );
    let err = refused(&format!(
        "{header}7,0,0,0,0,0,0,0.1,0.2\n8,1,0,0,0,0,0,0.1,0.2\n7,2,0,0,0,0,0,0.1,0.2\n"
    ));
    assert!(err.contains("cloud.csv:4: id 7 repeats line 2"), "{err}");
    let err = refused(&format!(
        "{header}9223372036854775808,0,0,0,0,0,0,0.1,0.2\n"
    ));
    assert!(
        err.contains("cloud.csv:2: id 9223372036854775808 is above"),
        "{err}"
    );
    let err = refused("id,x,y\n1,0,0\n");
    assert!(
        err.contains("cloud.csv:1: the header has no column z, vx, vy, vz, radius, mass"),
        "{err}"
    );
    // Lines are the file's own after blank lines and with CRLF ends (csv's drift: it said 3).
    let err = refused(&format!(
        "{header}\r\n1,0,0,0,0,0,0,0.1,0.2\r\n\r\n2,1,0,0,0,0,0,0.1\r\n"
    ));
    assert!(
        err.contains("cloud.csv:5: 8 values, the header has 9"),
        "{err}"
    );
    // A bad value names its column and text; a non-finite one its column.
    let err = refused(&format!("{header}1,0,0,0,0,0,0,abc,0.2\n"));
    assert!(
        err.contains("cloud.csv:2: column `radius` = \"abc\""),
        "{err}"
    );
    let err = refused(&format!("{header}1,0,0,1e999,0,0,0,0.1,0.2\n"));
    assert!(err.contains("cloud.csv:2: z = inf"), "{err}");
    // The scene's own ranges (a velocity of 1e300 m/s wrote `inf`).
    let err = refused(&format!("{header}1,0,0,0,1e300,0,0,0.1,0.2\n"));
    assert!(
        err.contains("cloud.csv:2: position") && err.contains("±1e5 m/s"),
        "{err}"
    );
    // Spaces around names and values, and columns in another order, are read as meant.
    std::fs::write(
        dir.join("cloud.csv"),
        "mass, radius, id, x, y, z, vx, vy, vz\n 0.2, 0.1, 4, 0, 0, 0, 1, 0, 0\n",
    )
    .unwrap();
    let sim = snare::Simulation::from_file(&scene).unwrap();
    assert_eq!(sim.state().particles.id, vec![4]);
    // The spec's velocity is added to the file's (it was dropped).
    let moving = std::fs::read_to_string(&scene).unwrap().replace(
        "csv(path: \"cloud.csv\"))",
        "csv(path: \"cloud.csv\"), velocity: (0.0, 2.0, 0.0))",
    );
    std::fs::write(&scene, moving).unwrap();
    let v = snare::Simulation::from_file(&scene)
        .unwrap()
        .state()
        .v
        .clone();
    let s = sim.state().particles.slots[0] as usize;
    assert_eq!(&v[3 * s..3 * s + 3], &[1.0, 2.0, 0.0]);
    assert_eq!(sim.state().particles.radius, vec![0.1]);
    assert_eq!(
        sim.state().lumped_mass[sim.state().particles.slots[0] as usize],
        0.2
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A reader that closes early (`snare check … | true`) is not a panic (exit 101): `check`
/// exits 0, the same as with a reader. A frame or checkpoint interval too short to advance the
/// clock is refused with its range before the run (a 1e-300 s frame interval looped forever).
#[test]
fn a_closed_stdout_is_no_panic_and_tiny_intervals_are_refused() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["check", "scenes/paper_capture.ron"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for flag in ["--frames-every", "--checkpoint-every"] {
        let out = Command::new(env!("CARGO_BIN_EXE_snare"))
            .args([
                "run",
                "scenes/pendulum.ron",
                "--quiet",
                flag,
                "1e-300",
                "--out",
            ])
            .arg(std::env::temp_dir().join("snare-tiny-interval"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag}: {stderr}");
        assert!(stderr.contains("[1e-9, 1e9]"), "{flag}: {stderr}");
    }
}

/// A scene whose fields are each in range but multiply past what a machine holds is refused by
/// its budget before anything is allocated (a 1000 m net of 0.1 m cells with 1000 elements a
/// cell, 2e11 elements, grew `check` to 6 GB in 19 s): the error names the budget, the count
/// and how to raise it; a raised budget admits the scene; the budget's own range is checked.
#[test]
fn a_scene_beyond_its_budget_is_refused_before_it_is_built() {
    let deploy = include_str!("../scenes/paper_deploy.ron");
    let started = std::time::Instant::now();
    let huge_net = deploy
        .replace("size: (4.0, 4.0)", "size: (1000.0, 1000.0)")
        .replace("mesh: 0.5", "mesh: 0.1")
        .replace("elements_per_cell: 1", "elements_per_cell: 1000");
    let many_threads = GOOD.replace(
        "ThreadSpec(start: (0.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 16),",
        &"ThreadSpec(start: (0.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 100000), "
            .repeat(1000),
    );
    assert_ne!(many_threads, GOOD);
    let capture = include_str!("../scenes/paper_capture.ron");
    let huge_cloud = capture.replace(
        "layers: 4, rows: 7, columns: 7",
        "layers: 100, rows: 100, columns: 101",
    );
    let rows = deploy.replace(
        "dt: 4e-6, duration: 0.6, output_every: 250",
        "dt: 4e-7, duration: 0.6, output_every: 1",
    );
    for (text, path, count) in [
        (huge_net, "budget.elements", "200020000000 cable elements"),
        (many_threads, "budget.elements", "100000000 cable elements"),
        (huge_cloud, "budget.spheres", "1010000 debris spheres"),
        (rows.clone(), "budget.rows", "1500001 time-series rows"),
    ] {
        let msg = err(&text).to_string();
        assert!(
            msg.contains(path) && msg.contains(count) && msg.contains("raises the limit"),
            "expected `{path}` and `{count}` in: {msg}"
        );
    }
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "refused before building"
    );
    // The same rows with a budget for them; a budget outside its range.
    let raised = rows.replace("solver:", "budget: Budget(rows: 2000000), solver:");
    parse_scene(&raised, "raised.ron").unwrap();
    let msg = err(&GOOD.replace("solver:", "budget: Budget(elements: 0), solver:")).to_string();
    assert!(
        msg.contains("budget.elements: 0 is outside the allowed range [1, 100000000]"),
        "{msg}"
    );
}

/// A syntax error on a very long line shows a window of it around the column, the caret under
/// the offending character, not the whole line (a 50 MB line was echoed twice); a UTF-8
/// byte-order mark before the scene is skipped (it gave "Expected opening `(`").
#[test]
fn a_long_line_is_shown_clipped_and_a_byte_order_mark_is_skipped() {
    parse_scene(&format!("\u{feff}{GOOD}"), "bom.ron").unwrap();
    let long = GOOD.replace(
        "elements: 16)",
        &format!("elements: 16{},,)", " ".repeat(1_000_000)),
    );
    let msg = err(&long).to_string();
    assert!(msg.len() < 1000, "{} bytes", msg.len());
    let lines: Vec<&str> = msg.lines().collect();
    let (shown, caret) = (lines[lines.len() - 2], lines[lines.len() - 1]);
    let at = caret.chars().position(|c| c == '^').unwrap();
    assert_eq!(shown.chars().nth(at), Some(','), "{shown}\n{caret}");
    assert!(shown.contains('…'), "{shown}");
}

/// An output folder is held by one run at a time: a lock held by a live process refuses a
/// second run into it (two runs mixed their outputs), a lock left by a process that is gone is
/// taken over and removed at the end; a fresh run removes an earlier run's `checkpoint.json`
/// (it was left beside the new outputs); a scene that is the run's own `summary.json` is
/// refused instead of overwritten.
#[test]
fn an_output_folder_is_one_runs_at_a_time() {
    let dir = std::env::temp_dir().join(format!("snare-lock-{}", std::process::id()));
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let scene = dir.join("pendulum.ron");
    let text = std::fs::read_to_string("scenes/pendulum.ron").unwrap();
    std::fs::write(&scene, text.replace("duration: 1.0", "duration: 0.01")).unwrap();
    let run = |scene: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_snare"))
            .arg("run")
            .arg(scene)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let lock = out.join(snare::output::LOCK_FILE);
    let mut holder = Command::new("sleep").arg("30").spawn().unwrap();
    std::fs::write(&lock, holder.id().to_string()).unwrap();
    let refused = run(&scene);
    assert_eq!(refused.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("in use by snare process"), "{stderr}");
    assert!(!out.join("summary.json").exists());
    holder.kill().unwrap();
    holder.wait().unwrap();
    std::fs::write(out.join("checkpoint.json"), "an earlier run's").unwrap();
    let ran = run(&scene);
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    assert!(out.join("summary.json").exists() && !lock.exists());
    assert!(!out.join("checkpoint.json").exists());

    let inside = out.join("summary.json");
    std::fs::write(&inside, &text).unwrap();
    let refused = run(&inside);
    assert_eq!(refused.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("would overwrite it"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&inside).unwrap(), text);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A CSV cloud may start with spheres overlapping (the DEM benchmark's lattice does, by
/// design): the run's summary warns, naming the count, the deepest pair and the penalty energy
/// the overlaps release (a pair blasted apart by 200 J did so silently); a cloud placed apart
/// gets no such warning.
#[test]
fn an_overlapping_csv_cloud_is_run_with_a_warning() {
    let dir = std::env::temp_dir().join(format!("snare-overlap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("overlap.ron");
    std::fs::write(
        &scene,
        r#"Scene(
            debris: Some(DebrisSpec(cloud: csv(path: "cloud.csv"))),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-3)),
        )"#,
    )
    .unwrap();
    let warnings = |rows: &str| {
        std::fs::write(
            dir.join("cloud.csv"),
            format!("id,x,y,z,vx,vy,vz,radius,mass\n{rows}"),
        )
        .unwrap();
        let mut sim = snare::Simulation::from_file(&scene).unwrap();
        sim.run().unwrap().warnings
    };
    let overlapping =
        warnings("7,0,0,0,0,0,0,0.1,1\n9,0.15,0,0,0,0,0,0.1,1\n20,3,0,0,0,0,0,0.1,1\n");
    assert!(
        overlapping.iter().any(|w| w.contains(
            "starts with 1 overlapping sphere pairs, the deepest by 5.000e-2 m (spheres 7 and 9); \
             their penalty energy, 1.250e3 J"
        )),
        "{overlapping:?}"
    );
    let apart = warnings("7,0,0,0,0,0,0,0.1,1\n9,0.25,0,0,0,0,0,0.1,1\n");
    assert!(
        !apart.iter().any(|w| w.contains("overlapping")),
        "{apart:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `--set PATH=VALUE` sets any field as the file would, before validation: through enum
/// variants (`solver.dt`), options (`net.bullets.mass`), list items, to a bare variant or a
/// JSON value; a path that names no field, a value of the wrong type and a value out of range
/// are each refused naming the path (exit 2 from the command line), and a RON value with
/// fields is told how to write it as JSON.
#[test]
fn any_field_is_set_by_its_path() {
    use snare::engine::scene::set::Set;
    let sets = |s: &[&str]| -> Vec<Set> { s.iter().map(|s| s.parse().unwrap()).collect() };
    let sim = Simulation::from_file_with(
        "scenes/paper_capture.ron",
        &sets(&[
            "solver.dt=3e-6",
            "net.bullets.mass=5",
            "contact.friction=0.3",
            "solver.integrator={\"generalized_alpha\": {\"rho_inf\": 0.5}}",
            "net.center=[0.0, 1.0, 0.0]",
        ]),
    )
    .unwrap();
    let scene = sim.scene();
    let snare::engine::scene::Solver::Dynamic(d) = &scene.solver else {
        panic!("dynamic")
    };
    assert_eq!(d.dt, 3e-6);
    assert_eq!(
        d.integrator,
        snare::engine::scene::Integrator::GeneralizedAlpha { rho_inf: 0.5 }
    );
    let net = scene.net.as_ref().unwrap();
    assert_eq!(net.bullets.unwrap().mass, 5.0);
    assert_eq!(net.center.to_array(), [0.0, 1.0, 0.0]);
    assert_eq!(scene.contact.friction, 0.3);
    let pendulum = Simulation::from_file_with(
        "scenes/pendulum.ron",
        &sets(&["threads.0.elements=4", "solver.integrator=newmark"]),
    )
    .unwrap();
    assert_eq!(pendulum.scene().threads[0].elements, 4);
    for (set, needles) in [
        (
            "solver.dtt=1",
            &[
                "--set solver.dtt=1",
                "`solver` has no field `dtt`",
                "`duration`",
            ][..],
        ),
        (
            "threads.3.elements=2",
            &["`threads` has no field `3`", "items 0 to 0"],
        ),
        ("solver.dt=fast", &["--set solver.dt=fast", "expected f64"]),
        (
            "solver.integrator=generalized_alpha(rho_inf: 0.5)",
            &[
                "unknown variant",
                "a value with fields is JSON here",
                "`{\"generalized_alpha\": {\"rho_inf\": 0.5}}`",
            ],
        ),
        (
            "solver.dt=-1",
            &["solver.dt: -1 is outside the allowed range"],
        ),
    ] {
        let e = format!(
            "{:#}",
            Simulation::from_file_with("scenes/pendulum.ron", &sets(&[set]))
                .err()
                .unwrap()
        );
        for needle in needles {
            assert!(e.contains(needle), "{set}: {needle:?} in {e}");
        }
    }
    assert!("solver.dt".parse::<Set>().is_err());
    let out = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["check", "scenes/pendulum.ron", "--set", "solver.dt=2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("solver.dt: 2 is outside"));
}

/// A scene file named `*.json` is the same schema in JSON: the pendulum written as JSON runs to
/// the RON file's series bit for bit; a JSON syntax error names the file, line and column.
#[test]
fn a_json_scene_is_the_same_scene() {
    let dir = std::env::temp_dir().join(format!("snare-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut ron = Simulation::from_file("scenes/pendulum.ron").unwrap();
    let json_path = dir.join("pendulum.json");
    std::fs::write(
        &json_path,
        serde_json::to_string_pretty(ron.scene()).unwrap(),
    )
    .unwrap();
    let mut json = Simulation::from_file(&json_path).unwrap();
    assert_eq!(json.scene(), ron.scene());
    ron.run().unwrap();
    json.run().unwrap();
    assert!(ron.series().to_csv().unwrap() == json.series().to_csv().unwrap());
    std::fs::write(&json_path, "{\n  \"name\": \"bad\",\n  \"solver\": [\n}").unwrap();
    let e = format!("{:#}", Simulation::from_file(&json_path).err().unwrap());
    assert!(e.contains("pendulum.json:3:13: expected value"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
