//! A simulation: scene → world → packed state → systems, with the run loop and its observers.

use crate::checkpoint::{Checkpoint, CheckpointPlan, FORMAT, SavedBodies};
use crate::error::Error;
use crate::output::{TimeSeries, write_atomic};
use crate::snapshot::SnapshotSchedule;
use crate::vtk::FrameWriter;
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use serde::Serialize;
use snare_engine::Vec3;
use snare_engine::ancf::AxialLaw;
use snare_engine::build::build_world;
use snare_engine::net::{cells, knot_grid, net_layout};
use snare_engine::scene::{
    DynamicSolver, MassMatrix, Scene, Solver, ThreadContactModel, ValidatedScene, parse_validated,
};
use snare_engine::state::{SlotKind, State};
use snare_systems::assembly::{Assembler, Energies};
use snare_systems::contact::bodies::BodyContact;
use snare_systems::contact::friction::Friction;
use snare_systems::contact::threads::{DepthWatch, SelfContact, ThreadPair};
use snare_systems::contact::{
    ContactDamping, ContactSystem, ThreadContact, TunnelWatch, damping_ratio,
};
use snare_systems::integrate::critical::{
    ContactPair, ContactStep, CriticalStep, CriticalStepEstimator, design_state,
};
use snare_systems::integrate::guard::{BlowUp, EnergyGuard, ROUNDOFF_MARGIN, hotspot};
use snare_systems::integrate::implicit::NewtonCounters;
use snare_systems::integrate::stepper::Stepper;
use snare_systems::metrics::audit::{AuditState, EnergyAudit};
use snare_systems::metrics::capture::{CaptureMetrics, CaptureObserver};
use snare_systems::metrics::deployment::{DeploymentMetrics, DeploymentObserver};
use snare_systems::schedule::{Schedule, Stage};
use snare_systems::solve::statics::solve_static;
use snare_systems::trigger::{HoldWatch, WinchWatch};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// A built simulation, ready to run.
pub struct Simulation {
    /// The validated scene ([`Simulation::scene`]): read-only, since the explicit-step check
    /// and the systems were built from it.
    scene: Scene,
    /// The hecs world the state was packed from, written back at every sample and at the end
    /// of a run ([`State::write_back`]): query a node's, bullet's or sphere's `Position` and
    /// `Velocity` by its entity.
    world: snare_engine::hecs::World,
    /// The packed state ([`Simulation::state`]; the systems write it).
    state: State,
    /// The global assembler (pattern, gravity, schedule, stage timers).
    assembler: Assembler,
    /// Time series recorded by the last run.
    series: TimeSeries,
    /// The explicit critical step of the threads estimated at the initial state (dynamic
    /// scenes).
    critical: Option<CriticalStep>,
    /// The explicit limit penalty contact sets (dynamic scenes with debris): a bound the
    /// threads' estimate cannot see, since no contact is closed when it runs.
    contact_step: Option<ContactStep>,
    estimator: Option<CriticalStepEstimator>,
    /// The net's deployment observer (scenes with a net).
    deployment: Option<DeploymentObserver>,
    /// Snapshots to take during a dynamic run ([`Simulation::set_snapshots`]).
    snapshots: Option<SnapshotSchedule>,
    /// The captured-count observer (scenes with a net and debris).
    capture: Option<CaptureObserver>,
    /// ParaView frames to write during a dynamic run ([`Simulation::set_frames`]).
    frames: Option<FrameWriter>,
    /// Checkpoints to write during a dynamic run ([`Simulation::set_checkpoints`]).
    checkpoints: Option<CheckpointPlan>,
    /// The flag that stops a run ([`Simulation::stop_flag`]).
    stop: Arc<AtomicBool>,
    /// How the run ended, once it has (complete or failed): a second run would start again
    /// from the end state (or from a failed one), so it is refused instead.
    ended: Option<RunStatus>,
    /// `q` as built from the scene (loaded-node displacements are measured from it).
    q_initial: Vec<f64>,
    /// The checkpoint a resumed run continues from.
    resume: Option<Box<Checkpoint>>,
    /// Where a run pauses ([`Simulation::run_until`], [`Simulation::advance`]).
    until: Option<Pause>,
    /// What the initial state gives a run's summary to warn about (a cloud starting
    /// overlapping).
    start_warnings: Vec<String>,
    /// The CRC-32 of the scene's CSV cloud file as it was read (what a checkpoint saves).
    cloud_crc: Option<u32>,
    /// The scene resolved ([`crate::provenance::resolved_scene`]: `scene.ron`) and the
    /// provenance of its runs, taken once at build (the scene does not change after it).
    resolved: String,
    provenance: crate::provenance::Provenance,
}

/// The fraction of a slack net's linear critical step above which `snare check` notes that
/// the energy may not close ([`Simulation::step_note`]).
pub const SLACK_NOTE: f64 = 0.3;

/// A warning if the cloud of `st` starts with spheres overlapping (a CSV cloud may: lattice
/// and random clouds are placed apart): the penalty energy of the overlaps is released as
/// kinetic energy when they part (a pair overlapping by 0.1 m at the paper's penalty, 5 J).
fn overlap_warning(contact: &ContactSystem, st: &State) -> Option<String> {
    let (mut pairs, mut energy, mut deepest) = (0, 0.0, None::<(f64, (u32, u32))>);
    for c in contact.sphere_contacts(st) {
        pairs += 1;
        energy += 0.5 * contact.penalty * c.gap * c.gap;
        if deepest.is_none_or(|(g, _)| c.gap < g) {
            deepest = Some((c.gap, c.pair));
        }
    }
    let (gap, (a, b)) = deepest?;
    let id = |k: u32| st.particles.id[k as usize];
    Some(format!(
        "debris: the cloud starts with {pairs} overlapping sphere pairs, the deepest by {:.3e} m \
         (spheres {} and {}); their penalty energy, {energy:.3e} J, is released as they part",
        -gap,
        id(a),
        id(b)
    ))
}

/// The start warning when threads begin in contact with each other: how many pairs, the
/// deepest, and the penalty energy they release.
fn self_overlap_warning(sc: &SelfContact, st: &State) -> Option<String> {
    let deepest = sc.contacts.iter().min_by(|a, b| a.gap.total_cmp(&b.gap))?;
    let energy: f64 = (sc.contacts.iter())
        .map(|c| 0.5 * sc.penalty * c.gap * c.gap)
        .sum();
    let name = |el: u32| {
        let thread = st.elements.thread[el as usize] as usize;
        let first = st.elements.of_thread(thread).start;
        format!("thread {thread} element {}", el as usize - first)
    };
    Some(format!(
        "self_contact: the threads start touching at {} points, the deepest by {:.3e} m ({} \
         and {}); their penalty energy, {energy:.3e} J, is released as they part",
        sc.contacts.len(),
        -deepest.gap,
        name(deepest.elements.0),
        name(deepest.elements.1)
    ))
}

/// Fewest steps between two refreshes of the explicit critical-step estimate.
const REFRESH_MIN_STEPS: usize = 1000;

/// Lanczos products of a refreshed (warm-started) critical-step estimate.
const REFRESH_ITERATIONS: usize = 50;

/// What an observer sees at each output sample of a dynamic run.
pub struct Sample<'a> {
    /// The packed state (read only).
    pub state: &'a State,
    /// The time-series row just recorded (columns as in [`Simulation::series`]'s header).
    pub row: &'a [f64],
    /// Steps taken (0 at the initial sample).
    pub step: usize,
    /// Steps of the whole run.
    pub steps: usize,
    /// The step size (s).
    pub dt: f64,
    /// Newton iterations of the last step (implicit integrators).
    pub newton_iterations: Option<usize>,
}

/// The step counters of a [`Sample`].
#[derive(Clone, Copy)]
struct SampleInfo {
    step: usize,
    steps: usize,
    dt: f64,
    newton_iterations: Option<usize>,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Ran to the end.
    Complete,
    /// Stopped by [`Simulation::stop_flag`] (Ctrl-C): outputs valid up to `sim_time_s`.
    Interrupted,
    /// Blew up or Newton failed: see `failure`.
    Failed,
    /// Still running: a summary written at a checkpoint.
    Running,
    /// Paused by [`Simulation::run_until`] or [`Simulation::advance`]: the next run continues.
    Paused,
}

/// What a dynamic run carries from step to step outside the packed state and the systems
/// (saved by checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RunState {
    step: usize,
    initial: Energies,
    kinetic: f64,
    guard: EnergyGuard,
    tunnel: Option<TunnelWatch>,
    /// Self-contacts pressed past half their depth (scenes with self-contact).
    #[serde(default)]
    depth: Option<DepthWatch>,
    critical_min: Option<f64>,
    audit: AuditState,
    /// Wall time of the run before this process took it over (s).
    wall_s: f64,
    /// The corner units' feedback (`thrust.hold`).
    #[serde(default)]
    hold: Option<HoldWatch>,
    /// The drawstring's winch waiting for its event (`drawstring.trigger`).
    #[serde(default)]
    winch: Option<WinchWatch>,
}

/// Displacement of a loaded node, reported by static solves.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[non_exhaustive]
pub struct NodeDisplacement {
    /// Thread index.
    pub thread: usize,
    /// Node index along the thread.
    pub node: usize,
    /// Displacement from the initial position (m).
    pub displacement: [f64; 3],
}

/// A rigid body at the end of a run (scenes with bodies).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[non_exhaustive]
pub struct BodyEnd {
    /// Centre of mass (m).
    pub center: [f64; 3],
    /// Velocity of the centre of mass (m/s).
    pub velocity: [f64; 3],
    /// Angular velocity, world frame (rad/s).
    pub angular_velocity: [f64; 3],
}

