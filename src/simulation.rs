//! A simulation: scene → world → packed state → systems, with the run loop and its observers.

use crate::output::{TimeSeries, write_atomic};
use crate::snapshot::SnapshotSchedule;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use snare_engine::Vec3;
use snare_engine::build::build_world;
use snare_engine::net::{cells, net_layout};
use snare_engine::scene::{DynamicSolver, MassMatrix, Scene, Solver, load_scene_file, parse_scene};
use snare_engine::state::{SlotKind, State};
use snare_systems::assembly::{Assembler, Energies};
use snare_systems::capture::{CaptureMetrics, CaptureObserver};
use snare_systems::contact::{ContactSystem, TunnelWatch};
use snare_systems::critical::{CriticalStep, CriticalStepEstimator};
use snare_systems::deployment::{DeploymentMetrics, DeploymentObserver};
use snare_systems::guard::{BlowUp, EnergyGuard, hotspot};
use snare_systems::schedule::{Schedule, Stage};
use snare_systems::statics::solve_static;
use snare_systems::stepper::Stepper;
use std::path::Path;
use std::time::Instant;

/// A built simulation, ready to run.
pub struct Simulation {
    /// The validated scene.
    pub scene: Scene,
    /// The hecs world the state was packed from.
    pub world: snare_engine::hecs::World,
    /// The packed state (read it; the systems write it).
    pub state: State,
    /// The global assembler (pattern, gravity, schedule, stage timers).
    pub assembler: Assembler,
    /// Time series recorded by the last run.
    pub series: TimeSeries,
    /// The explicit critical step estimated at the initial state (dynamic scenes).
    pub critical: Option<CriticalStep>,
    estimator: Option<CriticalStepEstimator>,
    /// The net's deployment observer (scenes with a net).
    pub deployment: Option<DeploymentObserver>,
    /// Snapshots to take during a dynamic run (set before [`Simulation::run`]).
    pub snapshots: Option<SnapshotSchedule>,
    /// The captured-count observer (scenes with a net and debris).
    pub capture: Option<CaptureObserver>,
}

/// Displacement of a loaded node, reported by static solves.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct NodeDisplacement {
    /// Thread index.
    pub thread: usize,
    /// Node index along the thread.
    pub node: usize,
    /// Displacement from the initial position (m).
    pub displacement: [f64; 3],
}

/// What a run reports in `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunSummary {
    /// Scene name.
    pub scene: String,
    /// `static_newton` or the integrator's name.
    pub integrator: String,
    /// Why the run stopped early, if it did (`null` for a complete run).
    pub failure: Option<String>,
    /// What the run noticed but survived (tunnelling risk, …).
    pub warnings: Vec<String>,
    /// Time steps (dynamic) or Newton iterations (static).
    pub steps: usize,
    /// Simulated time (s); 0 for a static solve.
    pub sim_time_s: f64,
    /// Wall time of the run (s).
    pub wall_time_s: f64,
    /// The stages that were scheduled, in order.
    pub systems: Vec<String>,
    /// Wall time per stage (s).
    pub stage_time_s: Vec<(String, f64)>,
    /// Number of DOFs and elements.
    pub dofs: usize,
    /// Number of cable elements.
    pub elements: usize,
    /// Explicit critical step at the initial state (s), dynamic runs.
    pub critical_step_s: Option<f64>,
    /// Smallest critical step seen during an explicit run (s), refreshed 20 times a run.
    pub critical_step_min_s: Option<f64>,
    /// Highest eigenfrequency at the initial state (rad/s), dynamic runs.
    pub omega_max_rad_s: Option<f64>,
    /// Newton iterations in all (implicit runs).
    pub newton_iterations: Option<usize>,
    /// Rejected (and retried) implicit steps.
    pub rejected_steps: Option<usize>,
    /// Axial strain energy of the initial configuration (J): ≈ 0 for a stress-free fold.
    pub initial_axial_energy_j: f64,
    /// Bending energy of the initial configuration (J): the curvature a fold puts in.
    pub initial_bending_energy_j: f64,
    /// Deployment metrics (scenes with a net; PHYSICS.md §5).
    pub deployment: Option<DeploymentMetrics>,
    /// Capture metrics (scenes with a net and debris; PHYSICS.md §5).
    pub capture: Option<CaptureMetrics>,
    /// Final axial strain energy (J).
    pub axial_energy_j: f64,
    /// Final bending strain energy (J).
    pub bending_energy_j: f64,
    /// Final kinetic energy (J).
    pub kinetic_energy_j: f64,
    /// Largest thread tension at the end (N).
    pub max_tension_n: f64,
    /// Displacements of the loaded nodes (static solves).
    pub loaded_nodes: Vec<NodeDisplacement>,
}

