//! The critical step of explicit stepping, estimated from the highest eigenfrequency of the
//! linearized system (PHYSICS.md §4, "stability facts").
//!
//! Central differences (velocity Verlet, symplectic Euler) are stable for `h ω_max ≤ 2`, and with
//! a modal damping ratio `ζ` for `h ω_max ≤ 2 (√(1+ζ²) − ζ)` (Belytschko & Hughes, *Computational
//! Methods for Transient Analysis*, 1983, §2.4). `ω_max² = λ_max(M⁻¹ K)` is found by power
//! iteration on `x ← M⁻¹ K x` in the `M`-norm; the Rayleigh quotient `xᵀKx / xᵀMx` of the iterate
//! converges to `λ_max` from below, so the step is slightly *over*-estimated while iterating:
//! iterations stop when the quotient changes by less than [`CriticalStepEstimator::tolerance`].
//! `M` is constant and factored once; `K` is the tangent at the current state, so the estimate is
//! refreshed when the state changes much (tension stiffens the thread: see the run loop).
//! `ζ = xᵀCx / (2 ω xᵀMx)` is measured on the same eigenvector.
//!
//! Only the thread DOFs are iterated: `K` here omits contact, so a sphere's rows hold its mass
//! and nothing else (eigenvalue 0, and no coupling to the net in `K`, `M` or `C`). The estimator
//! therefore keeps a copy of the state without its spheres ([`State::without_particles`]: the
//! spheres take the last slots, so the others keep their indices) and an assembler of its own
//! for it: its matrices, evaluations and products are the threads' size, whatever the cloud (a
//! cloud of 100,000 spheres made each estimate cost as much as hundreds of steps, and the
//! full-size matrices a fifth of the run's peak memory).

use crate::assembly::{Assembler, Jacobians};
use crate::linear::{MassSolver, SolveError};
use snare_engine::Real;
use snare_engine::state::State;

/// One estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CriticalStep {
    /// Highest angular eigenfrequency `ω_max` (rad/s); 0 if nothing is stiff.
    pub omega_max: Real,
    /// Damping ratio of that mode.
    pub damping_ratio: Real,
    /// The explicit stability limit (s); infinite if nothing is stiff.
    pub dt: Real,
    /// Power iterations used.
    pub iterations: usize,
}

impl CriticalStep {
    /// The estimate of a state with nothing stiff: no frequency, no limit (a cloud of spheres
    /// alone, whose penalty contacts the estimate leaves out).
    pub const UNBOUNDED: CriticalStep = CriticalStep {
        omega_max: 0.0,
        damping_ratio: 0.0,
        dt: Real::INFINITY,
        iterations: 0,
    };
}

/// Power iteration on `M⁻¹ K` with its buffers; the last eigenvector warm-starts the next call.
pub struct CriticalStepEstimator {
    /// The state without its spheres, at the last estimate.
    threads: State,
    /// The forces of `threads` (the scene's, without contact).
    asm: Assembler,
    /// The threads' mass `m` (slot-level values, `M = m ⊗ I₃`).
    mass: Vec<Real>,
    factor: MassSolver,
    k: Vec<Real>,
    c: Vec<Real>,
    x: Vec<Real>,
    y: Vec<Real>,
    r: Vec<Real>,
    /// Relative change of the Rayleigh quotient that ends the iteration. Default 1e-6.
    pub tolerance: Real,
    /// Iterations allowed per estimate. Default 500.
    pub max_iterations: usize,
}

fn dot(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl CriticalStepEstimator {
    /// Factor the mass matrix of `st`'s threads once (with `asm`'s forces and mass model) and
    /// seed the iterate (deterministic, with a component along every free DOF, so no mode is
    /// missed).
    pub fn new(st: &State, asm: &Assembler) -> Result<Self, SolveError> {
        let threads = st.without_particles();
        let mut own = Assembler::new(&threads, asm.gravity, asm.schedule.clone());
        own.lumped_mass = asm.lumped_mass;
        let mass = own.mass_slots(&threads);
        let factor = MassSolver::new(&own.pattern, &mass, own.lumped_mass)?;
        let n = threads.n_dofs();
        let x = (0..n)
            .map(|i| {
                if threads.fixed[i] {
                    0.0
                } else {
                    (12.9898 * (i + 1) as Real).sin()
                }
            })
            .collect();
        Ok(CriticalStepEstimator {
            mass,
            factor,
            k: own.matrix(),
            c: own.matrix(),
            threads,
            asm: own,
            x,
            y: vec![0.0; n],
            r: vec![0.0; n],
            tolerance: 1e-6,
            max_iterations: 500,
        })
    }

    /// The power iterate, which warm-starts the next estimate (what a checkpoint saves).
    pub fn iterate(&self) -> &[Real] {
        &self.x
    }

    /// Warm-start from a saved iterate (its leading part: an iterate saved over every DOF,
    /// the spheres' zero, before the estimator dropped them).
    pub fn restore_iterate(&mut self, x: &[Real]) {
        let n = self.x.len();
        if x.len() >= n {
            self.x.copy_from_slice(&x[..n]);
        }
    }

    /// Estimate the critical step at the threads of `st` (a whole state or one without its
    /// spheres: only the DOFs below the spheres' are read).
    pub fn estimate(&mut self, st: &State) -> CriticalStep {
        let (threads, asm) = (&mut self.threads, &mut self.asm);
        let n = threads.n_dofs();
        threads.time = st.time;
        threads.q.copy_from_slice(&st.q[..n]);
        threads.v.copy_from_slice(&st.v[..n]);
        let st = &*threads;
        asm.residual(
            st,
            1.0,
            &mut self.r,
            Some(Jacobians {
                stiffness: &mut self.k,
                damping: Some(&mut self.c),
                contact: false,
            }),
        );
        // Fixed DOFs carry identity rows in K and M (eigenvalue 1): keep them out of the iterate.
        let free = |v: &mut [Real]| {
            v.iter_mut()
                .zip(&st.fixed)
                .filter(|(_, f)| **f)
                .for_each(|(x, _)| *x = 0.0)
        };
        let p = &asm.pattern;
        let (mut lambda, mut iterations) = (0.0, 0);
        for it in 1..=self.max_iterations {
            iterations = it;
            p.mul_mass(&self.mass, &self.x, &mut self.y);
            let m_norm = dot(&self.x, &self.y).sqrt();
            if !(m_norm > 0.0 && m_norm.is_finite()) {
                break;
            }
            self.x.iter_mut().for_each(|v| *v /= m_norm);
            p.mul(&self.k, &self.x, &mut self.y);
            free(&mut self.y);
            let next = dot(&self.x, &self.y).abs();
            self.factor.solve(&mut self.y);
            free(&mut self.y);
            let converged = (next - lambda).abs() <= self.tolerance * next;
            lambda = next;
            if converged {
                break;
            }
            std::mem::swap(&mut self.x, &mut self.y);
        }
        if !(lambda > 0.0 && lambda.is_finite()) {
            return CriticalStep {
                iterations,
                ..CriticalStep::UNBOUNDED
            };
        }
        let omega = lambda.sqrt();
        p.mul_mass(&self.mass, &self.x, &mut self.y);
        let xm = dot(&self.x, &self.y);
        p.mul(&self.c, &self.x, &mut self.y);
        let zeta = (dot(&self.x, &self.y) / (2.0 * omega * xm)).max(0.0);
        CriticalStep {
            omega_max: omega,
            damping_ratio: zeta,
            dt: 2.0 * ((1.0 + zeta * zeta).sqrt() - zeta) / omega,
            iterations,
        }
    }
}