/// How often the broadphase searched its two candidate lists (scenes with contact), over the
/// whole run (a resumed one's count goes on from its checkpoint's). An element search every few steps means the
/// threads' gradients sweep the skin (`contact.margin`) that fast; the contacts found do not
/// depend on the margin, only the cost does (`docs/performance.md`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[non_exhaustive]
pub struct PairSearches {
    /// Element–sphere searches.
    pub element_sphere: usize,
    /// Sphere–sphere searches.
    pub sphere_sphere: usize,
}

/// What a run reports in `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[non_exhaustive]
pub struct RunSummary {
    /// Scene name.
    pub scene: String,
    /// `static_newton` or the integrator's name.
    pub integrator: String,
    /// `complete`, `interrupted`, `failed`, or `running` (a summary written at a checkpoint).
    pub status: RunStatus,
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
    /// Candidate pair searches (scenes with contact).
    pub pair_searches: Option<PairSearches>,
    /// Number of DOFs and elements.
    pub dofs: usize,
    /// Number of cable elements.
    pub elements: usize,
    /// Explicit critical step of the threads at the initial state (s), dynamic runs.
    pub critical_step_s: Option<f64>,
    /// The explicit limit of penalty contact: which pair, `ω` (rad/s) and `2/ω` (s), dynamic
    /// runs with debris.
    pub contact_step: Option<ContactStep>,
    /// Smallest critical step seen during an explicit run (s), refreshed 20 times a run.
    pub critical_step_min_s: Option<f64>,
    /// Highest eigenfrequency at the initial state (rad/s), dynamic runs.
    pub omega_max_rad_s: Option<f64>,
    /// Newton iterations in all (implicit runs).
    pub newton_iterations: Option<usize>,
    /// Rejected (and retried) implicit steps.
    pub rejected_steps: Option<usize>,
    /// Newton matrices assembled and factored (implicit runs; fewer than the iterations
    /// under modified Newton).
    pub newton_factorizations: Option<usize>,
    /// Newton increments the line search cut back (implicit runs).
    #[serde(default)]
    pub newton_backtracks: Option<usize>,
    /// Newton matrices that were indefinite and were factored with their elements' negative
    /// stiffness removed (implicit runs).
    #[serde(default)]
    pub newton_projections: Option<usize>,
    /// Axial strain energy of the initial configuration (J): ≈ 0 for a stress-free fold.
    pub initial_axial_energy_j: f64,
    /// Bending energy of the initial configuration (J): the curvature a fold puts in.
    pub initial_bending_energy_j: f64,
    /// Deployment metrics (scenes with a net; docs/theory.md §5).
    pub deployment: Option<DeploymentMetrics>,
    /// Capture metrics (scenes with a net and debris; docs/theory.md §5).
    pub capture: Option<CaptureMetrics>,
    /// Final axial strain energy (J).
    pub axial_energy_j: f64,
    /// Final bending strain energy (J).
    pub bending_energy_j: f64,
    /// Final kinetic energy (J).
    pub kinetic_energy_j: f64,
    /// Largest thread tension at the end (N).
    pub max_tension_n: f64,
    /// Where the energy went and the integrator's error; momentum drift for isolated scenes
    /// (dynamic runs; `snare_systems::metrics::audit`).
    pub audit: Option<EnergyAudit>,
    /// Displacements of the loaded nodes (static solves).
    pub loaded_nodes: Vec<NodeDisplacement>,
    /// The version, commit, resolved scene's SHA-256, threads and CPU features of the run.
    #[serde(default)]
    pub provenance: crate::provenance::Provenance,
    /// When the event that starts the drawstring's winch was seen (s): scenes whose
    /// `drawstring.trigger` is an event, once it is seen (the winch pulls from
    /// `drawstring.start` after it).
    #[serde(default)]
    pub winch_trigger_s: Option<f64>,
    /// How long the corner units fired, let by their feedback within their burn (s; scenes
    /// with `thrust.hold`).
    #[serde(default)]
    pub units_fired_s: Option<f64>,
    /// The tether's tension at the end (N; scenes with a tether).
    #[serde(default)]
    pub tether_tension_n: Option<f64>,
    /// The length the tether's reel has paid out at the end (m; scenes with a tether).
    #[serde(default)]
    pub tether_paid_out_m: Option<f64>,
    /// Each rigid body at the end, in the scene's order (none without bodies).
    #[serde(default)]
    pub bodies: Vec<BodyEnd>,
}

/// The bodies [`RunSummary::brief`] names one by one.
const BRIEF_BODIES: usize = 3;

impl RunSummary {
    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("summary serializes")
    }

    /// A few lines for a person: what ran and how it ended, the warnings first, then the
    /// deployment, the capture, the energy audit (what `snare run` prints; `summary.json`
    /// holds every figure).
    pub fn brief(&self) -> String {
        let status = match self.status {
            RunStatus::Complete => "complete",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Failed => "failed",
            RunStatus::Running => "running",
            RunStatus::Paused => "paused",
        };
        let what = if self.integrator == "static_newton" {
            format!("static solve in {} Newton iterations", self.steps)
        } else {
            format!(
                "{} steps of {} to t = {:.6} s",
                self.steps, self.integrator, self.sim_time_s
            )
        };
        let mut lines = vec![format!(
            "{}: {status}, {what} in {:.1} s",
            self.scene, self.wall_time_s
        )];
        if let Some(f) = &self.failure {
            lines.push(format!("failure: {f}"));
        }
        lines.extend(self.warnings.iter().map(|w| format!("warning: {w}")));
        if let Some(d) = &self.deployment {
            lines.push(format!(
                "deployment: peak area ratio {:.3} at {:.3} s after {:.2} m of travel; ratio ≥ \
                 0.8 for {:.3} s",
                d.max_area_ratio, d.deployment_time_s, d.traveling_distance_m, d.effective_period_s
            ));
        }
        if let Some(c) = &self.capture {
            let (e, i) = (c.exits, c.entries);
            lines.push(format!(
                "capture: {} spheres held at most (at {:.3} s), {} at the end; {} crossed a \
                 cell too small for them; out/in by the mouth {}/{}, through cells {}/{}, \
                 unresolved {}/{}",
                c.captured_max,
                c.captured_max_time_s,
                c.captured_final,
                c.tunnelled,
                e.mouth,
                i.mouth,
                e.cells,
                i.cells,
                e.unresolved,
                i.unresolved
            ));
        }
        if let Some(t) = self.winch_trigger_s {
            lines.push(format!("winch: its trigger seen at {t:.4} s"));
        }
        if let Some(t) = self.units_fired_s {
            lines.push(format!(
                "corner units: fired {t:.4} s, held by their feedback"
            ));
        }
        if let (Some(t), Some(l)) = (self.tether_tension_n, self.tether_paid_out_m) {
            let (brake, reel) =
                (self.audit.as_ref()).map_or((0.0, 0.0), |a| (a.brake_dissipated_j, a.reel_work_j));
            lines.push(format!(
                "tether: {t:.4e} N at the end, {l:.4} m paid out; the brake took {brake:.4e} J, \
                 the reel's motor gave {reel:.4e} J"
            ));
        }
        for (k, b) in self.bodies.iter().enumerate().take(BRIEF_BODIES) {
            let [x, y, z] = b.center;
            let [vx, vy, vz] = b.velocity;
            let spin = Vec3::from(b.angular_velocity).length();
            lines.push(format!(
                "body {k}: at ({x:.3}, {y:.3}, {z:.3}) m, moving ({vx:.3}, {vy:.3}, {vz:.3}) m/s, \
                 turning at {spin:.3} rad/s"
            ));
        }
        if self.bodies.len() > BRIEF_BODIES {
            lines.push(format!(
                "bodies: {} more in summary.json",
                self.bodies.len() - BRIEF_BODIES
            ));
        }
        if let Some(a) = &self.audit {
            let dissipated = if a.damping_dissipated_j > 0.0 {
                format!(", {:.4e} J dissipated", a.damping_dissipated_j)
            } else {
                String::new()
            };
            let percent = 100.0 * a.relative_error;
            let error = if percent.abs() >= 1e-3 {
                format!("{percent:.3} %")
            } else {
                format!("{percent:.1e} %")
            };
            lines.push(format!(
                "energy: integrator error {error} of the {:.4e} J scale{dissipated}",
                a.energy_scale_j
            ));
        }
        for n in &self.loaded_nodes {
            let [x, y, z] = n.displacement;
            lines.push(format!(
                "thread {} node {} moved ({x:.6e}, {y:.6e}, {z:.6e}) m",
                n.thread, n.node
            ));
        }
        lines.join("\n") + "\n"
    }
}

/// One debris sphere at a moment ([`Simulation::spheres`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SphereNow {
    /// Its id (a CSV cloud's, else 1 + its place in the cloud).
    pub id: u64,
    /// Radius (m).
    pub radius: f64,
    /// Centre (m).
    pub position: Vec3,
    /// Velocity (m/s).
    pub velocity: Vec3,
}

/// One rigid body at a moment ([`Simulation::bodies`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct BodyNow {
    /// Centre of mass (m).
    pub center: Vec3,
    /// Velocity of the centre of mass (m/s).
    pub velocity: Vec3,
    /// The shape's pose: a point `y` of the shape (in its own axes) is at
    /// `orientation·y + origin` in the world.
    pub orientation: snare_engine::body::Quat,
    /// Where the shape's own origin is (m).
    pub origin: Vec3,
    /// Angular velocity, world frame (rad/s).
    pub angular_velocity: Vec3,
    /// Angular momentum about the centre of mass, world frame (kg m²/s).
    pub angular_momentum: Vec3,
}

