//! Static equilibrium `r(q) = Q_int(q) - λ F_ext(q) = 0` by Newton's method on the analytic
//! tangent `K = ∂r/∂q`, with the load applied in equal increments `λ = k/n` and a backtracking
//! line search. The symbolic LU is computed once and reused by every iteration.
//!
//! Convergence: `|r| ≤ tol |F_ext|`, or — once round-off floors the residual (stiff axial terms
//! `EA ε` cancel to `~EA·1e-16` per element) — a Newton increment below
//! [`INCREMENT_TOLERANCE`] of the coordinate scale with `|r| ≤ 1e-6 |F_ext|`.

use crate::assembly::{Assembler, Energies, Jacobians};
use crate::schedule::Stage;
use crate::solve::linear::NewtonSolver;
use snare_engine::Real;
use snare_engine::scene::StaticSolver;
use snare_engine::state::State;
use std::sync::atomic::{AtomicBool, Ordering};

/// The outcome of a converged static solve.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticReport {
    /// Load increments taken.
    pub increments: usize,
    /// Newton iterations over all increments.
    pub iterations: usize,
    /// Final residual norm relative to the load scale.
    pub relative_residual: Real,
    /// Energies at equilibrium (at the last iterate, if interrupted).
    pub energies: Energies,
    /// Whether `stop` ended the solve before equilibrium (the state is the last iterate).
    pub interrupted: bool,
}

/// Why a static solve failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StaticError {
    /// Newton did not converge within the iteration limit.
    #[error(
        "static Newton did not converge at load factor {lambda:.4} (increment {increment}): \
         relative residual {residual:.3e} after {iterations} iterations; use more load_steps"
    )]
    NoConvergence {
        /// Load factor of the failing increment.
        lambda: Real,
        /// Its index (1-based).
        increment: usize,
        /// Relative residual reached.
        residual: Real,
        /// Iterations spent.
        iterations: usize,
    },
    /// The tangent could not be factored.
    #[error("static tangent is singular at load factor {lambda:.4}: {reason}")]
    Singular {
        /// Load factor.
        lambda: Real,
        /// Why: faer's message, or a residual that is not finite.
        reason: String,
    },
}

/// Newton increments below this fraction of `1 + max|q|` count as converged (1 pm on 1 m).
pub const INCREMENT_TOLERANCE: Real = 1e-12;

fn norm(x: &[Real]) -> Real {
    x.iter().map(|v| v * v).sum::<Real>().sqrt()
}

