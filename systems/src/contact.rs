//! Narrowphase and penalty forces, thread–sphere and sphere–sphere (PHYSICS.md §4).
//!
//! Thread–sphere: for a candidate element, the closest point `ξ_c` of the cubic to the centre `p`
//! minimizes `φ(ξ) = ½|r(ξ) − p|²` (Newton from the best of five samples, clamped to [0, 1]).
//! Along a thread the candidate elements of one sphere form runs of consecutive elements; a run
//! gets one contact per *local minimum* of the distance: an interior `ξ_c`, or a shared node
//! where the closest points of both neighbours meet (counted once, on the lower element), or a
//! free thread end. So a contact passes from one element to the next without a jump or a
//! double count. With `u = r − p`, `d = |u|`, `n = u/d`, gap `g = d − R_T − R_P < 0`:
//!
//! ```text
//! V = p g²/2,   ∂V/∂x = p g S̃ᵀ n,   S̃ = [S₁, S₂, S₃, S₄, −1] ⊗ I₃   (x = [e; r_P])
//! ∂²V/∂x² = (p/d) S̃ᵀ (g I + (R_T + R_P) n nᵀ) S̃  −  p g b bᵀ / (d φ_xx)
//! ```
//!
//! The first term is PHYSICS.md's Jacobian at fixed `ξ_c`; the second is the motion of the
//! closest point (`∂ξ/∂x = −b/φ_xx`, `b_k = S_k r_x + S_k,x u` with `S_P = −1`, `S_P,x = 0`,
//! `φ_xx = r_x·r_x + u·r_xx`), present only for an interior `ξ_c`. Sphere–sphere is the same
//! with `S̃ = [1, −1]`. Every contact's forces sum to zero (action equals reaction).

use crate::broadphase::Broadphase;
use rayon::prelude::*;
use snare_engine::ancf::Shape;
use snare_engine::math::outer;
use snare_engine::state::State;
use snare_engine::{Mat3, Real, Vec3};

/// Candidate pairs per rayon task (fewer pairs are not worth a thread).
const PARALLEL_PAIRS: usize = 1024;

/// `f(pair, out)` for every pair and its output slot: on rayon's threads when there are
/// several and enough pairs, else in a plain loop on this thread (a one-thread pool would only
/// move the data to another core and back).
fn for_each_pair<T: Send>(
    pairs: &[(u32, u32)],
    out: &mut [T],
    f: impl Fn((&(u32, u32), &mut T)) + Sync + Send,
) {
    if rayon::current_num_threads() > 1 && pairs.len() >= 2 * PARALLEL_PAIRS {
        pairs
            .par_iter()
            .zip(out.par_iter_mut())
            .with_min_len(PARALLEL_PAIRS)
            .for_each(f);
    } else {
        pairs.iter().zip(out.iter_mut()).for_each(f);
    }
}

/// One active thread–sphere contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreadContact {
    /// Element index.
    pub element: u32,
    /// Particle index.
    pub particle: u32,
    /// Closest point on the element.
    pub xi: Real,
    /// Gap (m), negative.
    pub gap: Real,
    /// Unit normal from the sphere centre to the thread point.
    pub normal: Vec3,
}

/// One active sphere–sphere contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereContact {
    /// The two particle indices.
    pub pair: (u32, u32),
    /// Gap (m), negative.
    pub gap: Real,
    /// Centre distance (m), > 0.
    pub distance: Real,
}

/// Largest motion per step, as a fraction of the contact size, above which a step could let a
/// thread and a sphere pass through each other unseen (tunnelling).
pub const TUNNEL_FRACTION: Real = 0.25;

/// Watches every step for motion that could tunnel: a sphere centre moving more than
/// [`TUNNEL_FRACTION`] of its own radius, or a thread node more than that fraction of
/// `R_T + R_min` (thread radius plus the smallest sphere), in one step. The contact sizes are
/// fixed for a run, so they are taken once, here, not every step.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TunnelWatch {
    q_prev: Vec<Real>,
    node_size: Real,
    /// Steps over the bound so far.
    pub steps: usize,
    /// The worst `(ratio, time, slot)` seen.
    pub worst: (Real, Real, u32),
}

