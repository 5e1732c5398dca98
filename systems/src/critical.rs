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
//! and nothing else (eigenvalue 0, and no coupling to the net in `K`, `M` or `C`); the spheres
//! take the state's last DOFs, so the products run over the leading block. A cloud of 100,000
//! spheres otherwise made each estimate cost as much as hundreds of steps.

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
    /// Factor the mass matrix of `st` once and seed the iterate (deterministic, with a component
    /// along every free DOF, so no mode is missed).
    pub fn new(st: &State, asm: &Assembler) -> Result<Self, SolveError> {
        let mass = asm.mass(st);
        let factor = MassSolver::new(&asm.pattern, &mass, asm.lumped_mass)?;
        let n = st.n_dofs();
        let x = (0..n)
            .map(|i| {
                if st.fixed[i] {
                    0.0
                } else {
                    (12.9898 * (i + 1) as Real).sin()
                }
            })
            .collect();
        Ok(CriticalStepEstimator {
            mass,
            factor,
            k: asm.matrix(),
            c: asm.matrix(),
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

    /// Warm-start from a saved iterate.
    pub fn restore_iterate(&mut self, x: &[Real]) {
        self.x.copy_from_slice(x);
    }

    /// Estimate the critical step at the state `st`.
    pub fn estimate(&mut self, st: &State, asm: &mut Assembler) -> CriticalStep {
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
        let n = st.particle_dofs().start;
        // The spheres' part of the iterate stays zero (so the full mass solve leaves it zero).
        self.x[n..].iter_mut().for_each(|v| *v = 0.0);
        self.y[n..].iter_mut().for_each(|v| *v = 0.0);
        let (mut lambda, mut iterations) = (0.0, 0);
        for it in 1..=self.max_iterations {
            iterations = it;
            p.mul_leading(&self.mass, &self.x, &mut self.y, n);
            let m_norm = dot(&self.x[..n], &self.y[..n]).sqrt();
            if !(m_norm > 0.0 && m_norm.is_finite()) {
                break;
            }
            self.x[..n].iter_mut().for_each(|v| *v /= m_norm);
            p.mul_leading(&self.k, &self.x, &mut self.y, n);
            free(&mut self.y[..n]);
            let next = dot(&self.x[..n], &self.y[..n]).abs();
            self.factor.solve(&mut self.y);
            free(&mut self.y[..n]);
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
        p.mul_leading(&self.mass, &self.x, &mut self.y, n);
        let xm = dot(&self.x[..n], &self.y[..n]);
        p.mul_leading(&self.c, &self.x, &mut self.y, n);
        let zeta = (dot(&self.x[..n], &self.y[..n]) / (2.0 * omega * xm)).max(0.0);
        CriticalStep {
            omega_max: omega,
            damping_ratio: zeta,
            dt: 2.0 * ((1.0 + zeta * zeta).sqrt() - zeta) / omega,
            iterations,
        }
    }
}
