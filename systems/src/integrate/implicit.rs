//! Generalized-α (Chung & Hulbert 1993, in the Arnold & Brüls 2007 form for `M q̈ + r = 0`)
//! with full Newton on the analytic Jacobian. Newmark's average-acceleration rule is the
//! special case `ρ∞ = 1`; `ρ∞ < 1` damps the highest (spurious axial) modes, `ρ∞ = 0` most.
//!
//! ```text
//! αm = (2ρ∞ - 1)/(ρ∞ + 1),  αf = ρ∞/(ρ∞ + 1),  γ = 1/2 + αf - αm,  β = (γ + 1/2)²/4
//! (1-αm) a' + αm a = (1-αf) q̈' + αf q̈
//! q' = q + h v + h² (1/2 - β) a + h² β a'        v' = v + h (1-γ) a + h γ a'
//! M q̈' + r(q', v', t+h) = 0                      (solved for q̈' by Newton)
//! ```
//!
//! Newton matrix (scaled by `1/β'`): `M/β' + (γ'/β') C + K`, with `β' = h² β (1-αf)/(1-αm)` and
//! `γ' = h γ (1-αf)/(1-αm)`. The symbolic analyses
//! ([`crate::solve::linear::NewtonSolver`]'s Cholesky and LU) are reused for every iteration of
//! every step; the matrix is kept and factored by [`NewtonMatrix`].
//! A step is accepted when an iterate's residual `|M q̈' + r| ≤ 1e-6 max(|M q̈'|, |r|) + f` and
//! an increment `|Δq|∞ ≤ 1e-10 (1 + |q|∞)` (`q` at the step's start) are both within tolerance
//! (the defaults of [`NewtonSettings`]): the
//! iterate the increment leads to, not evaluated again, when the increment is the one solved
//! from that residual and the residual not the predictor's (the usual end: the residual passes
//! one solve before the increment does, and the evaluation of the last iterate was a quarter of
//! a step's at 1e-4 s on the Exudyn cantilever); the iterate itself when the increment is the
//! one that led to it. The forces, energies and contact states a step reports are therefore
//! those of its last evaluated iterate, within the increment tolerance of the accepted state,
//! and the next step's predictor is that iterate too (`q̈' = q̈` to the same tolerance), whose
//! `M q̈'` was formed (tests/dynamics.rs: a stiff thread at rest, why not the predictor).
//! (Hairer & Wanner's estimate of the remaining error, `θ/(1-θ) |Δq|∞` for
//! the observed contraction `θ`, against the same tolerance saved a quarter of the iterations
//! on the Exudyn cantilever but let the Newton error grow to the discretization error on the
//! stiff paper thread: energy error 2e-7 → 6e-6 at twice the critical step, docs/tradeoff.md.)
//! Here `f = 10 ε (1 + |q|∞) max|S| √n` is the residual that round-off
//! of `q` alone leaves: for stiff threads on fine meshes (the paper's Kevlar at 0.05 m elements)
//! `1e-6` of the inertia/gravity scale is below it, and Newton would stagnate there. A step that
//! does not converge in [`NewtonSettings::max_iterations`] is **rejected**: the state is restored and the step
//! halved; after 4 accepted steps it doubles again, up to the nominal step. Below `min_step` the
//! run stops with an error. On a step-size change the pseudo-acceleration `a` is reset to `q̈`
//! (first order for that one step).
//!
//! **Globalization.** Two safeguards make Newton converge on slack, folded nets, where the
//! plain iteration did not (the 5 m capture at `generalized_alpha(rho_inf: 0)`, 1e-4 s: its
//! first 0.1 s went from 70 s, 1,118 rejected steps, to ~2 s; docs/performance.md):
//! - an indefinite Newton matrix (the nonlinear bending laws on a thread folded to a fraction
//!   of its length) is factored with each element's negative stiffness removed
//!   ([`crate::assembly::projection`]), so Cholesky, not LU, solves it and the increment
//!   descends the step's incremental potential `Φ(q̈') = ½ q̈'ᵀ M q̈' + U(q')/β'`, whose
//!   gradient is the residual's conservative part;
//! - a line search undoes an increment after which both the residual's norm and `Φ` (beyond
//!   Armijo's bound) grew: one from a kept matrix is solved again from where it started with
//!   a fresh matrix, a fresh one is halved (at most to 1/16). A thread snapping taut in the
//!   step is what needs it: from the matrix of its slack state Newton overshoots by metres.
//!
//! Both change the path to a step's solution, never the tolerances it must meet.
//!
//! **Modified Newton** (the default, [`NewtonMethod::Modified`]): the factored Newton matrix is
//! kept across iterations and steps, and the residual is evaluated without Jacobians; the
//! matrix is refreshed (Jacobians, assembly, factorization) when an iteration reduces the
//! residual by less than [`REFRESH_RATIO`], when the step size differs from the one it was
//! built for, after a rejected step, and when contact extends the pattern. The converged
//! answer meets the same two tolerances as full Newton's.

