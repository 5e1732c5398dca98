//! The energy–momentum midpoint step (docs/theory.md §7): implicit, conserving `T + U` and
//! linear momentum whatever the step (angular momentum too where only threads act), with no
//! numerical dissipation.
//!
//! ```text
//! q' = q + h (v + v')/2          M (v' − v)/h = −F̄(q, q'),     F̄·(q' − q) = U(q') − U(q)
//! ```
//!
//! With `Δq = q' − q` the unknown, `v' = 2Δq/h − v`, Newton solves
//!
//! ```text
//! G(Δq) = (2/h²) M (Δq − h v) + F̄ = 0,      ∂G/∂Δq ≈ (2/h²) M + ∂F̄/∂q' + C/h
//! ```
//!
//! and then `½(v'+v)ᵀM(v'−v) = −Δqᵀ F̄ = −(U(q') − U(q))`. `F̄` is, for the elements, their
//! exact discrete gradient between the step's ends (`ancf::element_discrete_gradient`), and
//! for every other force (contact, springs, gravity, loads) the average vector field
//! `∫₀¹ r(q + sΔq, Δq/h, t + sh) ds` by the Gauss–Legendre rule [`POINTS`], with its exact
//! Jacobian `Σ wᵢ (sᵢ K(qᵢ) + C(qᵢ)/h)`: exact for uniform gravity and loads, to the rule's
//! error for penalty contact (whose onset is a kink), whose torques about the midpoint the
//! rule also sums only approximately. (A Jacobian of those forces at the midpoint alone,
//! `½ K + C/h`, took 2× the iterations and 150× the rejected steps on the 5 m capture's first
//! 0.4 s.) Damping and friction are taken at the
//! mean velocity `Δq/h` and dissipate; nothing else does, so a step too large to resolve the
//! thread's axial modes keeps their energy rather than removing it as generalized-α's ρ∞ < 1
//! does (which took 62–64 % of a capture's energy at 1e-4 s).
//!
//! Newton is full or modified ([`NewtonMethod`], with generalized-α's refresh rule
//! [`REFRESH_RATIO`]); a step whose Newton does not meet both tolerances (generalized-α's, on
//! `|G|` and on the increment) within [`EnergyMomentum::max_iterations`] is rejected and
//! halved, and the step grows back after 4 accepted ones.

use crate::assembly::{Assembler, Energies, Forces, Jacobians};
use crate::integrate::implicit::{ImplicitError, NewtonCounters, REFRESH_RATIO};
use crate::integrate::stepper::StepperState;
use crate::schedule::Stage;
use crate::solve::linear::{Cholesky, NewtonSolver};
use snare_engine::Real;
use snare_engine::math::max_abs_lanes;
use snare_engine::scene::NewtonMethod;
use snare_engine::state::State;

/// The Gauss–Legendre rule on `[0, 1]` of the forces other than the elements' (contact,
/// springs, gravity, loads): five points, exact for polynomials of degree 9 along the step.
/// (On the 5 m capture at 1e-4 s three points left −0.73 % of the energy scale unaccounted by
/// 1.2 s, five +0.29 %, at 4 % more wall time.)
pub const POINTS: [(Real, Real); 5] = {
    const X: [Real; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683_1,
        0.0,
        0.538_469_310_105_683_1,
        0.906_179_845_938_664,
    ];
    const W: [Real; 5] = [
        0.236_926_885_056_189_1,
        0.478_628_670_499_366_5,
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
    ];
    let mut out = [(0.0, 0.0); 5];
    let mut i = 0;
    while i < 5 {
        out[i] = (0.5 * (1.0 + X[i]), 0.5 * W[i]);
        i += 1;
    }
    out
};

/// The round-off floor's factor (as generalized-α's).
const ROUND_OFF_FACTOR: Real = 10.0;

