//! A simulation: scene → world → packed state → systems, with the run loop and its observers.

use crate::output::{TimeSeries, write_atomic};
use anyhow::{Result, bail};
use serde::Serialize;
use snare_engine::build::build_world;
use snare_engine::scene::{Integrator, Scene, Solver, load_scene_file, parse_scene};
use snare_engine::state::State;
use snare_systems::assembly::Assembler;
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

impl Simulation {
    /// Build from a validated scene.
    pub fn from_scene(scene: Scene) -> Result<Self> {
        let errors = snare_engine::scene::validate(&scene);
        if !errors.is_empty() {
            let list: Vec<String> = errors.iter().map(|e| format!("  - {e}")).collect();
            bail!("invalid scene:\n{}", list.join("\n"));
        }
        let world = build_world(&scene);
        let state = State::pack(&world);
        let assembler = Assembler::new(&state, scene.gravity, Schedule::for_scene(&scene));
        Ok(Simulation {
            scene,
            world,
            state,
            assembler,
            series: TimeSeries::default(),
        })
    }

    /// Parse, validate and build from RON text; `name` labels errors.
    pub fn from_ron_str(text: &str, name: &str) -> Result<Self> {
        Self::from_scene(parse_scene(text, name)?)
    }

    /// Load, validate and build from a RON file.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_scene(load_scene_file(path)?)
    }

    /// Run the scene's solver to the end.
    pub fn run(&mut self) -> Result<RunSummary> {
        let start = Instant::now();
        let q0 = self.state.q.clone();
        let (integrator, steps, kinetic, energies) = match self.scene.solver.clone() {
            Solver::Static(params) => {
                let rep = solve_static(&mut self.state, &mut self.assembler, &params)?;
                (
                    "static_newton".to_string(),
                    rep.iterations,
                    0.0,
                    rep.energies,
                )
            }
            Solver::Dynamic(d) => {
                let (steps, ke, en) =
                    self.run_dynamic(d.integrator, d.dt, d.duration, d.output_every)?;
                (d.integrator.name().to_string(), steps, ke, en)
            }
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
        Ok(RunSummary {
            scene: self.scene.name.clone(),
            integrator,
            steps,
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
            axial_energy_j: energies.axial,
            bending_energy_j: energies.bending,
            kinetic_energy_j: kinetic,
            max_tension_n: energies.max_tension,
            loaded_nodes,
        })
    }

    fn run_dynamic(
        &mut self,
        integrator: Integrator,
        dt: f64,
        duration: f64,
        every: usize,
    ) -> Result<(usize, f64, snare_systems::Energies)> {
        let mut vv = Stepper::new(integrator, &self.state, &mut self.assembler)?;
        self.series = TimeSeries::new(&[
            ("time", "s"),
            ("kinetic_energy", "J"),
            ("axial_energy", "J"),
            ("bending_energy", "J"),
            ("potential_energy", "J"),
            ("total_energy", "J"),
            ("max_tension", "N"),
        ]);
        let n = (duration / dt).round().max(1.0) as usize;
        let record = |sim: &mut Self, vv: &mut Stepper| {
            let start = Instant::now();
            let ke = vv.kinetic_energy(&sim.state, &sim.assembler);
            let en = vv.energies();
            sim.assembler.timers.add(Stage::Observe, start.elapsed());
            sim.series.rows.push(vec![
                sim.state.time,
                ke,
                en.axial,
                en.bending,
                en.potential(),
                ke + en.potential(),
                en.max_tension,
            ]);
            ke
        };
        let mut ke = record(self, &mut vv);
        for step in 1..=n {
            vv.step(&mut self.state, &mut self.assembler, dt)?;
            if step % every == 0 || step == n {
                ke = record(self, &mut vv);
                if let Some(i) = self.state.q.iter().position(|x| !x.is_finite()) {
                    bail!(
                        "the state became non-finite at t = {:.6e} s (step {step}, dt = {dt:e} s) \
                         in slot {} ; the step is probably above the explicit stability limit: \
                         reduce solver.dt",
                        self.state.time,
                        i / 3
                    );
                }
            }
        }
        Ok((n, ke, vv.energies()))
    }

    /// Write `summary.json` and (for dynamic runs) `timeseries.csv` into `dir`.
    pub fn write_outputs(&self, dir: &Path, summary: &RunSummary) -> Result<()> {
        write_atomic(&dir.join("summary.json"), summary.to_json().as_bytes())?;
        write_atomic(&dir.join("timeseries.csv"), self.series.to_csv().as_bytes())?;
        Ok(())
    }
}