use crate::assembly::{Assembler, Energies, Jacobians};
use crate::integrate::newton::{self, NewtonMatrix, NewtonSettings, Substeps};
use crate::integrate::stepper::StepperState;
use crate::schedule::Stage;
use crate::solve::linear::SolveError;
use snare_engine::Real;
use snare_engine::math::{Lanes, dot_lanes, max_abs_lanes};
use snare_engine::scene::NewtonMethod;
use snare_engine::state::State;

/// Why an implicit step failed for good.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ImplicitError {
    /// Newton failed even at the smallest step allowed.
    #[error(
        "Newton did not converge at t = {time:.6e} s even with the step cut to {step:.3e} s \
         (residual {residual:.3e} after {iterations} iterations); the scene is probably \
         unstable or far too stiff: check loads, supports and material values"
    )]
    NoConvergence {
        /// Time at the start of the failing step (s).
        time: Real,
        /// Step size tried last (s).
        step: Real,
        /// Relative residual reached.
        residual: Real,
        /// Iterations used.
        iterations: usize,
    },
    /// Newton needed more sub-steps than [`NewtonSettings::max_substeps`] for one step: it
    /// converges only at steps so small that the run would not end.
    #[error(
        "Newton needed more than {attempts} sub-steps to advance one step of {h:.3e} s from \
         t = {time:.6e} s (cut to {step:.3e} s): the scene is far too stiff for this step, or \
         unstable; reduce solver.dt, or check loads, supports and material values (the limit \
         is solver.max_substeps)"
    )]
    TooManySubsteps {
        /// Time at the start of the step (s).
        time: Real,
        /// The step (s).
        h: Real,
        /// The sub-step tried last (s).
        step: Real,
        /// Sub-steps tried, accepted and rejected.
        attempts: usize,
    },
    /// A linear solve failed.
    #[error("Newton matrix could not be factored at t = {time:.6e} s: {source}")]
    Factor {
        /// Time (s).
        time: Real,
        /// faer's error.
        source: SolveError,
    },
}

/// What Newton's iterations count (saved by checkpoints).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NewtonCounters {
    /// Newton iterations of the last accepted step.
    pub last_iterations: usize,
    /// Steps rejected so far.
    pub rejected: usize,
    /// Newton iterations so far (accepted and rejected steps).
    pub total_iterations: usize,
    /// Times contact forced a new sparsity pattern (and a new symbolic factorization).
    pub pattern_rebuilds: usize,
    /// Newton matrices assembled and factored so far.
    pub factorizations: usize,
    /// Increments the line search undid (halved, or solved again with a fresh matrix).
    #[serde(default)]
    pub backtracks: usize,
    /// Newton matrices that were indefinite and lost their elements' negative stiffness.
    #[serde(default)]
    pub projections: usize,
    /// Accepted steps since the step was last cut (4 let it grow again).
    pub successes: usize,
}

/// Per-step work buffers (DOF-sized).
struct Scratch {
    q0: Vec<Real>,
    v0: Vec<Real>,
    pseudo0: Vec<Real>,
    /// The parts of `q'` and `v'` that do not depend on the unknown `q̈'`.
    q_base: Vec<Real>,
    v_base: Vec<Real>,
    x: Vec<Real>,
    dx: Vec<Real>,
    /// The iterate the last solved increment started from, and that increment (the line
    /// search's segment).
    x_prev: Vec<Real>,
    step: Vec<Real>,
}

