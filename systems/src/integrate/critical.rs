//! The critical step of explicit stepping, estimated from the highest eigenfrequency of the
//! linearized system (docs/theory.md §4, its stability paragraph).
//!
//! Central differences (velocity Verlet, symplectic Euler) are stable for `h ω_max ≤ 2`, and with
//! a modal damping ratio `ζ` for `h ω_max ≤ 2 (√(1+ζ²) − ζ)` (Belytschko & Hughes, *Computational
//! Methods for Transient Analysis*, 1983, §2.4). `ω_max² = λ_max(M⁻¹ K)` is found by Lanczos
//! iteration in the `M`-inner product ([`CriticalStepEstimator::estimate`]): its top Ritz value
//! plus the Ritz pair's residual, which bounds the distance to an eigenvalue, so the step is
//! not over-estimated by an unconverged iterate.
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
use crate::solve::linear::{MassSolver, SolveError};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use snare_engine::Real;
use snare_engine::ancf::shape::Shape;
use snare_engine::state::{SlotKind, State};

/// One estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CriticalStep {
    /// Highest angular eigenfrequency `ω_max` (rad/s); 0 if nothing is stiff.
    pub omega_max: Real,
    /// Damping ratio of that mode.
    pub damping_ratio: Real,
    /// The explicit stability limit (s); infinite if nothing is stiff.
    pub dt: Real,
    /// Operator products (Lanczos steps) used.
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

/// The two bodies of a penalty contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactPair {
    /// Two spheres.
    SphereSphere,
    /// A point of a thread element and a sphere.
    ThreadSphere,
    /// Points of two thread elements (self-contact).
    ThreadThread,
    /// A thread element and a rigid body.
    ThreadBody,
    /// A sphere and a rigid body.
    SphereBody,
    /// Two rigid bodies.
    BodyBody,
}

impl std::fmt::Display for ContactPair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ContactPair::SphereSphere => "sphere–sphere",
            ContactPair::ThreadSphere => "thread–sphere",
            ContactPair::ThreadThread => "thread–thread",
            ContactPair::ThreadBody => "thread–body",
            ContactPair::SphereBody => "sphere–body",
            ContactPair::BodyBody => "body–body",
        })
    }
}

/// The explicit stability limit that a penalty contact sets, which the linear estimate of
/// the threads ([`CriticalStepEstimator`]) cannot see: no contact is closed when it runs.
///
/// A contact is a spring of stiffness `p` along the normal `n` between two points; with the
/// force direction `g` (`n` at one point, `−n` at the other) the stiffness is `p g gᵀ` and
/// `x = M⁻¹ g` in Rayleigh's quotient gives `λ_max(M⁻¹ (K + p g gᵀ)) ≥ p gᵀ M⁻¹ g` for any
/// `K ⪰ 0`. So `ω² = p (μ_a + μ_b)`, with `μ` the mobility of each point (`1/m` for a sphere,
/// `sᵀ m⁻¹ s` for the point `ξ` of an element with shape functions `s`, `m` the threads'
/// slot-level mass: docs/theory.md §4, stability), is a *lower* bound on the highest
/// frequency of the scene in that contact, and an explicit step above `2/ω` is unstable in
/// every such contact (Verlet's limit for the linear spring). Several contacts on one body (a
/// packed cloud) raise the frequency further: a chain of spheres by `√2`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactStep {
    /// Which contact sets the limit (the most mobile pair).
    pub pair: ContactPair,
    /// `ω = √(p (μ_a + μ_b))` (rad/s).
    pub omega: Real,
    /// `2/ω` (s).
    pub dt: Real,
}

