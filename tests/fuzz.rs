//! Fuzzing the scene loader, validator, builder and a few steps of every scene that passes
//! (proptest). Four generators: two over the corpus `scenes/*.ron`, `studies/*.ron` and the
//! [`shapes`] (scenes of the kinds that once failed, and of fields no shipped scene sets),
//!
//! * **extreme values**: one to four numeric literals of a corpus file replaced by extremes
//!   (0, −0, −1, 1e-300, 1e300, NaN, ±inf, 2⁶⁴, …): the structure stays valid, so these reach
//!   the validator, the builder and the run (a study: its loading and its cases);
//! * **garbage**: bytes deleted, tokens inserted, lines duplicated, the text truncated: these
//!   exercise the parser's error paths;
//!
//! and two over the other inputs a run reads: a **CSV cloud** and a **checkpoint** (sealed
//! again with its checksum after the damage, so that it reaches the checks behind it).
//!
//! Every input must end in a scene error (with a message), or in a run whose summary and time
//! series are finite, or in a clear run error; never a panic, a hang or a NaN. Scenes that
//! validate but are too large to step in a fuzz loop (more than [`MAX_DOFS`] estimated DOFs or
//! [`MAX_PARTICLES`] spheres) are validated only; runs are cut to 20 steps.
//!
//! The test suite runs a bounded version (`SNARE_FUZZ_CASES`, default 1,000 inputs of each
//! kind). The long run, `SNARE_FUZZ_SECONDS` of each generator (the numbers of the last one
//! are in `docs/reliability.md`):
//!
//! ```sh
//! SNARE_FUZZ_SECONDS=2400 cargo test --release --test fuzz -- --nocapture --test-threads 4
//! ```
//!
//! A failing input is written to `tests/fuzz-regressions.txt` (proptest's seed file, replayed
//! first on every later run; commit it with the fix).

mod common;

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, FileFailurePersistence, TestRunner};
use snare::simulation::Simulation;
use snare_engine::scene::{Cloud, Scene, Solver, parse_scene};
use std::time::{Duration, Instant};

/// Scenes estimated above this many DOFs are validated but not built.
const MAX_DOFS: usize = 30_000;
/// Scenes with more spheres than this are validated but not built.
const MAX_PARTICLES: usize = 5_000;

const EXTREMES: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e-300",
    "1e300",
    "NaN",
    "inf",
    "-inf",
    "1e13",
    "1e-6",
    "1e6",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
    "2.5",
    "0.5",
    "1",
    "3",
    "1000",
    "100000",
];

const TOKENS: &[&str] = &[
    "(", ")", ",", "[", "]", "Some(", "None", "\"", ":", "true", "x", "1", "1e400", "//", "/*",
    "r#\"", "\\", "-", ".", "e", "é", "\u{0}",
];

/// Scenes of the shapes that once made main panic, hang or report a wrong result, and of the
/// fields no shipped scene sets, beside the shipped corpus: a very stiff thread at rest under
/// generalized-α ρ∞ = 0 at a step 1e3 times its axial period, a paper thread at rest in 1,000
/// elements, a static solve with a zero load, a tiny compact fold, a duration shorter than
/// the step, a net with an accordion fold over a random cloud with every option set (budget,
/// lumped mass, full Newton, Kelvin–Voigt damping, no bending, the slack law, dashpots,
/// friction) under generalized-α and under the energy–momentum step, and a CSV cloud (the file [`CLOUD`], written by [`cloud_file`]).
fn shapes() -> Vec<(String, String)> {
    let rest = |section: &str, elements: usize, solver: &str| {
        format!(
            "Scene(name: \"rest\", thread: ThreadModel(section: {section}), threads: \
             [ThreadSpec(start: (0.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: {elements})], \
             supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)], solver: {solver})"
        )
    };
    let csv = cloud_file().display().to_string();
    let options = common::every_option_scene();
    [
        (
            "stiff_rest",
            rest(
                "properties(ea: 1e13, ei: 10.0, rho_a: 1.0)",
                4,
                "dynamic(DynamicSolver(integrator: generalized_alpha(rho_inf: 0.0), dt: 1e-3, \
                 duration: 0.01))",
            ),
        ),
        (
            "fine_rest",
            rest(
                "circular(young: 131e9, diameter: 0.001, density: 1440.0)",
                1000,
                "dynamic(DynamicSolver(integrator: newmark, dt: 1e-5, duration: 1e-3, \
                 output_every: 100))",
            ),
        ),
        (
            "short_duration",
            rest(
                "circular(young: 131e9, diameter: 0.001, density: 1440.0)",
                4,
                "dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-6, duration: 5e-7))",
            ),
        ),
        (
            "static_zero_load",
            std::fs::read_to_string("scenes/cantilever.ron")
                .unwrap()
                .replace("force: (0.0, 0.0, -10.0)", "force: (0.0, 0.0, 0.0)"),
        ),
        (
            "tiny_compact",
            std::fs::read_to_string("scenes/paper_deploy.ron")
                .unwrap()
                .replace("compact(scale: 0.1)", "compact(scale: 0.001)"),
        ),
        ("every_option", options.clone()),
        (
            "every_option_energy_momentum",
            options.replace("generalized_alpha(rho_inf: 0.5)", "energy_momentum"),
        ),
        (
            "csv_cloud",
            std::fs::read_to_string("scenes/throw.ron").unwrap().replace(
                "cloud: lattice(layers: 1, rows: 1, columns: 3, spacing: 0.35,\n                                        layer_spacing: 1.0, distance: 0.2)",
                &format!("cloud: csv(path: {csv:?})"),
            ),
        ),
    ]
    .into_iter()
    .map(|(name, text)| (format!("shapes/{name}"), text))
    .collect()
}