/// The tether at a moment ([`Simulation::tether`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TetherNow {
    /// The chaser's position (m).
    pub chaser: Vec3,
    /// The chaser's velocity (m/s).
    pub chaser_velocity: Vec3,
    /// The knot's position (m).
    pub knot: Vec3,
    /// Tension (N).
    pub tension: f64,
    /// Length from chaser to knot (m).
    pub length: f64,
    /// The length the reel has paid out, the line's rest length (m).
    pub paid_out: f64,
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

/// Where a dynamic run pauses.
#[derive(Debug, Clone, Copy)]
enum Pause {
    /// Before the step that would pass this simulated time (s).
    At(f64),
    /// After this many more steps.
    Steps(usize),
}

/// What the dynamic loop hands back to [`Simulation::run`].
struct DynamicReport {
    status: RunStatus,
    steps: usize,
    kinetic: f64,
    initial: Energies,
    energies: Energies,
    critical_min: Option<f64>,
    newton: Option<NewtonCounters>,
    failure: Option<String>,
    warnings: Vec<String>,
    audit: Option<EnergyAudit>,
    wall_before_s: f64,
    winch_trigger_s: Option<f64>,
    units_fired_s: Option<f64>,
}

/// A simulation's scene and the outputs of its runs, set before it is built
/// ([`Simulation::builder`]).
#[must_use]
pub struct SimulationBuilder {
    scene: Scene,
    frames: Option<FrameWriter>,
    checkpoints: Option<CheckpointPlan>,
    snapshots: Option<SnapshotSchedule>,
    stop: Option<Arc<AtomicBool>>,
}

impl SimulationBuilder {
    /// Write ParaView frames during the runs.
    pub fn frames(mut self, frames: FrameWriter) -> Self {
        self.frames = Some(frames);
        self
    }

    /// Write checkpoints during the runs.
    pub fn checkpoints(mut self, plan: CheckpointPlan) -> Self {
        self.checkpoints = Some(plan);
        self
    }

    /// Take snapshots during the runs.
    pub fn snapshots(mut self, snapshots: SnapshotSchedule) -> Self {
        self.snapshots = Some(snapshots);
        self
    }

    /// Stop the runs when `stop` is set (shared with another simulation or a signal handler);
    /// else the simulation has its own ([`Simulation::stop_flag`]).
    pub fn stop_flag(mut self, stop: Arc<AtomicBool>) -> Self {
        self.stop = Some(stop);
        self
    }

    /// Check the scene and build the simulation ([`Simulation::from_scene`]).
    pub fn build(self) -> Result<Simulation, Error> {
        let mut sim = Simulation::from_scene(self.scene)?;
        sim.set_frames(self.frames);
        sim.checkpoints = self.checkpoints;
        sim.snapshots = self.snapshots;
        if let Some(stop) = self.stop {
            sim.stop = stop;
        }
        Ok(sim)
    }
}

impl Simulation {
    /// A builder over `scene`, to set a run's outputs before the simulation is built.
    pub fn builder(scene: Scene) -> SimulationBuilder {
        SimulationBuilder {
            scene,
            frames: None,
            checkpoints: None,
            snapshots: None,
            stop: None,
        }
    }

    /// Build from a validated scene. For a dynamic scene the explicit critical step is estimated
    /// here; an explicit integrator asked to step above it is refused (unless
    /// `solver.force_step`), with the estimate in the message.
    pub fn from_scene(scene: Scene) -> Result<Self, Error> {
        Self::build(scene).map_err(|e| Error::from_anyhow(e, Error::Scene))
    }

    /// [`Simulation::from_scene`]'s work.
    fn build(scene: Scene) -> Result<Self> {
        match ValidatedScene::new(scene) {
            Ok(validated) => Self::build_validated(validated),
            Err(errors) => {
                let list: Vec<String> = errors.iter().map(|e| format!("  - {e}")).collect();
                bail!("invalid scene:\n{}", list.join("\n"));
            }
        }
    }

    /// Build from a scene validated already (its cloud generated or read once).
    fn build_validated(validated: ValidatedScene) -> Result<Self> {
        let world = build_world(&validated);
        let cloud_crc = validated.cloud_crc();
        let scene = validated.into_scene();
        let state = State::pack(&world);
        let mut assembler = Assembler::new(&state, scene.gravity, Schedule::for_scene(&scene));
        assembler.lumped_mass =
            matches!(&scene.solver, Solver::Dynamic(d) if d.mass == MassMatrix::Lumped);
        let c = &scene.contact;
        let friction = (c.friction > 0.0).then_some(Friction {
            mu: c.friction,
            slip: c.slip_velocity,
        });
        if scene.debris.is_some() {
            let mut contact = ContactSystem::new(&state, c.penalty, c.margin);
            contact.thread_model = c.thread;
            contact.damping = (c.restitution < 1.0 || friction.is_some())
                .then(|| ContactDamping::new(&state, c.restitution, friction));
            assembler.contact = Some(contact);
        }
        if let Some(r) = &scene.rigid {
            let zeta = damping_ratio(c.restitution);
            assembler.bodies = Some(BodyContact::new(&state, r, zeta, friction));
        }
        if let Some(sc) = c.self_contact
            && assembler.schedule.has(Stage::SelfContact)
        {
            assembler.self_contact = Some(SelfContact::new(
                &state,
                sc.penalty,
                c.margin,
                c.restitution,
                friction,
            ));
        }
        let self_overlap = assembler.self_contact.as_mut().and_then(|sc| {
            sc.detect(&state);
            self_overlap_warning(sc, &state)
        });
        let start_warnings: Vec<String> = (assembler.contact.as_ref())
            .and_then(|c| overlap_warning(c, &state))
            .into_iter()
            .chain(self_overlap)
            .collect();
        let (mut estimator, mut critical, mut contact_step) = (None, None, None);
        let penalty = scene.contact.penalty;
        let thread_penalty =
            (assembler.contact.as_ref()).map_or(penalty, |c| c.thread_point_stiffness(&state));
        // Only threads and bullets (the DOFs below the spheres') have a critical step to
        // estimate: a cloud alone gets none and no estimator (whose matrices span every DOF:
        // a fifth of the peak memory of a 100,000-sphere cloud).
        match &scene.solver {
            Solver::Dynamic(_) if state.particle_dofs().start == 0 => {
                critical = Some(CriticalStep::UNBOUNDED);
                contact_step = ContactStep::of(&state, penalty, thread_penalty, 0.0);
            }
            Solver::Dynamic(d) => {
                let mut est = CriticalStepEstimator::new(&state, &assembler)?;
                let sc = assembler.self_contact.as_ref();
                let mobility =
                    (scene.debris.is_some() || sc.is_some()).then(|| est.thread_mobility());
                if let (true, Some(mobility)) = (scene.debris.is_some(), mobility) {
                    contact_step = ContactStep::of(&state, penalty, thread_penalty, mobility);
                }
                if let (Some(sc), Some(mobility)) = (sc, mobility) {
                    let threads = ContactStep::threads(sc.penalty, mobility);
                    contact_step = ContactStep::lower(contact_step, threads);
                }
                let mut c = est.estimate(&state);
                // Slack or folded threads are soft now and taut later: also estimate at the design
                // configuration, gradients stretched by 1e-6 so the slack law is on its taut branch
                // (the threads only: the estimate reads no sphere).
                if state.q_reference != state.q {
                    let at_design = est.estimate(&design_state(&state));
                    if at_design.dt < c.dt {
                        c = at_design;
                    }
                }
                if d.integrator.is_explicit() && d.dt > c.dt && !d.force_step {
                    bail!(
                        "solver.dt = {:e} s is above the explicit stability limit of this scene: the \
                     critical step is about {:.3e} s (highest eigenfrequency {:.4e} rad/s, damping \
                     ratio {:.2e}). Use solver.dt <= {:.2e} s (0.9x the estimate){} or set \
                     solver.force_step: true to run anyway (the run is then stopped with a \
                     diagnosis when it blows up)",
                        d.dt,
                        c.dt,
                        c.omega_max,
                        c.damping_ratio,
                        0.9 * c.dt,
                        implicit_hint(&scene),
                    );
                }
                // Refreshes during the run start from the last Ritz vector and are reported, not
                // enforced: a few dozen Lanczos steps keep them cheap on big scenes (each is a
                // pattern product), the residual added to the Ritz value if unconverged.
                est.max_iterations = REFRESH_ITERATIONS;
                // Only explicit runs refresh it (an implicit step has no such limit to watch):
                // an implicit run does not keep its matrices.
                estimator = d.integrator.is_explicit().then_some(est);
                critical = Some(c);
            }
            Solver::Static(_) => {}
        }
        // Dashpots lower the contact's explicit limit as damping lowers the threads'.
        let zeta = (assembler.contact.as_ref())
            .and_then(|c| c.damping.as_ref())
            .map(|d| d.zeta)
            .or(assembler.self_contact.as_ref().map(|c| c.zeta));
        if let (Some(c), Some(zeta)) = (contact_step.as_mut(), zeta) {
            *c = c.damped(zeta);
        }
        if let (Solver::Dynamic(_), Some(b)) = (&scene.solver, &assembler.bodies) {
            contact_step = ContactStep::lower(contact_step, b.step_limit(&state));
        }
        if let (Solver::Dynamic(d), Some(c)) = (&scene.solver, contact_step)
            && d.integrator.is_explicit()
            && d.dt > c.dt
            && !d.force_step
        {
            let (field, value) = penalty_field(&scene, c.pair);
            let implicit = implicit_hint(&scene);
            bail!(
                "solver.dt = {:e} s is above the explicit stability limit of penalty contact: a \
                 {} contact ({field} = {value}) oscillates at {:.4e} rad/s or faster, which \
                 explicit steps follow only below 2/ω = {:.3e} s. Use solver.dt <= {:.2e} s \
                 (0.9x the limit), a smaller {field}{implicit} or set solver.force_step: true \
                 to run anyway (the run is then stopped with a diagnosis when it blows up)",
                d.dt,
                c.pair,
                c.omega,
                c.dt,
                0.9 * c.dt
            );
        }
        let deployment = scene.net.as_ref().map(|net| {
            let layout = net_layout(net, scene.threads.len());
            let corners = layout.corners.map(|r| state.thread_nodes[r.thread][r.node]);
            let mass = assembler.mass_slots(&state);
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
                let grid = (knot_grid(net, first).iter())
                    .map(|row| {
                        (row.iter())
                            .map(|r| state.thread_nodes[r.thread][r.node])
                            .collect()
                    })
                    .collect();
                let corners = net_layout(net, first)
                    .corners
                    .map(|r| state.thread_nodes[r.thread][r.node]);
                let perimeter = 2.0 * (net.size.0 / na as f64 + net.size.1 / nb as f64);
                Some(CaptureObserver::new(grid, corners, perimeter))
            }
            _ => None,
        };
        let resolved = crate::provenance::resolved_scene(&scene);
        let provenance = crate::provenance::Provenance::of_resolved(&resolved);
        let series = match &scene.solver {
            Solver::Dynamic(_) => dynamic_series(deployment.is_some(), capture.is_some(), &scene),
            Solver::Static(_) => TimeSeries::default(),
        };
        Ok(Simulation {
            capture,
            q_initial: state.q.clone(),
            frames: None,
            checkpoints: None,
            stop: Arc::new(AtomicBool::new(false)),
            ended: None,
            resume: None,
            until: None,
            start_warnings,
            cloud_crc,
            resolved,
            provenance,
            scene,
            world,
            state,
            assembler,
            series,
            critical,
            contact_step,
            estimator,
            deployment,
            snapshots: None,
        })
    }