impl ContactStep {
    /// The limit over the contacts `st` can close: the two lightest spheres (stiffness
    /// `penalty`), and the lightest sphere against the most mobile point of a thread
    /// (`thread_mobility`, [`CriticalStepEstimator::thread_mobility`]; 0 without elements) with
    /// the stiffness of one thread contact point, `thread_penalty`
    /// ([`crate::contact::ContactSystem::thread_point_stiffness`]). `None` when no contact can
    /// close (fewer than two spheres and no thread to touch).
    pub fn of(
        st: &State,
        penalty: Real,
        thread_penalty: Real,
        thread_mobility: Real,
    ) -> Option<Self> {
        let light = two_lightest(
            st.particles
                .slots
                .iter()
                .map(|&s| st.lumped_mass[s as usize]),
        );
        // ω² = stiffness × mobility of each pair; the largest sets the limit.
        let spheres = (light[1].is_finite()).then(|| {
            (
                ContactPair::SphereSphere,
                penalty * (1.0 / light[0] + 1.0 / light[1]),
            )
        });
        let thread = (light[0].is_finite() && thread_mobility > 0.0).then(|| {
            let mobility = thread_mobility + 1.0 / light[0];
            (ContactPair::ThreadSphere, thread_penalty * mobility)
        });
        Self::stiffest([spheres, thread].into_iter().flatten())
    }

    /// The limit of thread–thread contacts of stiffness `penalty` between two points of the
    /// most mobile thread point's `thread_mobility`: `ω² = 2 p μ`. `None` without elements.
    pub fn threads(penalty: Real, thread_mobility: Real) -> Option<Self> {
        (thread_mobility > 0.0).then(|| {
            let omega = (2.0 * penalty * thread_mobility).sqrt();
            ContactStep {
                pair: ContactPair::ThreadThread,
                omega,
                dt: 2.0 / omega,
            }
        })
    }

    /// The limit of the highest `ω²` among `pairs`, `None` if there are none.
    pub fn stiffest(pairs: impl IntoIterator<Item = (ContactPair, Real)>) -> Option<Self> {
        let (pair, omega2) = (pairs.into_iter()).max_by(|a, b| a.1.total_cmp(&b.1))?;
        let omega = omega2.sqrt();
        Some(ContactStep {
            pair,
            omega,
            dt: 2.0 / omega,
        })
    }

    /// The lower of two limits, either of which may be absent.
    pub fn lower(a: Option<Self>, b: Option<Self>) -> Option<Self> {
        match (a, b) {
            (Some(a), Some(b)) => Some(if b.dt < a.dt { b } else { a }),
            (a, b) => a.or(b),
        }
    }

    /// The limit with the contacts' dashpots of damping ratio `zeta`
    /// ([`crate::contact::ContactDamping`]): `2 (√(1+ζ²) − ζ)/ω`, as for the threads.
    pub fn damped(self, zeta: Real) -> Self {
        ContactStep {
            dt: 2.0 * ((1.0 + zeta * zeta).sqrt() - zeta) / self.omega,
            ..self
        }
    }
}

/// The two least of `masses`, the lighter first (infinite where there are fewer than two).
pub fn two_lightest(masses: impl IntoIterator<Item = Real>) -> [Real; 2] {
    let mut light = [Real::INFINITY; 2];
    for m in masses {
        if m < light[0] {
            light = [m, light[0]];
        } else if m < light[1] {
            light[1] = m;
        }
    }
    light
}