impl RunSummary {
    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("summary serializes")
    }
}

/// A run that stopped before its end (blow-up, Newton failure): why, and the summary of the
/// part that ran, so the caller can still write the outputs (they stay valid up to the failure).
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct RunFailed {
    /// What happened, when and where, and what to change.
    pub message: String,
    /// The summary up to the failure (its `failure` field holds `message`).
    pub summary: Box<RunSummary>,
}

/// What the dynamic loop hands back to [`Simulation::run`].
struct DynamicReport {
    steps: usize,
    kinetic: f64,
    energies: Energies,
    critical_min: Option<f64>,
    newton: Option<(usize, usize)>,
    failure: Option<String>,
    warnings: Vec<String>,
}

impl Simulation {
    /// Build from a validated scene. For a dynamic scene the explicit critical step is estimated
    /// here; an explicit integrator asked to step above it is refused (unless
    /// `solver.force_step`), with the estimate in the message.
    pub fn from_scene(scene: Scene) -> Result<Self> {
        let errors = snare_engine::scene::validate(&scene);
        if !errors.is_empty() {
            let list: Vec<String> = errors.iter().map(|e| format!("  - {e}")).collect();
            bail!("invalid scene:\n{}", list.join("\n"));
        }
        let world = build_world(&scene);
        let state = State::pack(&world);
        let mut assembler = Assembler::new(&state, scene.gravity, Schedule::for_scene(&scene));
        assembler.lumped_mass =
            matches!(&scene.solver, Solver::Dynamic(d) if d.mass == MassMatrix::Lumped);
        if scene.debris.is_some() {
            assembler.contact = Some(ContactSystem::new(
                &state,
                scene.contact.penalty,
                scene.contact.margin,
            ));
        }
        let (mut estimator, mut critical) = (None, None);
        if let Solver::Dynamic(d) = &scene.solver {
            let mut est = CriticalStepEstimator::new(&state, &assembler)?;
            let mut c = est.estimate(&state, &mut assembler);
            // Slack or folded threads are soft now and taut later: also estimate at the design
            // configuration, gradients stretched by 1e-6 so the slack law is on its taut branch.
            if state.q_reference != state.q {
                let mut taut = state.clone();
                taut.q.copy_from_slice(&taut.q_reference);
                for (s, kind) in taut.slot_kind.iter().enumerate() {
                    if *kind == SlotKind::Gradient {
                        taut.q[3 * s..3 * s + 3]
                            .iter_mut()
                            .for_each(|g| *g *= 1.0 + 1e-6);
                    }
                }
                let at_design = est.estimate(&taut, &mut assembler);
                if at_design.dt < c.dt {
                    c = at_design;
                }
            }
            if d.integrator.is_explicit() && d.dt > c.dt && !d.force_step {
                bail!(
                    "solver.dt = {:e} s is above the explicit stability limit of this scene: the \
                     critical step is about {:.3e} s (highest eigenfrequency {:.4e} rad/s, damping \
                     ratio {:.2e}). Use solver.dt <= {:.2e} s (0.9x the estimate), or an implicit \
                     integrator (newmark, generalized_alpha), or set solver.force_step: true to run \
                     anyway (the run is then stopped with a diagnosis when it blows up)",
                    d.dt,
                    c.dt,
                    c.omega_max,
                    c.damping_ratio,
                    0.9 * c.dt
                );
            }
            estimator = Some(est);
            critical = Some(c);
        }
        let deployment = scene.net.as_ref().map(|net| {
            let layout = net_layout(net, scene.threads.len());
            let corners = layout.corners.map(|r| state.thread_nodes[r.thread][r.node]);
            let mass = assembler.mass(&state);
            DeploymentObserver::new(
                &state,
                &assembler.pattern,
                &mass,
                corners,
                layout.axes,
                net.size.0 * net.size.1,
            )
        });
        let capture = match (&scene.net, &scene.debris) {
            (Some(net), Some(_)) => {
                let first = scene.threads.len();
                let (na, nb) = (cells(net.size.0, net.mesh), cells(net.size.1, net.mesh));
                let per = net.elements_per_cell;
                let grid = (0..=nb)
                    .map(|j| {
                        (0..=na)
                            .map(|i| state.thread_nodes[first + j][i * per])
                            .collect()
                    })
                    .collect();
                let corners = net_layout(net, first)
                    .corners
                    .map(|r| state.thread_nodes[r.thread][r.node]);
                Some(CaptureObserver::new(grid, corners))
            }
            _ => None,
        };
        Ok(Simulation {
            capture,
            scene,
            world,
            state,
            assembler,
            series: TimeSeries::default(),
            critical,
            estimator,
            deployment,
            snapshots: None,
        })
    }

