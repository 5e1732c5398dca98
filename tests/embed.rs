//! The embedding example runs against the library alone (no default features) and checks its
//! own result; the library alone depends on no command-line or plotting crate; determinism of
//! a run does not depend on the number of rayon threads.

use std::process::Command;

/// `cargo run --example embed` with `--no-default-features`: the library without the `cli`
/// and `plot` features is what an embedder compiles (`snare = { default-features = false }`).
#[test]
fn the_embedding_example_runs_on_the_library_alone() {
    let out = Command::new(env!("CARGO"))
        .args([
            "run",
            "--release",
            "--quiet",
            "--no-default-features",
            "--example",
            "embed",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("tip lowest z"), "{stdout}");
}

/// The library's dependency graph without default features holds none of the binary's or the
/// plots' crates.
#[test]
fn the_library_alone_compiles_no_cli_or_plot_crates() {
    let tree = |features: &[&str]| {
        let mut args = vec!["tree", "-p", "snare", "-e", "normal", "--prefix", "none"];
        args.extend_from_slice(features);
        let out = Command::new(env!("CARGO")).args(&args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let crates = ["clap ", "indicatif ", "ctrlc ", "plotters ", "dejavu "];
    let (alone, full) = (tree(&["--no-default-features"]), tree(&[]));
    for c in crates {
        assert!(!alone.contains(c), "{c}in the library alone:\n{alone}");
        assert!(full.contains(c), "{c}not in the default build");
    }
}

/// The same scene with 1 and 2 rayon threads gives bit-identical time series (the capture
/// scene on a finer mesh with the cloud 2.5 m ahead, in contact from ~0.15 s: parallel element
/// forces and narrowphase, summed in a fixed order), with the point and the distributed thread
/// contact, the latter with the contacts' dashpots.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    for (name, contact) in [
        ("point", ", thread: point"),
        (
            "distributed",
            ", thread: distributed(penalty: 1e7), restitution: 0.5",
        ),
    ] {
        same_on_one_and_two_threads(name, contact);
    }
}

fn same_on_one_and_two_threads(name: &str, contact: &str) {
    let dir = std::env::temp_dir().join(format!("snare-det-{name}-{}", std::process::id()));
    let scene = dir.join("short.ron");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("scenes/paper_capture.ron")
        .unwrap()
        .replace("duration: 1.2", "duration: 0.2")
        .replace("distance: 5.0", "distance: 2.5")
        // 544 elements: enough for the parallel element stage (and its ordered sum) to run.
        .replace("mesh: 0.5", "mesh: 0.25")
        .replace("dt: 4e-6", "dt: 5e-6")
        .replace("output_every: 250", "output_every: 200")
        .replace(
            "margin: 0.1, thread: distributed(penalty: 1e7, points: 16))",
            &format!("margin: 0.1{contact})"),
        );
    assert!(text.contains(contact));
    std::fs::write(&scene, text).unwrap();
    let run = |threads: &str| {
        let out = dir.join(format!("out{threads}"));
        let status = Command::new(env!("CARGO_BIN_EXE_snare"))
            .env("RAYON_NUM_THREADS", threads)
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        std::fs::read(out.join("timeseries.csv")).unwrap()
    };
    let (one, two) = (run("1"), run("2"));
    assert!(!one.is_empty());
    assert!(
        one == two,
        "{name}: time series differ between 1 and 2 threads"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The hecs world is the live view of the model: after a run (and at every sample) each
/// node's, bullet's and sphere's `Position` and `Velocity` are those of the packed state, to
/// the bit, queried by entity; a sphere keeps its id.
#[test]
fn the_world_holds_the_state_after_a_run() {
    use snare::engine::components::{Particle, Position, Velocity};
    let mut sim = snare::Simulation::from_file("scenes/throw.ron").unwrap();
    let before: Vec<_> = sim.state().q.clone();
    let mut seen = 0;
    sim.run_with(&mut |s| seen += usize::from(s.state.time > 0.0))
        .unwrap();
    assert!(seen > 0 && sim.state().q != before, "it moved");
    let st = sim.state();
    for (s, &e) in st.slot_entity.iter().enumerate() {
        if st.slot_kind[s] != snare::engine::state::SlotKind::Position {
            continue;
        }
        let x = sim.world().get::<&Position>(e).unwrap().0;
        let v = sim.world().get::<&Velocity>(e).unwrap().0;
        let slot = snare::engine::state::State::slot;
        assert_eq!(
            (x, v),
            (slot(&st.q, s as u32), slot(&st.v, s as u32)),
            "slot {s}"
        );
    }
    for (k, &s) in st.particles.slots.iter().enumerate() {
        let e = st.slot_entity[s as usize];
        assert_eq!(
            sim.world().get::<&Particle>(e).unwrap().id,
            st.particles.id[k]
        );
    }
}

/// The library's calls fail with a typed [`snare::Error`]: a scene outside its ranges is
/// `Scene` (naming the field), a missing file `Io` (naming it), a NaN pause or a second run of
/// a finished one `Usage`, a damaged checkpoint `Checkpoint`.
#[test]
fn failures_are_typed() {
    use snare::{Error, Simulation};
    let text = std::fs::read_to_string("scenes/pendulum.ron").unwrap();
    let bad = text.replace("dt: ", "dt: -");
    match Simulation::from_ron_str(&bad, "bad") {
        Err(Error::Scene(m)) => assert!(m.contains("solver.dt"), "{m}"),
        other => panic!("{:?}", other.err()),
    }
    match Simulation::from_file("scenes/no_such_scene.ron") {
        Err(Error::Io(m)) => assert!(m.contains("no_such_scene.ron"), "{m}"),
        other => panic!("{:?}", other.err()),
    }
    let short = text.replace("duration: 1.0", "duration: 0.01");
    let mut sim = Simulation::from_ron_str(&short, "short").unwrap();
    assert!(matches!(
        sim.run_until(f64::NAN, &mut |_| {}),
        Err(Error::Usage(_))
    ));
    sim.run().unwrap();
    assert!(matches!(sim.run(), Err(Error::Usage(m)) if m.contains("its run is over")));
    let damaged = std::env::temp_dir().join(format!("snare-damaged-{}.json", std::process::id()));
    std::fs::write(&damaged, "{}").unwrap();
    let resumed = Simulation::resume(&damaged);
    std::fs::remove_file(&damaged).ok();
    assert!(
        matches!(resumed, Err(Error::Checkpoint(_))),
        "{:?}",
        resumed.err()
    );
}

/// `summary.json` reads back into the `RunSummary` that wrote it, equal field for field.
#[test]
fn the_summary_reads_back() {
    let text = std::fs::read_to_string("scenes/throw.ron").unwrap();
    let mut sim = snare::Simulation::from_ron_str(&text, "throw").unwrap();
    let summary = sim.run().unwrap();
    let back: snare::RunSummary = serde_json::from_str(&summary.to_json()).unwrap();
    assert_eq!(back, summary);
}

/// A run advanced ten steps at a time (`Simulation::advance`) ends with the state and series
/// of one run, to the bit, and pauses after exactly each ten.
#[test]
fn a_run_advanced_in_pieces_is_one_run() {
    let text = std::fs::read_to_string("scenes/throw.ron").unwrap();
    let mut whole = snare::Simulation::from_ron_str(&text, "throw").unwrap();
    let full = whole.run().unwrap();
    let mut pieces = snare::Simulation::from_ron_str(&text, "throw").unwrap();
    let mut calls = 0;
    let last = loop {
        let s = pieces.advance(10, &mut |_| {}).unwrap();
        calls += 1;
        if s.status != snare::simulation::RunStatus::Paused {
            break s;
        }
        assert_eq!(s.steps, 10 * calls);
    };
    assert_eq!((last.steps, calls), (full.steps, full.steps.div_ceil(10)));
    assert!(pieces.state().q == whole.state().q && pieces.state().v == whole.state().v);
    assert!(pieces.series().to_csv().unwrap() == whole.series().to_csv().unwrap());
}

/// The typed accessors: a thread under an axial tip load `P` carries `P` at every element's
/// middle (`thread_tension`, Green strain closed form, to 1e-9); nodes, spheres and bullets
/// read the packed state; contacts are listed while a thread presses a sphere.
#[test]
fn typed_accessors_read_the_model() {
    let text = "Scene(name: \"axial\", thread: ThreadModel(section: properties(ea: 100.0, ei: 0.01, rho_a: 2.0), axial: full, bending: exact),
          threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (2.0, 0.0, 0.0), elements: 4)],
          supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)],
          loads: [PointLoad(at: NodeRef(thread: 0, node: 4), force: (15.0, 0.0, 0.0))],
          solver: static(StaticSolver(load_steps: 4, tolerance: 1e-12)))";
    let mut sim = snare::Simulation::from_ron_str(text, "axial").unwrap();
    sim.run().unwrap();
    let tension = sim.thread_tension(0, 0.5);
    assert_eq!(tension.len(), 4);
    assert!(
        tension.iter().all(|t| (t - 15.0).abs() < 1e-9 * 15.0),
        "{tension:?}"
    );
    assert!(sim.thread_tension(1, 0.5).is_empty());
    let (tip, _) = sim.node(0, 4).unwrap();
    assert!(tip.x > 2.0 && sim.node(0, 5).is_none());

    let throw = std::fs::read_to_string("scenes/throw.ron").unwrap();
    let mut sim = snare::Simulation::from_ron_str(&throw, "throw").unwrap();
    let mut touching = 0;
    while sim.advance(100, &mut |_| {}).unwrap().status == snare::simulation::RunStatus::Paused {
        touching += usize::from(!sim.thread_contacts().is_empty());
    }
    assert!(touching > 0, "the thread pressed a sphere at some pause");
    let spheres: Vec<_> = sim.spheres().collect();
    assert_eq!(spheres.len(), sim.state().particles.slots.len());
    for (s, &slot) in spheres.iter().zip(&sim.state().particles.slots) {
        let at = snare::engine::state::State::slot(&sim.state().q, slot);
        assert_eq!(s.position, at);
    }
    assert_eq!(sim.bullets().count(), sim.state().bullets.len());
}