/// Energy–momentum stepping over a packed state.
pub struct EnergyMomentum {
    /// Newton tolerance on `|G|` relative to the larger of its inertia and force parts.
    pub residual_tolerance: Real,
    /// Newton tolerance on the increment relative to `1 + |q|∞` (`q` at the step's start).
    pub increment_tolerance: Real,
    /// Newton iterations before a step is rejected.
    pub max_iterations: usize,
    /// The smallest step tried before giving up (s).
    pub min_step: Real,
    /// Full or modified Newton.
    pub method: NewtonMethod,
    /// The mass matrix in the pattern and its slot-level values.
    mass: Vec<Real>,
    mass_slots: Vec<Real>,
    solver: NewtonSolver,
    k: Vec<Real>,
    c: Vec<Real>,
    /// The Newton matrix (its values as factored).
    s: Vec<Real>,
    r: Vec<Real>,
    /// `r̄`, the step's mean residual.
    rbar: Vec<Real>,
    tmp: Vec<Real>,
    /// The last step's mean acceleration `(v' − v)/h`.
    acc: Vec<Real>,
    q0: Vec<Real>,
    v0: Vec<Real>,
    /// The unknown `Δq` and Newton's increment of it.
    dq: Vec<Real>,
    dx: Vec<Real>,
    last_residual: Real,
    /// The step the factored matrix was built for (`None`: none valid).
    factored_for: Option<Real>,
    /// `max |S|` of the factored matrix (the round-off floor's scale).
    s_max: Real,
    /// Energies at the current state.
    pub energies: Energies,
    /// What the iterations have counted so far.
    pub counters: NewtonCounters,
}

impl EnergyMomentum {
    /// Set up for `st` (the mass matrix, the initial acceleration).
    pub fn new(st: &State, asm: &mut Assembler) -> Result<Self, ImplicitError> {
        let n = st.n_dofs();
        let mass = asm.mass(st);
        let mut solver = NewtonSolver::new(&asm.pattern);
        solver.factor(&mass).map_err(|e| ImplicitError::Factor {
            time: st.time,
            source: e,
        })?;
        let mut r = vec![0.0; n];
        let energies = asm.residual(st, 1.0, &mut r, None);
        let mut acc: Vec<Real> = r.iter().map(|x| -x).collect();
        solver.solve(&mut acc);
        Ok(EnergyMomentum {
            residual_tolerance: 1e-6,
            increment_tolerance: 1e-10,
            max_iterations: 20,
            min_step: 1e-12,
            method: NewtonMethod::Full,
            mass_slots: asm.pattern.scalar_part(&mass),
            mass,
            solver,
            k: asm.matrix(),
            c: asm.matrix(),
            s: asm.matrix(),
            r,
            rbar: vec![0.0; n],
            tmp: vec![0.0; n],
            acc,
            q0: vec![0.0; n],
            v0: vec![0.0; n],
            dq: vec![0.0; n],
            dx: vec![0.0; n],
            last_residual: 0.0,
            factored_for: None,
            s_max: 0.0,
            energies,
            counters: NewtonCounters::default(),
        })
    }

    /// The mean acceleration `(v' − v)/h` of the last step (the initial one before any).
    pub fn acceleration(&self) -> &[Real] {
        &self.acc
    }

    /// Advance by `h` (in halved sub-steps where Newton needs them), ending at `st.time + h`.
    pub fn step(
        &mut self,
        st: &mut State,
        asm: &mut Assembler,
        h: Real,
    ) -> Result<usize, ImplicitError> {
        let target = st.time + h;
        let mut sub = h;
        let mut taken = 0;
        while st.time < target - 1e-12 * h {
            let trial = sub.min(target - st.time);
            if self.try_step(st, asm, trial)? {
                taken += 1;
                self.counters.successes += 1;
                if self.counters.successes >= 4 && sub < h {
                    sub = (2.0 * sub).min(h);
                    self.counters.successes = 0;
                }
            } else {
                self.counters.rejected += 1;
                self.counters.successes = 0;
                sub *= 0.5;
                if sub < self.min_step {
                    return Err(ImplicitError::NoConvergence {
                        time: st.time,
                        step: sub,
                        residual: self.last_residual,
                        iterations: self.max_iterations,
                    });
                }
            }
        }
        st.time = target;
        Ok(taken)
    }

    /// New matrices and symbolic analyses after contact extended the pattern.
    fn new_pattern(&mut self, st: &State, asm: &Assembler) {
        self.mass = asm.mass(st);
        self.mass_slots = asm.pattern.scalar_part(&self.mass);
        self.solver = NewtonSolver::new(&asm.pattern);
        self.k = asm.matrix();
        self.c = asm.matrix();
        self.s = asm.matrix();
        self.counters.pattern_rebuilds += 1;
        self.factored_for = None;
    }