/// Lanczos on `M⁻¹ K` with its buffers; the last Ritz vector warm-starts the next call.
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
    /// The Lanczos vectors `q_i` and `M q_i` of the current restart.
    basis: Vec<Vec<Real>>,
    m_basis: Vec<Vec<Real>>,
    /// Relative residual of the top Ritz pair that ends the iteration. Default 1e-6.
    pub tolerance: Real,
    /// Operator products allowed per estimate. Default 500.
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
        let mut own = Assembler::new(&threads, asm.gravity(), asm.schedule.clone());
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
            basis: vec![],
            m_basis: vec![],
            tolerance: 1e-6,
            max_iterations: 500,
        })
    }

    /// Points of an element at which [`CriticalStepEstimator::thread_mobility`] evaluates its
    /// mobility: `ξ = k/16`. The mobility is a polynomial of degree 6 in `ξ`, largest at a free
    /// end or inside an element: on a free chain of 8 elements these points find the ends'
    /// maxima exactly and the inner elements' within 0.8 % (against 2,001 points), which moves
    /// `2/ω` by under 0.4 %.
    const MOBILITY_POINTS: usize = 17;

    /// Most slots in a patch of [`CriticalStepEstimator::thread_mobility`] (a net's knot of
    /// four threads gives 18): a hub where hundreds of threads meet would make a dense factor
    /// of thousands of slots for each of its elements, so there the element's own slots are
    /// the patch (a lower bound still, if a looser one).
    const MOST_PATCH: usize = 64;

    /// The most mobile point of the threads: a lower bound (1/kg) on the largest mobility
    /// `sᵀ m⁻¹ s` of a point of an element (0 without elements), how fast a unit force there
    /// accelerates it ([`ContactStep`]). Rayleigh's quotient again: for any `x`, `gᵀ m⁻¹ g ≥
    /// (gᵀ x)² / (xᵀ m x)`, and over the `x` that vanish outside a set of slots `P` its largest
    /// value is `gᵀ m_P⁻¹ g`, with `m_P` the block of the threads' whole mass on `P`: the
    /// mobility with everything outside `P` held still. `P` is the element's patch, its slots
    /// and those of every element that shares one (at a knot, the crossing thread's elements
    /// with their own gradients: with only the element's own slots, a knot of two threads
    /// came out 2.6× too heavy). A small dense factor an element instead of a solve with the
    /// whole mass per slot (which took 1.9 s for the 3,280 elements of the scale study's
    /// net). On a free chain of 8 elements the bound is within 0.3 % of the exact mobility
    /// (`tests` below). Fixed slots take no force and are left out.
    pub fn thread_mobility(&self) -> Real {
        let st = &self.threads;
        let pattern = &self.asm.pattern;
        let free = |s: &u32| !st.fixed[3 * *s as usize];
        // The elements of each slot.
        let mut of_slot = vec![vec![]; st.n_slots()];
        for (e, slots) in st.elements.slots.iter().enumerate() {
            slots.iter().for_each(|&s| of_slot[s as usize].push(e));
        }
        // An element's largest mobility.
        let element = |e: usize| {
            let slots = st.elements.slots[e];
            let mut patch: Vec<u32> = (slots.iter())
                .flat_map(|&s| &of_slot[s as usize])
                .flat_map(|&near| st.elements.slots[near])
                .filter(free)
                .collect();
            patch.sort_unstable();
            patch.dedup();
            if patch.len() > Self::MOST_PATCH {
                // A hub of many threads: the element's own slots, a looser bound still.
                patch.retain(|s| slots.contains(s));
            }
            let entry = |i: usize, j: usize| {
                (pattern.block(patch[i], patch[j]))
                    .map_or(0.0, |b| self.mass[pattern.slot_index(b)])
            };
            let n = patch.len();
            // A principal block of the (factored, so positive definite) mass is positive
            // definite: the factor cannot fail but for a mass beyond f64's range.
            let Ok(llt) = Mat::from_fn(n, n, entry).llt(Side::Lower) else {
                return 0.0;
            };
            // Columns of `m_P⁻¹` at the element's free slots.
            let at = slots.map(|s| patch.binary_search(&s).ok());
            let mut columns = Mat::from_fn(n, 4, |i, k| Real::from(u8::from(at[k] == Some(i))));
            llt.solve_in_place(&mut columns);
            let l = st.element_kinds[st.elements.kind[e] as usize].cable.length;
            let mobility = |i: usize| {
                let s = Shape::at(i as Real / (Self::MOBILITY_POINTS - 1) as Real, l).s;
                let row = |j: usize, r: usize| {
                    s[j] * (0..4).map(|k| columns[(r, k)] * s[k]).sum::<Real>()
                };
                (0..4)
                    .filter_map(|j| at[j].map(|r| row(j, r)))
                    .sum::<Real>()
            };
            (0..Self::MOBILITY_POINTS)
                .map(mobility)
                .fold(0.0, Real::max)
        };
        // Independent elements, a maximum: the same bits in any order, on any thread count.
        let chunk = |r: std::ops::Range<usize>| r.map(element).fold(0.0, Real::max);
        crate::par::reduce(st.elements.slots.len(), 64, 0.0, chunk, Real::max)
    }

    /// Lanczos vectors kept before a restart from the Ritz vector.
    pub const KRYLOV: usize = 40;

    /// The Ritz vector, which warm-starts the next estimate (what a checkpoint saves).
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
    ///
    /// Lanczos in the `M`-inner product on `M⁻¹ K` (self-adjoint in that product), with full
    /// reorthogonalization, from the last Ritz vector: the largest Ritz value `θ` of the
    /// tridiagonal `T_j` converges to `λ_max` from below, and its residual `‖M⁻¹K y − θ y‖_M =
    /// β_j |s_j|` (Parlett, *The Symmetric Eigenvalue Problem*, 1998, §13.2) bounds the distance
    /// to an eigenvalue; the estimate is `θ + β_j |s_j|`, stopped when that residual is below
    /// [`CriticalStepEstimator::tolerance`] `θ`. Power iteration, which this replaced, stalled
    /// on a folded net's cluster of nearly equal top modes (its quotient changed by less than
    /// 1e-6 an iteration while 50 % below `λ_max`). The basis is restarted from the Ritz
    /// vector every [`CriticalStepEstimator::KRYLOV`] vectors, so memory stays `KRYLOV` DOF
    /// vectors whatever the scene.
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
        // Fixed DOFs carry identity rows in K and M (eigenvalue 1): keep them out of the basis.
        let free = |v: &mut [Real]| {
            v.iter_mut()
                .zip(&st.fixed)
                .filter(|(_, f)| **f)
                .for_each(|(x, _)| *x = 0.0)
        };
        let p = &asm.pattern;
        let (mut lambda, mut iterations) = (0.0, 0);
        free(&mut self.x);
        'restarts: while iterations < self.max_iterations {
            let (basis, m_basis) = (&mut self.basis, &mut self.m_basis);
            basis.clear();
            m_basis.clear();
            p.mul_mass(&self.mass, &self.x, &mut self.y);
            let m_norm = dot(&self.x, &self.y).sqrt();
            if !(m_norm > 0.0 && m_norm.is_finite()) {
                break;
            }
            basis.push(self.x.iter().map(|v| v / m_norm).collect());
            m_basis.push(self.y.iter().map(|v| v / m_norm).collect());
            let (mut alpha, mut beta): (Vec<Real>, Vec<Real>) = (vec![], vec![]);
            let mut ritz = (0.0, vec![1.0]);
            while iterations < self.max_iterations {
                iterations += 1;
                let j = basis.len() - 1;
                // w = M⁻¹ K q_j, then orthogonal to the basis in the M-product (twice: one
                // Gram–Schmidt pass loses orthogonality as θ converges).
                p.mul(&self.k, &basis[j], &mut self.y);
                free(&mut self.y);
                alpha.push(dot(&basis[j], &self.y));
                self.factor.solve(&mut self.y);
                free(&mut self.y);
                for _ in 0..2 {
                    for (q, mq) in basis.iter().zip(m_basis.iter()) {
                        let c = dot(&self.y, mq);
                        self.y.iter_mut().zip(q).for_each(|(w, q)| *w -= c * q);
                    }
                }
                p.mul_mass(&self.mass, &self.y, &mut self.r);
                let b = dot(&self.y, &self.r).max(0.0).sqrt();
                ritz = top_ritz(&alpha, &beta);
                let (theta, s) = (&ritz.0, &ritz.1);
                let residual = b * s[j].abs();
                if !theta.is_finite() {
                    break 'restarts;
                }
                lambda = theta + residual;
                // b is finite here (θ is): the basis spans an invariant subspace when it vanishes.
                let exhausted = b <= Real::EPSILON * theta.abs();
                if residual <= self.tolerance * theta.abs() || exhausted {
                    self.x = ritz_vector(basis, s);
                    break 'restarts;
                }
                if basis.len() == Self::KRYLOV {
                    break;
                }
                beta.push(b);
                basis.push(self.y.iter().map(|v| v / b).collect());
                m_basis.push(self.r.iter().map(|v| v / b).collect());
            }
            self.x = ritz_vector(basis, &ritz.1);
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