/// The generalized-α parameters `αm, αf, γ, β`.
#[derive(Clone, Copy)]
struct Coefficients {
    am: Real,
    af: Real,
    gamma: Real,
    beta: Real,
}

impl Coefficients {
    /// `a'` from `(1-αm) a' + αm a = (1-αf) q̈' + αf q̈`: the weights of `q̈'`, `q̈` and `a`.
    fn pseudo_weights(&self) -> [Real; 3] {
        let i = 1.0 / (1.0 - self.am);
        [(1.0 - self.af) * i, self.af * i, -self.am * i]
    }
}

/// Modified Newton refreshes the Newton matrix when an iteration leaves more than this fraction
/// of the previous residual.
pub const REFRESH_RATIO: Real = 0.25;

/// Armijo's sufficient-decrease fraction of the line search.
const ARMIJO: Real = 1e-4;

/// The line search halves an increment at most until this fraction of it is left.
const MIN_FRACTION: Real = 1.0 / 16.0;

/// The round-off floor of the residual is `ROUND_OFF_FACTOR · ε · (1 + |q|∞) · max|S| · √n`:
/// the force error of representing `q` to working precision, with a margin of 10.
const ROUND_OFF_FACTOR: Real = 10.0;

/// Generalized-α stepping over a packed state.
pub struct GeneralizedAlpha {
    co: Coefficients,
    /// What Newton and the sub-steps are allowed.
    pub settings: NewtonSettings,
    /// The Newton matrix, its Jacobians, the mass matrix and the factorization.
    newton: NewtonMatrix,
    acc: Vec<Real>,
    pseudo: Vec<Real>,
    r: Vec<Real>,
    tmp: Vec<Real>,
    /// The next step's predictor: the last evaluated iterate of the accepted step (`acc`
    /// itself, or the iterate one increment within tolerance before it).
    guess: Vec<Real>,
    /// `M guess`, when `mass_guess_known`: formed by the iteration that evaluated `guess`
    /// (one mass product of the ~4 a step at 1e-4 s).
    mass_guess: Vec<Real>,
    mass_guess_known: bool,
    /// Step-start copies and Newton unknowns, kept so a step allocates nothing.
    scratch: Scratch,
    last_residual: Real,
    /// Energies at the current state.
    pub energies: Energies,
    /// What the iterations have counted so far.
    pub counters: NewtonCounters,
}

impl GeneralizedAlpha {
    /// The acceleration at the last accepted state.
    pub fn acceleration(&self) -> &[Real] {
        &self.acc
    }

    /// Set up for spectral radius `rho_inf ∈ [0, 1]` and compute the initial acceleration.
    pub fn new(st: &State, asm: &mut Assembler, rho_inf: Real) -> Result<Self, ImplicitError> {
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 + alpha_f - alpha_m;
        let beta = 0.25 * (gamma + 0.5) * (gamma + 0.5);
        let n = st.n_dofs();
        let (newton, acc, energies) = NewtonMatrix::new(st, asm)?;
        Ok(GeneralizedAlpha {
            co: Coefficients {
                am: alpha_m,
                af: alpha_f,
                gamma,
                beta,
            },
            settings: NewtonSettings::new(NewtonMethod::Full),
            pseudo: acc.clone(),
            guess: acc.clone(),
            acc,
            newton,
            r: vec![0.0; n],
            tmp: vec![0.0; n],
            mass_guess: vec![0.0; n],
            mass_guess_known: false,
            scratch: Scratch {
                q0: vec![0.0; n],
                v0: vec![0.0; n],
                pseudo0: vec![0.0; n],
                q_base: vec![0.0; n],
                v_base: vec![0.0; n],
                x: vec![0.0; n],
                dx: vec![0.0; n],
                x_prev: vec![0.0; n],
                step: vec![0.0; n],
            },
            last_residual: 0.0,
            energies,
            counters: NewtonCounters::default(),
        })
    }

