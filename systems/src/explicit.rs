//! Velocity Verlet (leapfrog) with the consistent mass matrix. `M` is constant (the reason to
//! use ANCF), so it is factored once by sparse Cholesky and every step costs one residual and
//! one pair of triangular solves:
//!
//! ```text
//! v½ = v + h/2 a(q, v),   q' = q + h v½,   a' = -M⁻¹ r(q', v½, t+h),   v' = v½ + h/2 a'
//! ```
//!
//! (the viscous force is evaluated at `v½`, the usual explicit treatment of damping).

use crate::assembly::{Assembler, Energies};
use crate::linear::{CholeskySolver, SolveError};
use crate::schedule::Stage;
use snare_engine::Real;
use snare_engine::state::State;

/// Velocity Verlet over a packed state.
pub struct VelocityVerlet {
    mass: Vec<Real>,
    factor: CholeskySolver,
    acc: Vec<Real>,
    r: Vec<Real>,
    tmp: Vec<Real>,
    /// Energies at the current state (from the last force evaluation).
    pub energies: Energies,
}

impl VelocityVerlet {
    /// Factor the mass matrix and evaluate the initial acceleration.
    pub fn new(st: &State, asm: &mut Assembler) -> Result<Self, SolveError> {
        let mass = asm.mass(st);
        let factor = CholeskySolver::new(&asm.pattern, &mass)?;
        let n = st.n_dofs();
        let mut vv = VelocityVerlet {
            mass,
            factor,
            acc: vec![0.0; n],
            r: vec![0.0; n],
            tmp: vec![0.0; n],
            energies: Energies::default(),
        };
        vv.accelerate(st, asm);
        Ok(vv)
    }

    fn accelerate(&mut self, st: &State, asm: &mut Assembler) {
        self.energies = asm.residual(st, 1.0, &mut self.r, None);
        self.acc.iter_mut().zip(&self.r).for_each(|(a, r)| *a = -r);
        let (factor, acc) = (&self.factor, &mut self.acc);
        asm.timers.time(Stage::Solve, || factor.solve(acc));
    }

    /// Advance `st` by one step `h`.
    pub fn step(&mut self, st: &mut State, asm: &mut Assembler, h: Real) {
        for i in 0..st.q.len() {
            st.v[i] += 0.5 * h * self.acc[i];
            st.q[i] += h * st.v[i];
        }
        st.time += h;
        self.accelerate(st, asm);
        for (v, a) in st.v.iter_mut().zip(&self.acc) {
            *v += 0.5 * h * a;
        }
    }

    /// Kinetic energy of `st`.
    pub fn kinetic_energy(&mut self, st: &State, asm: &Assembler) -> Real {
        asm.kinetic_energy(&self.mass, &st.v, &mut self.tmp)
    }

    /// The mass matrix values (pattern order).
    pub fn mass(&self) -> &[Real] {
        &self.mass
    }
}
