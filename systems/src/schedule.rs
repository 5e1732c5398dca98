//! The order of the systems, written once (like avian's schedule), which of them a scene needs,
//! and per-stage wall-clock timers (like rapier's counters).

use snare_engine::scene::{Scene, ThreadKind};

/// The stages of one evaluation of the equations of motion, then of the step around it, in
/// execution order: [`Stage::ALL`] is the order [`crate::assembly::Assembler::residual`] runs
/// them in (a loop over it), and the order of the timers in a summary. A stage a scene does not
/// need is not scheduled (see [`Schedule::for_scene`]). The force stages add into one residual
/// in this order, so it is also the order of its sums (the bits of a result).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stage {
    /// The contact broadphase: the element BVH (parry) refit and the sphere cell grid, pairs
    /// searched again only past the skin (scenes with debris).
    Broadphase,
    /// The thread–sphere narrowphase: the candidate pairs' kept proofs, boxes and closest
    /// points, the contacts picked in pair order (scenes with debris).
    Narrowphase,
    /// Internal forces of every cable element: axial, bending (unless `none`), damping (if
    /// `α > 0`), and their Jacobians when an implicit method asks.
    ElementResidual,
    /// Forces of the springs of mass–spring threads (and their Jacobians).
    SpringForces,
    /// The closing drawstring's pull on its rings (and its Jacobian); scenes with one.
    Drawstring,
    /// The main tether's pull on its chaser and knot (and its Jacobian); scenes with one.
    Tether,
    /// Gravity on elements (Gauss points) and point masses; skipped for `gravity: none`.
    Gravity,
    /// Contact forces: the narrowphase's thread–sphere contacts and the sphere–sphere pairs
    /// (penalty springs, dashpots, friction and their Jacobians).
    ContactForces,
    /// Thread–thread contact (`contact.self_contact`): the element pairs searched past the
    /// skin, their closest points, penalty springs, dashpots, friction and Jacobians.
    SelfContact,
    /// Rigid bodies' contact with the threads, the spheres and each other (penalty forces and
    /// the bodies' torques); scenes with `rigid`.
    Bodies,
    /// Dead point loads; skipped when a scene has none.
    Loads,
    /// The corner units' thrust on the bullets; scenes with thrusters.
    Thrust,
    /// The linear solves of the integrator or static solver.
    Solve,
    /// The rest of a step (or of a static solve): the integrator's vector updates, Newton
    /// norms and matrix sums, pattern growth (each step's time less the stages timed inside
    /// it), so that the stages together account for the whole run.
    Integrate,
    /// Metrics and time series: the energy checks, the recorded samples (deployment and
    /// capture metrics included), the explicit step's refreshed limit, and each step's watches
    /// (the audit's contact power, the tunnelling watch, snapshots).
    Observe,
    /// Files written while the run steps: frames and checkpoints, each written atomically and
    /// made durable (`fsync`). Apart from `observe`, so that the time of the integration alone
    /// is the wall time less this one.
    Output,
}

impl Stage {
    /// All stages in order.
    pub const ALL: [Stage; 16] = [
        Stage::Broadphase,
        Stage::Narrowphase,
        Stage::ElementResidual,
        Stage::SpringForces,
        Stage::Drawstring,
        Stage::Tether,
        Stage::Gravity,
        Stage::ContactForces,
        Stage::SelfContact,
        Stage::Bodies,
        Stage::Loads,
        Stage::Thrust,
        Stage::Solve,
        Stage::Integrate,
        Stage::Observe,
        Stage::Output,
    ];

    /// A short name for summaries.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Broadphase => "broadphase",
            Stage::Narrowphase => "narrowphase",
            Stage::ElementResidual => "element_forces",
            Stage::SpringForces => "spring_forces",
            Stage::Drawstring => "drawstring",
            Stage::Tether => "tether",
            Stage::Gravity => "gravity",
            Stage::ContactForces => "contact_forces",
            Stage::SelfContact => "self_contact",
            Stage::Bodies => "bodies",
            Stage::Loads => "loads",
            Stage::Thrust => "thrust",
            Stage::Solve => "solve",
            Stage::Integrate => "integrate",
            Stage::Observe => "observe",
            Stage::Output => "output",
        }
    }
}

/// The stages a scene runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schedule {
    stages: Vec<Stage>,
}