/// The CSV cloud of the `csv_cloud` shape: three spheres in a thread's way, the last two
/// overlapping by 1 cm (which runs, with a warning).
const CLOUD: &str = "id,x,y,z,vx,vy,vz,radius,mass\n\
                     1,-0.35,0.0,0.2,0.0,0.0,0.0,0.15,0.01\n\
                     2,0.0,0.0,0.2,0.0,0.0,-1.0,0.15,0.01\n\
                     5,0.29,0.0,0.2,0.0,0.0,0.0,0.15,0.01\n";

/// This process's copy of [`CLOUD`] (a fixed path, so an input that names it is replayable).
fn cloud_file() -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("snare-fuzz-cloud-{}.csv", std::process::id()));
    if !path.exists() {
        std::fs::write(&path, CLOUD).unwrap();
    }
    path
}

/// This test thread's folder for a study under test, `…/studies/`, beside a link `…/scenes` to
/// the shipped scenes (a study names its base scene as `../scenes/…`).
fn study_dir() -> std::path::PathBuf {
    let root = std::env::temp_dir().join(format!(
        "snare-fuzz-study-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    let dir = root.join("studies");
    if !dir.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let scenes = std::env::current_dir().unwrap().join("scenes");
        std::os::unix::fs::symlink(scenes, root.join("scenes")).unwrap();
    }
    dir
}

fn corpus() -> Vec<(String, String)> {
    let mut files = shapes();
    for dir in ["scenes", "studies"] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "ron") {
                let (name, text) = (
                    path.display().to_string(),
                    std::fs::read_to_string(&path).unwrap(),
                );
                // Each scene with contact also with the distributed thread contact, whose
                // numbers the extreme values then reach too (no shipped scene uses it).
                if dir == "scenes" && text.contains("ContactSpec(") {
                    let distributed = text.replace(
                        "ContactSpec(",
                        "ContactSpec(thread: distributed(penalty: 1e7, points: 8), ",
                    );
                    files.push((format!("{name} (distributed)"), distributed));
                }
                files.push((name, text));
            }
        }
    }
    files.sort();
    files
}

/// Byte ranges of the numeric literals of `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = vec![];
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit());
        let after_ident = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !after_ident {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit()
                    || matches!(b[i], b'.' | b'e' | b'E' | b'_')
                    || (matches!(b[i], b'-' | b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Estimated DOFs and spheres of a parsed scene (before building it).
fn size(scene: &Scene) -> (usize, usize) {
    let mut elements: usize = scene.threads.iter().map(|t| t.elements).sum();
    if let Some(net) = &scene.net {
        let cells = |side: f64| (side / net.mesh).round().clamp(0.0, 1e9) as usize;
        let (na, nb) = (cells(net.size.0), cells(net.size.1));
        elements = elements.saturating_add(
            net.elements_per_cell.saturating_mul(
                na.saturating_mul(nb + 1)
                    .saturating_add(nb.saturating_mul(na + 1)),
            ),
        );
    }
    let particles = match scene.debris.as_ref().map(|d| &d.cloud) {
        Some(Cloud::Lattice {
            layers,
            rows,
            columns,
            ..
        }) => layers.saturating_mul(*rows).saturating_mul(*columns),
        Some(Cloud::Random { count, .. }) => *count,
        Some(Cloud::Csv { .. }) => 0,
        None => 0,
    };
    (
        elements
            .saturating_mul(6)
            .saturating_add(particles.saturating_mul(3)),
        particles,
    )
}

/// What one input did.
#[derive(Default, Debug)]
struct Tally {
    inputs: usize,
    syntax_errors: usize,
    invalid: usize,
    too_large: usize,
    refused_at_build: usize,
    ran: usize,
    run_failed: usize,
    slowest: Duration,
}

fn finite_json(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
        serde_json::Value::Array(a) => a.iter().all(finite_json),
        serde_json::Value::Object(o) => o.values().all(finite_json),
        _ => true,
    }
}

/// `f`'s result, or a panic in it as an error with the panic's message.
fn caught<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(format!("panic: {what}"))
    })
}