    /// Parse, validate and build from RON text; `name` labels errors.
    pub fn from_ron_str(text: &str, name: &str) -> Result<Self, Error> {
        parse_validated(text, name)
            .map_err(anyhow::Error::from)
            .and_then(|v| Self::build_validated(v).with_context(|| format!("scene {name}")))
            .map_err(|e| Error::from_anyhow(e, Error::Scene))
    }

    /// Notes for an explicit run above half of a limit that is not the whole story, one a
    /// line, or `None`:
    /// - a slack net above [`SLACK_NOTE`] of the threads' linear critical step. Threads that
    ///   start slack and snap taut as the net unfolds are a stiffness that switches on, which
    ///   the linear estimate does not see, and the axial force injects energy at each snap
    ///   (the audit's `axial_injected_j`): the paper's slack deployment gains 5.2 % of its
    ///   energy at 0.63× (the paper's 1e-5 s), 0.11 % at 0.31× and 0.10 % at 0.25×, and blows
    ///   up at 0.94× (docs/reliability.md);
    /// - above half the contact's limit ([`ContactStep`]), which is that of one contact:
    ///   several on one body raise the frequency (a sphere cradled by a string at two points
    ///   blows up at 0.9×, `tests/stability.rs`).
    ///
    /// `snare check` prints them; the scene stays valid.
    pub fn step_note(&self) -> Option<String> {
        let Solver::Dynamic(d) = &self.scene.solver else {
            return None;
        };
        if !d.integrator.is_explicit() {
            return None;
        }
        let mut notes = vec![];
        let slack =
            self.scene.thread.axial == AxialLaw::Slack && !self.state.elements.slots.is_empty();
        if let Some(c) = self.critical.filter(|c| slack && d.dt > SLACK_NOTE * c.dt) {
            notes.push(format!(
                "note: solver.dt = {:e} s is {:.2}x the linear critical step, and slack threads \
                 snapping taut are a stiffness that estimate does not see: the paper's slack \
                 deployment gains 5.2 % of its energy at 0.63x, 0.11 % at 0.31x and 0.10 % at \
                 0.25x, and blows up at 0.94x; use solver.dt <= {:.2e} s (0.25x) where the \
                 energy matters",
                d.dt,
                d.dt / c.dt,
                0.25 * c.dt
            ));
        }
        if let Some(c) = self.contact_step.filter(|c| d.dt > 0.5 * c.dt) {
            notes.push(format!(
                "note: solver.dt = {:e} s is {:.2}x the {} contact's explicit limit, which is \
                 that of one contact: several on one body raise the frequency (a sphere resting \
                 on a string at two points blows up at 0.9x); use solver.dt <= {:.2e} s (0.5x)",
                d.dt,
                d.dt / c.dt,
                c.pair,
                0.5 * c.dt
            ));
        }
        (!notes.is_empty()).then(|| notes.join("\n"))
    }

