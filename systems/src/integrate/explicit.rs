//! Explicit stepping with the consistent mass matrix: velocity Verlet (leapfrog) and symplectic
//! Euler. `M` is constant (the reason to use ANCF), so it is factored once by sparse Cholesky
//! and every step costs one residual and one pair of triangular solves:
//!
//! ```text
//! Verlet:            v½ = v + h/2 a(q, v),  q' = q + h v½,  a' = -M⁻¹ r(q', v½, t+h),  v' = v½ + h/2 a'
//! symplectic Euler:  v' = v + h a(q, v),    q' = q + h v',  a' = -M⁻¹ r(q', v', t+h)
//! ```
//!
//! (the viscous force is evaluated at the latest velocity, the usual explicit treatment of
//! damping). Both are symplectic and conserve linear and angular momentum exactly for the
//! rotation-invariant cable forces; Verlet is second order, symplectic Euler first order (its
//! velocities are offset by half a step). Both are stable for `h ≤ 2/ω_max` (see
//! [`crate::integrate::critical`]).

use crate::assembly::{Assembler, Energies};
use crate::integrate::stepper::StepperState;
use crate::par;
use crate::schedule::Stage;
use crate::solve::linear::{MassSolver, SolveError};
use snare_engine::Real;
use snare_engine::state::State;

/// `f(q_i, v_i, a_i)` for every DOF, in parallel chunks (elementwise, so the result is the
/// same whatever the split).
fn elementwise(
    q: &mut [Real],
    v: &mut [Real],
    a: &[Real],
    f: impl Fn(&mut Real, &mut Real, Real) + Sync + Send,
) {
    par::zip3(q, v, a, par::STREAM, |q, v, a| {
        for ((q, v), &a) in q.iter_mut().zip(v.iter_mut()).zip(a) {
            f(q, v, a);
        }
    });
}

/// Which explicit scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExplicitScheme {
    /// Velocity Verlet (second order).
    Verlet,
    /// Symplectic Euler (first order).
    SymplecticEuler,
}

/// Explicit stepping over a packed state.
pub struct Explicit {
    scheme: ExplicitScheme,
    /// The mass matrix's slot-level values `m` (`M = m ⊗ I₃`), for the kinetic energy.
    mass_slots: Vec<Real>,
    factor: MassSolver,
    acc: Vec<Real>,
    /// The last step's acceleration, kept while the forces of the next are evaluated at the
    /// predicted velocity (only with `predict`; else empty).
    acc_old: Vec<Real>,
    /// Whether the forces are evaluated at the predicted velocity
    /// ([`Assembler::only_contact_velocity_forces`]).
    predict: bool,
    r: Vec<Real>,
    tmp: Vec<Real>,
    /// Energies at the current state (from the last force evaluation).
    pub energies: Energies,
}

impl Explicit {
    /// Factor the mass matrix and evaluate the initial acceleration.
    pub fn new(
        scheme: ExplicitScheme,
        st: &State,
        asm: &mut Assembler,
    ) -> Result<Self, SolveError> {
        let mass_slots = asm.mass_slots(st);
        let factor = MassSolver::new(&asm.pattern, &mass_slots, asm.lumped_mass)?;
        let n = st.n_dofs();
        let predict = asm.only_contact_velocity_forces(st);
        let mut vv = Explicit {
            scheme,
            mass_slots,
            factor,
            acc: vec![0.0; n],
            acc_old: vec![0.0; if predict { n } else { 0 }],
            predict,
            r: vec![0.0; n],
            tmp: vec![0.0; n],
            energies: Energies::default(),
        };
        vv.accelerate(st, asm);
        Ok(vv)
    }

    fn accelerate(&mut self, st: &State, asm: &mut Assembler) {
        self.energies = asm.residual(st, 1.0, &mut self.r, None);
        let (factor, r, acc) = (&mut self.factor, &self.r, &mut self.acc);
        asm.timers
            .time(Stage::Solve, || factor.solve_negated(r, acc));
    }

