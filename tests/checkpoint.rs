//! Checkpoints, resume, pause and clean stops: a resumed run gives the time series of an
//! uninterrupted run bit for bit (explicit and implicit, with contact); a run killed by SIGKILL
//! leaves a readable checkpoint and outputs, and resumes to the same answer; Ctrl-C (SIGINT) and
//! a batch scheduler's SIGTERM stop cleanly with exit code 130 and valid outputs; a checkpoint
//! of another format is refused with both formats named.

mod common;
use common::temp;
use snare::checkpoint::{CheckpointPlan, FORMAT};
use snare::output::TimeSeries;
use snare::simulation::{RunStatus, RunSummary, Simulation};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// `scenes/throw.ron` (a thread thrown into three spheres, 0.1 s) with Kelvin–Voigt damping:
/// contact, broadphase skin and critical-step refreshes all carry state across the checkpoint.
fn throw() -> String {
    std::fs::read_to_string("scenes/throw.ron")
        .unwrap()
        .replace("density: 1440.0))", "density: 1440.0), damping: 1e-5)")
}

/// A run's series and its summary's pair-search counts, as text to compare.
fn searches(sim: &Simulation, s: &RunSummary) -> String {
    format!("{}{:?}", sim.series().to_csv().unwrap(), s.pair_searches)
}

/// A run's series and its energy audit, as text to compare.
fn audited(sim: &Simulation, s: &RunSummary) -> String {
    format!("{}{:?}", sim.series().to_csv().unwrap(), s.audit)
}

/// Run `sim` to its end; its `report`.
fn complete(mut sim: Simulation, report: fn(&Simulation, &RunSummary) -> String) -> String {
    let s = sim.run().unwrap();
    assert_eq!(s.status, RunStatus::Complete);
    report(&sim, &s)
}

/// One uninterrupted run's [`searches`].
fn full_run(text: &str) -> String {
    complete(Simulation::from_ron_str(text, "scene").unwrap(), searches)
}

/// Run to `pause` with checkpoints every `every` (`check`ed there), then resume from the file
/// in a new simulation to the end: its `report` (the whole series, and the whole run's
/// pair-search counts or audit), to compare with one uninterrupted run's.
fn resumed(
    text: &str,
    dir: &Path,
    (every, pause): (f64, f64),
    check: impl Fn(&Simulation),
    report: fn(&Simulation, &RunSummary) -> String,
) -> String {
    let path = dir.join("checkpoint.json");
    let mut first = Simulation::from_ron_str(text, "scene").unwrap();
    first.set_checkpoints(Some(CheckpointPlan {
        every_s: every,
        path: path.clone(),
        outputs: None,
    }));
    let paused = first.run_until(pause, &mut |_| {}).unwrap();
    assert_eq!(paused.status, RunStatus::Paused);
    check(&first);
    drop(first);
    complete(Simulation::resume(&path).unwrap(), report)
}

/// [`resumed`] compared by [`searches`], with nothing checked at the pause.
fn resumed_run(text: &str, dir: &Path, every: f64, pause: f64) -> String {
    resumed(text, dir, (every, pause), |_| {}, searches)
}