    /// Parse, validate and build from RON text; `name` labels errors.
    pub fn from_ron_str(text: &str, name: &str) -> Result<Self> {
        Self::from_scene(parse_scene(text, name)?).with_context(|| format!("scene {name}"))
    }

    /// Load, validate and build from a RON file.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_scene(load_scene_file(path)?)
            .with_context(|| format!("scene {}", path.display()))
    }

    /// Run the scene's solver to the end. A dynamic run that blows up (non-finite state, energy
    /// growth, Newton failure at the smallest step) returns [`RunFailed`], which carries the
    /// summary of the part that ran; [`Simulation::series`] holds its (finite) rows.
    pub fn run(&mut self) -> Result<RunSummary> {
        self.run_with(&mut |_, _| {})
    }

    /// [`Simulation::run`] with an observer of one's own: called with the packed state (read
    /// only) and the time-series row just recorded (columns as in [`Simulation::series`]'s
    /// header), at every output sample of a dynamic run.
    pub fn run_with(&mut self, observer: &mut dyn FnMut(&State, &[f64])) -> Result<RunSummary> {
        let start = Instant::now();
        let q0 = self.state.q.clone();
        let mut scratch = vec![0.0; self.state.n_dofs()];
        let initial = self
            .assembler
            .residual(&self.state, 1.0, &mut scratch, None);
        let report = match self.scene.solver.clone() {
            Solver::Static(params) => {
                let rep = solve_static(&mut self.state, &mut self.assembler, &params)?;
                DynamicReport {
                    steps: rep.iterations,
                    kinetic: 0.0,
                    energies: rep.energies,
                    critical_min: None,
                    newton: None,
                    failure: None,
                    warnings: vec![],
                }
            }
            Solver::Dynamic(d) => self.run_dynamic(&d, observer)?,
        };
        let integrator = match &self.scene.solver {
            Solver::Static(_) => "static_newton",
            Solver::Dynamic(d) => d.integrator.name(),
        };
        let loaded_nodes = self
            .scene
            .loads
            .iter()
            .map(|l| {
                let s = self.state.thread_nodes[l.at.thread][l.at.node];
                let d = State::slot(&self.state.q, s) - State::slot(&q0, s);
                NodeDisplacement {
                    thread: l.at.thread,
                    node: l.at.node,
                    displacement: d.to_array(),
                }
            })
            .collect();
        let asm = &self.assembler;
        let energies = report.energies;
        let summary = RunSummary {
            scene: self.scene.name.clone(),
            integrator: integrator.to_string(),
            failure: report.failure.clone(),
            warnings: report.warnings.clone(),
            steps: report.steps,
            sim_time_s: self.state.time,
            wall_time_s: start.elapsed().as_secs_f64(),
            systems: asm
                .schedule
                .stages()
                .iter()
                .map(|s| s.name().to_string())
                .collect(),
            stage_time_s: asm
                .timers
                .seconds()
                .into_iter()
                .filter(|(s, _)| asm.schedule.has(*s))
                .map(|(s, t)| (s.name().to_string(), t))
                .collect(),
            dofs: self.state.n_dofs(),
            elements: self.state.elements.slots.len(),
            critical_step_s: self.critical.map(|c| c.dt),
            critical_step_min_s: report.critical_min,
            omega_max_rad_s: self.critical.map(|c| c.omega_max),
            newton_iterations: report.newton.map(|n| n.0),
            rejected_steps: report.newton.map(|n| n.1),
            initial_axial_energy_j: initial.axial,
            initial_bending_energy_j: initial.bending,
            deployment: self.deployment.as_ref().map(|d| d.metrics()),
            capture: self.capture.as_ref().map(|c| c.metrics()),
            axial_energy_j: energies.axial,
            bending_energy_j: energies.bending,
            kinetic_energy_j: report.kinetic,
            max_tension_n: energies.max_tension,
            loaded_nodes,
        };
        match report.failure {
            Some(message) => Err(RunFailed {
                message,
                summary: Box::new(summary),
            }
            .into()),
            None => Ok(summary),
        }
    }

    fn run_dynamic(
        &mut self,
        d: &DynamicSolver,
        observer: &mut dyn FnMut(&State, &[f64]),
    ) -> Result<DynamicReport> {
        let (dt, every) = (d.dt, d.output_every);
        let mut stepper = Stepper::new(d.integrator, &self.state, &mut self.assembler)?;
        let mut columns = vec![
            ("time", "s"),
            ("kinetic_energy", "J"),
            ("axial_energy", "J"),
            ("bending_energy", "J"),
            ("potential_energy", "J"),
            ("total_energy", "J"),
            ("max_tension", "N"),
        ];
        if self.deployment.is_some() {
            columns.extend([("area_ratio", "1"), ("travel", "m")]);
        }
        if self.capture.is_some() {
            columns.push(("captured", "1"));
        }
        self.series = TimeSeries::new(&columns);
        let n = (d.duration / dt).round().max(1.0) as usize;
        let ke = self.observe(&mut stepper);
        let mut guard = EnergyGuard::new(ke, &stepper.energies());
        if let Some(s) = self.snapshots.as_mut() {
            s.observe(&self.state, dt);
        }
        self.record(ke, &stepper.energies(), observer);
        // The explicit limit shrinks as tension stiffens the thread: refresh it 20 times a run.
        let refresh = d.integrator.is_explicit().then_some((n / 20).max(1));
        let mut critical_min = self.critical.map(|c| c.dt);
        // Energy checks cost one mass product: every 10 steps for explicit schemes (a blow-up
        // needs dozens of steps to matter), every step for implicit ones (cheap beside Newton).
        let check_every = if d.integrator.is_explicit() {
            every.min(10)
        } else {
            1
        };
        let mut report = DynamicReport {
            steps: 0,
            kinetic: ke,
            energies: stepper.energies(),
            critical_min: None,
            newton: None,
            failure: None,
            warnings: vec![],
        };
        // Tunnelling watch (scenes with contact): the step's largest motion against the sizes.
        let mut tunnel = self
            .assembler
            .contact
            .as_ref()
            .map(|_| TunnelWatch::new(&self.state));
        for step in 1..=n {
            let t0 = self.state.time;
            if let Err(e) = stepper.step(&mut self.state, &mut self.assembler, dt) {
                report.failure = Some(format!(
                    "run stopped in step {step} of {n} (from t = {t0:.6e} s, dt = {dt:e} s): {e}; {}",
                    hotspot(&self.state)
                ));
                break;
            }
            report.steps = step;
            if let Some(t) = tunnel.as_mut() {
                t.observe(&self.state);
            }
            if let Some(s) = self.snapshots.as_mut() {
                s.observe(&self.state, dt);
            }
            let en = stepper.energies();
            let output = step % every == 0 || step == n;
            if output || step % check_every == 0 || !en.potential().is_finite() {
                let ke = self.observe(&mut stepper);
                if let Err(why) = guard.check(ke, &en) {
                    report.failure = Some(self.diagnose(&why, step, n, dt, critical_min));
                    break;
                }
                if output {
                    self.record(ke, &en, observer);
                }
                report.kinetic = ke;
            }
            if let (Some(r), Some(est)) = (refresh, self.estimator.as_mut())
                && step % r == 0
            {
                let c = est.estimate(&self.state, &mut self.assembler);
                critical_min = critical_min.map(|m| m.min(c.dt));
            }
        }
        report
            .warnings
            .extend(tunnel.as_ref().and_then(TunnelWatch::warning));
        report.energies = stepper.energies();
        report.critical_min = critical_min;
        report.newton = stepper.newton_stats();
        Ok(report)
    }

    /// Kinetic energy now, timed as observation.
    fn observe(&mut self, stepper: &mut Stepper) -> f64 {
        let start = Instant::now();
        let ke = stepper.kinetic_energy(&self.state, &self.assembler);
        self.assembler.timers.add(Stage::Observe, start.elapsed());
        ke
    }

    fn record(&mut self, ke: f64, en: &Energies, observer: &mut dyn FnMut(&State, &[f64])) {
        let mut row = vec![
            self.state.time,
            ke,
            en.axial,
            en.bending,
            en.potential(),
            ke + en.potential(),
            en.max_tension,
        ];
        if let Some(d) = self.deployment.as_mut() {
            let (ratio, travel) = d.observe(&self.state);
            row.extend([ratio, travel]);
        }
        if let Some(c) = self.capture.as_mut() {
            row.push(c.observe(&self.state) as f64);
        }
        observer(&self.state, &row);
        self.series.rows.push(row);
    }

    /// The message of a blow-up: when, where, why, and what to change.
    fn diagnose(
        &self,
        why: &BlowUp,
        step: usize,
        n: usize,
        dt: f64,
        critical: Option<f64>,
    ) -> String {
        let advice = match (&self.scene.solver, critical) {
            (Solver::Dynamic(d), Some(c)) if d.integrator.is_explicit() => format!(
                "the explicit critical step is about {c:.3e} s (dt/critical = {:.2}): reduce \
                 solver.dt below {:.2e} s or use an implicit integrator",
                dt / c,
                0.9 * c
            ),
            _ => "reduce solver.dt, add damping, or check loads, supports and material values"
                .to_string(),
        };
        format!(
            "run stopped at t = {:.6e} s (step {step} of {n}, dt = {dt:e} s): {why}; {}; {advice}. \
             The outputs hold the run up to the last finite sample",
            self.state.time,
            hotspot(&self.state)
        )
    }

    /// Linear and angular momentum (about the origin) of everything: `p = Σ_pos (M v)_k` and
    /// `L = Σ_k e_k × (M v)_k` over all slots. Both hold for the consistent cable mass because it
    /// is a scalar matrix times I₃ (`∫ r × ṙ ρA dx = Σ_kj M_kj e_k × ė_j`).
    pub fn momenta(&self) -> (Vec3, Vec3) {
        let st = &self.state;
        let m = self.assembler.mass(st);
        let mut mv = vec![0.0; st.n_dofs()];
        self.assembler.pattern.mul(&m, &st.v, &mut mv);
        let (mut p, mut l) = (Vec3::ZERO, Vec3::ZERO);
        for s in 0..st.n_slots() {
            let f = State::slot(&mv, s as u32);
            if st.slot_kind[s] == SlotKind::Position {
                p += f;
            }
            l += State::slot(&st.q, s as u32).cross(f);
        }
        (p, l)
    }

    /// Write `summary.json` and (for dynamic runs) `timeseries.csv` into `dir`.
    pub fn write_outputs(&self, dir: &Path, summary: &RunSummary) -> Result<()> {
        write_atomic(&dir.join("summary.json"), summary.to_json().as_bytes())?;
        write_atomic(&dir.join("timeseries.csv"), self.series.to_csv().as_bytes())?;
        Ok(())
    }
}