    /// Load, validate and build from a RON file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, Error> {
        Self::from_file_with(path, &[])
    }

    /// [`Simulation::from_file`] with fields set by their paths before the scene is validated
    /// (`snare run --set`, [`snare_engine::scene::set`]).
    pub fn from_file_with(
        path: impl AsRef<Path>,
        sets: &[snare_engine::scene::set::Set],
    ) -> Result<Self, Error> {
        let path = path.as_ref();
        snare_engine::scene::load_with(path, sets)
            .map_err(anyhow::Error::from)
            .and_then(|v| {
                Self::build_validated(v).with_context(|| format!("scene {}", path.display()))
            })
            .map_err(|e| Error::from_anyhow(e, Error::Scene))
    }

    /// Rebuild the simulation a checkpoint saved, ready to [`Simulation::run`] on from where
    /// it stopped (frames and snapshots continue too; call [`Simulation::set_checkpoints`] again to
    /// keep checkpointing).
    pub fn resume(path: &Path) -> Result<Self, Error> {
        Self::rebuild(path).map_err(|e| Error::from_anyhow(e, Error::Checkpoint))
    }

    /// [`Simulation::resume`]'s work.
    fn rebuild(path: &Path) -> Result<Self> {
        let mut c = Checkpoint::load(path)?;
        let mut sim = Self::build(c.scene.clone())
            .with_context(|| format!("checkpoint {}", path.display()))?;
        if let (Some(saved), Some(now)) = (c.cloud_crc, sim.cloud_crc)
            && now != saved
            && let Some(snare_engine::scene::Cloud::Csv { path: csv }) =
                c.scene.debris.as_ref().map(|d| &d.cloud)
        {
            bail!(
                "{}: the debris cloud {csv} has changed since the checkpoint was written: \
                 resume with the file the run started from",
                path.display()
            );
        }
        if c.q.len() != sim.state.q.len() || c.v.len() != sim.state.v.len() {
            bail!(
                "{}: the checkpoint has {} DOFs but its scene builds {}: damaged checkpoint",
                path.display(),
                c.q.len(),
                sim.state.q.len()
            );
        }
        let n = sim.state.q.len();
        let st = &c.stepper;
        let wrong = |v: &Option<Vec<f64>>| v.as_ref().is_some_and(|v| v.len() != n);
        if st.acc.len() != n || wrong(&st.pseudo) || wrong(&st.guess) {
            bail!(
                "{}: the checkpoint's stepper accelerations do not have the scene's {n} DOFs: \
                 damaged checkpoint",
                path.display()
            );
        }
        let slots = sim.state.n_slots();
        if let Some(&(i, j)) =
            (c.couplings.iter()).find(|&&(i, j)| i as usize >= slots || j as usize >= slots)
        {
            bail!(
                "{}: the checkpoint couples slots {i} and {j}, but its scene has {slots}: damaged \
                 checkpoint",
                path.display()
            );
        }
        let spheres = sim.state.particle_dofs().len();
        if c.anchor.as_ref().is_some_and(|a| a.len() != c.q.len())
            || c.sphere_anchor.as_ref().is_some_and(|a| a.len() != spheres)
        {
            bail!(
                "{}: the checkpoint's pair-search anchors do not match its scene's DOFs: damaged \
                 checkpoint",
                path.display()
            );
        }
        // A checkpoint is at the end of a step: `time` is `step · dt` (summed, so to round-off
        // far below half a step) and no later than the run's last step.
        if let Solver::Dynamic(d) = &sim.scene.solver {
            let n = (d.duration / d.dt).round().max(1.0) as usize;
            let at = c.run.step as f64 * d.dt;
            if c.run.step > n || !c.time.is_finite() || (c.time - at).abs() > 0.5 * d.dt {
                bail!(
                    "{}: the checkpoint is at t = {:e} s after step {} of {n}, which a run of dt \
                     = {:e} s reaches at t = {at:e} s: damaged checkpoint",
                    path.display(),
                    c.time,
                    c.run.step,
                    d.dt
                );
            }
        }
        // The frame writer is the simulation's from here (a resume into another folder moves
        // it, `FrameWriter::move_to`); the rest is put back when the run starts.
        sim.frames = c.frames.take();
        sim.resume = Some(Box::new(c));
        Ok(sim)
    }

    /// Put the saved run back: state, stepper, broadphase, estimator, observers, series.
    fn restore(&mut self, c: Checkpoint, stepper: &mut Stepper) -> Result<RunState> {
        self.state.time = c.time;
        self.state.q.copy_from_slice(&c.q);
        self.state.v.copy_from_slice(&c.v);
        if let (Some(tie), Some(slip)) = (self.state.tether.as_mut(), c.tether_slip) {
            tie.slip = slip;
        }
        if let Some((s, _, _)) = &c.stepper.newton_matrix
            && s.len() != self.assembler.matrix().len()
        {
            bail!(
                "the checkpoint's Newton matrix has {} entries, its pattern {}: damaged checkpoint",
                s.len(),
                self.assembler.matrix().len()
            );
        }
        stepper.restore(&c.stepper, c.time)?;
        if self.assembler.bodies.is_some() != c.bodies.is_some() {
            bail!("the checkpoint's rigid bodies do not match its scene's: damaged checkpoint");
        }
        if let (Some(b), Some(saved)) = (self.assembler.bodies.as_mut(), &c.bodies) {
            let n = self.state.bodies.len();
            let lengths = [
                saved.rotation.len(),
                saved.momentum.len(),
                saved.torques.len(),
            ];
            if lengths != [n; 3] {
                bail!("the checkpoint's rigid bodies are not its scene's {n}: damaged checkpoint");
            }
            self.state.bodies.rotation.clone_from(&saved.rotation);
            self.state.bodies.momentum.clone_from(&saved.momentum);
            b.torques.clone_from(&saved.torques);
            b.deepest = saved.deepest;
            b.grip = saved.grip;
        }
        if let (Some(contact), Some(anchor)) = (self.assembler.contact.as_mut(), &c.anchor) {
            let spheres = c.sphere_anchor.as_deref();
            contact
                .broadphase
                .restore_anchors(&self.state, anchor, spheres);
            if let Some((elements, spheres)) = c.pair_searches {
                contact.broadphase.element_searches = elements;
                contact.broadphase.sphere_searches = spheres;
            }
        }
        if let (Some(sc), Some(starts)) =
            (self.assembler.self_contact.as_mut(), &c.self_contact_starts)
        {
            sc.restore_warm_starts(&self.state, starts);
        }
        if let (Some(est), Some(x)) = (self.estimator.as_mut(), &c.estimator) {
            est.restore_iterate(x);
        }
        if let Some(w) = &c.run.winch {
            w.start(&mut self.state);
        }
        self.deployment = c.deployment;
        self.capture = c.capture;
        self.snapshots = c.snapshots;
        self.series = c.series;
        Ok(c.run)
    }

    /// Save the run at its current step to the planned file, and refresh the outputs beside it.
    fn write_checkpoint(&self, run: &RunState, stepper: &Stepper, start: Instant) -> Result<()> {
        let Some(plan) = &self.checkpoints else {
            return Ok(());
        };
        let c = self.checkpoint(run, stepper, start);
        c.save(&plan.path)?;
        if let Some(dir) = &plan.outputs {
            let report = self.report(&c.run, stepper, RunStatus::Running, None);
            self.write_outputs(dir, &self.summarize(&report, start))?;
        }
        Ok(())
    }

    /// The run at its current step, as a checkpoint.
    fn checkpoint(&self, run: &RunState, stepper: &Stepper, start: Instant) -> Checkpoint {
        let mut run = run.clone();
        run.wall_s += start.elapsed().as_secs_f64();
        let anchors = (self.assembler.contact.as_ref()).map(|c| c.broadphase.anchors());
        Checkpoint {
            format: FORMAT,
            version: env!("CARGO_PKG_VERSION").to_string(),
            scene: self.scene.clone(),
            time: self.state.time,
            q: self.state.q.clone(),
            v: self.state.v.clone(),
            stepper: stepper.save(),
            couplings: self.assembler.couplings().to_vec(),
            anchor: anchors.map(|(a, _)| a.to_vec()),
            sphere_anchor: anchors.map(|(_, s)| s.to_vec()),
            estimator: self.estimator.as_ref().map(|e| e.iterate().to_vec()),
            deployment: self.deployment.clone(),
            capture: self.capture.clone(),
            snapshots: self.snapshots.clone(),
            frames: self.frames.clone(),
            series: self.series.clone(),
            run,
            pair_searches: (self.assembler.contact.as_ref())
                .map(|c| (c.broadphase.element_searches, c.broadphase.sphere_searches)),
            cloud_crc: self.cloud_crc,
            tether_slip: self.state.tether.as_ref().map(|t| t.slip),
            self_contact_starts: (self.assembler.self_contact.as_ref()).map(|s| s.warm_starts()),
            bodies: (self.assembler.bodies.as_ref()).map(|b| SavedBodies {
                rotation: self.state.bodies.rotation.clone(),
                momentum: self.state.bodies.momentum.clone(),
                torques: b.torques.clone(),
                deepest: b.deepest,
                grip: b.grip,
            }),
        }
    }

    /// Run a dynamic scene until simulated time `t` (or its end) and pause there: the next
    /// `run_until`, [`Simulation::run`] or [`Simulation::run_with`] continues from that step,
    /// with results identical to an uninterrupted run. The summary's status is `paused` until
    /// the end is reached. A NaN `t` is an error (it would never be reached, and the run would
    /// go on to its end unasked).
    pub fn run_until(
        &mut self,
        t: f64,
        observer: &mut dyn FnMut(&Sample<'_>),
    ) -> Result<RunSummary, Error> {
        if t.is_nan() {
            return Err(Error::Usage(
                "run_until: the pause time is NaN; give a time in seconds".into(),
            ));
        }
        self.run_paused(Pause::At(t), observer)
    }

    /// Run `steps` more steps of a dynamic scene (fewer if its end comes first) and pause, as
    /// [`Simulation::run_until`] does: a run advanced in pieces gives the results of one run
    /// to the bit. A static scene is solved whole.
    pub fn advance(
        &mut self,
        steps: usize,
        observer: &mut dyn FnMut(&Sample<'_>),
    ) -> Result<RunSummary, Error> {
        self.run_paused(Pause::Steps(steps), observer)
    }

    /// [`Simulation::run_with`] that pauses at `pause`.
    fn run_paused(
        &mut self,
        pause: Pause,
        observer: &mut dyn FnMut(&Sample<'_>),
    ) -> Result<RunSummary, Error> {
        self.until = Some(pause);
        let result = self.run_with(observer);
        self.until = None;
        result
    }

    /// Run the scene's solver to the end (or on from where a paused or interrupted run
    /// stopped). A dynamic run that blows up (non-finite state, energy
    /// growth, Newton failure at the smallest step) returns [`Error::Run`], which carries the
    /// summary of the part that ran; [`Simulation::series`] holds its (finite) rows. A run
    /// that is over (complete or failed) does not start again: that call is an error.
    pub fn run(&mut self) -> Result<RunSummary, Error> {
        self.run_with(&mut |_| {})
    }

    /// [`Simulation::run`] with an observer of one's own, called at every output sample of a
    /// dynamic run with the packed state (read only), the row just recorded (columns as in
    /// [`Simulation::series`]'s header) and the step counters.
    pub fn run_with(&mut self, observer: &mut dyn FnMut(&Sample<'_>)) -> Result<RunSummary, Error> {
        self.run_inner(observer)
            .map_err(|e| Error::from_anyhow(e, Error::Usage))
    }

    /// [`Simulation::run_with`]'s work.
    fn run_inner(&mut self, observer: &mut dyn FnMut(&Sample<'_>)) -> Result<RunSummary> {
        if let Some(status) = self.ended {
            bail!(
                "scene {}: its run is over ({}); build a new Simulation (from_scene, from_file, \
                 resume) to run it again",
                self.scene.name,
                if status == RunStatus::Failed {
                    "failed"
                } else {
                    "complete"
                }
            );
        }
        let start = Instant::now();
        let report = match self.scene.solver.clone() {
            Solver::Static(params) => {
                let initial = self.energies_now();
                let solving = self.assembler.timers.around();
                let rep = solve_static(&mut self.state, &mut self.assembler, &params, &self.stop);
                self.assembler.timers.stop_around(Stage::Integrate, solving);
                self.state.write_back(&mut self.world);
                let status = match &rep {
                    Ok(r) if r.interrupted => RunStatus::Interrupted,
                    Ok(_) => RunStatus::Complete,
                    Err(_) => RunStatus::Failed,
                };
                // (An interrupted solve may be run again, from its last iterate.)
                self.ended = (status != RunStatus::Interrupted).then_some(status);
                let rep = rep?;
                DynamicReport {
                    status,
                    steps: rep.iterations,
                    kinetic: 0.0,
                    initial,
                    energies: rep.energies,
                    critical_min: None,
                    newton: None,
                    failure: None,
                    warnings: vec![],
                    audit: None,
                    wall_before_s: 0.0,
                    winch_trigger_s: None,
                    units_fired_s: None,
                }
            }
            Solver::Dynamic(d) => self.run_dynamic(&d, observer, start)?,
        };
        if matches!(report.status, RunStatus::Complete | RunStatus::Failed) {
            self.ended = Some(report.status);
        }
        let summary = self.summarize(&report, start);
        match report.failure {
            Some(message) => Err(RunFailed {
                message,
                summary: Box::new(summary),
            }
            .into()),
            None => Ok(summary),
        }
    }

    /// Energies of the current state (one residual evaluation).
    fn energies_now(&mut self) -> Energies {
        let mut scratch = vec![0.0; self.state.n_dofs()];
        self.assembler
            .residual(&self.state, 1.0, &mut scratch, None)
    }

    /// The summary of a run (or of the part of it that ran so far).
    fn summarize(&self, report: &DynamicReport, start: Instant) -> RunSummary {
        let tether = self.tether();
        let integrator = match &self.scene.solver {
            Solver::Static(_) => "static_newton",
            Solver::Dynamic(d) => d.integrator.name(),
        };
        let q0 = &self.q_initial;
        let loaded_nodes = self
            .scene
            .loads
            .iter()
            .map(|l| {
                let s = self.state.thread_nodes[l.at.thread][l.at.node];
                let d = State::slot(&self.state.q, s) - State::slot(q0, s);
                NodeDisplacement {
                    thread: l.at.thread,
                    node: l.at.node,
                    displacement: d.to_array(),
                }
            })
            .collect();
        let asm = &self.assembler;
        let energies = report.energies;
        RunSummary {
            scene: self.scene.name.clone(),
            integrator: integrator.to_string(),
            status: report.status,
            failure: report.failure.clone(),
            warnings: report.warnings.clone(),
            steps: report.steps,
            sim_time_s: self.state.time,
            wall_time_s: report.wall_before_s + start.elapsed().as_secs_f64(),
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
            pair_searches: asm.contact.as_ref().map(|c| PairSearches {
                element_sphere: c.broadphase.element_searches,
                sphere_sphere: c.broadphase.sphere_searches,
            }),
            dofs: self.state.n_dofs(),
            elements: self.state.elements.slots.len(),
            critical_step_s: self.critical.map(|c| c.dt),
            contact_step: self.contact_step,
            critical_step_min_s: report.critical_min,
            omega_max_rad_s: self.critical.map(|c| c.omega_max),
            newton_iterations: report.newton.map(|n| n.total_iterations),
            rejected_steps: report.newton.map(|n| n.rejected),
            newton_factorizations: report.newton.map(|n| n.factorizations),
            newton_backtracks: report.newton.map(|n| n.backtracks),
            newton_projections: report.newton.map(|n| n.projections),
            initial_axial_energy_j: report.initial.axial,
            initial_bending_energy_j: report.initial.bending,
            deployment: self.deployment.as_ref().map(|d| d.metrics()),
            capture: self.capture.as_ref().map(|c| c.metrics()),
            winch_trigger_s: report.winch_trigger_s,
            units_fired_s: report.units_fired_s,
            tether_tension_n: tether.map(|t| t.tension),
            tether_paid_out_m: tether.map(|t| t.paid_out),
            bodies: (self.bodies())
                .map(|b| BodyEnd {
                    center: b.center.to_array(),
                    velocity: b.velocity.to_array(),
                    angular_velocity: b.angular_velocity.to_array(),
                })
                .collect(),
            axial_energy_j: energies.axial,
            bending_energy_j: energies.bending,
            kinetic_energy_j: report.kinetic,
            max_tension_n: energies.max_tension,
            audit: report.audit,
            loaded_nodes,
            provenance: self.provenance.clone(),
        }
    }

    fn run_dynamic(
        &mut self,
        d: &DynamicSolver,
        observer: &mut dyn FnMut(&Sample<'_>),
        start: Instant,
    ) -> Result<DynamicReport> {
        let (dt, every) = (d.dt, d.output_every);
        let resume = self.resume.take();
        if let Some(c) = &resume {
            // The pattern the interrupted run had grown to, before the stepper sizes matrices.
            self.assembler.restore_couplings(&self.state, &c.couplings);
        }
        // The corner units' feedback decides before the first forces are formed.
        let hold = match &resume {
            Some(c) => c.run.hold,
            None => {
                let held = (self.scene.net.as_ref()).and_then(|n| n.bullets?.thrust?.hold);
                held.zip(self.deployment.as_ref())
                    .map(|(h, d)| HoldWatch::new(h, &self.state, d))
            }
        };
        if let Some(h) = &hold {
            h.apply(&mut self.state);
        }
        let mut stepper = Stepper::new(d.integrator, &self.state, &mut self.assembler)?;
        stepper.set_newton(d.newton, d.max_substeps);
        let n = (d.duration / dt).round().max(1.0) as usize;
        let mut run = match resume {
            Some(c) => self.restore(*c, &mut stepper)?,
            None => self.start_run(&mut stepper, dt, observer)?,
        };
        run.hold = hold;
        // The explicit limit shrinks as tension stiffens the thread: refresh it 20 times a run,
        // but at most every REFRESH_MIN_STEPS steps (an estimate costs up to hundreds of
        // residual-sized products: in a short run of a big scene it would cost more than the
        // steps).
        let refresh = d
            .integrator
            .is_explicit()
            .then_some((n / 20).max(REFRESH_MIN_STEPS));
        // Energy checks cost one mass product: every 10 steps (a blow-up needs dozens of steps
        // to matter, and a non-finite energy is checked at once). Implicit schemes too: with
        // three evaluations a step (the Exudyn cantilever at 1e-4 s) the check was 4 % of a run.
        let check_every = every.min(10);
        let mut next_checkpoint = self
            .checkpoints
            .as_ref()
            .map(|c| c.next_after(self.state.time + 0.5 * dt));
        let mut status = RunStatus::Complete;
        let mut failure = None;
        while run.step < n {
            // Checked before a step, so a pause at `t` that is already reached takes none.
            let pause = match self.until {
                Some(Pause::At(t)) => self.state.time + 0.5 * dt >= t,
                Some(Pause::Steps(left)) => left == 0,
                None => false,
            };
            if pause {
                status = RunStatus::Paused;
                break;
            }
            let step = run.step + 1;
            let t0 = self.state.time;
            let stepping = self.assembler.timers.around();
            let stepped = stepper.step(&mut self.state, &mut self.assembler, dt);
            self.assembler
                .timers
                .stop_around(Stage::Integrate, stepping);
            if let Err(e) = stepped {
                failure = Some(format!(
                    "run stopped in step {step} of {n} (from t = {t0:.6e} s, dt = {dt:e} s): {e}; {}",
                    hotspot(&self.state)
                ));
                break;
            }
            run.step = step;
            if let Some(w) = run.winch.as_mut() {
                let contact = self.assembler.contact.as_ref();
                w.observe(&mut self.state, contact, self.deployment.as_ref());
            }
            if let (Some(h), Some(d)) = (run.hold.as_mut(), self.deployment.as_ref()) {
                h.observe(&mut self.state, dt, d);
            }
            if let Some(Pause::Steps(left)) = self.until.as_mut() {
                *left -= 1;
            }
            let en = stepper.energies();
            let watched = self.assembler.timers.start();
            let powers = self.assembler.powers(&self.state, stepper.acceleration());
            run.audit.integrate(&en, powers, dt);
            if let Some(t) = run.tunnel.as_mut() {
                t.observe(&self.state, dt);
            }
            if let (Some(w), Some(sc)) = (run.depth.as_mut(), &self.assembler.self_contact) {
                w.observe(sc, &self.state);
            }
            if let Some(s) = self.snapshots.as_mut() {
                s.observe(&self.state, dt, self.capture.as_mut());
            }
            self.assembler.timers.stop(Stage::Observe, watched);
            let output = step % every == 0 || step == n;
            if output || step % check_every == 0 || !en.potential().is_finite() {
                let ke = self.observe(&mut stepper);
                if let Err(why) = run.guard.check(ke, &en, run.audit.supplied_work()) {
                    failure = Some(self.diagnose(&why, step, n, dt, run.critical_min));
                    break;
                }
                run.kinetic = ke;
                run.audit.observe(ke, &en);
                if output {
                    let sample = SampleInfo {
                        step,
                        steps: n,
                        dt,
                        newton_iterations: stepper.newton_counters().map(|n| n.last_iterations),
                    };
                    self.record(ke, &en, sample, observer)?;
                }
            }
            if let (Some(r), Some(est)) = (refresh, self.estimator.as_mut())
                && step % r == 0
            {
                let start = self.assembler.timers.start();
                let c = est.estimate(&self.state);
                run.critical_min = run.critical_min.map(|m| m.min(c.dt));
                self.assembler.timers.stop(Stage::Observe, start);
            }
            let stop = self.stop.load(Ordering::Relaxed);
            if let Some(next) = next_checkpoint
                && (self.state.time + 0.5 * dt >= next || stop)
            {
                let written = self.assembler.timers.start();
                self.write_checkpoint(&run, &stepper, start)?;
                self.assembler.timers.stop(Stage::Output, written);
                next_checkpoint = self
                    .checkpoints
                    .as_ref()
                    .map(|c| c.next_after(self.state.time + 0.5 * dt));
            }
            if stop && run.step < n {
                status = RunStatus::Interrupted;
                break;
            }
        }
        if failure.is_some() {
            status = RunStatus::Failed;
        } else if status != RunStatus::Complete {
            // Keep the run in memory so that the next call continues it.
            self.resume = Some(Box::new(self.checkpoint(&run, &stepper, start)));
        }
        self.state.write_back(&mut self.world);
        Ok(self.report(&run, &stepper, status, failure))
    }

    /// The first sample of a fresh run: initial energies, guard, audit, the row at t = 0.
    fn start_run(
        &mut self,
        stepper: &mut Stepper,
        dt: f64,
        observer: &mut dyn FnMut(&Sample<'_>),
    ) -> Result<RunState> {
        let ke = self.observe(stepper);
        let en = stepper.energies();
        if let Some(s) = self.snapshots.as_mut() {
            s.observe(&self.state, dt, self.capture.as_mut());
        }
        let momenta = self
            .isolated()
            .then(|| self.momenta_with(stepper.mass_slots()));
        let sample = SampleInfo {
            step: 0,
            steps: 0,
            dt,
            newton_iterations: None,
        };
        self.record(ke, &en, sample, observer)?;
        // Energy below this is round-off or the step's own resolution: a thousand times what
        // rounding `q` holds, or `½ h² q̈₀ᵀ M q̈₀`, the kinetic energy one step of the initial
        // forces gives from rest. The second covers a step far longer than an axial period,
        // where rounded strains are forces that generalized-α's first step turns into 1/16 of
        // that energy (its velocity overshoot, `h q̈₀/4`, in a mode with `ω h ≫ 1`): a thread
        // at rest with EA = 1e13 N, stopped at step 1 for 1e-11 J before this floor.
        let mut tmp = vec![0.0; self.state.n_dofs()];
        let impulse = dt
            * dt
            * self
                .assembler
                .kinetic_energy(stepper.mass_slots(), stepper.acceleration(), &mut tmp);
        let floor = (ROUNDOFF_MARGIN * self.state.roundoff_energy()).max(impulse);
        Ok(RunState {
            step: 0,
            initial: en,
            kinetic: ke,
            guard: EnergyGuard::new(ke, &en, floor),
            depth: self
                .assembler
                .self_contact
                .as_ref()
                .map(|_| DepthWatch::default()),
            tunnel: {
                let touch = self.assembler.self_contact.is_some();
                (self.assembler.contact.is_some() || touch)
                    .then(|| TunnelWatch::new(&self.state, touch))
            },
            critical_min: self.critical.map(|c| c.dt),
            audit: AuditState::new(
                ke,
                &en,
                self.assembler.powers(&self.state, stepper.acceleration()),
                stepper.displacement(),
                momenta,
                floor,
            ),
            wall_s: 0.0,
            winch: (self.scene.drawstring.as_ref())
                .and_then(|d| WinchWatch::new(d.trigger, d.start)),
            hold: None,
        })
    }

    /// Whether nothing outside acts on the scene (no supports, gravity, loads or thrusters),
    /// so its momenta are conserved and audited.
    fn isolated(&self) -> bool {
        !self.state.fixed.iter().any(|f| *f)
            && matches!(self.scene.gravity, snare_engine::gravity::Gravity::None)
            && self.scene.loads.is_empty()
            && self.state.thrusters.is_empty()
    }

    /// What the run loop hands back to [`Simulation::run_with`].
    fn report(
        &self,
        run: &RunState,
        stepper: &Stepper,
        status: RunStatus,
        failure: Option<String>,
    ) -> DynamicReport {
        let energies = stepper.energies();
        let momenta = run
            .audit
            .momenta
            .map(|_| self.momenta_with(stepper.mass_slots()));
        let mut audit = run.audit.finish(run.kinetic, &energies, momenta);
        if self.scene.contact.friction > 0.0 {
            // Friction on spheres without spin turns their orbital angular momentum (the
            // torque a sphere's spin would take): not a conserved quantity of the model.
            audit.angular_momentum_drift_n_m_s = None;
        }
        let mut warnings = self.start_warnings.clone();
        warnings.extend(run.tunnel.iter().filter_map(TunnelWatch::warning));
        warnings.extend(run.depth.iter().filter_map(DepthWatch::warning));
        if let (Some(b), Solver::Dynamic(d)) = (&self.assembler.bodies, &self.scene.solver) {
            warnings.extend(b.warnings(d.dt));
        }
        warnings.extend(audit.warning());
        let tunnelled = self.capture.as_ref().map_or(0, |c| c.metrics().tunnelled);
        if tunnelled > 0 {
            warnings.push(format!(
                "capture: {tunnelled} spheres crossed the net through mesh cells too small for \
                 them (a cell's threads shorter than a sphere's circumference: contact missed \
                 them); reduce solver.dt or stiffen the contact"
            ));
        }
        DynamicReport {
            status,
            steps: run.step,
            kinetic: run.kinetic,
            initial: run.initial,
            energies,
            critical_min: run.critical_min,
            newton: stepper.newton_counters(),
            failure,
            warnings,
            audit: Some(audit),
            wall_before_s: run.wall_s,
            winch_trigger_s: run.winch.and_then(|w| w.seen_at),
            units_fired_s: run.hold.map(|h| h.fired_s),
        }
    }

    /// Kinetic energy now, timed as observation.
    fn observe(&mut self, stepper: &mut Stepper) -> f64 {
        let start = self.assembler.timers.start();
        let ke = stepper.kinetic_energy(&self.state, &self.assembler);
        self.assembler.timers.stop(Stage::Observe, start);
        ke
    }

    fn record(
        &mut self,
        ke: f64,
        en: &Energies,
        info: SampleInfo,
        observer: &mut dyn FnMut(&Sample<'_>),
    ) -> Result<()> {
        let mut row = vec![
            self.state.time,
            ke,
            en.axial,
            en.bending,
            en.potential(),
            ke + en.potential(),
            en.max_tension,
        ];
        let measured = self.assembler.timers.start();
        if let Some(d) = self.deployment.as_mut() {
            let (ratio, travel) = d.observe(&self.state);
            row.extend([ratio, travel]);
            if let Some(s) = self.snapshots.as_mut() {
                s.observe_area(&self.state, ratio, self.capture.as_mut());
            }
        }
        if let Some(c) = self.capture.as_mut() {
            row.push(c.observe(&self.state) as f64);
        }
        if self.state.drawstring.is_some() {
            row.extend([en.drawstring_tension, en.drawstring_length]);
        }
        if self.state.tether.is_some() {
            row.extend([en.tether_tension, en.tether_length, en.tether_paid_out]);
        }
        if let Some(sc) = &self.assembler.self_contact {
            row.push(sc.contacts.len() as f64);
        }
        if let Some(b) = &self.assembler.bodies {
            row.push(b.contacts as f64);
        }
        self.assembler.timers.stop(Stage::Observe, measured);
        if let Some(f) = self.frames.as_mut() {
            let written = self.assembler.timers.start();
            let contact = self.assembler.contact.as_ref();
            f.observe(&self.state, info.dt, self.capture.as_mut(), contact)?;
            self.assembler.timers.stop(Stage::Output, written);
        }
        self.state.write_back(&mut self.world);
        observer(&Sample {
            state: &self.state,
            row: &row,
            step: info.step,
            steps: info.steps,
            dt: info.dt,
            newton_iterations: info.newton_iterations,
        });
        self.series.rows.push(row);
        Ok(())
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
        // The tighter of the threads' linear limit and the contact's, each with what it does
        // not see and a remedy of its own.
        let threads = critical.filter(|c| c.is_finite()).map(|c| {
            let unseen = "slack threads snapping taut, contact onsets";
            (
                c,
                "the explicit critical step".to_string(),
                unseen,
                String::new(),
            )
        });
        let contact = self.contact_step.map(|c| {
            let what = format!("the {} contact's explicit limit", c.pair);
            let unseen = "several contacts on one body, slack threads snapping taut";
            let lower = format!(", lower {}", penalty_field(&self.scene, c.pair).0);
            (c.dt, what, unseen, lower)
        });
        let limit = [threads, contact]
            .into_iter()
            .flatten()
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let advice = match (&self.scene.solver, limit) {
            (Solver::Dynamic(d), Some((c, what, _, penalty)))
                if d.integrator.is_explicit() && dt > 0.9 * c =>
            {
                format!(
                    "{what} is about {c:.3e} s (dt/critical = {:.2}): reduce solver.dt below \
                     {:.2e} s{penalty} or use an implicit integrator",
                    dt / c,
                    0.9 * c
                )
            }
            // Below the linear limits the energy came from what a linearization does not see:
            // slack threads snapping taut (a stiffness that switches on), contact onsets (a
            // sphere cradled by a string at two points blows up at 0.9× of one contact's
            // limit): advising "below 0.9×" there would send the user round in circles.
            (Solver::Dynamic(d), Some((c, what, unseen, _))) if d.integrator.is_explicit() => {
                format!(
                    "dt is within {what} of about {c:.3e} s (dt/critical = {:.2}), so the energy \
                 came from what that linear limit does not see ({unseen}): halve solver.dt (to \
                 {:.2e} s) or use an implicit integrator",
                    dt / c,
                    0.5 * dt
                )
            }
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
    /// `L = Σ_k e_k × (M v)_k` over all slots, plus the rigid bodies' spins. Both hold for the consistent cable mass because it
    /// is a scalar matrix times I₃ (`∫ r × ṙ ρA dx = Σ_kj M_kj e_k × ė_j`).
    pub fn momenta(&self) -> (Vec3, Vec3) {
        self.momenta_with(&self.assembler.mass_slots(&self.state))
    }

    /// [`Simulation::momenta`] with the mass's slot-level values at hand (a run's, from its
    /// stepper: assembling another copy at the run's end was the peak of a big cloud's memory).
    fn momenta_with(&self, mass: &[f64]) -> (Vec3, Vec3) {
        let st = &self.state;
        let mut mv = vec![0.0; st.n_dofs()];
        self.assembler.pattern.mul_mass(mass, &st.v, &mut mv);
        let (mut p, mut l) = (Vec3::ZERO, Vec3::ZERO);
        for s in 0..st.n_slots() {
            let f = State::slot(&mv, s as u32);
            if st.slot_kind[s] == SlotKind::Position {
                p += f;
            }
            l += State::slot(&st.q, s as u32).cross(f);
        }
        (p, l + st.bodies.spin())
    }

    /// The hecs world the state was packed from, written back at every sample and at the end
    /// of a run ([`State::write_back`]): query a node's, bullet's or sphere's `Position` and
    /// `Velocity` by its entity.
    pub fn world(&self) -> &snare_engine::hecs::World {
        &self.world
    }

    /// The packed state now.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The assembler: pattern, gravity, schedule, contact system and stage timers.
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }

    /// The packed state and the assembler, to drive the systems directly (a custom stepper,
    /// a Jacobian check) or to set initial conditions the scene cannot express. The checks
    /// made when the simulation was built (the explicit-step refusal and its critical-step
    /// estimate) are not made again, and the world is stale until the next sample writes the
    /// state back.
    pub fn parts_mut(&mut self) -> (&mut State, &mut Assembler) {
        (&mut self.state, &mut self.assembler)
    }

    /// The time series recorded so far (columns in its header).
    pub fn series(&self) -> &TimeSeries {
        &self.series
    }

    /// The time series, taking the simulation apart (a sweep keeps the series, not the state).
    pub fn into_series(self) -> TimeSeries {
        self.series
    }

    /// The explicit critical step of the threads estimated at the initial state (dynamic
    /// scenes).
    pub fn critical(&self) -> Option<CriticalStep> {
        self.critical
    }

    /// The explicit limit penalty contact sets (dynamic scenes with debris): a bound the
    /// threads' estimate cannot see, since no contact is closed when it runs.
    pub fn contact_step(&self) -> Option<ContactStep> {
        self.contact_step
    }

    /// Which spheres the net encloses now, in the cloud's order (scenes with a net and debris;
    /// the capture count's test, [`CaptureObserver::captured`]), without recording a sample.
    pub fn captured_now(&mut self) -> Option<Vec<bool>> {
        let state = &self.state;
        self.capture.as_mut().map(|c| c.captured(state))
    }

    /// The flag that stops a dynamic run or a static solve cleanly: set it (from a signal
    /// handler or another thread) and the run returns after the current step or Newton
    /// iteration with status `interrupted`, its outputs valid, and a checkpoint if
    /// [`Simulation::set_checkpoints`] set a plan.
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.stop)
    }

    /// The checkpoint plan, if any.
    pub fn checkpoints(&self) -> Option<&CheckpointPlan> {
        self.checkpoints.as_ref()
    }

    /// Write checkpoints during the next dynamic run (`None`: none).
    pub fn set_checkpoints(&mut self, plan: Option<CheckpointPlan>) {
        self.checkpoints = plan;
    }

    /// The ParaView frame writer, if any (a resumed run carries on its predecessor's).
    pub fn frames_mut(&mut self) -> Option<&mut FrameWriter> {
        self.frames.as_mut()
    }

    /// Write ParaView frames during the next dynamic run (`None`: none).
    pub fn set_frames(&mut self, mut frames: Option<FrameWriter>) {
        if let Some(f) = frames.as_mut() {
            f.provenance = Some(self.provenance.clone());
        }
        self.frames = frames;
    }

    /// The snapshot schedule, if any.
    pub fn snapshots(&self) -> Option<&SnapshotSchedule> {
        self.snapshots.as_ref()
    }

    /// Take snapshots during the next dynamic run (`None`: none).
    pub fn set_snapshots(&mut self, snapshots: Option<SnapshotSchedule>) {
        self.snapshots = snapshots;
    }

    /// The scene this simulation was built from (to run another, change a copy and build a
    /// new simulation from it: [`Simulation::from_scene`] checks it again).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The position and velocity of node `node` of thread `thread` (m, m/s), if it has one.
    pub fn node(&self, thread: usize, node: usize) -> Option<(Vec3, Vec3)> {
        let &s = self.state.thread_nodes.get(thread)?.get(node)?;
        Some((State::slot(&self.state.q, s), State::slot(&self.state.v, s)))
    }

    /// The axial tension (N) at the point `xi ∈ [0, 1]` of each element of thread `thread`, in
    /// order along it ([`snare_engine::ancf::CableElement::tension_at`]: with the strain its
    /// axial rule defines; 0 where a slack thread is slack; empty for a mass–spring thread or
    /// no such thread).
    pub fn thread_tension(&self, thread: usize, xi: f64) -> Vec<f64> {
        let st = &self.state;
        if thread + 1 >= st.elements.starts.len() {
            return vec![];
        }
        st.elements
            .of_thread(thread)
            .map(|el| {
                let kind = &st.element_kinds[st.elements.kind[el] as usize];
                kind.cable.tension_at(&st.gather(&st.q, el), xi)
            })
            .collect()
    }

    /// Every debris sphere now, in the cloud's order.
    pub fn spheres(&self) -> impl Iterator<Item = SphereNow> + '_ {
        let p = &self.state.particles;
        (p.slots.iter().zip(&p.id).zip(&p.radius)).map(|((&s, &id), &radius)| SphereNow {
            id,
            radius,
            position: State::slot(&self.state.q, s),
            velocity: State::slot(&self.state.v, s),
        })
    }

    /// Every rigid body now, in the scene's order (none without `rigid`).
    pub fn bodies(&self) -> impl Iterator<Item = BodyNow> + '_ {
        let b = &self.state.bodies;
        (0..b.len()).map(move |k| {
            let center = State::slot(&self.state.q, b.slots[k]);
            let (orientation, origin) = b.shape_pose(k, center);
            BodyNow {
                center,
                velocity: State::slot(&self.state.v, b.slots[k]),
                orientation,
                origin,
                angular_velocity: b.angular_velocity(k),
                angular_momentum: b.momentum[k],
            }
        })
    }

    /// Every bullet's position and velocity now (m, m/s), in the net's corner order.
    pub fn bullets(&self) -> impl Iterator<Item = (Vec3, Vec3)> + '_ {
        (self.state.bullets.iter())
            .map(|&s| (State::slot(&self.state.q, s), State::slot(&self.state.v, s)))
    }

    /// The tether now: chaser, knot, tension and lengths (`None` without one).
    pub fn tether(&self) -> Option<TetherNow> {
        let tie = self.state.tether.as_ref()?;
        let s = tie.evaluate(&self.state);
        let [a, b] = tie.slots;
        Some(TetherNow {
            chaser: State::slot(&self.state.q, a),
            chaser_velocity: State::slot(&self.state.v, a),
            knot: State::slot(&self.state.q, b),
            tension: s.law.tension,
            length: s.length,
            paid_out: s.rest,
        })
    }

    /// The thread–sphere contacts of the last force evaluation (none without debris).
    pub fn thread_contacts(&self) -> &[ThreadContact] {
        self.assembler
            .contact
            .as_ref()
            .map_or(&[], |c| &c.thread_contacts)
    }

    /// The thread–thread contacts of the last force evaluation (none without
    /// `contact.self_contact`): each pair of elements, their closest points, gap and normal.
    pub fn self_contacts(&self) -> &[ThreadPair] {
        (self.assembler.self_contact.as_ref()).map_or(&[], |c| &c.contacts)
    }

    /// Write the resolved scene `scene.ron` ([`crate::provenance`]), `timeseries.csv` and then
    /// `summary.json` into `dir`, each atomically: a `summary.json` is always beside its own
    /// series or a newer one.
    pub fn write_outputs(&self, dir: &Path, summary: &RunSummary) -> Result<(), Error> {
        // The series first: a summary is then never beside an older series (a second signal
        // during the writes left a summary saying "interrupted" and no series).
        (|| {
            write_atomic(&dir.join("scene.ron"), self.resolved.as_bytes())?;
            write_atomic(
                &dir.join("timeseries.csv"),
                self.series.to_csv()?.as_bytes(),
            )?;
            write_atomic(&dir.join("summary.json"), summary.to_json().as_bytes())
        })()
        .map_err(|e| Error::from_anyhow(e, Error::Io))
    }
}

/// The empty time series of a dynamic run, its header filled (so an observer or an embedder
/// knows the columns before the run): time, the energies, the largest tension, and the
/// deployment's and the capture's columns where the scene has them, and the drawstring's and
/// the tether's where `scene` has one.
fn dynamic_series(deployment: bool, capture: bool, scene: &Scene) -> TimeSeries {
    let mut columns = vec![
        ("time", "s"),
        ("kinetic_energy", "J"),
        ("axial_energy", "J"),
        ("bending_energy", "J"),
        ("potential_energy", "J"),
        ("total_energy", "J"),
        ("max_tension", "N"),
    ];
    if deployment {
        columns.extend([("area_ratio", "1"), ("travel", "m")]);
    }
    if capture {
        columns.push(("captured", "1"));
    }
    if scene.drawstring.is_some() {
        columns.extend([("drawstring_tension", "N"), ("drawstring_length", "m")]);
    }
    if scene.tether.is_some() {
        columns.extend([
            ("tether_tension", "N"),
            ("tether_length", "m"),
            ("tether_paid_out", "m"),
        ]);
    }
    if Schedule::for_scene(scene).has(Stage::SelfContact) {
        columns.push(("self_contacts", "1"));
    }
    if scene.rigid.is_some() {
        columns.push(("body_contacts", "1"));
    }
    TimeSeries::new(&columns)
}

/// The implicit integrators as a way round an explicit limit, where the scene can take them
/// (rigid bodies step explicitly only).
fn implicit_hint(scene: &Scene) -> &'static str {
    match scene.rigid {
        None => ", or an implicit integrator (newmark, generalized_alpha),",
        Some(_) => ",",
    }
}

/// The scene field that sets the stiffness of a `pair` contact, and its value as written.
fn penalty_field(scene: &Scene, pair: ContactPair) -> (&'static str, String) {
    match (pair, scene.contact.thread) {
        (ContactPair::ThreadSphere, ThreadContactModel::Distributed { penalty, .. }) => {
            ("contact.thread.penalty", format!("{penalty:e} N/m²"))
        }
        (ContactPair::ThreadBody, _) => (
            "rigid.thread_penalty",
            format!(
                "{:e} N/m²",
                scene.rigid.as_ref().map_or(0.0, |r| r.thread_penalty)
            ),
        ),
        (ContactPair::SphereBody | ContactPair::BodyBody, _) => (
            "rigid.penalty",
            format!("{:e} N/m", scene.rigid.as_ref().map_or(0.0, |r| r.penalty)),
        ),
        (ContactPair::ThreadThread, _) => (
            "contact.self_contact.penalty",
            format!(
                "{:e} N/m",
                scene.contact.self_contact.map_or(0.0, |s| s.penalty)
            ),
        ),
        _ => (
            "contact.penalty",
            format!("{:e} N/m", scene.contact.penalty),
        ),
    }
}