    /// `r̄` at the increment `dq` into `rbar` and, with `jacobian`, the Newton matrix's force
    /// part `∫ (s K + C/h) ds` into `s`: the elements' discrete gradient between the step's
    /// ends, every other force by the quadrature [`POINTS`] along the step. `st` is left at the
    /// step's end with the mean velocity.
    fn average_residual(
        &mut self,
        st: &mut State,
        asm: &mut Assembler,
        h: Real,
        t0: Real,
        jacobian: bool,
    ) {
        self.rbar.fill(0.0);
        if jacobian {
            self.s.fill(0.0);
        }
        let mut i = 0;
        while i <= POINTS.len() {
            // The quadrature points, then the step's end for the elements.
            let (s, w) = POINTS.get(i).copied().unwrap_or((1.0, 1.0));
            let qv = st.q.iter_mut().zip(st.v.iter_mut());
            for ((q, v), (q0, dq)) in qv.zip(self.q0.iter().zip(&self.dq)) {
                *q = q0 + s * dq;
                *v = dq / h;
            }
            st.time = t0 + s * h;
            if jacobian && asm.ensure_contact_pattern(st) {
                self.new_pattern(st, asm);
                if i > 0 {
                    // The earlier points' blocks were in the old pattern: take them again.
                    self.rbar.fill(0.0);
                    self.s.fill(0.0);
                    i = 0;
                    continue;
                }
            }
            let forces = match i < POINTS.len() {
                true => Forces::AllButElements,
                false => Forces::ElementsBetween(&self.q0),
            };
            let jac = jacobian.then_some(Jacobians {
                stiffness: &mut self.k,
                damping: Some(&mut self.c),
                contact: true,
            });
            asm.evaluate(st, 1.0, &mut self.r, jac, forces);
            self.rbar
                .iter_mut()
                .zip(&self.r)
                .for_each(|(a, r)| *a += w * r);
            if jacobian {
                let (ws, wh) = (w * s, w / h);
                for (x, (k, c)) in self.s.iter_mut().zip(self.k.iter().zip(&self.c)) {
                    *x += ws * k + wh * c;
                }
            }
            i += 1;
        }
    }