/// Solve for equilibrium, updating `st.q` in place. Setting `stop` (a signal handler) ends
/// the solve before its next Newton iteration, with the last iterate and `interrupted`.
pub fn solve_static(
    st: &mut State,
    asm: &mut Assembler,
    params: &StaticSolver,
    stop: &AtomicBool,
) -> Result<StaticReport, StaticError> {
    let n = st.n_dofs();
    let (mut r, mut r0) = (vec![0.0; n], vec![0.0; n]);
    // The contact blocks of the pairs at the start, before a Jacobian takes them.
    asm.ensure_contact_pattern(st);
    let mut k = asm.matrix();
    asm.residual(st, 1.0, &mut r, None);
    asm.residual(
        st,
        0.0,
        &mut r0,
        Some(Jacobians {
            stiffness: &mut k,
            damping: None,
            contact: true,
        }),
    );
    // What round-off of `q` alone leaves in the residual (the implicit steppers' floor).
    let q_max = st.q.iter().fold(0.0, |a: Real, b| a.max(b.abs()));
    let k_max = k.iter().fold(0.0, |a: Real, b| a.max(b.abs()));
    let floor = 10.0 * Real::EPSILON * (1.0 + q_max) * k_max * (n as Real).sqrt();
    // The load's norm, or without a load (a pre-stressed configuration relaxing) the
    // out-of-balance internal force at the start: a zero load's scale was `MIN_POSITIVE`, and
    // the residual of round-off read as 1e298 of it. Below round-off nothing acts.
    let load = r
        .iter()
        .zip(&r0)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<Real>()
        .sqrt();
    let scale = load.max(norm(&r0));
    if scale <= floor {
        // Nothing acts: the configuration as built is the equilibrium.
        return Ok(StaticReport {
            increments: params.load_steps,
            iterations: 0,
            relative_residual: 0.0,
            energies: asm.residual(st, 1.0, &mut r, None),
            interrupted: false,
        });
    }
    let mut solver = NewtonSolver::new(&asm.pattern);
    let mut dq = vec![0.0; n];
    let mut iterations = 0;
    let mut rel = 0.0;
    let mut energies = Energies::default();
    for inc in 1..=params.load_steps {
        let lambda = inc as Real / params.load_steps as Real;
        let mut it = 0;
        let mut last_step = Real::INFINITY;
        loop {
            if asm.ensure_contact_pattern(st) {
                k = asm.matrix();
                solver = NewtonSolver::new(&asm.pattern);
            }
            energies = asm.residual(
                st,
                lambda,
                &mut r,
                Some(Jacobians {
                    stiffness: &mut k,
                    damping: None,
                    contact: true,
                }),
            );
            rel = norm(&r) / scale;
            if !rel.is_finite() {
                return Err(StaticError::Singular {
                    lambda,
                    reason: "the residual is not finite (a thread free to move as a rigid body \
                             has no static equilibrium: support every thread)"
                        .to_string(),
                });
            }
            let q_scale = 1.0 + st.q.iter().fold(0.0, |a: Real, b| a.max(b.abs()));
            if rel <= params.tolerance
                || (last_step <= INCREMENT_TOLERANCE * q_scale && rel <= 1e-6)
            {
                break;
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(StaticReport {
                    increments: inc,
                    iterations: iterations + it,
                    relative_residual: rel,
                    energies,
                    interrupted: true,
                });
            }
            if it == params.max_iterations {
                return Err(StaticError::NoConvergence {
                    lambda,
                    increment: inc,
                    residual: rel,
                    iterations: it,
                });
            }
            it += 1;
            asm.timers
                .time(Stage::Solve, || solver.factor(&k))
                .map_err(|e| StaticError::Singular {
                    lambda,
                    reason: e.to_string(),
                })?;
            dq.iter_mut().zip(&r).for_each(|(d, ri)| *d = -ri);
            asm.timers.time(Stage::Solve, || solver.solve(&mut dq));
            last_step = dq.iter().fold(0.0, |a: Real, b| a.max(b.abs()));
            line_search(
                st,
                asm,
                lambda,
                &dq,
                &mut r,
                energies.potential(),
                rel * scale,
            );
        }
        iterations += it;
    }
    Ok(StaticReport {
        increments: params.load_steps,
        iterations,
        relative_residual: rel,
        energies,
        interrupted: false,
    })
}

/// Take the Newton step `dq`, backtracking on the total potential `Π = U - λ F·q` (whose
/// gradient is `r`, so `rᵀdq < 0` makes `dq` a descent direction): accept the first `α = 2⁻ᵏ`
/// with `Π(α) ≤ Π(0) + 10⁻⁴ α rᵀdq` (Armijo) or with a smaller `|r|`. A residual-norm search
/// alone stalls far from equilibrium (the stiff axial terms dominate `|r|` while the soft
/// bending ones set the path); the energy test alone stalls near it (the decrease `~|r|²`
/// falls below the round-off of `Π`). If `dq` is not a descent direction (an indefinite
/// tangent) the full step is taken.
fn line_search(
    st: &mut State,
    asm: &mut Assembler,
    lambda: Real,
    dq: &[Real],
    r: &mut [Real],
    pi0: Real,
    r0: Real,
) {
    let slope: Real = r.iter().zip(dq).map(|(a, b)| a * b).sum();
    let base = st.q.clone();
    let mut trial = base.clone();
    let mut alpha = 1.0;
    if slope < 0.0 {
        for _ in 0..20 {
            trial
                .iter_mut()
                .zip(base.iter().zip(dq))
                .for_each(|(t, (q, d))| *t = q + alpha * d);
            std::mem::swap(&mut st.q, &mut trial);
            let pi = asm.residual(st, lambda, r, None).potential();
            std::mem::swap(&mut st.q, &mut trial);
            if pi <= pi0 + 1e-4 * alpha * slope || norm(r) < r0 {
                break;
            }
            alpha *= 0.5;
        }
    }
    st.q.iter_mut()
        .zip(base.iter().zip(dq))
        .for_each(|(q, (b, d))| *q = b + alpha * d);
}
