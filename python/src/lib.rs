//! `snare._snare`, the extension module under the `snare` Python package (`python/snare/`): a
//! [`snare::Simulation`] for Python, its outputs as flat lists and JSON text that the package
//! turns into numpy arrays and dicts. Errors are the package's exceptions: `SceneError` (with
//! every invalid field's path and message, or a syntax error's line and column), `RunError`
//! (a run that stopped, with the summary of the part that ran) and `UsageError`; a file that
//! cannot be read or written is an `OSError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use snare::Simulation;
use snare::engine::scene::set::{self, Set};
use snare::engine::scene::{
    Scene, SceneError as Invalid, ValidatedScene, load_with, parse_json, parse_ron,
};
use std::path::Path;

create_exception!(_snare, SceneError, PyValueError);
create_exception!(_snare, RunError, PyRuntimeError);
create_exception!(_snare, UsageError, PyRuntimeError);

/// A scene's problems as `SceneError(message, fields, line, column)`: `fields` the
/// `(path, message)` of every invalid field (empty for a syntax error), `line` and `column` a
/// syntax error's (else `None`).
fn scene_error(message: String, problem: Option<Invalid>) -> PyErr {
    let (fields, at) = match problem {
        Some(Invalid::Invalid { errors, .. }) => (
            errors.into_iter().map(|e| (e.path, e.message)).collect(),
            None,
        ),
        Some(Invalid::Syntax { line, column, .. }) => (vec![], Some((line, column))),
        _ => (vec![], None),
    };
    let (line, column) = at.unzip();
    SceneError::new_err((message, fields, line, column))
}

/// `path=value` pairs as the engine's field settings.
fn settings(pairs: Vec<(String, String)>) -> Vec<Set> {
    pairs
        .into_iter()
        .map(|(path, value)| Set { path, value })
        .collect()
}

/// The scene in `text` (RON, or JSON if `json`) with `sets` applied, unvalidated.
fn read(text: &str, name: &str, json: bool, sets: &[Set]) -> Result<Scene, PyErr> {
    let scene = if json {
        parse_json(text, name)
    } else {
        parse_ron(text, name)
    };
    let mut scene = scene.map_err(|e| scene_error(e.to_string(), Some(e)))?;
    for s in sets {
        scene = set::apply(&scene, s).map_err(|m| scene_error(format!("{name}: {m}"), None))?;
    }
    Ok(scene)
}

/// `e` as the package's exception; `scene` reads the scene again for a scene error's fields.
fn to_py(e: snare::Error, scene: impl FnOnce() -> Option<Invalid>) -> PyErr {
    match e {
        snare::Error::Scene(m) => scene_error(m, scene()),
        snare::Error::Run(f) => RunError::new_err((f.message.clone(), f.summary.to_json())),
        snare::Error::Io(m) => PyOSError::new_err(m),
        other => UsageError::new_err(other.to_string()),
    }
}

/// A simulation: a scene built and ready to run, run on in pieces, and its state read.
#[pyclass(unsendable, module = "snare._snare")]
struct Sim {
    sim: Simulation,
}

/// Flat `[x0, y0, z0, x1, …]` of 3-vectors.
fn flat(points: impl Iterator<Item = snare::engine::Vec3>) -> Vec<f64> {
    points.flat_map(|p| p.to_array()).collect()
}

#[pymethods]
impl Sim {
    /// The scene in the file `path` (RON, or JSON if it ends in `.json`), with the fields
    /// `sets` (`(path, value)`, as `snare run --set` takes them) set first.
    #[staticmethod]
    fn from_file(path: &str, sets: Vec<(String, String)>) -> PyResult<Self> {
        let sets = settings(sets);
        Simulation::from_file_with(path, &sets)
            .map(|sim| Sim { sim })
            .map_err(|e| to_py(e, || load_with(Path::new(path), &sets).err()))
    }

    /// The scene in `text` (RON, or JSON if `json`), named `name` in messages, with the fields
    /// `sets` set first.
    #[staticmethod]
    fn from_text(
        text: &str,
        name: &str,
        json: bool,
        sets: Vec<(String, String)>,
    ) -> PyResult<Self> {
        let scene = read(text, name, json, &settings(sets))?;
        let problem = || {
            ValidatedScene::new(scene.clone())
                .err()
                .map(|errors| Invalid::Invalid {
                    file: name.into(),
                    errors,
                })
        };
        Simulation::from_scene(scene.clone())
            .map(|sim| Sim { sim })
            .map_err(|e| to_py(e, problem))
    }