impl Schedule {
    /// Only the stages `scene` needs (no threads: no thread forces; a debris cloud alone is a
    /// sphere-packing problem).
    pub fn for_scene(scene: &Scene) -> Self {
        let threads = scene.has_threads();
        let stages = Stage::ALL
            .into_iter()
            .filter(|s| match s {
                Stage::ElementResidual => threads && scene.thread.model == ThreadKind::Ancf,
                Stage::SpringForces => threads && scene.thread.model == ThreadKind::MassSpring,
                Stage::Broadphase | Stage::Narrowphase | Stage::ContactForces => {
                    scene.debris.is_some()
                }
                Stage::SelfContact => threads && scene.contact.self_contact.is_some(),
                Stage::Bodies => scene.rigid.is_some(),
                Stage::Drawstring => scene.drawstring.is_some(),
                Stage::Tether => scene.tether.is_some(),
                Stage::Gravity => scene.gravity.is_active(),
                Stage::Loads => !scene.loads.is_empty(),
                Stage::Thrust => (scene.net.as_ref())
                    .is_some_and(|n| n.bullets.is_some_and(|b| b.thrust.is_some())),
                _ => true,
            })
            .collect();
        Schedule { stages }
    }

    /// Whether `stage` runs.
    pub fn has(&self, stage: Stage) -> bool {
        self.stages.contains(&stage)
    }

    /// The scheduled stages in order.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }
}

/// Accumulated wall time per stage. A stage call is timed by two raw readings of `quanta`'s
/// clock (the CPU's time-stamp counter where it is invariant, calibrated once per process
/// against the OS clock; the OS clock where it is not), summed as ticks and scaled when read:
/// ~17 ns a reading on the Intel VM against ~33 ns for `Instant::now` with its `Duration`
/// arithmetic, and a small implicit system times three stages an evaluation (the timers were
/// 17 % of the 8-element Exudyn cantilever's run, docs/performance.md).
#[derive(Debug, Clone)]
pub struct StageTimers {
    clock: quanta::Clock,
    ticks: [u64; Stage::ALL.len()],
}

impl Default for StageTimers {
    fn default() -> Self {
        StageTimers {
            clock: quanta::Clock::new(),
            ticks: [0; Stage::ALL.len()],
        }
    }
}

/// A reading of [`StageTimers`]' clock, for [`StageTimers::stop`].
#[derive(Debug, Clone, Copy)]
pub struct Started(u64);

/// A reading of [`StageTimers`]' clock and of the ticks of every stage so far, for
/// [`StageTimers::stop_around`].
#[derive(Debug, Clone, Copy)]
pub struct Around {
    start: Started,
    nested: u64,
}

impl StageTimers {
    /// Time `f` as part of `stage`.
    pub fn time<T>(&mut self, stage: Stage, f: impl FnOnce() -> T) -> T {
        let start = self.start();
        let out = f();
        self.stop(stage, start);
        out
    }

    /// Start timing work that [`StageTimers::time`] cannot wrap (it borrows what owns the
    /// timers).
    pub fn start(&self) -> Started {
        Started(self.clock.raw())
    }

    /// Add the time since `start` to `stage`.
    pub fn stop(&mut self, stage: Stage, start: Started) {
        // Saturating: counters of two cores that disagree never subtract below zero.
        self.ticks[stage as usize] += self.clock.raw().saturating_sub(start.0);
    }

    /// Start timing work that contains timed stages (a step: its forces and solves).
    pub fn around(&self) -> Around {
        Around {
            start: self.start(),
            nested: self.ticks.iter().sum(),
        }
    }

    /// Add to `stage` the time since `around` less that of the stages timed since.
    pub fn stop_around(&mut self, stage: Stage, around: Around) {
        let nested = self.ticks.iter().sum::<u64>().saturating_sub(around.nested);
        let all = self.clock.raw().saturating_sub(around.start.0);
        self.ticks[stage as usize] += all.saturating_sub(nested);
    }

    /// Seconds spent in each stage so far.
    pub fn seconds(&self) -> Vec<(Stage, f64)> {
        Stage::ALL
            .iter()
            .map(|&s| (s, self.clock.delta(0, self.ticks[s as usize]).as_secs_f64()))
            .collect()
    }
}