impl TunnelWatch {
    /// Start watching from the state `st`.
    pub fn new(st: &State) -> Self {
        let r_min = st
            .particles
            .radius
            .iter()
            .copied()
            .fold(Real::INFINITY, Real::min);
        let thread_radius = st
            .element_kinds
            .iter()
            .map(|k| k.radius)
            .fold(0.0, Real::max);
        TunnelWatch {
            q_prev: st.q.clone(),
            node_size: thread_radius + r_min,
            steps: 0,
            worst: (0.0, 0.0, 0),
        }
    }

    /// Measure the step that led to `st`.
    pub fn observe(&mut self, st: &State) {
        let q0 = &self.q_prev;
        let moved = |s: u32| (State::slot(&st.q, s) - State::slot(q0, s)).length();
        // The largest ratio, ties to the lowest slot: the same whatever the thread split.
        let larger = |a: (Real, u32), b: (Real, u32)| {
            if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                b
            } else {
                a
            }
        };
        let spheres = &st.particles;
        let ratio = |k: usize| {
            (
                moved(spheres.slots[k]) / spheres.radius[k],
                spheres.slots[k],
            )
        };
        let n = spheres.slots.len();
        let mut worst = if n >= 2 * PARALLEL_PAIRS && rayon::current_num_threads() > 1 {
            (0..n)
                .into_par_iter()
                .with_min_len(PARALLEL_PAIRS)
                .map(ratio)
                .reduce(|| (0.0, 0), larger)
        } else {
            (0..n).map(ratio).fold((0.0, 0), larger)
        };
        for &s in st.thread_nodes.iter().flatten() {
            worst = larger(worst, (moved(s) / self.node_size, s));
        }
        if worst.0 > TUNNEL_FRACTION {
            self.steps += 1;
            if worst.0 > self.worst.0 {
                self.worst = (worst.0, st.time, worst.1);
            }
        }
        self.q_prev.copy_from_slice(&st.q);
    }

    /// The summary's warning, if any step was over the bound.
    pub fn warning(&self) -> Option<String> {
        (self.steps > 0).then(|| {
            format!(
                "tunnelling risk: in {} steps something moved more than {TUNNEL_FRACTION} of the \
                 contact size in one step (worst {:.2} at t = {:.6e} s, slot {}): reduce solver.dt",
                self.steps, self.worst.0, self.worst.1, self.worst.2
            )
        })
    }
}

/// The closest point of an element's cubic to `p`: `(ξ, interior)`.
pub fn closest_point(e: &[Vec3; 4], l: Real, p: Vec3) -> (Real, bool) {
    let dist2 = |xi: Real| (Shape::at(xi, l).position(e) - p).length_squared();
    let mut xi = [0.0, 0.25, 0.5, 0.75, 1.0]
        .into_iter()
        .min_by(|a, b| dist2(*a).total_cmp(&dist2(*b)))
        .unwrap_or(0.0);
    for _ in 0..30 {
        let sh = Shape::at(xi, l);
        let u = sh.position(e) - p;
        let (rx, rxx) = (sh.gradient(e), sh.curvature_vector(e));
        // φ' and φ'' in x = ξ l.
        let (g1, g2) = (u.dot(rx), rx.dot(rx) + u.dot(rxx));
        let step = if g2 > 0.0 { -g1 / g2 } else { -g1.signum() * l };
        let next = (xi + step / l).clamp(0.0, 1.0);
        let done = (next - xi).abs() < 1e-13;
        xi = next;
        if done {
            break;
        }
    }
    (xi, xi > 0.0 && xi < 1.0)
}

/// Contact detection and forces for one scene.
pub struct ContactSystem {
    /// Penalty stiffness (N/m).
    pub penalty: Real,
    /// The broadphase.
    pub broadphase: Broadphase,
    /// Active thread–sphere contacts of the last evaluation.
    pub thread_contacts: Vec<ThreadContact>,
    /// Active sphere–sphere contacts of the last evaluation.
    pub sphere_contacts: Vec<SphereContact>,
    /// The generalized contact forces `(slot, −∂V/∂x)` of the last evaluation, for the energy
    /// audit's contact power ([`ContactSystem::power`]).
    pub forces: Vec<(u32, Vec3)>,
    first_element: Vec<u32>,
    /// `(element, ξ, interior)` of each element–sphere candidate pair, in pair order.
    candidates: Vec<(u32, Real, bool)>,
    /// Gap of each sphere–sphere candidate pair, in pair order.
    sphere_gaps: Vec<Real>,
}