/// Load, validate, build and step `text`; Err on a contract violation.
fn exercise(text: &str, name: &str, tally: &mut Tally) -> Result<(), String> {
    let start = Instant::now();
    tally.inputs += 1;
    let result = caught(|| {
        if name.contains("studies") {
            // A study is loaded as `snare sweep` loads it (its base scene beside it, its axes
            // checked: named once each, at most `MAX_CASES` cases) and its cases are made.
            let path = study_dir().join("study.ron");
            std::fs::write(&path, text).unwrap();
            let made = snare::sweep::load(&path)
                .and_then(|(study, base)| snare::sweep::cases(&study, &base));
            match made {
                Ok(_) => tally.ran += 1,
                Err(e) if format!("{e:#}").trim().is_empty() => {
                    return Err("empty error".into());
                }
                Err(_) => tally.syntax_errors += 1,
            }
            return Ok(());
        }
        let mut scene = match parse_scene(text, name) {
            Ok(s) => s,
            Err(e) => {
                let msg = e.to_string();
                if msg.trim().is_empty() {
                    return Err("a scene error with no message".into());
                }
                if msg.contains("invalid scene") {
                    tally.invalid += 1;
                } else {
                    tally.syntax_errors += 1;
                }
                return Ok(());
            }
        };
        let (dofs, particles) = size(&scene);
        if dofs > MAX_DOFS || particles > MAX_PARTICLES {
            tally.too_large += 1;
            return Ok(());
        }
        if let Solver::Dynamic(d) = &mut scene.solver {
            d.duration = d.duration.min(20.0 * d.dt);
            d.output_every = d.output_every.min(5);
        }
        let mut sim = match Simulation::from_scene(scene) {
            Ok(sim) => sim,
            Err(e) => {
                if format!("{e:#}").trim().is_empty() {
                    return Err("a build error with no message".into());
                }
                tally.refused_at_build += 1;
                return Ok(());
            }
        };
        match sim.run() {
            Ok(summary) => {
                tally.ran += 1;
                let json: serde_json::Value = serde_json::from_str(&summary.to_json()).unwrap();
                if !finite_json(&json) {
                    return Err(format!("non-finite summary: {}", summary.to_json()));
                }
                if sim.series().rows.iter().flatten().any(|v| !v.is_finite()) {
                    return Err("non-finite time series".into());
                }
            }
            Err(e) => {
                tally.run_failed += 1;
                if format!("{e:#}").trim().is_empty() {
                    return Err("a run error with no message".into());
                }
            }
        }
        Ok(())
    });
    tally.slowest = tally.slowest.max(start.elapsed());
    result
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/fuzz-regressions.txt",
        ))),
        ..Config::default()
    })
}

