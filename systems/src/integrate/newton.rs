//! What the implicit steppers (generalized-α, energy–momentum) share: the Newton matrix with
//! the mass it is built on, its factorization, and the sub-stepping that rejects a step whose
//! Newton does not converge and halves it.

use crate::assembly::{Assembler, Energies};
use crate::integrate::implicit::{ImplicitError, NewtonCounters};
use crate::schedule::Stage;
use crate::solve::linear::{Cholesky, NewtonSolver};
use snare_engine::Real;
use snare_engine::scene::{DEFAULT_MAX_SUBSTEPS, NewtonMethod};
use snare_engine::state::State;

/// The Newton matrix `S` of an implicit step, the Jacobians it is formed from and the mass
/// matrix, all in the assembler's pattern order, and `S`'s factorization.
pub struct NewtonMatrix {
    /// The mass matrix (the first term of every Newton matrix).
    pub mass: Vec<Real>,
    /// Its slot-level values `m` (`M = m ⊗ I₃`: its products).
    pub mass_slots: Vec<Real>,
    /// The factorization of the last matrix factored.
    pub solver: NewtonSolver,
    /// The stiffness Jacobian `K`.
    pub k: Vec<Real>,
    /// The damping Jacobian `C`.
    pub c: Vec<Real>,
    /// The Newton matrix.
    pub s: Vec<Real>,
    /// The step the factored matrix was built for (`None`: none valid).
    pub factored_for: Option<Real>,
    /// `max |S|` of the factored matrix (the round-off floor's scale).
    pub s_max: Real,
}

impl NewtonMatrix {
    /// The matrices of `st`'s pattern, and the initial acceleration `−M⁻¹ r` with the energies
    /// of that evaluation.
    pub fn new(
        st: &State,
        asm: &mut Assembler,
    ) -> Result<(Self, Vec<Real>, Energies), ImplicitError> {
        let mass = asm.mass(st);
        let mut solver = NewtonSolver::new(&asm.pattern);
        solver.factor(&mass).map_err(|e| ImplicitError::Factor {
            time: st.time,
            source: e,
        })?;
        let mut acc = vec![0.0; st.n_dofs()];
        let energies = asm.residual(st, 1.0, &mut acc, None);
        acc.iter_mut().for_each(|a| *a = -*a);
        solver.solve(&mut acc);
        let matrices = NewtonMatrix {
            mass_slots: asm.pattern.scalar_part(&mass),
            mass,
            solver,
            k: asm.matrix(),
            c: asm.matrix(),
            s: asm.matrix(),
            factored_for: None,
            s_max: 0.0,
        };
        Ok((matrices, acc, energies))
    }

    /// New matrices and symbolic analyses after contact extended the pattern.
    pub fn rebuild(&mut self, st: &State, asm: &Assembler, counters: &mut NewtonCounters) {
        self.mass = asm.mass(st);
        self.mass_slots = asm.pattern.scalar_part(&self.mass);
        self.solver = NewtonSolver::new(&asm.pattern);
        self.k = asm.matrix();
        self.c = asm.matrix();
        self.s = asm.matrix();
        self.factored_for = None;
        counters.pattern_rebuilds += 1;
    }

    /// Factor `s`, formed for the step `h`: its fixed DOFs' rows made identity, an indefinite
    /// symmetric matrix without its elements' negative stiffness
    /// ([`Assembler::remove_negative_stiffness`]), so that Cholesky solves it, and LU only if
    /// that fails too.
    pub fn factor(
        &mut self,
        asm: &mut Assembler,
        h: Real,
        t0: Real,
        counters: &mut NewtonCounters,
    ) -> Result<(), ImplicitError> {
        asm.pattern.apply_fixed(&mut self.s, 1.0);
        let start = asm.timers.start();
        let mut factored = self.solver.cholesky(&self.s);
        if factored == Cholesky::Indefinite && asm.remove_negative_stiffness(&mut self.s) > 0 {
            counters.projections += 1;
            factored = self.solver.cholesky(&self.s);
        }
        let result = if factored == Cholesky::Factored {
            Ok(())
        } else {
            self.solver.lu(&self.s)
        };
        asm.timers.stop(Stage::Solve, start);
        result.map_err(|e| ImplicitError::Factor {
            time: t0,
            source: e,
        })?;
        counters.factorizations += 1;
        self.factored_for = Some(h);
        Ok(())
    }

    /// The kept matrix a checkpoint saves: its values, its step and its `max |S|`.
    pub fn save(&self) -> Option<(Vec<Real>, Real, Real)> {
        self.factored_for.map(|h| (self.s.clone(), h, self.s_max))
    }