/// What a contact evaluation adds: its energy and, per contact, the slots, generalized
/// forces `∂V/∂x` and Hessian blocks it contributes.
pub struct ContactTerms<'a> {
    /// `(slot, force)` pairs to add to the residual.
    pub forces: &'a mut dyn FnMut(u32, Vec3),
    /// `(row slot, column slot, block)` to add to the stiffness, if wanted.
    pub blocks: Option<&'a mut dyn FnMut(u32, u32, Mat3)>,
}

impl ContactSystem {
    /// Set up for `st` with penalty `penalty` and broadphase `margin`.
    pub fn new(st: &State, penalty: Real, margin: Real) -> Self {
        let mut first_element = vec![u32::MAX; st.thread_nodes.len()];
        for (el, &t) in st.elements.thread.iter().enumerate().rev() {
            first_element[t as usize] = el as u32;
        }
        ContactSystem {
            penalty,
            broadphase: Broadphase::new(st, margin),
            thread_contacts: vec![],
            sphere_contacts: vec![],
            forces: vec![],
            first_element,
            candidates: vec![],
            sphere_gaps: vec![],
        }
    }

    /// Detect the contacts of `st` (broadphase refit included). The per-pair work (closest
    /// points, sphere distances) runs in parallel into buffers in pair order; the contacts are
    /// then picked from them in that order on one thread, so the result does not depend on the
    /// thread count.
    pub fn detect(&mut self, st: &State) {
        self.broadphase.update(st);
        self.thread_contacts.clear();
        self.sphere_contacts.clear();
        let pairs = std::mem::take(&mut self.broadphase.element_sphere);
        self.candidates.resize(pairs.len(), (0, 0.0, false));
        let closest = |(&(el, p), c): (&(u32, u32), &mut (u32, Real, bool))| {
            let kind = &st.element_kinds[st.elements.kind[el as usize] as usize];
            let e = st.gather(&st.q, el as usize);
            let centre = State::slot(&st.q, st.particles.slots[p as usize]);
            let (xi, interior) = closest_point(&e, kind.cable.length, centre);
            *c = (el, xi, interior);
        };
        for_each_pair(&pairs, &mut self.candidates, closest);
        let mut i = 0;
        while i < pairs.len() {
            // One particle and one thread at a time: a run of consecutive candidate elements.
            let particle = pairs[i].1;
            let thread = st.elements.thread[pairs[i].0 as usize];
            let mut j = i;
            while j < pairs.len()
                && pairs[j].1 == particle
                && st.elements.thread[pairs[j].0 as usize] == thread
            {
                j += 1;
            }
            self.thread_region(st, particle, i..j);
            i = j;
        }
        self.broadphase.element_sphere = pairs;
        let pairs = &self.broadphase.sphere_sphere;
        self.sphere_gaps.resize(pairs.len(), 0.0);
        let distance = |(&(a, b), out): (&(u32, u32), &mut Real)| {
            let (sa, sb) = (
                st.particles.slots[a as usize],
                st.particles.slots[b as usize],
            );
            let d2 = (State::slot(&st.q, sa) - State::slot(&st.q, sb)).length_squared();
            let reach = st.particles.radius[a as usize] + st.particles.radius[b as usize];
            // Only pairs that touch need the square root; a coincident pair has no normal
            // and gets no force (as a zero distance gives none).
            *out = if d2 < reach * reach && d2 > 0.0 {
                d2.sqrt()
            } else {
                Real::INFINITY
            };
        };
        for_each_pair(pairs, &mut self.sphere_gaps, distance);
        for (&(a, b), &distance) in pairs.iter().zip(&self.sphere_gaps) {
            if distance < Real::INFINITY {
                let reach = st.particles.radius[a as usize] + st.particles.radius[b as usize];
                self.sphere_contacts.push(SphereContact {
                    pair: (a, b),
                    gap: distance - reach,
                    distance,
                });
            }
        }
    }

