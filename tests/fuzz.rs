//! Fuzzing the scene loader, validator, builder and a few steps of every scene that passes
//! (proptest). Two generators over the corpus `scenes/*.ron` and `studies/*.ron`:
//!
//! * **extreme values**: one to four numeric literals of a corpus file replaced by extremes
//!   (0, −0, −1, 1e-300, 1e300, NaN, ±inf, 2⁶⁴, …): the structure stays valid, so these reach
//!   the validator, the builder and the run;
//! * **garbage**: bytes deleted, tokens inserted, lines duplicated, the text truncated: these
//!   exercise the parser's error paths.
//!
//! Every input must end in a scene error (with a message), or in a run whose summary and time
//! series are finite, or in a clear run error; never a panic, a hang or a NaN. Scenes that
//! validate but are too large to step in a fuzz loop (more than [`MAX_DOFS`] estimated DOFs or
//! [`MAX_PARTICLES`] spheres) are validated only; runs are cut to 20 steps.
//!
//! The test suite runs a bounded version (`SNARE_FUZZ_CASES`, default 1,000 inputs of each
//! kind). The long run, 10 minutes of each kind (the numbers of the last one are in
//! `docs/reliability.md`):
//!
//! ```sh
//! SNARE_FUZZ_SECONDS=600 cargo test --release --test fuzz -- --nocapture --test-threads 1
//! ```
//!
//! A failing input is written to `tests/fuzz-regressions.txt` (proptest's seed file, replayed
//! first on every later run; commit it with the fix).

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

fn corpus() -> Vec<(String, String)> {
    let mut files = vec![];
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

/// Load, validate, build and step `text`; Err on a contract violation.
fn exercise(text: &str, name: &str, tally: &mut Tally) -> Result<(), String> {
    let start = Instant::now();
    tally.inputs += 1;
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if name.contains("studies") {
            // Studies parse through the same RON front end.
            match snare_engine::scene::parse_ron::<snare::sweep::Study>(text, name) {
                Ok(_) => tally.ran += 1,
                Err(e) if e.to_string().is_empty() => return Err("empty error".into()),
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
    }))
    .unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(format!("panic: {what}"))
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

#[test]
fn extreme_values_never_panic_or_produce_nan() {
    let corpus = corpus();
    let tally = std::cell::RefCell::new(Tally::default());
    let strategy = (
        0..corpus.len(),
        prop::collection::vec((any::<prop::sample::Index>(), 0..EXTREMES.len()), 1..5),
    );
    drive(strategy, |(file, edits)| {
        let (name, text) = &corpus[file];
        let spans = numbers(text);
        if spans.is_empty() {
            return Ok(());
        }
        let mut text = text.clone();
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
    let edit = prop_oneof![
        (any::<prop::sample::Index>(), 1..40usize).prop_map(|(i, n)| (0u8, i, n)),
        (any::<prop::sample::Index>(), 0..TOKENS.len()).prop_map(|(i, n)| (1u8, i, n)),
        (any::<prop::sample::Index>(), 0..1usize).prop_map(|(i, n)| (2u8, i, n)),
        (any::<prop::sample::Index>(), 0..1usize).prop_map(|(i, n)| (3u8, i, n)),
    ];
    let strategy = (0..corpus.len(), prop::collection::vec(edit, 1..6));
    drive(strategy, |(file, edits)| {
        let (name, text) = &corpus[file];
        let mut bytes = text.clone().into_bytes();
        for (kind, at, n) in edits {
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
        let text = String::from_utf8_lossy(&bytes).into_owned();
        exercise(&text, name, &mut tally.borrow_mut())
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))
    });
    let tally = tally.into_inner();
    println!("garbage: {tally:?}");
    assert!(tally.syntax_errors > 0, "{tally:?}");
}