    /// Form the Newton matrix `(2/h²) M + s` and factor it (an indefinite one without its
    /// elements' negative stiffness, as generalized-α does; LU if that fails too).
    fn factor(&mut self, asm: &mut Assembler, h: Real, t0: Real) -> Result<(), ImplicitError> {
        let inertia = 2.0 / (h * h);
        for (x, m) in self.s.iter_mut().zip(&self.mass) {
            *x += inertia * m;
        }
        self.s_max = max_abs_lanes(&self.s);
        asm.pattern.apply_fixed(&mut self.s, 1.0);
        let start = asm.timers.start();
        let mut factored = self.solver.cholesky(&self.s);
        if factored == Cholesky::Indefinite && asm.remove_negative_stiffness(&mut self.s) > 0 {
            self.counters.projections += 1;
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
        self.counters.factorizations += 1;
        self.factored_for = Some(h);
        Ok(())
    }

    /// One step of size `h`; `Ok(false)` if Newton did not converge (state restored).
    fn try_step(
        &mut self,
        st: &mut State,
        asm: &mut Assembler,
        h: Real,
    ) -> Result<bool, ImplicitError> {
        let n = st.n_dofs();
        let t0 = st.time;
        self.q0.copy_from_slice(&st.q);
        self.v0.copy_from_slice(&st.v);
        // Predictor: the last step's mean acceleration held over this one.
        for ((dq, v), a) in self.dq.iter_mut().zip(&self.v0).zip(&self.acc) {
            *dq = h * v + 0.5 * h * h * a;
        }
        let q_scale = 1.0 + max_abs_lanes(&self.q0);
        let inertia = 2.0 / (h * h);
        let (mut converged, mut last_increment, mut previous) =
            (false, Real::INFINITY, Real::INFINITY);
        let mut iterations = 0;
        for it in 1..=self.max_iterations {
            iterations = it;
            self.counters.total_iterations += 1;
            let refresh = self.method == NewtonMethod::Full || self.factored_for != Some(h);
            self.average_residual(st, asm, h, t0, refresh);
            // −G = −(2/h²) M (Δq − h v) − r̄ into `dx`, with the norms of both parts.
            for ((x, dq), v) in self.dx.iter_mut().zip(&self.dq).zip(&self.v0) {
                *x = dq - h * v;
            }
            asm.pattern
                .mul_mass(&self.mass_slots, &self.dx, &mut self.tmp);
            let (mut gg, mut mm, mut rr) = (0.0, 0.0, 0.0);
            for ((x, m), r) in self.dx.iter_mut().zip(&self.tmp).zip(&self.rbar) {
                let m = inertia * m;
                let g = m + r;
                gg += g * g;
                mm += m * m;
                rr += r * r;
                *x = -g;
            }
            if refresh {
                self.factor(asm, h, t0)?;
            }
            let floor =
                ROUND_OFF_FACTOR * Real::EPSILON * q_scale * self.s_max * (n as Real).sqrt();
            let scale = mm.max(rr).sqrt().max(Real::MIN_POSITIVE);
            let res = gg.sqrt() / (scale + floor / self.residual_tolerance);
            self.last_residual = res;
            if !res.is_finite() {
                break;
            }
            let settled = last_increment <= self.increment_tolerance * q_scale;
            if res <= self.residual_tolerance && settled {
                converged = true;
                break;
            }
            // A kept matrix that converges slowly is refreshed for the next iteration.
            if !refresh && res > REFRESH_RATIO * previous {
                self.factored_for = None;
            }
            previous = res;
            let (solver, dx) = (&mut self.solver, &mut self.dx);
            asm.timers.time(Stage::Solve, || solver.solve(dx));
            last_increment = max_abs_lanes(&self.dx);
            if !last_increment.is_finite() {
                break;
            }
            self.dq.iter_mut().zip(&self.dx).for_each(|(a, d)| *a += d);
            if res <= self.residual_tolerance
                && last_increment <= self.increment_tolerance * q_scale
            {
                converged = true;
                break;
            }
        }
        if !converged {
            st.q.copy_from_slice(&self.q0);
            st.v.copy_from_slice(&self.v0);
            st.time = t0;
            self.factored_for = None;
            return Ok(false);
        }
        for j in 0..n {
            st.q[j] = self.q0[j] + self.dq[j];
            let v1 = 2.0 * self.dq[j] / h - self.v0[j];
            self.acc[j] = (v1 - self.v0[j]) / h;
            st.v[j] = v1;
        }
        st.time = t0 + h;
        // The energies (and forces) at the step's end.
        self.energies = asm.residual(st, 1.0, &mut self.r, None);
        self.counters.last_iterations = iterations;
        Ok(true)
    }

    /// The accelerations, energies, counters and kept matrix a checkpoint saves.
    pub fn save(&self) -> StepperState {
        StepperState {
            acc: self.acc.clone(),
            pseudo: None,
            guess: None,
            energies: self.energies,
            counters: Some(self.counters),
            newton_matrix: self.factored_for.map(|h| (self.s.clone(), h, self.s_max)),
        }
    }

    /// Continue from a saved state at time `time` (refactoring modified Newton's kept matrix).
    pub fn restore(&mut self, saved: &StepperState, time: Real) -> Result<(), ImplicitError> {
        self.acc.copy_from_slice(&saved.acc);
        self.energies = saved.energies;
        self.counters = saved.counters.unwrap_or_default();
        self.factored_for = None;
        if let Some((s, h, s_max)) = &saved.newton_matrix {
            self.s.copy_from_slice(s);
            self.solver
                .factor(&self.s)
                .map_err(|e| ImplicitError::Factor { time, source: e })?;
            (self.factored_for, self.s_max) = (Some(*h), *s_max);
        }
        Ok(())
    }

    /// Kinetic energy of `st`.
    pub fn kinetic_energy(&mut self, st: &State, asm: &Assembler) -> Real {
        asm.kinetic_energy(&self.mass_slots, &st.v, &mut self.tmp)
    }

    /// The mass matrix's slot-level values (the assembler's current pattern order).
    pub fn mass_slots(&self) -> &[Real] {
        &self.mass_slots
    }
}