    /// Advance `st` by one step `h`.
    pub fn step(&mut self, st: &mut State, asm: &mut Assembler, h: Real) {
        let kick = match self.scheme {
            ExplicitScheme::Verlet => 0.5 * h,
            ExplicitScheme::SymplecticEuler => h,
        };
        // Rigid bodies (docs/rigid.md): the same kick and drift for their rotation, `L += kick τ`
        // and the free body's turn over `h`.
        st.bodies.kick(asm.torques(), kick);
        st.bodies.turn(h);
        elementwise(&mut st.q, &mut st.v, &self.acc, |q, v, a| {
            *v += kick * a;
            *q += h * *v;
        });
        st.time += h;
        // Velocity Verlet evaluates the forces with the velocity at hand, `v_{n+1/2}`: a
        // velocity-dependent force then lags by half a step, a first-order error in what it
        // dissipates (a capture with the contacts' dashpots at restitution 0.2: 4.9 % of its
        // energy at 4e-6 s, halving with the step). Where the dashpots are the only such
        // forces, they see `v_{n+1/2} + (h/2) a_n`, the end-of-step velocity to O(h²) (1.5 %),
        // and the half-step velocity is restored after. Not with Kelvin–Voigt damping: its
        // stiff axial modes are overdamped (ζ ≫ 1), and the extrapolation from the last
        // acceleration is unstable there (a damped free thread blew up at 0.57× the limit).
        let predict = self.scheme == ExplicitScheme::Verlet && self.predict;
        if predict {
            elementwise(&mut st.q, &mut st.v, &self.acc, |_, v, a| *v += 0.5 * h * a);
            self.acc_old.copy_from_slice(&self.acc);
        }
        self.accelerate(st, asm);
        if predict {
            let old = &self.acc_old;
            elementwise(&mut st.q, &mut st.v, old, |_, v, a| *v -= 0.5 * h * a);
        }
        if self.scheme == ExplicitScheme::Verlet {
            elementwise(&mut st.q, &mut st.v, &self.acc, |_, v, a| *v += 0.5 * h * a);
            st.bodies.kick(asm.torques(), 0.5 * h);
        }
    }

    /// Which scheme steps.
    pub fn scheme(&self) -> ExplicitScheme {
        self.scheme
    }

    /// The acceleration at the last evaluation.
    pub fn acceleration(&self) -> &[Real] {
        &self.acc
    }

    /// The acceleration and energies a checkpoint saves.
    pub fn save(&self) -> StepperState {
        StepperState {
            acc: self.acc.clone(),
            pseudo: None,
            guess: None,
            energies: self.energies,
            counters: None,
            newton_matrix: None,
        }
    }

    /// Continue from a saved acceleration and energies.
    pub fn restore(&mut self, saved: &StepperState) {
        self.acc.copy_from_slice(&saved.acc);
        self.energies = saved.energies;
    }

    /// Kinetic energy of `st`, the rigid bodies' rotation included.
    pub fn kinetic_energy(&mut self, st: &State, asm: &Assembler) -> Real {
        let translation = match &self.factor {
            // A diagonal mass: ½ Σ m v², without the product over the whole pattern.
            MassSolver::Diagonal(inv) => {
                let v = &st.v;
                0.5 * par::sum(v.len(), par::STREAM, &mut self.tmp, |r| {
                    v[r.clone()]
                        .iter()
                        .zip(&inv[r])
                        .map(|(v, d)| v * v / d)
                        .sum()
                })
            }
            MassSolver::Cholesky(_) => asm.kinetic_energy(&self.mass_slots, &st.v, &mut self.tmp),
        };
        translation + st.bodies.rotational_energy()
    }

    /// The mass matrix's slot-level values (pattern order).
    pub fn mass_slots(&self) -> &[Real] {
        &self.mass_slots
    }
}
