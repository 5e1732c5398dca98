//! Outputs read back by others: ParaView frames through VTK's own reader (Python `vtk`,
//! installed by `.ci/run`), and a sweep split into shards and merged equals the sweep run
//! whole.

mod common;
use common::{succeeded, temp};
use snare::simulation::Simulation;
use snare::vtk::FrameWriter;
use snare_engine::Vec3;
use snare_engine::state::State;
use std::process::Command;

/// Two threads of 6 elements thrown into three spheres: every sphere's centre, radius and
/// velocity, the counts of points, lines and vertices, the arrays and the frame times come back
/// exactly through `vtkXMLPolyDataReader`.
#[test]
fn paraview_frames_read_back_with_vtk() {
    let scene = r#"Scene(
        name: "frames",
        thread: ThreadModel(section: circular(young: 1e9, diameter: 0.002, density: 1440.0)),
        threads: [
            ThreadSpec(start: (-0.5, 0.0, 0.0), end: (0.5, 0.0, 0.0), elements: 6, velocity: (0.0, 0.0, 5.0)),
            ThreadSpec(start: (-0.5, 0.2, 0.0), end: (0.5, 0.2, 0.0), elements: 6, velocity: (0.0, 0.0, 5.0)),
        ],
        debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 3, spacing: 0.35,
                                            layer_spacing: 1.0, distance: 0.2), radius: 0.15, mass: 0.01)),
        contact: ContactSpec(penalty: 1e4),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 0.06, output_every: 100)),
    )"#;
    let dir = temp("vtk");
    let mut sim = Simulation::from_ron_str(scene, "frames").unwrap();
    let samples = 4;
    sim.set_frames(Some(FrameWriter::new(dir.clone(), 0.02, samples)));
    // Paused at 0.01 s, while the threads press on the spheres, a frame of its own: each
    // sphere's contact force is minus the residual at its coordinates (no gravity, no loads).
    sim.run_until(0.01, &mut |_| {}).unwrap();
    let pressed_dir = temp("vtk-pressed");
    let mut r = vec![0.0; sim.state().n_dofs()];
    {
        let (st, asm) = sim.parts_mut();
        let mut frame = FrameWriter::new(pressed_dir.clone(), 1.0, samples);
        frame.observe(st, 1e-5, None, asm.contact.as_ref()).unwrap();
        asm.residual(st, 1.0, &mut r, None);
    }
    let pressed: Vec<[f64; 3]> = (sim.state().particles.slots.iter())
        .map(|&s| std::array::from_fn(|c| -r[3 * s as usize + c]))
        .collect();
    let summary = sim.run().unwrap();
    let read = read_frames(&dir);
    let frames = read["frames"].as_array().unwrap();
    let times: Vec<f64> = frames
        .iter()
        .map(|f| f["timestep"].as_f64().unwrap())
        .collect();
    assert_eq!(times.len(), 4, "frames at 0, 0.02, 0.04, 0.06 s: {times:?}");
    for (k, t) in times.iter().enumerate() {
        assert!((t - 0.02 * k as f64).abs() < 1e-9, "{times:?}");
        assert_eq!(frames[k]["time_value"].as_f64().unwrap(), *t);
    }
    let last = frames.last().unwrap();
    let (threads, per_thread, spheres) = (2, 6 * samples + 1, 3);
    assert_eq!(last["points"], threads * per_thread + spheres);
    assert_eq!(last["lines"], threads);
    assert_eq!(last["line_points"], threads * per_thread);
    assert_eq!(last["verts"], spheres);
    for (name, components) in [
        ("tension", 1),
        ("strain", 1),
        ("radius", 1),
        ("velocity", 3),
        ("id", 1),
        ("kind", 1),
        ("thread", 1),
        ("element", 1),
        ("captured", 1),
        ("contact_force", 3),
    ] {
        assert_eq!(last["arrays"][name], components, "{name}");
    }
    // The ParaView script beside the frames is Python.
    let compiled = Command::new("python3")
        .args(["-m", "py_compile"])
        .arg(dir.join("frames.py"))
        .status()
        .unwrap();
    assert!(compiled.success(), "frames.py compiles");
    let out = Command::new("python3")
        .arg("tests/scripts/read_vtk.py")
        .arg(&pressed_dir)
        .output()
        .unwrap();
    let read: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut largest: f64 = 0.0;
    for (k, sphere) in read["frames"][0]["spheres"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let f: Vec<f64> = serde_json::from_value(sphere["contact_force"].clone()).unwrap();
        for c in 0..3 {
            let want = pressed[k][c];
            assert!(
                (f[c] - want).abs() <= 1e-9 * (1.0 + want.abs()),
                "sphere {k}: {f:?}"
            );
        }
        largest = largest.max(f.iter().map(|x| x.abs()).fold(0.0, f64::max));
    }
    assert!(
        largest > 1.0,
        "the threads press on the spheres at 0.01 s: {largest} N"
    );
    let st = sim.state();
    for (k, sphere) in last["spheres"].as_array().unwrap().iter().enumerate() {
        let s = st.particles.slots[k];
        let x: Vec<f64> = serde_json::from_value(sphere["x"].clone()).unwrap();
        let v: Vec<f64> = serde_json::from_value(sphere["velocity"].clone()).unwrap();
        assert_eq!(x, State::slot(&st.q, s).to_array().to_vec(), "sphere {k}");
        assert_eq!(v, State::slot(&st.v, s).to_array().to_vec(), "sphere {k}");
        assert_eq!(sphere["radius"].as_f64().unwrap(), 0.15);
        // A lattice numbers its spheres from 1, as LIGGGHTS does.
        assert_eq!(sphere["id"].as_u64().unwrap(), k as u64 + 1, "sphere {k}");
    }
    assert_eq!(
        last["line_ids"],
        serde_json::json!([-1]),
        "thread points carry no id"
    );
    // Thread points are kind 0 on threads 0 and 1, elements 0–11; spheres kind 1, on no
    // thread, and (no net to hold them) not captured.
    assert_eq!(last["line_kinds"], serde_json::json!([0]));
    assert_eq!(last["line_threads"], serde_json::json!([0, 1]));
    assert_eq!(
        last["line_elements"],
        serde_json::json!((0..12).collect::<Vec<_>>())
    );
    for sphere in last["spheres"].as_array().unwrap() {
        assert_eq!(
            (sphere["kind"].as_i64(), sphere["captured"].as_i64()),
            (Some(1), Some(0))
        );
    }
    // The strain is the tension's: EA ε |r_x| with |r_x| = √(1 + 2ε) ≥ 1 where stretched.
    let (strain, ea) = (
        last["max_line_strain"].as_f64().unwrap(),
        1e9 * std::f64::consts::PI * 1e-6,
    );
    let tension = last["max_line_tension"].as_f64().unwrap();
    assert!(
        strain > 0.0 && (tension / (ea * strain) - 1.0).abs() < 0.05,
        "{strain} {tension}"
    );
    // The sampled tension is the thread's, interpolated between its Gauss points: positive
    // (the spheres stretch the threads), never above the largest Gauss-point tension that the
    // summary reports, and near it (the samples lie between the Gauss points).
    let sampled = last["max_line_tension"].as_f64().unwrap();
    let gauss = summary.max_tension_n;
    assert!(
        sampled > 0.5 * gauss && sampled <= gauss * (1.0 + 1e-12),
        "{sampled} vs {gauss}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A four-case study run whole, and as shards 1/2 and 2/2 merged: the same table (but the
/// wall-time column) and bit-identical case series. A gravity label with a comma and quotes
/// survives both as one field.
#[test]
fn sweep_shards_merge_into_the_whole_study() {
    let dir = temp("shards");
    let pendulum = std::fs::canonicalize("scenes/pendulum.ron").unwrap();
    let scene = std::fs::read_to_string(&pendulum)
        .unwrap()
        .replace("duration: 1.0", "duration: 0.05");
    std::fs::write(dir.join("pendulum.ron"), scene).unwrap();
    std::fs::write(
        dir.join("study.ron"),
        r#"Study(name: "shards", scene: "pendulum.ron", axes: [dt([2e-5, 1e-5]),
            gravity([NamedGravity("g, \"down\"", uniform(g: (0.0, 0.0, -9.81))),
                     NamedGravity("g/2", uniform(g: (0.0, 0.0, -4.905)))])])"#,
    )
    .unwrap();
    // A command's success and its error output; one that must pass, one that must not.
    let cli = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_snare"))
            .current_dir(&dir)
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.success(), stderr)
    };
    let snare = |args: &[&str]| {
        let (ok, stderr) = cli(args);
        assert!(ok, "{args:?}: {stderr}");
    };
    let refused = |args: &[&str]| {
        let (ok, stderr) = cli(args);
        assert!(!ok, "{args:?} must be refused");
        stderr
    };
    snare(&["sweep", "study.ron", "--out", "whole"]);
    snare(&["sweep", "study.ron", "--out", "s1", "--shard", "1/2"]);
    snare(&["sweep", "study.ron", "--out", "s2", "--shard", "2/2"]);
    snare(&["merge", "s1", "s2", "--out", "merged"]);
    let table = |name: &str| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(dir.join(name).join("sweep.csv")).unwrap();
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let rows: Vec<Vec<String>> = (reader.records())
            .map(|r| r.unwrap().iter().map(str::to_string).collect())
            .collect();
        let wall = rows[0].iter().position(|h| h.starts_with("wall")).unwrap();
        (rows.into_iter())
            .map(|mut cells| {
                cells.remove(wall);
                cells
            })
            .collect()
    };
    let (whole, merged) = (table("whole"), table("merged"));
    assert_eq!(whole.len(), 5, "header and four cases");
    assert_eq!(whole, merged);
    assert_eq!(whole[1][2], "g, \"down\"", "{:?}", whole[1]);
    assert!(whole.iter().all(|row| row.len() == whole[0].len()));
    let manifest = |d: &str| std::fs::read_to_string(dir.join(d).join("sweep.json")).unwrap();
    assert_eq!(
        manifest("whole"),
        manifest("merged"),
        "a whole sweep's manifest"
    );
    assert_eq!(table("s1").len(), 3, "cases 0 and 2");
    for case in ["000", "001", "002", "003"] {
        let read =
            |d: &str| std::fs::read(dir.join(d).join("cases").join(case).join("timeseries.csv"));
        assert!(
            read("whole").unwrap() == read("merged").unwrap(),
            "case {case}"
        );
    }
    // A bad shard and a shard given twice are refused.
    let bad = refused(&["sweep", "study.ron", "--shard", "3/2"]);
    assert!(bad.contains("1 <= K <= N"), "{bad}");
    let twice = refused(&["merge", "s1", "s1"]);
    assert!(twice.contains("shard 1/2 is given twice"), "{twice}");
    // An incomplete set (shard 2/2 not run, or its folder not given) is refused before
    // anything is written, naming the missing case and shard.
    let alone = refused(&["merge", "s1", "--out", "alone"]);
    assert!(
        alone.contains("no results for case 1, 3 of its 4") && alone.contains("2/2"),
        "{alone}"
    );
    assert!(!dir.join("alone").exists());
    // Into one of the shards' own folders: refused (it would overwrite what it reads).
    let onto = refused(&["merge", "s1", "s2", "--out", "./s2"]);
    assert!(onto.contains("is the shard folder s2"), "{onto}");
    // Shards of another split of the same study are refused.
    snare(&["sweep", "study.ron", "--out", "t2", "--shard", "2/3"]);
    let mixed = refused(&["merge", "s1", "t2", "--out", "mixed"]);
    assert!(mixed.contains("different studies or splits"), "{mixed}");
    // A case whose step is above the critical one is refused before any case runs.
    std::fs::write(
        dir.join("bad.ron"),
        r#"Study(name: "bad", scene: "pendulum.ron", axes: [dt([2e-5, 1e-3])])"#,
    )
    .unwrap();
    let stderr = refused(&["sweep", "bad.ron", "--out", "bad"]);
    assert!(
        stderr.contains("bad.ron: study bad case 1") && stderr.contains("solver.dt"),
        "{stderr}"
    );
    assert!(!dir.join("bad").join("cases").exists());
    // Shard 2/2 of another version of the study (a value changed, the name and the case count
    // the same) is refused: its digest differs.
    let study = std::fs::read_to_string(dir.join("study.ron")).unwrap();
    std::fs::write(dir.join("study.ron"), study.replace("1e-5", "5e-6")).unwrap();
    snare(&["sweep", "study.ron", "--out", "v2", "--shard", "2/2"]);
    let versions = refused(&["merge", "s1", "v2", "--out", "versions"]);
    assert!(
        versions.contains("another version of the study"),
        "{versions}"
    );
    // A case listed in a shard's table whose files are gone is named before anything is
    // copied.
    std::fs::remove_file(dir.join("s2/cases/003/summary.json")).unwrap();
    let gone = refused(&["merge", "s1", "s2", "--out", "partial"]);
    assert!(gone.contains("003/summary.json: missing"), "{gone}");
    assert!(!dir.join("partial/cases").exists());
    // A folder swept before loses its old table before the cases of a new sweep run, so a
    // rerun killed before its end leaves no earlier table to merge (it was merged as this
    // run's).
    let long = std::fs::read_to_string(&pendulum)
        .unwrap()
        .replace("duration: 1.0", "duration: 30.0");
    std::fs::write(dir.join("long.ron"), long).unwrap();
    std::fs::write(
        dir.join("study.ron"),
        study.replace("pendulum.ron", "long.ron"),
    )
    .unwrap();
    let mut rerun = Command::new(env!("CARGO_BIN_EXE_snare"))
        .current_dir(&dir)
        .args(["sweep", "study.ron", "--out", "s1", "--shard", "1/2"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while dir.join("s1/sweep.csv").exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    rerun.kill().unwrap();
    rerun.wait().unwrap();
    assert!(
        !dir.join("s1/sweep.csv").exists(),
        "the earlier table is gone"
    );
    let killed = refused(&["merge", "s1", "s2", "--out", "killed"]);
    assert!(killed.contains("has not finished"), "{killed}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Every shipped study loads and every one of its cases builds (validated, its explicit limits
/// checked), labelled by its axes: a study broken by a schema change fails here, not on a
/// cluster. `paper_capture_contact` labels its contact models as CSV cells (no commas).
#[test]
fn every_shipped_study_builds_all_its_cases() {
    let mut studies = 0;
    for entry in std::fs::read_dir("studies").unwrap() {
        let path = entry.unwrap().path();
        let (study, base) = snare::sweep::load(&path).unwrap();
        let cases = snare::sweep::cases(&study, &base).unwrap();
        assert!(!cases.is_empty(), "{}", path.display());
        for (k, (params, scene)) in cases.into_iter().enumerate() {
            assert!(params.iter().all(|(_, v)| !v.contains(',')), "{params:?}");
            if let Err(e) = Simulation::from_scene(scene) {
                panic!("{} case {k} ({params:?}): {e:#}", path.display());
            }
        }
        if study.name == "paper_capture_contact" {
            let labels: Vec<String> = snare::sweep::cases(&study, &base)
                .unwrap()
                .iter()
                .map(|(p, _)| p[1].1.clone())
                .collect();
            assert_eq!(
                labels[..4],
                [
                    "point",
                    "distributed k=1e7 n=16",
                    "distributed k=1e7 n=64",
                    "distributed k=4e7 n=16"
                ]
            );
        }
        studies += 1;
    }
    assert!(studies >= 13, "{studies} studies");
}

/// A study that names one parameter twice (the second value overwrote the first in every case,
/// both columns kept) or whose axes multiply past the case limit (8 axes of 256 values wrapped
/// to 0 cases and exited 0 with an empty table) is refused before any case is built.
#[test]
fn a_repeated_axis_or_too_many_cases_is_refused() {
    let dir = std::env::temp_dir().join(format!("snare-bad-study-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::fs::canonicalize("scenes/paper_deploy.ron").unwrap();
    let values: Vec<String> = (0..256).map(|i| format!("{}.0", 10 + i)).collect();
    let many = format!("bullet_speed([{}])", values.join(", "));
    let wide = format!("axes: [{}]", vec![many; 8].join(", "));
    for (axes, needle) in [
        (
            "axes: [bullet_speed([15.0]), bullet_speed([21.0])]".to_string(),
            "axes[1] (bullet_speed) repeats axes[0]",
        ),
        (wide, "more than 100000 cases"),
    ] {
        let path = dir.join("study.ron");
        let text = format!("Study(name: \"bad\", scene: {:?}, {axes})", scene.display());
        std::fs::write(&path, text).unwrap();
        let err = format!("{:#}", snare::sweep::load(&path).err().unwrap());
        assert!(err.contains(needle), "{err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Every output traces back: `snare run` writes the resolved scene as `scene.ron`, whose
/// SHA-256 `summary.json`'s provenance carries with the version, the commit `snare --version`
/// prints, the thread count and the CPU features; running `scene.ron` again gives the same
/// series byte for byte; `frames.pvd` and `sweep.json` carry the provenance too. The terminal
/// gets a brief (`--json`: the summary itself).
#[test]
fn outputs_trace_back_to_their_scene_and_build() {
    assert_eq!(
        snare::provenance::sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    let dir = temp("provenance");
    let snare = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_snare"))
            .args(args)
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .unwrap();
        String::from_utf8(succeeded(out).stdout).unwrap()
    };
    let first = dir.join("first");
    let brief = snare(&[
        "run",
        "scenes/throw.ron",
        "--quiet",
        "--frames-every",
        "0.05",
        "--out",
        first.to_str().unwrap(),
    ]);
    assert!(
        brief.starts_with("throw: complete, 10000 steps of velocity_verlet")
            && brief.contains("energy: integrator error"),
        "{brief}"
    );
    let read = |p: &std::path::Path| std::fs::read(p).unwrap();
    let summary: serde_json::Value =
        serde_json::from_slice(&read(&first.join("summary.json"))).unwrap();
    let provenance = &summary["provenance"];
    assert_eq!(
        provenance["scene_sha256"],
        snare::provenance::sha256_hex(&read(&first.join("scene.ron")))
    );
    assert_eq!(provenance["threads"], 2);
    assert_eq!(provenance["snare_version"], env!("CARGO_PKG_VERSION"));
    let commit = provenance["git_commit"].as_str().unwrap();
    assert!(
        commit == "unknown"
            || (commit.len() == 12 && commit.chars().all(|c| c.is_ascii_hexdigit())),
        "{commit}"
    );
    assert!(snare(&["--version"]).contains(&format!("({commit})")));
    assert!(
        provenance["cpu_features"]
            .as_str()
            .unwrap()
            .starts_with(std::env::consts::ARCH)
    );
    let pvd = String::from_utf8(read(&first.join("frames.pvd"))).unwrap();
    assert!(
        pvd.contains(&format!("\"scene_sha256\":{}", provenance["scene_sha256"])),
        "{pvd}"
    );
    // The resolved scene runs again to the same bytes, and its own resolution is itself.
    let again = dir.join("again");
    let json = snare(&[
        "run",
        first.join("scene.ron").to_str().unwrap(),
        "--quiet",
        "--json",
        "--out",
        again.to_str().unwrap(),
    ]);
    let printed: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(printed["provenance"], *provenance);
    assert!(read(&first.join("timeseries.csv")) == read(&again.join("timeseries.csv")));
    assert!(read(&first.join("scene.ron")) == read(&again.join("scene.ron")));
    // A sweep's manifest carries its base scene's provenance.
    let (sweep, study) = (dir.join("sweep"), dir.join("study.ron"));
    let throw = std::fs::canonicalize("scenes/throw.ron").unwrap();
    std::fs::write(
        &study,
        format!("Study(name: \"steps\", scene: {throw:?}, axes: [dt([1e-5, 2e-5])])"),
    )
    .unwrap();
    snare(&[
        "sweep",
        study.to_str().unwrap(),
        "--out",
        sweep.to_str().unwrap(),
    ]);
    let manifest: serde_json::Value =
        serde_json::from_slice(&read(&sweep.join("sweep.json"))).unwrap();
    assert_eq!(manifest["provenance"]["git_commit"], commit);
    assert_eq!(
        manifest["provenance"]["scene_sha256"]
            .as_str()
            .unwrap()
            .len(),
        64
    );
}

/// The values of the `Float64` array `name` of a frame: its block in the raw appended data
/// (after the underscore that opens it, at the array's `offset`: a `UInt64` byte count, then
/// the values, little-endian).
fn appended_floats(vtp: &[u8], name: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(vtp);
    let at = text.find(&format!("Name=\"{name}\"")).unwrap();
    let offset: usize = text[at..]
        .split("offset=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let base = text.find("<AppendedData encoding=\"raw\">").unwrap();
    let start = base + text[base..].find('_').unwrap() + 1 + offset;
    let count = u64::from_le_bytes(vtp[start..start + 8].try_into().unwrap()) as usize;
    (vtp[start + 8..start + 8 + count].chunks(8))
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

/// The frames in `dir` as VTK's own reader sees them (`tests/scripts/read_vtk.py`).
fn read_frames(dir: &std::path::Path) -> serde_json::Value {
    let out = Command::new("python3")
        .arg("tests/scripts/read_vtk.py")
        .arg(dir)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "the VTK reader failed (needs Python's vtk: `python3 -m pip install vtk`, done by \
         .ci/run): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A frame carries each rigid body as its surface's triangles, read back by VTK's reader: a
/// box turning about z at 2 rad/s and moving at 1 m/s along x is 12 triangles on its 8 corners,
/// each corner at the box's pose and moving at `v + ω × (p − c)`, its `id` the body's number;
/// a ball beside it is its triangulation's points, each on its sphere.
#[test]
fn frames_draw_each_body_as_its_surface() {
    let scene = r#"Scene(
        name: "bodies",
        rigid: Some(RigidSpec(bodies: [
            BodySpec(shape: cuboid(half_extents: (0.3, 0.2, 0.1)), density: 100.0,
                     position: (1.0, 2.0, 3.0), orientation: (0.0, 0.0, 0.5),
                     velocity: (1.0, 0.0, 0.0), angular_velocity: (0.0, 0.0, 2.0)),
            BodySpec(shape: ball(radius: 0.25), density: 100.0, position: (-2.0, 0.0, 0.0)),
        ])),
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-3, duration: 1e-3)),
    )"#;
    let dir = temp("bodies_frame");
    let sim = Simulation::from_ron_str(scene, "bodies").unwrap();
    let mut frames = FrameWriter::new(dir.clone(), 1.0, 4);
    frames.observe(sim.state(), 1e-3, None, None).unwrap();
    let read = read_frames(&dir);
    let frame = &read["frames"][0];
    let points = frame["poly_points"].as_array().unwrap();
    let ball =
        snare::engine::body::surface(&snare::engine::scene::BodyShape::Ball { radius: 0.25 });
    assert_eq!(frame["polys"].as_u64().unwrap() as usize, 12 + ball.1.len());
    let turn = snare::engine::body::Quat::from_rotation_z(0.5);
    let (c, v, omega) = (
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 2.0),
    );
    let vec = |x: &serde_json::Value| {
        let a: Vec<f64> = serde_json::from_value(x.clone()).unwrap();
        Vec3::new(a[0], a[1], a[2])
    };
    let (boxes, balls): (Vec<_>, Vec<_>) = points.iter().partition(|p| p["id"] == 0);
    assert_eq!(boxes.len(), 8);
    for p in &boxes {
        assert_eq!(p["kind"], 5);
        let x = vec(&p["x"]);
        let local = turn.inverse() * (x - c);
        assert!(
            (local.abs() - Vec3::new(0.3, 0.2, 0.1)).abs().max_element() < 1e-12,
            "{local:?}"
        );
        assert!((vec(&p["velocity"]) - (v + omega.cross(x - c))).length() < 1e-12);
    }
    assert_eq!(balls.len(), ball.0.len());
    for p in &balls {
        let x = vec(&p["x"]);
        assert!(
            ((x - Vec3::new(-2.0, 0.0, 0.0)).length() - 0.25).abs() < 1e-12,
            "{x:?}"
        );
        assert_eq!(vec(&p["velocity"]), Vec3::ZERO);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A frame carries a drawstring as one more line, closed through its rings, whose points read
/// the string's tension: a 2 m net's 16 rim rings, the winch at its full pull, on a loop
/// longer than the closed length (the pull is the tension).
#[test]
fn frames_draw_the_drawstring_through_its_rings() {
    let scene = common::purse(
        "",
        "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 0.5, pull: 2.0, start: 0.0, \
         ramp: 0.01)), solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, \
         duration: 1e-5)),",
    );
    let dir = temp("purse_frame");
    let mut sim = Simulation::from_ron_str(&scene, "purse").unwrap();
    sim.parts_mut().0.time = 1.0;
    let mut frames = FrameWriter::new(dir.clone(), 1.0, 4);
    frames.observe(sim.state(), 1e-5, None, None).unwrap();
    let vtp = std::fs::read(dir.join("frames/frame_00000.vtp")).unwrap();
    let tension = appended_floats(&vtp, "tension");
    let text = String::from_utf8_lossy(&vtp);
    let threads = sim.state().thread_nodes.len();
    assert!(text.contains(&format!("NumberOfLines=\"{}\"", threads + 1)));
    let rings = &tension[tension.len() - 16..];
    assert!(rings.iter().all(|&t| t == 2.0), "{rings:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A frame's thread tension is the element's where its quadrature defines it: one element,
/// its end gradients stretched to 1.5 (the cubic's gradient is 1.5 at the ends and 0.75 at the
/// middle, so its ends read 0.94 EA and its Gauss points at most 0.59 EA). Every sample is
/// at most the largest Gauss-point tension the assembler reports as `max_tension` (equal to it
/// at the samples beyond the outer Gauss points), where sampling the cubic's ends gave 1.59
/// times it.
#[test]
fn frames_sample_tension_where_the_element_defines_it() {
    let scene = r#"Scene(
        name: "ends",
        thread: ThreadModel(section: properties(ea: 1000.0, ei: 1e-3, rho_a: 1.0)),
        threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 1)],
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-6, duration: 1e-6)),
    )"#;
    let dir = temp("ends");
    let mut sim = Simulation::from_ron_str(scene, "ends").unwrap();
    for s in [1, 3] {
        sim.parts_mut().0.q[3 * s] = 1.5;
    }
    let mut r = vec![0.0; sim.state().n_dofs()];
    let gauss = {
        let (st, asm) = sim.parts_mut();
        asm.residual(st, 0.0, &mut r, None).max_tension
    };
    let mut frames = FrameWriter::new(dir.clone(), 1.0, 16);
    frames.observe(sim.state(), 1e-6, None, None).unwrap();
    let vtp = std::fs::read(dir.join("frames/frame_00000.vtp")).unwrap();
    let tension = appended_floats(&vtp, "tension");
    let end = 1000.0 * 0.5 * (1.5f64 * 1.5 - 1.0) * 1.5;
    let sampled = tension.iter().fold(0.0f64, |a, &b| a.max(b));
    println!("ends {end} N, Gauss points at most {gauss} N, frame at most {sampled} N");
    assert_eq!(tension.len(), 17);
    assert!(
        end > 1.3 * gauss,
        "the ends read more than the Gauss points: {end} vs {gauss}"
    );
    assert!(
        sampled <= gauss * (1.0 + 1e-12) && sampled > 0.9 * gauss,
        "{sampled} vs {gauss}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A study's `set(path, values)` axis sweeps any field: each case's scene has the value, its
/// label is the value and its column the path; a path that names no field stops the study
/// before any case runs.
#[test]
fn a_set_axis_sweeps_any_field() {
    let dir = temp("set-axis");
    let throw = std::fs::canonicalize("scenes/throw.ron").unwrap();
    let study = |axis: &str| {
        let path = dir.join("study.ron");
        std::fs::write(
            &path,
            format!("Study(name: \"set\", scene: {throw:?}, axes: [{axis}])"),
        )
        .unwrap();
        snare::sweep::load(&path).and_then(|(s, base)| snare::sweep::cases(&s, &base))
    };
    let cases = study(r#"set("contact.penalty", ["2e4", "5e4"])"#).unwrap();
    let penalties: Vec<f64> = cases.iter().map(|(_, s)| s.contact.penalty).collect();
    assert_eq!(penalties, [2e4, 5e4]);
    assert_eq!(
        cases[1].0,
        [("contact.penalty".to_string(), "5e4".to_string())]
    );
    let e = format!(
        "{:#}",
        study(r#"set("contact.penalti", ["1"])"#).unwrap_err()
    );
    assert!(e.contains("`contact` has no field `penalti`"), "{e}");
}

/// `snare run` draws its pictures: the energies, and for a net the area ratio and six
/// snapshots from the start to the end, oblique and from the side (PNG files); `--no-plots`
/// draws none; `--movie` writes a GIF of 61 frames (with or without the pictures), and is
/// refused for a scene without a net.
#[test]
fn a_run_draws_its_pictures_unless_asked_not_to() {
    let dir = temp("pictures");
    let run = |out: &std::path::Path, extra: &[&str]| {
        let done = Command::new(env!("CARGO_BIN_EXE_snare"))
            .args([
                "run",
                "scenes/paper_deploy.ron",
                "--quiet",
                "--set",
                "solver.duration=0.004",
            ])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        succeeded(done);
    };
    let (drawn, plain) = (dir.join("drawn"), dir.join("plain"));
    run(&drawn, &[]);
    for file in [
        "plots/energy.png",
        "plots/area_ratio.png",
        "snapshots.png",
        "snapshots_side.png",
    ] {
        let bytes = std::fs::read(drawn.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 10_000,
            "{file}"
        );
    }
    assert!(
        !drawn.join("plots/captured.png").exists(),
        "no debris, no count"
    );
    run(&plain, &["--no-plots"]);
    assert!(!plain.join("plots").exists() && !plain.join("snapshots.png").exists());
    assert!(plain.join("summary.json").exists());
    let movie = dir.join("movie");
    run(&movie, &["--no-plots", "--movie"]);
    assert!(!movie.join("snapshots.png").exists());
    let file = std::fs::File::open(movie.join("movie.gif")).unwrap();
    let mut gif = gif::DecodeOptions::new().read_info(file).unwrap();
    let (w, h) = (gif.width(), gif.height());
    let mut frames = 0;
    while let Some(frame) = gif.read_next_frame().unwrap() {
        assert_eq!((frame.width, frame.height), (w, h));
        frames += 1;
    }
    assert_eq!((frames, w), (61, 420));
    let refused = Command::new(env!("CARGO_BIN_EXE_snare"))
        .args(["run", "scenes/pendulum.ron", "--quiet", "--movie", "--out"])
        .arg(dir.join("no_net"))
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--movie draws a net's run"));
}