    /// The contacts of one particle with one thread, from the closest points of its run of
    /// candidate elements `range` (indices into the candidate buffer).
    fn thread_region(&mut self, st: &State, particle: u32, range: std::ops::Range<usize>) {
        let p = State::slot(&st.q, st.particles.slots[particle as usize]);
        let rp = st.particles.radius[particle as usize];
        let candidates = &self.candidates[range];
        let thread = st.elements.thread[candidates[0].0 as usize] as usize;
        let (first, last) = (
            self.first_element[thread],
            self.first_element[thread] + st.thread_nodes[thread].len() as u32 - 2,
        );
        for (k, &(el, xi, interior)) in candidates.iter().enumerate() {
            let keep = interior
                || if xi == 0.0 {
                    // Start node: a thread end, or a node whose lower neighbour is no
                    // candidate. A candidate lower neighbour either ends here too (and keeps
                    // the contact) or comes closer inside (so the node is no minimum).
                    el == first || !(k > 0 && candidates[k - 1].0 == el - 1)
                } else {
                    // End node: keep it here only if the upper neighbour is not a candidate
                    // pulling away from it.
                    el == last
                        || !(k + 1 < candidates.len()
                            && candidates[k + 1].0 == el + 1
                            && candidates[k + 1].1 > 0.0)
                };
            if !keep {
                continue;
            }
            let kind = &st.element_kinds[st.elements.kind[el as usize] as usize];
            let e = st.gather(&st.q, el as usize);
            let u = Shape::at(xi, kind.cable.length).position(&e) - p;
            let d = u.length();
            let gap = d - kind.radius - rp;
            if gap < 0.0 && d > 0.0 {
                self.thread_contacts.push(ThreadContact {
                    element: el,
                    particle,
                    xi,
                    gap,
                    normal: u / d,
                });
            }
        }
    }

    /// The power of the last evaluation's contact forces at the velocities `v`,
    /// `Σ f·v` over [`ContactSystem::forces`] (W).
    pub fn power(&self, v: &[Real]) -> Real {
        self.forces
            .iter()
            .map(|&(s, f)| f.dot(State::slot(v, s)))
            .sum()
    }

    /// Add the forces (and, if asked, the Hessian blocks) of the contacts detected last;
    /// returns the penalty energy.
    pub fn apply(&mut self, st: &State, terms: ContactTerms<'_>) -> Real {
        let ContactTerms { forces, mut blocks } = terms;
        self.forces.clear();
        let kept = &mut self.forces;
        let mut forces = |s: u32, f: Vec3| {
            kept.push((s, -f));
            forces(s, f);
        };
        let pen = self.penalty;
        let mut energy = 0.0;
        for c in &self.thread_contacts {
            let kind = &st.element_kinds[st.elements.kind[c.element as usize] as usize];
            let e = st.gather(&st.q, c.element as usize);
            let sh = Shape::at(c.xi, kind.cable.length);
            let mut slots = [0u32; 5];
            slots[..4].copy_from_slice(&st.elements.slots[c.element as usize]);
            slots[4] = st.particles.slots[c.particle as usize];
            let s = [sh.s[0], sh.s[1], sh.s[2], sh.s[3], -1.0];
            let n = c.normal;
            energy += 0.5 * pen * c.gap * c.gap;
            for k in 0..5 {
                forces(slots[k], n * (pen * c.gap * s[k]));
            }
            if let Some(add) = blocks.as_deref_mut() {
                let p = State::slot(&st.q, slots[4]);
                let u = sh.position(&e) - p;
                let d = u.length();
                let core = (Mat3::IDENTITY * c.gap + outer(n, n) * (d - c.gap)) * (pen / d);
                let rx = sh.gradient(&e);
                let phi_xx = rx.dot(rx) + u.dot(sh.curvature_vector(&e));
                let moving = c.xi > 0.0 && c.xi < 1.0 && phi_xx > 0.0;
                let dx = [sh.dx[0], sh.dx[1], sh.dx[2], sh.dx[3], 0.0];
                let b: [Vec3; 5] = std::array::from_fn(|k| rx * s[k] + u * dx[k]);
                for k in 0..5 {
                    for m in 0..5 {
                        let mut h = core * (s[k] * s[m]);
                        if moving {
                            h -= outer(b[k], b[m]) * (pen * c.gap / (d * phi_xx));
                        }
                        add(slots[k], slots[m], h);
                    }
                }
            }
        }
        for c in &self.sphere_contacts {
            let (a, b) = (
                st.particles.slots[c.pair.0 as usize],
                st.particles.slots[c.pair.1 as usize],
            );
            let u = State::slot(&st.q, a) - State::slot(&st.q, b);
            let d = c.distance;
            let n = u / d;
            energy += 0.5 * pen * c.gap * c.gap;
            forces(a, n * (pen * c.gap));
            forces(b, n * (-pen * c.gap));
            if let Some(add) = blocks.as_deref_mut() {
                let h = (Mat3::IDENTITY * c.gap + outer(n, n) * (d - c.gap)) * (pen / d);
                add(a, a, h);
                add(b, b, h);
                add(a, b, -h);
                add(b, a, -h);
            }
        }
        energy
    }
}