#[test]
fn a_resumed_explicit_contact_run_is_bit_identical() {
    let dir = temp("explicit");
    let full = full_run(&throw());
    // The checkpoint at 0.03 s is mid-impact (contacts active, broadphase between searches).
    let resumed = resumed_run(&throw(), &dir, 0.03, 0.045);
    assert!(full == resumed, "the resumed series differs");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_resumed_implicit_contact_run_is_bit_identical() {
    let dir = temp("implicit");
    let implicit = throw()
        .replace(
            "velocity_verlet, dt: 1e-5",
            "generalized_alpha(rho_inf: 0.8), dt: 2e-4",
        )
        .replace("output_every: 100", "output_every: 5");
    let full = full_run(&implicit);
    let resumed = resumed_run(&implicit, &dir, 0.03, 0.035);
    assert!(full == resumed, "the resumed series differs");
    std::fs::remove_dir_all(&dir).ok();
}

/// One uninterrupted run of `text` and one [`resumed`] from a checkpoint, each compared by
/// [`audited`] (series and energy audit).
fn resumed_with_audit(
    text: &str,
    dir: &Path,
    every: f64,
    pause: f64,
    check: impl Fn(&Simulation),
) -> (String, String) {
    let full = complete(Simulation::from_ron_str(text, "scene").unwrap(), audited);
    (full, resumed(text, dir, (every, pause), check, audited))
}

/// A net drawn in by a drawstring's winch, pushed by its corner units and held back by a tether
/// whose chaser pulls away against the reel's brake, checkpointed while the winch's pull
/// rises, the units burn and the brake slips: the resumed run's series and energy audit (the
/// winch's and the thrust's work, the brake's dissipation included) are the uninterrupted
/// run's, bit for bit.
#[test]
fn a_resumed_run_with_a_winch_corner_units_and_a_tether_is_bit_identical() {
    let dir = temp("winch");
    let text = common::purse(
        ", bullets: Some(NetBullets(mass: 0.05, speed: 0.0, angle_deg: 0.0, \
         thrust: Some(Thrust(force: 0.5, angle_deg: 45.0, start: 0.01, duration: 0.05))))",
        "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 0.5, pull: 2.0, start: 0.02, \
         ramp: 0.05)), tether: Some(TetherSpec(chaser: ChaserSpec(position: (0.0, 0.0, -0.3), \
         velocity: (0.0, 0.0, -3.0), mass: Some(0.2)), ea: 1e3, paid_out: 0.3, \
         brake: Some(0.5))), solver: dynamic(DynamicSolver(integrator: velocity_verlet, \
         dt: 1e-5, duration: 0.1, output_every: 100)),",
    );
    let (full, resumed) = resumed_with_audit(&text, &dir, 0.03, 0.045, |_| {});
    assert!(full.contains("winch_work_j") && full.contains("thrust_work_j"));
    let braked = |s: &str| {
        let at = s.find("brake_dissipated_j: ").unwrap() + 20;
        s[at..].split(',').next().unwrap().parse::<f64>().unwrap()
    };
    assert!(braked(&full) > 0.01, "the brake slips: {}", braked(&full));
    assert!(full == resumed, "the resumed run differs");
    std::fs::remove_dir_all(&dir).ok();
}

/// `run_until` pauses and the next call continues: the same series as one run. A pause at a
/// time already reached (again, or earlier) takes no step, a NaN one is refused, and a complete
/// run does not run again.
#[test]
fn paused_runs_continue_where_they_stopped() {
    let full = full_run(&throw());
    let mut sim = Simulation::from_ron_str(&throw(), "scene").unwrap();
    for (t, reached) in [
        (0.01, 0.01),
        (0.02, 0.02),
        (0.02, 0.02),
        (0.015, 0.02),
        (0.05, 0.05),
    ] {
        let s = sim.run_until(t, &mut |_| {}).unwrap();
        assert_eq!(s.status, RunStatus::Paused);
        assert!(
            (s.sim_time_s - reached).abs() < 1e-9,
            "{} vs {reached}",
            s.sim_time_s
        );
    }
    // A NaN pause would never be reached (the run would go on to its end): refused, no step.
    let nan = format!("{:#}", sim.run_until(f64::NAN, &mut |_| {}).unwrap_err());
    assert!(nan.contains("pause time is NaN"), "{nan}");
    let last = sim.run().unwrap();
    assert_eq!(last.status, RunStatus::Complete);
    let series =
        |sim: &Simulation| format!("{}{:?}", sim.series().to_csv().unwrap(), last.pair_searches);
    assert!(series(&sim) == full);
    // Once complete, another run would start over from the end state: refused.
    let again = format!("{:#}", sim.run().expect_err("a second run is refused"));
    assert!(again.contains("its run is over (complete)"), "{again}");
    assert!(series(&sim) == full);
}

/// `json` as a checkpoint file, its checksum first as `Checkpoint::save` writes it: an edit
/// that also fixes the checksum reaches the checks behind it.
fn sealed(json: &serde_json::Value) -> String {
    let mut json = json.clone();
    json.as_object_mut().unwrap().remove("checksum");
    let body = json.to_string();
    format!(
        "{{\"checksum\":{},{}",
        crc32fast::hash(body.as_bytes()),
        &body[1..]
    )
}

#[test]
fn a_checkpoint_of_another_format_or_damaged_is_refused() {
    let dir = temp("format");
    let path = dir.join("checkpoint.json");
    let mut sim = Simulation::from_ron_str(&throw(), "scene").unwrap();
    sim.set_checkpoints(Some(CheckpointPlan {
        every_s: 0.01,
        path: path.clone(),
        outputs: None,
    }));
    sim.run_until(0.015, &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replacen(&format!("\"format\":{FORMAT}"), "\"format\":99", 1),
    )
    .unwrap();
    let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
    assert!(
        err.contains("format 99") && err.contains(&format!("reads format {FORMAT}")),
        "{err}"
    );
    // Any change to the file is refused by its checksum (a velocity edited by hand resumed
    // silently into another history).
    std::fs::write(&path, text.replacen("\"v\":[", "\"v\":[1.0,", 1)).unwrap();
    let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
    assert!(err.contains("checksum does not match"), "{err}");
    std::fs::write(&path, text.replacen("{\"checksum\":", "{\"sum\":", 1)).unwrap();
    let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
    assert!(err.contains("does not open with its checksum"), "{err}");
    // Behind the checksum, a time that is not its step's (a hand edit with the checksum
    // fixed) is refused too: resumed, it would report a run ending at another time.
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let time = json["time"].as_f64().unwrap();
    for shifted in [-1.0, time + 0.01, 1e300] {
        let mut edited = json.clone();
        edited["time"] = shifted.into();
        std::fs::write(&path, sealed(&edited)).unwrap();
        let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
        assert!(
            err.contains("damaged checkpoint") && err.contains("after step 1000 of 10000"),
            "{err}"
        );
    }
    // A stepper state of the wrong length or contact couplings of slots the scene lacks (they
    // panicked in `copy_from_slice` and in the pattern) are damage too.
    let mut short = json.clone();
    short["stepper"]["acc"].as_array_mut().unwrap().pop();
    let mut far = json.clone();
    far["couplings"] = serde_json::json!([[0, 4_000_000_000u32]]);
    for (edited, what) in [
        (short, "stepper accelerations"),
        (far, "couples slots 0 and"),
    ] {
        std::fs::write(&path, sealed(&edited)).unwrap();
        let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
        assert!(
            err.contains("damaged checkpoint") && err.contains(what),
            "{err}"
        );
    }
    std::fs::write(&path, format!("{{\"format\":{FORMAT},\"q\":[1.0]}}")).unwrap();
    let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
    assert!(err.contains("damaged checkpoint"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The paper's capture scene cut to 0.3 s with the cloud at 4 m (contact from 0.23 s), ~5 s
/// of wall time: long enough to be killed mid-run.
fn short_capture(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string("scenes/paper_capture.ron")
        .unwrap()
        .replace("duration: 1.2", "duration: 0.3")
        .replace("distance: 5.0", "distance: 4.0");
    let scene = dir.join("short.ron");
    std::fs::write(&scene, text).unwrap();
    scene
}

fn snare(args: &[&std::ffi::OsStr]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_snare"));
    c.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

/// Run `command` to its end; it must succeed (its error output in the message if not).
fn succeeds(command: &mut Command) {
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Wait until `path` exists and the run has passed simulated time `t` (per the time series
/// written beside the checkpoint).
fn wait_for_checkpoint(out: &Path, t: f64) {
    let start = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(out.join("timeseries.csv"))
            && out.join("checkpoint.json").exists()
            && let Ok(series) = TimeSeries::from_csv(&text)
            && series.rows.last().is_some_and(|r| r[0] >= t)
        {
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_run_leaves_a_checkpoint_that_resumes_to_the_same_answer() {
    let dir = temp("kill");
    let scene = short_capture(&dir);
    let (full, part) = (dir.join("full"), dir.join("part"));
    let status = snare(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        full.as_os_str(),
    ])
    .status()
    .unwrap();
    assert!(status.success());
    let mut child = snare(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        part.as_os_str(),
        "--checkpoint-every".as_ref(),
        "0.02".as_ref(),
    ])
    .spawn()
    .unwrap();
    wait_for_checkpoint(&part, 0.1);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    // What the killed run left is readable: a partial series and a `running` summary.
    let series =
        TimeSeries::from_csv(&std::fs::read_to_string(part.join("timeseries.csv")).unwrap())
            .unwrap();
    let last = series.rows.last().unwrap()[0];
    assert!((0.1..0.3).contains(&last), "killed at t = {last}");
    assert!(series.rows.iter().flatten().all(|v| v.is_finite()));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "running");
    let out = snare(&["resume".as_ref(), part.join("checkpoint.json").as_os_str()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = std::fs::read(full.join("timeseries.csv")).unwrap();
    let b = std::fs::read(part.join("timeseries.csv")).unwrap();
    assert!(a == b, "the resumed run differs from the uninterrupted one");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn ctrl_c_stops_cleanly_with_valid_outputs() {
    stops_cleanly_on("INT");
}

/// What a batch scheduler sends at its time limit (SLURM: SIGTERM, then SIGKILL after a grace
/// period): the run stops as on Ctrl-C, not killed with its last outputs unwritten.
#[test]
fn sigterm_stops_cleanly_with_valid_outputs() {
    stops_cleanly_on("TERM");
}

/// Send `signal` to a run once its first checkpoint is written: it stops after its step with
/// exit code 130, an `interrupted` summary, a finite series, and a checkpoint that resumes.
fn stops_cleanly_on(signal: &str) {
    let dir = temp(&format!("sig{signal}"));
    let scene = short_capture(&dir);
    let out = dir.join("out");
    let mut child = snare(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--checkpoint-every".as_ref(),
        "0.05".as_ref(),
    ])
    .spawn()
    .unwrap();
    wait_for_checkpoint(&out, 0.05);
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "exit code of an interrupted run");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let t = summary["sim_time_s"].as_f64().unwrap();
    let series =
        TimeSeries::from_csv(&std::fs::read_to_string(out.join("timeseries.csv")).unwrap())
            .unwrap();
    assert!(t > 0.05 && t < 0.3, "stopped at {t}");
    assert!(series.rows.iter().flatten().all(|v| v.is_finite()));
    // The checkpoint written at the stop continues to the end.
    let resumed = snare(&["resume".as_ref(), out.join("checkpoint.json").as_os_str()])
        .status()
        .unwrap();
    assert!(resumed.success());
    std::fs::remove_dir_all(&dir).ok();
}

/// A checkpoint of a scene with a CSV cloud resumes from another working folder (the cloud's
/// path, relative to the scene file, was kept relative to the first run's folder, so a resume
/// elsewhere failed or read another file) to the uninterrupted run's series; once the cloud file
/// has changed, the resume is refused naming it.
#[test]
fn a_csv_cloud_checkpoint_resumes_elsewhere_and_refuses_a_changed_cloud() {
    let dir = temp("csv");
    let scene = dir.join("cloud_scene.ron");
    std::fs::write(
        &scene,
        r#"Scene(
            debris: Some(DebrisSpec(cloud: csv(path: "cloud.csv"))),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 0.2, output_every: 100)),
        )"#,
    )
    .unwrap();
    let cloud = dir.join("cloud.csv");
    std::fs::write(
        &cloud,
        "id,x,y,z,vx,vy,vz,radius,mass\n1,0,0,0,1,0,0,0.1,0.2\n2,0.5,0,0,-1,0,0,0.15,0.3\n",
    )
    .unwrap();
    // The first run from the scene's folder, the scene named relative to it.
    succeeds(
        snare(
            &[
                "run",
                "cloud_scene.ron",
                "--out",
                "first",
                "--checkpoint-every",
                "0.07",
            ]
            .map(std::ffi::OsStr::new),
        )
        .current_dir(&dir),
    );
    let path = dir.join("first/checkpoint.json");
    let mut whole = Simulation::from_file(&scene).unwrap();
    whole.run().unwrap();
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let resume = [
        "resume".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        "out".as_ref(),
    ];
    succeeds(snare(&resume).current_dir(&elsewhere));
    let series = std::fs::read_to_string(elsewhere.join("out/timeseries.csv")).unwrap();
    assert_eq!(series, whole.series().to_csv().unwrap());
    std::fs::write(
        &cloud,
        "id,x,y,z,vx,vy,vz,radius,mass\n1,0,0,0,1,0,0,0.1,0.2\n2,0.5,0,0,-1,0,0,0.15,0.35\n",
    )
    .unwrap();
    let err = format!("{:#}", Simulation::resume(&path).err().unwrap());
    assert!(err.contains("cloud.csv has changed"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A run resumed into another output folder (`resume --out NEW`) writes its frames there, with
/// the earlier ones copied beside them, so `frames.pvd` in the new folder lists files that are
/// there (they went on into the first run's folder).
#[test]
fn a_run_resumed_elsewhere_writes_all_its_frames_there() {
    let dir = temp("frames");
    let (first_out, new_out) = (dir.join("first"), dir.join("new"));
    let path = first_out.join("checkpoint.json");
    let mut first = Simulation::from_ron_str(&throw(), "scene").unwrap();
    first.set_frames(Some(snare::vtk::FrameWriter::new(
        first_out.clone(),
        0.01,
        1,
    )));
    first.set_checkpoints(Some(CheckpointPlan {
        every_s: 0.03,
        path: path.clone(),
        outputs: None,
    }));
    first.run_until(0.04, &mut |_| {}).unwrap();
    succeeds(&mut snare(&[
        "resume".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        new_out.as_os_str(),
    ]));
    let index = std::fs::read_to_string(new_out.join("frames.pvd")).unwrap();
    let files: Vec<&str> = index
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    // 0.1 s of frames every 0.01 s: 11, the first four written before the checkpoint.
    assert_eq!(files.len(), 11, "{index}");
    for f in files {
        assert!(new_out.join(f).exists(), "{f} missing beside {index}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A net shot at a sphere whose first contact starts its drawstring's winch (0.211 s),
/// checkpointed after it: the resumed run's winch pulls from the same moment, so its series
/// is the uninterrupted run's bit for bit.
#[test]
fn a_resumed_run_keeps_the_winch_its_trigger_started() {
    let dir = temp("trigger");
    let text = common::purse_at_a_sphere(100);
    let full = full_run(&text);
    let resumed = resumed_run(&text, &dir, 0.25, 0.26);
    assert!(full.contains("drawstring_tension"));
    assert!(full == resumed, "the resumed series differs");
    std::fs::remove_dir_all(&dir).ok();
}

/// A thread falling onto a free crossing one (self-contact, with dashpots and friction),
/// checkpointed while they touch: the resumed run's series and energy audit are the
/// uninterrupted run's, bit for bit (the contact's closest points start where the saved run's
/// were).
#[test]
fn a_resumed_self_contact_run_is_bit_identical() {
    let dir = temp("self_contact");
    let text = "Scene(name: \"strike\", thread: ThreadModel(section: properties(ea: 1e4, \
         ei: 10.0, rho_a: 0.1, radius: 0.005)), threads: [ThreadSpec(start: (-0.5, 0.0, 0.0), \
         end: (0.5, 0.0, 0.0), elements: 3), ThreadSpec(start: (0.1, -0.5, 0.0105), \
         end: (0.1, 0.5, 0.0105), elements: 3, velocity: (0.3, 0.0, -0.05))], \
         contact: ContactSpec(restitution: 0.5, friction: 0.3, self_contact: \
         Some(SelfContactSpec(penalty: 50.0))), gravity: none, solver: \
         dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-4, duration: 0.3, \
         output_every: 10)))";
    let (full, resumed) = resumed_with_audit(text, &dir, 0.05, 0.07, |first| {
        assert!(!first.self_contacts().is_empty(), "the threads touch");
    });
    assert!(full == resumed, "the resumed run differs");
    std::fs::remove_dir_all(&dir).ok();
}

/// Corner units held by their feedback (`thrust.hold`), checkpointed while they are off (the
/// net opened past the held area ratio): the resumed run's series and audit (the thrust's
/// work) are the uninterrupted run's, bit for bit.
#[test]
fn a_resumed_run_with_held_corner_units_is_bit_identical() {
    let dir = temp("held_units");
    let text = common::held_units(1e-5, 100);
    let (full, resumed) = resumed_with_audit(&text, &dir, 0.15, 0.16, |first| {
        assert!(!first.state().thrusters[0].1.on, "the units are held off");
    });
    assert!(full == resumed, "the resumed run differs");
    std::fs::remove_dir_all(&dir).ok();
}

/// A spinning cube striking another off their centre line, checkpointed in the impact: the
/// resumed run's series and audit (the rotation's energy and both momenta) are the
/// uninterrupted run's, bit for bit; the bodies' rotations, angular momenta and last torques
/// travel in the checkpoint.
#[test]
fn a_resumed_rigid_body_run_is_bit_identical() {
    let dir = temp("rigid");
    let cube = "shape: cuboid(half_extents: (0.1, 0.1, 0.1)), density: 1000.0";
    let text = format!(
        "Scene(name: \"cubes\", rigid: Some(RigidSpec(bodies: [BodySpec({cube}, position: \
         (-0.3, 0.05, 0.0), velocity: (1.0, 0.0, 0.0), angular_velocity: (0.0, 0.0, 3.0)), \
         BodySpec({cube}, position: (0.3, 0.0, 0.0))])), solver: \
         dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 0.5, \
         output_every: 100)))"
    );
    let (full, resumed) = resumed_with_audit(&text, &dir, 0.365, 0.367, |first| {
        let b = first.assembler().bodies.as_ref().unwrap();
        assert!(b.contacts > 0, "the cubes touch at the checkpoint");
    });
    assert!(full == resumed, "the resumed run differs");
    std::fs::remove_dir_all(&dir).ok();
}