    /// Run to the end; the summary as JSON text.
    fn run(&mut self) -> PyResult<String> {
        self.sim
            .run()
            .map(|s| s.to_json())
            .map_err(|e| to_py(e, || None))
    }

    /// Run until simulated time `t` (s) and pause; the summary as JSON text.
    fn run_until(&mut self, t: f64) -> PyResult<String> {
        self.sim
            .run_until(t, &mut |_| {})
            .map(|s| s.to_json())
            .map_err(|e| to_py(e, || None))
    }

    /// Run `steps` more steps and pause; the summary as JSON text.
    fn advance(&mut self, steps: usize) -> PyResult<String> {
        self.sim
            .advance(steps, &mut |_| {})
            .map(|s| s.to_json())
            .map_err(|e| to_py(e, || None))
    }

    /// Simulated time now (s).
    fn time(&self) -> f64 {
        self.sim.state().time
    }

    /// The time series so far: its column names and its rows, flat.
    fn series(&self) -> (Vec<String>, Vec<f64>) {
        let s = self.sim.series();
        (s.header.clone(), s.rows.iter().flatten().copied().collect())
    }

    /// Each thread's node positions now (flat) and its elements' tension at their middles (N).
    fn threads(&self) -> Vec<(Vec<f64>, Vec<f64>)> {
        let st = self.sim.state();
        (0..st.thread_nodes.len())
            .map(|t| {
                let nodes = (0..st.thread_nodes[t].len())
                    .filter_map(|n| self.sim.node(t, n).map(|(x, _)| x));
                (flat(nodes), self.sim.thread_tension(t, 0.5))
            })
            .collect()
    }

    /// The spheres now: ids, radii, centres (flat) and velocities (flat).
    fn spheres(&self) -> (Vec<u64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let s: Vec<_> = self.sim.spheres().collect();
        (
            s.iter().map(|s| s.id).collect(),
            s.iter().map(|s| s.radius).collect(),
            flat(s.iter().map(|s| s.position)),
            flat(s.iter().map(|s| s.velocity)),
        )
    }

    /// The bullets now: positions (flat) and velocities (flat).
    fn bullets(&self) -> (Vec<f64>, Vec<f64>) {
        let b: Vec<_> = self.sim.bullets().collect();
        (flat(b.iter().map(|b| b.0)), flat(b.iter().map(|b| b.1)))
    }

    /// The rigid bodies now: centres, velocities, shape origins, angular velocities and
    /// angular momenta (each flat, 3 a body) and orientations (flat, `[x, y, z, w]` a body).
    #[allow(clippy::type_complexity)]
    fn bodies(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let b: Vec<_> = self.sim.bodies().collect();
        (
            flat(b.iter().map(|b| b.center)),
            flat(b.iter().map(|b| b.velocity)),
            flat(b.iter().map(|b| b.origin)),
            flat(b.iter().map(|b| b.angular_velocity)),
            flat(b.iter().map(|b| b.angular_momentum)),
            b.iter().flat_map(|b| b.orientation.to_array()).collect(),
        )
    }

    /// The tether now: chaser position and velocity, knot position (each flat), tension,
    /// length and paid-out length; `None` without one.
    #[allow(clippy::type_complexity)]
    fn tether(&self) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>, f64, f64, f64)> {
        self.sim.tether().map(|t| {
            (
                t.chaser.to_array().to_vec(),
                t.chaser_velocity.to_array().to_vec(),
                t.knot.to_array().to_vec(),
                t.tension,
                t.length,
                t.paid_out,
            )
        })
    }

    /// Which spheres the net holds now (empty without a net and debris).
    fn captured(&mut self) -> Vec<bool> {
        self.sim.captured_now().unwrap_or_default()
    }
}

/// The extension module.
#[pymodule]
fn _snare(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Sim>()?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add("UsageError", m.py().get_type::<UsageError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