/// The threads of `st` in their design configuration, taut: the reference configuration
/// dilated by [`DESIGN_STRETCH`] about its centroid (positions `c + (1+δ)(x − c)`, gradients
/// `(1+δ) t`), so every point of every element is stretched by `δ` and the slack law is on its
/// taut branch everywhere. (Stretching the gradients alone leaves the middle of each element
/// compressed, `|r_x| = 1 − δ/2` at `ξ = ½`: those Gauss points went slack, lost their
/// stiffness, and a compact-folded net's limit came out 23 % above a dense eigensolve's.) A
/// slack or folded net is soft where it starts and this stiff later: the explicit limit is the
/// smaller of the two estimates.
pub fn design_state(st: &State) -> State {
    let mut taut = st.without_particles();
    taut.q.copy_from_slice(&taut.q_reference);
    let positions = || (taut.slot_kind.iter()).filter(|k| **k == SlotKind::Position);
    let count = positions().count().max(1) as Real;
    let centroid = (taut.slot_kind.iter().enumerate())
        .filter(|(_, k)| **k == SlotKind::Position)
        .map(|(s, _)| State::slot(&taut.q, s as u32))
        .sum::<snare_engine::Vec3>()
        / count;
    let stretch = 1.0 + DESIGN_STRETCH;
    for (s, kind) in taut.slot_kind.iter().enumerate() {
        let x = &mut taut.q[3 * s..3 * s + 3];
        let origin = match kind {
            SlotKind::Position => centroid.to_array(),
            SlotKind::Gradient => [0.0; 3],
        };
        for (x, c) in x.iter_mut().zip(origin) {
            *x = c + stretch * (*x - c);
        }
    }
    taut
}