/// The builder sets a run's outputs before the scene is built: frames are written, snapshots
/// taken at their times; a stop flag shared with the caller, already set, stops the run after
/// its first step with status `interrupted`; an invalid scene is refused as a scene error.
#[test]
fn the_builder_sets_a_runs_outputs() {
    use snare::simulation::RunStatus;
    use snare::snapshot::SnapshotSchedule;
    use snare::vtk::FrameWriter;
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    let text = std::fs::read_to_string("scenes/throw.ron").unwrap();
    let scene = snare::engine::scene::parse_scene(&text, "throw").unwrap();
    let dir = std::env::temp_dir().join(format!("snare-builder-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut sim = snare::Simulation::builder(scene.clone())
        .frames(FrameWriter::new(dir.clone(), 0.05, 1))
        .snapshots(SnapshotSchedule::new(vec![0.02, 0.06]))
        .build()
        .unwrap();
    let full = sim.run().unwrap();
    assert_eq!(full.status, RunStatus::Complete);
    assert!(dir.join("frames.pvd").exists());
    assert_eq!(sim.snapshots().unwrap().taken.len(), 2);

    let stop = Arc::new(AtomicBool::new(true));
    let mut stopped = snare::Simulation::builder(scene.clone())
        .stop_flag(Arc::clone(&stop))
        .build()
        .unwrap();
    let s = stopped.run().unwrap();
    assert_eq!((s.status, s.steps), (RunStatus::Interrupted, 1));

    let mut bad = scene;
    bad.contact.penalty = -1.0;
    let refused = snare::Simulation::builder(bad).build();
    assert!(matches!(refused, Err(snare::Error::Scene(_))));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The time series' columns are known once the simulation is built, before a run: an
/// observer (the command line's progress bar) finds its columns by name.
#[test]
fn the_series_header_is_filled_before_a_run() {
    let sim = snare::Simulation::from_file("scenes/paper_capture.ron").unwrap();
    let header = &sim.series().header;
    assert_eq!(header[0], "time [s]");
    assert_eq!(header[5], "total_energy [J]");
    assert_eq!(header.last().unwrap(), "captured [1]");
    assert!(header.iter().any(|h| h == "area_ratio [1]"), "{header:?}");
    assert!(sim.series().rows.is_empty());
}

/// A run's snapshots keep the moment of the net's largest area ratio beside the requested
/// times: its time and ratio are the time series' peak row's and the summary's peak, it is
/// labelled with both, and the panels come in time order.
#[test]
fn the_snapshots_keep_the_moment_of_the_peak_area() {
    use snare::engine::scene::Solver;
    use snare::snapshot::SnapshotSchedule;
    let text = std::fs::read_to_string("scenes/paper_deploy.ron").unwrap();
    let mut scene = snare::engine::scene::parse_scene(&text, "deploy").unwrap();
    if let Solver::Dynamic(d) = &mut scene.solver {
        d.duration = 0.3; // the peak is near 0.26 s
    }
    let mut sim = snare::Simulation::builder(scene)
        .snapshots(SnapshotSchedule::new(vec![0.0, 0.3]))
        .build()
        .unwrap();
    let summary = sim.run().unwrap();
    let series = sim.series();
    let column = series
        .header
        .iter()
        .position(|h| h.starts_with("area_ratio"))
        .unwrap();
    let top = series
        .rows
        .iter()
        .max_by(|a, b| a[column].total_cmp(&b[column]))
        .unwrap();
    let shots = sim.snapshots().unwrap();
    let (peak, ratio) = shots.peak.as_ref().unwrap();
    assert_eq!((peak.time, *ratio), (top[0], top[column]));
    assert_eq!(*ratio, summary.deployment.unwrap().max_area_ratio);
    assert!(
        peak.label.starts_with(&format!("peak area {ratio:.3}")),
        "{}",
        peak.label
    );
    let times: Vec<f64> = shots.panels(1).iter().map(|s| s.time).collect();
    assert_eq!(times.len(), 3);
    assert!(
        times.windows(2).all(|w| w[0] <= w[1]) && times[1] == peak.time,
        "{times:?}"
    );
}