    /// Advance by `h` (or by smaller sub-steps if Newton needs them), ending exactly at
    /// `st.time + h`; on a step-size change the pseudo-acceleration `a` is reset to `q̈`.
    /// Returns the number of sub-steps taken.
    pub fn step(
        &mut self,
        st: &mut State,
        asm: &mut Assembler,
        h: Real,
    ) -> Result<usize, ImplicitError> {
        newton::advance(self, st, asm, h)
    }

    /// The accelerations, energies and counters a checkpoint saves.
    pub fn save(&self) -> StepperState {
        StepperState {
            acc: self.acc.clone(),
            pseudo: Some(self.pseudo.clone()),
            guess: Some(self.guess.clone()),
            energies: self.energies,
            counters: Some(self.counters),
            newton_matrix: self.newton.save(),
        }
    }

    /// Continue from a saved state at time `time` (refactoring modified Newton's kept matrix).
    pub fn restore(&mut self, saved: &StepperState, time: Real) -> Result<(), ImplicitError> {
        self.acc.copy_from_slice(&saved.acc);
        self.guess
            .copy_from_slice(saved.guess.as_deref().unwrap_or(&saved.acc));
        self.mass_guess_known = false;
        if let Some(p) = &saved.pseudo {
            self.pseudo.copy_from_slice(p);
        }
        self.energies = saved.energies;
        self.counters = saved.counters.unwrap_or_default();
        self.newton.restore(saved.newton_matrix.as_ref(), time)
    }

    /// Kinetic energy of `st`.
    pub fn kinetic_energy(&mut self, st: &State, asm: &Assembler) -> Real {
        asm.kinetic_energy(&self.newton.mass_slots, &st.v, &mut self.tmp)
    }

    /// The mass matrix's slot-level values (the assembler's current pattern order).
    pub fn mass_slots(&self) -> &[Real] {
        &self.newton.mass_slots
    }
}