fn cases() -> u32 {
    std::env::var("SNARE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000)
}

/// Run `body` on inputs drawn from `strategy`: `cases()` of them with proptest's shrinking,
/// or, with `SNARE_FUZZ_SECONDS`, as many as that many seconds allow (no shrinking: a failure
/// prints its input as it is).
fn drive<S: Strategy>(strategy: S, body: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let seconds: Option<u64> = std::env::var("SNARE_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok());
    let Some(seconds) = seconds else {
        runner(cases()).run(&strategy, body).unwrap();
        return;
    };
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let mut runner = runner(1);
    while Instant::now() < deadline {
        let input = strategy.new_tree(&mut runner).unwrap().current();
        if let Err(e) = body(input) {
            panic!("{e}");
        }
    }
}

/// One extreme-value edit: which numeric literal (an index into them) and which extreme.
type ExtremeEdit = (prop::sample::Index, usize);

/// One to four numeric literals replaced by extremes.
fn extreme_edits() -> impl Strategy<Value = Vec<ExtremeEdit>> {
    prop::collection::vec((any::<prop::sample::Index>(), 0..EXTREMES.len()), 1..5)
}

/// `text` with the numeric literals `edits` picks replaced by their extremes (`None` if it has
/// no numbers).
fn with_extremes(text: &str, edits: &[ExtremeEdit]) -> Option<String> {
    let spans = numbers(text);
    if spans.is_empty() {
        return None;
    }
    let mut text = text.to_string();
    // Replace from the back so the earlier spans stay valid.
    let mut chosen: Vec<(usize, usize)> = edits
        .iter()
        .map(|(i, e)| (i.index(spans.len()), *e))
        .collect();
    chosen.sort_unstable();
    chosen.dedup_by_key(|(i, _)| *i);
    for &(i, e) in chosen.iter().rev() {
        let (s, t) = spans[i];
        text.replace_range(s..t, EXTREMES[e]);
    }
    Some(text)
}

/// One garbage edit: its kind (delete, insert a token, duplicate a line, truncate), where, and
/// how much.
type GarbageEdit = (u8, prop::sample::Index, usize);

/// One to five garbage edits.
fn garbage_edits() -> impl Strategy<Value = Vec<GarbageEdit>> {
    let edit = prop_oneof![
        (any::<prop::sample::Index>(), 1..40usize).prop_map(|(i, n)| (0u8, i, n)),
        (any::<prop::sample::Index>(), 0..TOKENS.len()).prop_map(|(i, n)| (1u8, i, n)),
        (any::<prop::sample::Index>(), 0..1usize).prop_map(|(i, n)| (2u8, i, n)),
        (any::<prop::sample::Index>(), 0..1usize).prop_map(|(i, n)| (3u8, i, n)),
    ];
    prop::collection::vec(edit, 1..6)
}

/// `text` with the garbage `edits` applied (as bytes, read back lossily).
fn with_garbage(text: &str, edits: &[GarbageEdit]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for &(kind, at, n) in edits {
        if bytes.is_empty() {
            break;
        }
        let i = at.index(bytes.len());
        match kind {
            0 => {
                let end = (i + n).min(bytes.len());
                bytes.drain(i..end);
            }
            1 => {
                bytes.splice(i..i, TOKENS[n].bytes());
            }
            2 => {
                let line_end = bytes[i..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(bytes.len(), |p| i + p);
                let line: Vec<u8> = bytes[i..line_end].to_vec();
                bytes.splice(line_end..line_end, line);
            }
            _ => bytes.truncate(i),
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn extreme_values_never_panic_or_produce_nan() {
    let corpus = corpus();
    let tally = std::cell::RefCell::new(Tally::default());
    drive((0..corpus.len(), extreme_edits()), |(file, edits)| {
        let (name, text) = &corpus[file];
        let Some(text) = with_extremes(text, &edits) else {
            return Ok(());
        };
        exercise(&text, name, &mut tally.borrow_mut())
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))
    });
    let tally = tally.into_inner();
    println!("extreme values: {tally:?}");
    assert!(tally.ran > 0 && tally.invalid > 0, "{tally:?}");
}

#[test]
fn garbage_never_panics() {
    let corpus = corpus();
    let tally = std::cell::RefCell::new(Tally::default());
    drive((0..corpus.len(), garbage_edits()), |(file, edits)| {
        let (name, text) = &corpus[file];
        let text = with_garbage(text, &edits);
        exercise(&text, name, &mut tally.borrow_mut())
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))
    });
    let tally = tally.into_inner();
    println!("garbage: {tally:?}");
    assert!(tally.syntax_errors > 0, "{tally:?}");
}

/// The CSV cloud [`CLOUD`] damaged by extreme values or garbage, read by the `csv_cloud`
/// shape's scene: a scene error naming the file, or a finite run.
#[test]
fn damaged_csv_clouds_never_panic_or_produce_nan() {
    let (_, scene) = shapes()
        .into_iter()
        .find(|(n, _)| n.ends_with("csv_cloud"))
        .unwrap();
    let path = std::env::temp_dir().join(format!("snare-fuzz-damaged-{}.csv", std::process::id()));
    let scene = scene.replace(
        &cloud_file().display().to_string(),
        &path.display().to_string(),
    );
    let tally = std::cell::RefCell::new(Tally::default());
    let strategy = (any::<bool>(), extreme_edits(), garbage_edits());
    drive(strategy, |(extreme, extremes, garbage)| {
        let csv = if extreme {
            with_extremes(CLOUD, &extremes).unwrap()
        } else {
            with_garbage(CLOUD, &garbage)
        };
        std::fs::write(&path, &csv).unwrap();
        exercise(&scene, "csv_cloud", &mut tally.borrow_mut())
            .map_err(|e| TestCaseError::fail(format!("{e}\n{csv}")))
    });
    let tally = tally.into_inner();
    println!("CSV clouds: {tally:?}");
    assert!(tally.ran > 0 && tally.invalid > 0, "{tally:?}");
}

/// A checkpoint of `scenes/throw.ron` mid-impact damaged by extreme values or garbage and
/// sealed again with its checksum (so the edit reaches the checks behind it): refused with a
/// message, or resumed into a run whose next 20 steps stay finite.
#[test]
fn damaged_checkpoints_never_panic() {
    let dir = std::env::temp_dir().join(format!("snare-fuzz-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.json");
    let mut sim = Simulation::from_ron_str(
        &std::fs::read_to_string("scenes/throw.ron").unwrap(),
        "throw",
    )
    .unwrap();
    sim.set_checkpoints(Some(snare::checkpoint::CheckpointPlan {
        every_s: 0.01,
        path: path.clone(),
        outputs: None,
    }));
    sim.run_until(0.015, &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    // The file is `{"checksum":N,` and the rest of the body `{…}` whose CRC-32 N is.
    let comma = text.find(',').unwrap();
    let body = format!("{{{}", &text[comma + 1..]);
    let tally = std::cell::RefCell::new(Tally::default());
    let strategy = (any::<bool>(), extreme_edits(), garbage_edits());
    drive(strategy, |(extreme, extremes, garbage)| {
        let damaged = if extreme {
            with_extremes(&body, &extremes).unwrap()
        } else {
            with_garbage(&body, &garbage)
        };
        let sealed = format!(
            "{{\"checksum\":{},{}",
            crc32fast::hash(damaged.as_bytes()),
            damaged.get(1..).unwrap_or("")
        );
        std::fs::write(&path, &sealed).unwrap();
        let mut tally = tally.borrow_mut();
        tally.inputs += 1;
        let outcome = caught(|| {
            let mut sim = match Simulation::resume(&path) {
                Ok(sim) => sim,
                Err(e) => {
                    return if format!("{e:#}").trim().is_empty() {
                        Err("a resume error with no message".to_string())
                    } else {
                        Ok(false)
                    };
                }
            };
            let dt = match &sim.scene().solver {
                Solver::Dynamic(d) => d.dt,
                Solver::Static(_) => 0.0,
            };
            match sim.run_until(sim.state().time + 20.0 * dt, &mut |_| {}) {
                Ok(_) if sim.series().rows.iter().flatten().any(|v| !v.is_finite()) => {
                    Err("non-finite time series".to_string())
                }
                Ok(_) => Ok(true),
                Err(e) if format!("{e:#}").trim().is_empty() => {
                    Err("a run error with no message".to_string())
                }
                Err(_) => Ok(true),
            }
        });
        match outcome {
            Ok(true) => tally.ran += 1,
            Ok(false) => tally.invalid += 1,
            Err(e) => return Err(TestCaseError::fail(format!("{e}\n{sealed}"))),
        }
        Ok(())
    });
    let tally = tally.into_inner();
    println!("checkpoints: {tally:?}");
    assert!(tally.ran > 0 && tally.invalid > 0, "{tally:?}");
}

/// The shapes reach what they are for: each builds and runs 20 steps, but the duration shorter
/// than its step, which is refused naming `solver.duration`.
#[test]
fn the_shapes_are_scenes_that_run() {
    let shapes = shapes();
    let csv = &shapes
        .iter()
        .find(|(n, _)| n.ends_with("csv_cloud"))
        .unwrap()
        .1;
    assert!(csv.contains("cloud: csv(path: "), "{csv}");
    for (name, text) in shapes {
        let built = Simulation::from_ron_str(&text, &name);
        if name.ends_with("short_duration") {
            let e = format!("{:#}", built.err().expect("refused"));
            assert!(e.contains("solver.duration"), "{e}");
            continue;
        }
        let mut sim = built.unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let t = match &sim.scene().solver {
            Solver::Dynamic(d) => 20.0 * d.dt,
            Solver::Static(_) => 0.0,
        };
        sim.run_until(t, &mut |_| {})
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
    }
}