    /// Factor a saved kept matrix again at time `time` (none: no matrix is kept).
    pub fn restore(
        &mut self,
        saved: Option<&(Vec<Real>, Real, Real)>,
        time: Real,
    ) -> Result<(), ImplicitError> {
        self.factored_for = None;
        if let Some((s, h, s_max)) = saved {
            self.s.copy_from_slice(s);
            self.solver
                .factor(&self.s)
                .map_err(|e| ImplicitError::Factor { time, source: e })?;
            (self.factored_for, self.s_max) = (Some(*h), *s_max);
        }
        Ok(())
    }
}

/// What an implicit scheme's Newton iterations and sub-steps are allowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Tolerance on the residual relative to the larger of its inertia and force parts.
    pub residual_tolerance: Real,
    /// Tolerance on the position increment relative to `1 + |q|∞` (`q` at the step's start).
    pub increment_tolerance: Real,
    /// Iterations (line-search cuts included) before a step is rejected; 20 by default
    /// (generalized-α's modified Newton on the deployment scene's first 0.05 s at 1e-4 s: 12
    /// rejected 9 % of the steps, 20 2.6 %, 30 1.6 % with more iterations in all).
    pub max_iterations: usize,
    /// The smallest sub-step tried before giving up (s).
    pub min_step: Real,
    /// The most sub-steps, accepted and rejected, one step may take
    /// ([`snare_engine::scene::DynamicSolver::max_substeps`]): a scene whose Newton converges
    /// only far below the step would otherwise grind through millions of them before it
    /// reached the end of one step or the smallest sub-step.
    pub max_substeps: usize,
    /// Full or modified Newton.
    pub method: NewtonMethod,
}

impl NewtonSettings {
    /// The defaults, with Newton's method `method`.
    pub fn new(method: NewtonMethod) -> Self {
        NewtonSettings {
            residual_tolerance: 1e-6,
            increment_tolerance: 1e-10,
            max_iterations: 20,
            min_step: 1e-12,
            max_substeps: DEFAULT_MAX_SUBSTEPS,
            method,
        }
    }
}

/// An implicit scheme's single step, which [`advance`] repeats, halves and grows.
pub trait Substeps {
    /// One step of size `h`; `Ok(false)` if Newton did not converge (state restored).
    fn try_step(
        &mut self,
        st: &mut State,
        asm: &mut Assembler,
        h: Real,
    ) -> Result<bool, ImplicitError>;
    /// The step size is about to change (a scheme with memory of the last step resets it).
    fn step_changes(&mut self) {}
    /// What the iterations have counted so far.
    fn counters(&mut self) -> &mut NewtonCounters;
    /// What the iterations and sub-steps are allowed.
    fn settings(&self) -> &NewtonSettings;
    /// The relative residual the last failing step reached.
    fn last_residual(&self) -> Real;
}

/// Advance `scheme` by `h`, ending exactly at `st.time + h`: a step whose Newton does not
/// converge is rejected (the state restored) and halved; after 4 accepted steps it doubles
/// again, up to `h`. Below the scheme's smallest step, or after its
/// [`NewtonSettings::max_substeps`] sub-steps, the run stops with an error. Returns the number of
/// sub-steps taken.
pub fn advance(
    scheme: &mut impl Substeps,
    st: &mut State,
    asm: &mut Assembler,
    h: Real,
) -> Result<usize, ImplicitError> {
    let target = st.time + h;
    let mut sub = h;
    let (t0, mut taken, mut attempts) = (st.time, 0, 0);
    let settings = *scheme.settings();
    while st.time < target - 1e-12 * h {
        if attempts == settings.max_substeps {
            return Err(ImplicitError::TooManySubsteps {
                time: t0,
                h,
                step: sub,
                attempts,
            });
        }
        attempts += 1;
        let trial = sub.min(target - st.time);
        if scheme.try_step(st, asm, trial)? {
            taken += 1;
            let c = scheme.counters();
            c.successes += 1;
            if c.successes >= 4 && sub < h {
                sub = (2.0 * sub).min(h);
                c.successes = 0;
                scheme.step_changes();
            }
        } else {
            let c = scheme.counters();
            c.rejected += 1;
            c.successes = 0;
            sub *= 0.5;
            scheme.step_changes();
            if sub < settings.min_step {
                return Err(ImplicitError::NoConvergence {
                    time: st.time,
                    step: sub,
                    residual: scheme.last_residual(),
                    iterations: settings.max_iterations,
                });
            }
        }
    }
    st.time = target;
    Ok(taken)
}