impl Substeps for GeneralizedAlpha {
    fn try_step(
        &mut self,
        st: &mut State,
        asm: &mut Assembler,
        h: Real,
    ) -> Result<bool, ImplicitError> {
        let co = self.co;
        let (g, b) = (co.gamma, co.beta);
        let n = st.n_dofs();
        let t0 = st.time;
        let Scratch {
            q0,
            v0,
            pseudo0,
            q_base,
            v_base,
            x,
            dx,
            x_prev,
            step,
        } = &mut self.scratch;
        q0.copy_from_slice(&st.q);
        v0.copy_from_slice(&st.v);
        pseudo0.copy_from_slice(&self.pseudo);
        // Predictor: q̈' = q̈ (its last evaluated iterate).
        x.copy_from_slice(&self.guess);
        let [wx, wa, wp] = co.pseudo_weights();
        // q' = q + h v + h² ((1/2 - β) a + β a') and v' = v + h ((1-γ) a + γ a') with
        // a' = wx q̈' + wa q̈ + wp a: linear in q̈', `q_base + β' q̈'` and `v_base + γ' q̈'`.
        let (bp, gp) = (h * h * b * wx, h * g * wx);
        for i in 0..n {
            let known = wa * self.acc[i] + wp * pseudo0[i];
            q_base[i] = q0[i] + h * v0[i] + h * h * ((0.5 - b) * pseudo0[i] + b * known);
            v_base[i] = v0[i] + h * ((1.0 - g) * pseudo0[i] + g * known);
        }
        // The increments' scale, `1 + |q|∞` at the step's start.
        let q_scale = 1.0 + max_abs_lanes(q0);
        // q', v' of the unknown q̈' = x + dx, x first advanced by dx (`None`: x itself, the
        // predictor): two zipped passes, which vectorize (one indexed loop with the increment
        // optional inside kept its bounds checks and ran scalar).
        let advance = |st: &mut State, x: &mut [Real], dx: Option<&[Real]>| {
            if let Some(dx) = dx {
                x.iter_mut().zip(dx).for_each(|(x, dx)| *x += dx);
            }
            let qv = st.q.iter_mut().zip(st.v.iter_mut());
            let bases = q_base.iter().zip(v_base.iter());
            for (((q, v), (qb, vb)), x) in qv.zip(bases).zip(x.iter()) {
                *q = qb + bp * x;
                *v = vb + gp * x;
            }
        };
        advance(st, x, None);
        let inv_bp = 1.0 / bp;
        st.time = t0 + h;
        let mut previous = Real::INFINITY;
        // The increment that led to the current iterate (none to the predictor).
        let mut last_dq = Real::INFINITY;
        // The residual norm at `x_prev`, and the fraction of `step` the current iterate took.
        let (mut last_norm, mut fraction) = (Real::INFINITY, 1.0);
        // `Φ` at `x_prev` and its derivative along `step`.
        let (mut phi_prev, mut slope) = (Real::INFINITY, 0.0);
        // Whether that increment was solved with a matrix formed at `x_prev`.
        let mut fresh_step = false;
        // Once converged: the evaluations made and whether `guess`'s mass product was known.
        let mut accepted = None;
        for it in 1..=self.settings.max_iterations {
            self.counters.total_iterations += 1;
            if asm.ensure_contact_pattern(st) {
                // Contact reached new slot pairs: matrices and symbolic analyses in the new pattern.
                self.newton.rebuild(st, asm, &mut self.counters);
                self.mass_guess_known = false;
            }
            // Full Newton takes a new matrix for every iterate that will be solved from, not for
            // one that its increment already accepts (a factorization the step would not use).
            let settled = last_dq <= self.settings.increment_tolerance * q_scale;
            let refresh = (self.settings.method == NewtonMethod::Full && !settled)
                || self.newton.factored_for != Some(h);
            self.energies = asm.residual(
                st,
                1.0,
                &mut self.r,
                refresh.then_some(Jacobians {
                    stiffness: &mut self.newton.k,
                    damping: Some(&mut self.newton.c),
                    contact: true,
                }),
            );
            // The predictor's product was formed when it was evaluated.
            let known = it == 1 && self.mass_guess_known;
            if !known {
                asm.pattern
                    .mul_mass(&self.newton.mass_slots, x, &mut self.tmp);
            }
            let mass_x = if known { &self.mass_guess } else { &self.tmp };
            // One pass: the norms of r and M q̈', their sum, its norm, and the Newton
            // right-hand side -(M q̈' + r)/β' (solved below unless this iterate is accepted).
            // Four DOFs at a time, each sum in four lanes (three running sums were three chains
            // of dependent additions over every DOF).
            let (mut rr, mut mm, mut ss) = (Lanes::ZERO, Lanes::ZERO, Lanes::ZERO);
            let (r4, r_tail) = self.r.as_chunks_mut::<4>();
            let (m4, m_tail) = mass_x.as_chunks::<4>();
            let (d4, d_tail) = dx.as_chunks_mut::<4>();
            for ((r, m), d) in r4.iter_mut().zip(m4).zip(d4) {
                let (rv, mv) = (Lanes::new(*r), Lanes::new(*m));
                let sv = rv + mv;
                rr += rv * rv;
                mm += mv * mv;
                ss += sv * sv;
                *r = sv.to_array();
                *d = (-sv * inv_bp).to_array();
            }
            let total = |l: Lanes| {
                let l = l.to_array();
                (l[0] + l[1]) + (l[2] + l[3])
            };
            let (mut rr, mut mm, mut ss) = (total(rr), total(mm), total(ss));
            for ((r, m), d) in r_tail.iter_mut().zip(m_tail).zip(d_tail) {
                rr += *r * *r;
                mm += m * m;
                *r += m;
                ss += *r * *r;
                *d = -*r * inv_bp;
            }
            let scale = rr.max(mm).sqrt().max(Real::MIN_POSITIVE);
            // A line search: an increment that made both the residual's norm and the step's
            // incremental potential `Φ = ½ q̈'ᵀ M q̈' + U(q')/β'` (whose gradient is the
            // residual's conservative part) grow beyond Armijo's bound is undone. (A thread
            // snapping taut within the step: from a matrix in which it was slack Newton
            // overshoots by metres and, unchecked, wanders; the norm alone also rejects the
            // good steps across the slack law's kink, where Φ is C¹ but the residual is not.)
            // One solved with a kept matrix is solved again with a fresh one from where it
            // started; a fresh one is halved.
            let norm = ss.sqrt();
            let phi = 0.5 * dot_lanes(x, mass_x) + self.energies.potential() * inv_bp;
            let armijo = phi_prev + ARMIJO * fraction * slope;
            if norm > last_norm && phi > armijo && fraction > MIN_FRACTION {
                fraction = if fresh_step { 0.5 * fraction } else { 0.0 };
                x.copy_from_slice(x_prev);
                dx.iter_mut()
                    .zip(step.iter())
                    .for_each(|(d, s)| *d = fraction * s);
                advance(st, x, Some(dx));
                last_dq = Real::INFINITY;
                self.newton.factored_for = None;
                self.counters.backtracks += 1;
                continue;
            }
            if refresh {
                // Two loops: the sum vectorizes and the maximum runs in lanes (one loop with a
                // running maximum was a scalar chain, a sixth of this function's time).
                let nm = &mut self.newton;
                let damping = gp / bp;
                for (s, ((m, c), k)) in nm.s.iter_mut().zip(nm.mass.iter().zip(&nm.c).zip(&nm.k)) {
                    *s = m / bp + c * damping + k;
                }
                nm.s_max = max_abs_lanes(&nm.s);
                nm.factor(asm, h, t0, &mut self.counters)?;
            }
            // The residual cannot fall below what round-off of q alone produces.
            let floor =
                ROUND_OFF_FACTOR * Real::EPSILON * q_scale * self.newton.s_max * (n as Real).sqrt();
            let res = ss.sqrt() / (scale + floor / self.settings.residual_tolerance);
            self.last_residual = res;
            let converged = res <= self.settings.residual_tolerance;
            if converged && settled {
                self.guess.copy_from_slice(x);
                accepted = Some((it, known));
                break;
            }
            // A stale matrix that converges slowly is refreshed for the next iteration.
            if !refresh && res > REFRESH_RATIO * previous {
                self.newton.factored_for = None;
            }
            previous = res;
            let solver = &mut self.newton.solver;
            asm.timers.time(Stage::Solve, || solver.solve(dx));
            // (A NaN entry is skipped here: a NaN iterate shows in the next residual.)
            let dq = bp * max_abs_lanes(dx);
            if !dq.is_finite() || !res.is_finite() {
                break;
            }
            // Not from the predictor: on a scene at rest every step would end there, the
            // predictor would stay the first step's guess, and the energies reported would be
            // a guess's (a stiff thread at rest: 1e-18 J of strain against the state's 1e-22 J,
            // growth to the energy guard).
            if it > 1 && converged && dq <= self.settings.increment_tolerance * q_scale {
                // The evaluated iterate is the next predictor; the step ends one increment on.
                self.guess.copy_from_slice(x);
                advance(st, x, Some(dx));
                accepted = Some((it, known));
                break;
            }
            x_prev.copy_from_slice(x);
            step.copy_from_slice(dx);
            (last_norm, fraction, fresh_step) = (norm, 1.0, refresh);
            (phi_prev, slope) = (phi, dot_lanes(&self.r, dx));
            advance(st, x, Some(dx));
            last_dq = dq;
        }
        if let Some((it, known)) = accepted {
            for i in 0..n {
                self.pseudo[i] = wx * x[i] + wa * self.acc[i] + wp * pseudo0[i];
            }
            self.acc.copy_from_slice(x);
            // `guess`'s product, formed in its iteration, is the next predictor's.
            if !known {
                std::mem::swap(&mut self.tmp, &mut self.mass_guess);
            }
            self.mass_guess_known = true;
            self.counters.last_iterations = it;
            return Ok(true);
        }
        st.q.copy_from_slice(q0);
        st.v.copy_from_slice(v0);
        st.time = t0;
        // The retry starts from a fresh matrix.
        self.newton.factored_for = None;
        Ok(false)
    }

    /// A new step size restarts `a` from `q̈` (first order for that one step).
    fn step_changes(&mut self) {
        self.pseudo.copy_from_slice(&self.acc);
    }

    fn counters(&mut self) -> &mut NewtonCounters {
        &mut self.counters
    }

    fn settings(&self) -> &NewtonSettings {
        &self.settings
    }

    fn last_residual(&self) -> Real {
        self.last_residual
    }
}