/// The strain `δ` of [`design_state`]: small enough that the tension's geometric stiffness
/// (`EA δ`) is negligible beside the axial `EA`, large enough to be far above round-off.
pub const DESIGN_STRETCH: Real = 1e-6;

/// The largest eigenvalue of the symmetric tridiagonal matrix with diagonal `alpha` and
/// off-diagonal `beta` (one shorter), and its unit eigenvector.
fn top_ritz(alpha: &[Real], beta: &[Real]) -> (Real, Vec<Real>) {
    let k = alpha.len();
    let t = Mat::from_fn(k, k, |i, j| match i.abs_diff(j) {
        0 => alpha[i],
        1 => beta[i.min(j)],
        _ => 0.0,
    });
    match t.self_adjoint_eigen(Side::Lower) {
        Ok(eig) => (
            eig.S()[k - 1],
            (0..k).map(|i| eig.U()[(i, k - 1)]).collect(),
        ),
        Err(_) => (Real::NAN, vec![0.0; k]),
    }
}

/// `Σ s_i q_i`.
fn ritz_vector(basis: &[Vec<Real>], s: &[Real]) -> Vec<Real> {
    let mut y = vec![0.0; basis[0].len()];
    for (q, &si) in basis.iter().zip(s) {
        y.iter_mut().zip(q).for_each(|(y, q)| *y += si * q);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::Schedule;
    use snare_engine::build::build_world;
    use snare_engine::scene::parse_validated;

    /// The threads' mobility bound of a scene of straight threads (`ρA = 2 kg/m`, 0.5 m
    /// elements: `ρA l = 1 kg`) and its state.
    fn mobility(threads: &str, supports: &str) -> Real {
        let text = format!(
            r#"Scene(
                name: "mobility",
                thread: ThreadModel(section: properties(ea: 1e4, ei: 1.0, rho_a: 2.0, radius: 0.001)),
                threads: [{threads}],
                supports: [{supports}],
                solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-5)),
            )"#
        );
        let validated = parse_validated(&text, "mobility").unwrap();
        let (st, scene) = (State::pack(&build_world(&validated)), validated.scene());
        let asm = Assembler::new(&st, scene.gravity, Schedule::for_scene(scene));
        CriticalStepEstimator::new(&st, &asm)
            .unwrap()
            .thread_mobility()
    }

    /// The generalized eigenvalues of `K x = λ M x` of the estimator's matrices at `st`, dense.
    fn dense_eigenvalues(est: &mut CriticalStepEstimator, st: &State) -> Vec<Real> {
        est.estimate(st);
        let p = &est.asm.pattern;
        let n = est.threads.n_dofs();
        let column = |values: &[Real], mass: bool, j: usize| {
            let (mut e, mut y) = (vec![0.0; n], vec![0.0; n]);
            e[j] = 1.0;
            if mass {
                p.mul_mass(values, &e, &mut y);
            } else {
                p.mul(values, &e, &mut y);
            }
            y
        };
        let k: Vec<_> = (0..n).map(|j| column(&est.k, false, j)).collect();
        let m: Vec<_> = (0..n).map(|j| column(&est.mass, true, j)).collect();
        let m = Mat::from_fn(n, n, |i, j| m[j][i]);
        let k = Mat::from_fn(n, n, |i, j| 0.5 * (k[j][i] + k[i][j]));
        let eig = m.self_adjoint_eigen(Side::Lower).unwrap();
        let (u, d) = (eig.U(), eig.S());
        let half = Mat::from_fn(n, n, |i, j| u[(i, j)] / d[j].sqrt());
        let a = half.transpose() * &k * &half;
        a.self_adjoint_eigenvalues(Side::Lower).unwrap()
    }

    fn net(fold: &str) -> (State, Assembler) {
        let text = format!(
            r#"Scene(
                name: "net",
                thread: ThreadModel(section: circular(young: 131e9, diameter: 0.001, density: 1440.0),
                                    axial: slack, bending: paper),
                net: Some(NetSpec(size: (4.0, 4.0), mesh: 0.5, elements_per_cell: 1,
                                  travel: (0.0, 0.0, 1.0), fold: {fold},
                                  bullets: Some(NetBullets(mass: 0.6, speed: 21.0, angle_deg: 30.0)))),
                solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-5)),
            )"#
        );
        let validated = parse_validated(&text, "net").unwrap();
        let (st, scene) = (State::pack(&build_world(&validated)), validated.scene());
        let asm = Assembler::new(&st, scene.gravity, Schedule::for_scene(scene));
        (st, asm)
    }

    /// The paper's compact-folded deployment net: the estimate at the folded state and at the
    /// design state within 1e-5 of a dense eigensolve of the same `K` and `M`, and the
    /// explicit limit (the design estimate, the smaller) within 2 % of the dense limit of the
    /// same net built flat (measured 0.23 %; stretching the gradients alone put it 23 % above).
    #[test]
    fn a_folded_nets_limit_matches_a_dense_eigensolve() {
        let dense_dt = |est: &mut CriticalStepEstimator, st: &State| {
            2.0 / dense_eigenvalues(est, st).last().unwrap().sqrt()
        };
        let (st, asm) = net("compact(scale: 0.1)");
        let mut est = CriticalStepEstimator::new(&st, &asm).unwrap();
        let design = design_state(&st);
        for at in [&st, &design] {
            let dt = est.estimate(at).dt;
            let dense = dense_dt(&mut est, at);
            assert!((dt - dense).abs() < 1e-5 * dense, "{dt} against {dense}");
        }
        let limit = est.estimate(&st).dt.min(est.estimate(&design).dt);
        let (flat, flat_asm) = net("flat");
        let mut flat_est = CriticalStepEstimator::new(&flat, &flat_asm).unwrap();
        let flat_dense = dense_dt(&mut flat_est, &flat);
        println!("folded net's limit {limit:e} s, flat net's dense {flat_dense:e} s");
        assert!((limit - flat_dense).abs() < 0.02 * flat_dense);
    }

    /// A free element alone is its own patch, so the bound is exact: the consistent mass's
    /// end mobility `(M_e⁻¹)₀₀ = 16/(ρA l)` (the cubic-Hermite mass `ρA l/420 [156 …]`).
    #[test]
    fn a_free_element_has_the_closed_form_end_mobility() {
        let mu = mobility(
            "ThreadSpec(start: (0.0, 0.0, 0.0), end: (0.5, 0.0, 0.0), elements: 1)",
            "",
        );
        assert!((mu - 16.0).abs() < 1e-12 * 16.0, "{mu}");
    }

    /// Against the exact largest mobility (the dense inverse of the whole assembled mass, at
    /// 2,001 points an element, computed apart in numpy): a free chain of 8 elements, 13.8485
    /// at its ends, and two threads of 4 knotted end to end, each with its own gradient at the
    /// knot, their far ends pinned, 6.9245 at the knot. The patch bound is below each and
    /// within 0.3 % and 0.7 %; the element's own slots alone would give 13.68 and 2.62.
    #[test]
    fn the_patch_bound_is_close_below_the_exact_mobility() {
        let chain = mobility(
            "ThreadSpec(start: (0.0, 0.0, 0.0), end: (4.0, 0.0, 0.0), elements: 8)",
            "",
        );
        let knot = mobility(
            "ThreadSpec(start: (0.0, 0.0, 0.0), end: (2.0, 0.0, 0.0), elements: 4),
             ThreadSpec(start: (2.0, 0.0, 0.0), end: (4.0, 0.0, 0.0), elements: 4)",
            "Support(at: NodeRef(thread: 0, node: 0), kind: pinned),
             Support(at: NodeRef(thread: 1, node: 4), kind: pinned)",
        );
        println!("chain {chain}, knot {knot}");
        for (mu, exact, within) in [(chain, 13.848484665, 3e-3), (knot, 6.924497168, 7e-3)] {
            assert!(
                mu <= exact && mu >= (1.0 - within) * exact,
                "{mu} against {exact}"
            );
        }
    }

    /// The limit of the two lightest spheres (`ω² = p (1/m_a + 1/m_b)`), or of the lightest
    /// against a thread's most mobile point when that is the faster; nothing to touch, none.
    #[test]
    fn the_contact_limit_takes_the_most_mobile_pair() {
        let text = r#"Scene(
            name: "cloud",
            debris: Some(DebrisSpec(cloud: lattice(layers: 1, rows: 1, columns: 3, spacing: 1.0,
                                                layer_spacing: 1.0, distance: 0.0), radius: 0.1, mass: 0.3)),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-5)),
        )"#;
        let mut st = State::pack(&build_world(&parse_validated(text, "cloud").unwrap()));
        for (&s, m) in st.particles.slots.clone().iter().zip([0.3, 0.1, 0.2]) {
            st.lumped_mass[s as usize] = m;
        }
        let p = 1e6;
        let spheres = ContactStep::of(&st, p, p, 0.0).unwrap();
        let omega = (p * (1.0 / 0.1 + 1.0 / 0.2)).sqrt();
        assert_eq!(spheres.pair, ContactPair::SphereSphere);
        assert!((spheres.omega - omega).abs() < 1e-12 * omega);
        assert!((spheres.dt - 2.0 / omega).abs() < 1e-12 * spheres.dt);
        let thread = ContactStep::of(&st, p, p, 20.0).unwrap();
        assert_eq!(thread.pair, ContactPair::ThreadSphere);
        assert!((thread.omega - (p * 30.0f64).sqrt()).abs() < 1e-9 * thread.omega);
        // A softer thread contact point (a distributed contact's `k l/n`) leaves the spheres'.
        let soft = ContactStep::of(&st, p, p / 100.0, 20.0).unwrap();
        assert_eq!(soft.pair, ContactPair::SphereSphere);
        assert_eq!(soft.omega, spheres.omega);
        st.particles.slots.truncate(1);
        assert!(ContactStep::of(&st, p, p, 0.0).is_none());
        assert_eq!(
            ContactStep::of(&st, p, p, 20.0).unwrap().pair,
            ContactPair::ThreadSphere
        );
    }
}
