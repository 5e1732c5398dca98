//! Narrowphase and penalty forces, thread–sphere and sphere–sphere (docs/theory.md §4); the
//! threads' contact with each other is [`threads`]', the rigid bodies' with everything is
//! [`bodies`]'.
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
//! The first term is docs/theory.md §4's Jacobian at fixed `ξ_c`; the second is the motion of the
//! closest point (`∂ξ/∂x = −b/φ_xx`, `b_k = S_k r_x + S_k,x u` with `S_P = −1`, `S_P,x = 0`,
//! `φ_xx = r_x·r_x + u·r_xx`), present only for an interior `ξ_c`. Sphere–sphere is the same
//! with `S̃ = [1, −1]`. Every contact's forces sum to zero (action equals reaction).
//!
//! Distributed thread–sphere contact (`contact.thread: distributed(penalty: k, points: n)`,
//! beyond the paper, docs/theory.md §4):
//! `V = Σᵢ (k l/n) gᵢ²/2` over the element's midpoints `ξᵢ = (i + ½)/n` that penetrate, the
//! midpoint rule of `∫ (k/2) g² ds`. Each is the point contact above with stiffness `k l/n` at
//! a *fixed* `ξᵢ`: the same force and first Hessian term, no closest-point motion term. Why:
//! one contact per local minimum lets an element bent around a sphere penetrate it at a
//! second point unseen until that one is the nearer, and then release the energy stored there
//! (the 4 m capture: 132 J injected by 0.5 s; distributed −0.4 J, docs/paper_capture.md).
//! Fixed points make the potential exact for the rule, so it conserves energy like any
//! conservative force; the price is a ripple of the potential at the point spacing.
//!
//! Normal damping (`contact.restitution: e < 1`, beyond the paper): each contact spring of
//! stiffness `k` gets a dashpot on its gap rate `ġ = n·(v_T − v_P)`, the generalized force
//! `c ġ S̃ᵀ n` (`v_T = S(ξ) ė`) with `c = 2ζ √(k m_eff)`, the damping ratio of the linear
//! spring–dashpot whose head-on impact rebounds with `e`:
//! `ζ = −ln e / √(π² + ln² e)`, `e = exp(−πζ/√(1 − ζ²))` (the contact ends where the gap closes).
//! `m_eff` is the pair's reduced mass, a thread point's mass taken as its share of its
//! element's lumped mass `1/m_T = (1/m_i + 1/m_j)/2` over the element's two nodes (half of
//! each element at a node, plus a bullet): all of `m_T` for the paper's point contact, `m_T/n`
//! at each of a distributed contact's `n` points. Exact for sphere–sphere, a lumped-mass
//! reading for a thread. The distributed points are then the midpoint rule of a dashpot
//! density `2ζ √(k ρ)` along the thread (`ρ = m_T/l`, each piece of thread rebounds from a
//! heavy sphere with `e`, however many points press it); with all of `m_T` at every point the
//! density would be `√n` times that, and a thread would not rebound at all at `e = 0.2` with
//! `n = 16`. It
//! dissipates `c ġ²`; it pulls where the gap opens faster than `k g / c` (the model's known
//! tail, kept so that `e` is the closed form's). Its Jacobians: `C = c S̃ᵀ n nᵀ S̃` and
//! `K = (c/d) S̃ᵀ (n (P Δv)ᵀ + ġ P) S̃`, `P = I − n nᵀ`, plus, at an interior closest point,
//! its motion `−(∂R/∂ξ) bᵀ/φ_xx`.
//!
//! Friction (`contact.friction: μ`, beyond the paper): each contact spring also gets the
//! regularized Coulomb force of [`friction`] on the slip of the thread point against the sphere,
//! weighed onto the element's slots by `S̃` like the spring; its position Jacobian at an interior
//! closest point adds the same motion term, with `∂R/∂ξ` from `∂u/∂ξ = r_x` and
//! `∂Δv/∂ξ = v_x`.

pub mod bodies;
pub mod broadphase;
pub mod friction;
pub mod spheres;
pub mod threads;

use crate::contact::broadphase::{Broadphase, bounds, control_points};
use crate::contact::friction::Friction;
use crate::par;
use snare_engine::ancf::Shape;
use snare_engine::math::{dot_lanes, max_lanes, max_lanes_zip, outer};
use snare_engine::scene::ThreadContactModel;
use snare_engine::state::{SlotKind, State};
use snare_engine::{Mat3, Real, Vec3};
use spheres::{SphereDamping, SpherePairs};

/// Candidate pairs per rayon task (fewer pairs are not worth a thread).
const PARALLEL_PAIRS: usize = 1024;

/// `f(pair, out)` for every pair and its output slot, in chunks of [`PARALLEL_PAIRS`].
fn for_each_pair<T: Send>(
    pairs: &[(u32, u32)],
    out: &mut [T],
    f: impl Fn((&(u32, u32), &mut T)) + Sync + Send,
) {
    par::for_chunks(out, PARALLEL_PAIRS, |c, out| {
        pairs[c * PARALLEL_PAIRS..].iter().zip(out).for_each(&f);
    });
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
    /// The contact's stiffness (N/m): `contact.penalty` at a closest point, `k l/n` at a
    /// point of a distributed contact.
    pub stiffness: Real,
    /// Whether `xi` is a closest point (moving with the state: the Hessian's second term) and
    /// not a fixed point of a distributed contact.
    pub closest: bool,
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
/// `R_T + R_min` (thread radius plus the smallest sphere; `2 R_T` where it is smaller and the
/// threads touch each other), in one step. The contact sizes are
/// fixed for a run, so they are taken once, here, not every step.
///
/// A step's motion is measured as `h |v|` at its end, not as the change of position `q' − q`:
/// the two differ by `h² |a|/2` (velocity Verlet: `q' − q = h v½ = h (v' − h a'/2)`), small
/// beside the motion wherever the step resolves a contact at all, and the change of position
/// needed a copy of `q` kept and renewed every step: reading `q`, the copy, and writing it was
/// ~7 % of a 1,000-sphere lattice's step, the velocities' pass under half of that
/// (`docs/performance.md`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TunnelWatch {
    node_size: Real,
    /// Steps over the bound so far.
    pub steps: usize,
    /// The worst `(ratio, time, slot)` seen.
    pub worst: (Real, Real, u32),
    /// Each chunk of spheres' worst `(ratio², slot)` of the last step.
    #[serde(skip)]
    parts: Vec<(Real, u32)>,
    /// `1/R²` of each sphere (the radii are fixed for a run; rebuilt after a checkpoint).
    #[serde(skip)]
    inv_r2: Vec<Real>,
    /// The thread nodes' slots, ascending, each once (`State::thread_slots`; rebuilt after a
    /// checkpoint).
    #[serde(skip)]
    nodes: Vec<u32>,
}

impl TunnelWatch {
    /// Start watching the state `st`, whose threads touch each other if `self_contact`.
    pub fn new(st: &State, self_contact: bool) -> Self {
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
        let threads = if self_contact {
            2.0 * thread_radius
        } else {
            Real::INFINITY
        };
        TunnelWatch {
            node_size: (thread_radius + r_min).min(threads),
            steps: 0,
            worst: (0.0, 0.0, 0),
            parts: vec![],
            inv_r2: vec![],
            nodes: vec![],
        }
    }

    /// Measure the step of length `h` that led to `st`. Ratios are compared squared (the square
    /// root only for the worst); the spheres' velocities are read in parallel chunks.
    pub fn observe(&mut self, st: &State, h: Real) {
        // The largest ratio, ties to the lowest slot: the same whatever the thread split.
        let larger = |a: (Real, u32), b: (Real, u32)| {
            if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                b
            } else {
                a
            }
        };
        if self.nodes.is_empty() {
            self.nodes = st.thread_slots(SlotKind::Position);
        }
        let h2 = h * h;
        let moved2 = |s: u32| State::slot(&st.v, s).length_squared() * h2;
        let node2 = self.node_size * self.node_size;
        // The nodes' largest ratio as the spheres' below: in four lanes, which node only if over.
        let nodes = &self.nodes;
        let mut worst = (max_lanes(nodes.len(), |i| moved2(nodes[i])) / node2, 0);
        if worst.0.sqrt() > TUNNEL_FRACTION {
            worst.1 = nodes
                .iter()
                .copied()
                .find(|&s| moved2(s) / node2 == worst.0)
                .unwrap_or(0);
        }
        let radius = &st.particles.radius;
        if self.inv_r2.len() != radius.len() {
            self.inv_r2 = radius.iter().map(|r| 1.0 / (r * r)).collect();
        }
        let dofs = st.particle_dofs();
        let (v, inv_r2, first) = (&st.v[dofs.clone()], &self.inv_r2, dofs.start / 3);
        let chunk = par::CHUNK;
        self.parts.resize(radius.len().div_ceil(chunk), (0.0, 0));
        par::for_chunks(&mut self.parts, 1, |c, part| {
            let inv_r2 = &inv_r2[c * chunk..][..chunk.min(inv_r2.len() - c * chunk)];
            let v = &v[3 * c * chunk..].as_chunks::<3>().0[..inv_r2.len()];
            let ratio2 = |v: &[Real; 3], w: &Real| Vec3::from_array(*v).length_squared() * h2 * w;
            // The largest ratio in a pass without branches; which sphere it is (the first of
            // equals) only for a chunk over the bound.
            let worst2 = max_lanes_zip(v, inv_r2, ratio2);
            part[0] = (worst2, first as u32);
            if worst2.sqrt() > TUNNEL_FRACTION {
                let over = v
                    .iter()
                    .zip(inv_r2)
                    .position(|(v, w)| ratio2(v, w) == worst2);
                part[0].1 = (first + c * chunk + over.unwrap_or(0)) as u32;
            }
        });
        let worst = self.parts.iter().fold(worst, |w, &p| larger(w, p));
        let worst = (worst.0.sqrt(), worst.1);
        if worst.0 > TUNNEL_FRACTION {
            self.steps += 1;
            if worst.0 > self.worst.0 {
                self.worst = (worst.0, st.time, worst.1);
            }
        }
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

/// The squared distance from `centre` to the box `(lo, hi)` (0 inside it).
fn box_distance2((lo, hi): (Vec3, Vec3), centre: Vec3) -> Real {
    (lo - centre)
        .max(centre - hi)
        .max(Vec3::ZERO)
        .length_squared()
}

/// How often [`apart_subdivided`] halves a candidate's cubic: into 32nds, where needed. Of
/// the capture scene's candidates inside their element's control box, 99 % turn out apart; the
/// boxes of the halves prove 46 % of them so, of the quarters 68 %, of the eighths 82 %, of the
/// sixteenths 91 %, each for a few box tests instead of a closest-point iteration. A proof is
/// kept for as long as it holds ([`Candidate::until`]), so a deeper one is paid for once in
/// many steps: with 32nds the capture scene's closest points fell from ~48 to ~14 a step
/// (against eighths), its contact stage 15 % in all (16ths and 64ths the same within the
/// machine's spread, 8ths and 128ths slower, `docs/performance.md`).
const SUBDIVISIONS: u32 = 5;

/// Whether the cubic Bézier curve of `points` lies `reach` (`reach2 = reach²`) or more from
/// `centre`, proved by the boxes of its halves (de Casteljau at ½), of theirs, `depth` times:
/// each piece lies in its own control points' box, and the pieces' boxes hug the curve ever
/// closer. Exact: `Some` only if no point of the curve is within `reach` (`None` may still be
/// apart), with the least squared distance of the proving boxes (the curve is no closer).
fn apart_subdivided(points: &[Vec3; 4], centre: Vec3, reach2: Real, depth: u32) -> Option<Real> {
    let mut least = Real::INFINITY;
    for half in halves(points) {
        let d2 = box_distance2(bounds(&half), centre);
        let d2 = if d2 >= reach2 {
            d2
        } else if depth > 1 {
            apart_subdivided(&half, centre, reach2, depth - 1)?
        } else {
            return None;
        };
        least = least.min(d2);
    }
    Some(least)
}

/// The control points of the two halves of the cubic Bézier curve of `points` (de Casteljau
/// at ½): each half lies in its own control points' hull.
pub fn halves(points: &[Vec3; 4]) -> [[Vec3; 4]; 2] {
    let [p0, p1, p2, p3] = *points;
    let (a, m, b) = ((p0 + p1) * 0.5, (p1 + p2) * 0.5, (p2 + p3) * 0.5);
    let (a2, b1) = ((a + m) * 0.5, (m + b) * 0.5);
    let mid = (a2 + b1) * 0.5;
    [[p0, a, a2, mid], [mid, b1, b, p3]]
}

/// The fraction of the contact reach a pair's proved clearance is shortened by before it is
/// kept ([`Candidate::until`]), for the round-off of the distances and motions summed into it
/// (~1e-14 m on distances of metres): a nanometre on the paper's 0.15 m.
pub(crate) const CLEARANCE_ROUND_OFF: Real = 1e-8;

/// The closest point of an element's cubic to `p`: `(ξ, interior)`.
pub fn closest_point(e: &[Vec3; 4], l: Real, p: Vec3) -> (Real, bool) {
    // The best of five samples, each distance computed once (ties to the lower ξ).
    let samples = [0.0, 0.25, 0.5, 0.75, 1.0].map(|xi| {
        let d2 = (Shape::at(xi, l).position(e) - p).length_squared();
        (xi, d2)
    });
    let mut xi = samples
        .into_iter()
        .reduce(|a, b| if b.1 < a.1 { b } else { a })
        .map_or(0.0, |(xi, _)| xi);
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

/// The midpoint `ξᵢ = (i + ½)/n` of piece `i` of `n` of an element (a distributed contact's
/// points).
fn midpoint(i: u32, n: u32) -> Real {
    (i as Real + 0.5) / n as Real
}

/// The contact of an `(element, particle)` pair at the point `xi` of the element, if they
/// overlap there (`g = |r(ξ) − p| − R_T − R_P < 0`).
fn contact_at(
    st: &State,
    (element, particle): (u32, u32),
    xi: Real,
    stiffness: Real,
    closest: bool,
) -> Option<ThreadContact> {
    let p = State::slot(&st.q, st.particles.slots[particle as usize]);
    let rp = st.particles.radius[particle as usize];
    let kind = &st.element_kinds[st.elements.kind[element as usize] as usize];
    let e = st.gather(&st.q, element as usize);
    let u = Shape::at(xi, kind.cable.length).position(&e) - p;
    let d = u.length();
    let gap = d - kind.radius - rp;
    (gap < 0.0 && d > 0.0).then(|| ThreadContact {
        element,
        particle,
        xi,
        gap,
        normal: u / d,
        stiffness,
        closest,
    })
}

/// The damping ratio `ζ = −ln e / √(π² + ln² e)` of the spring–dashpot whose head-on impact
/// rebounds with restitution `e ∈ (0, 1]` (module docs).
pub fn damping_ratio(restitution: Real) -> Real {
    let log = restitution.ln();
    -log / (std::f64::consts::PI.powi(2) + log * log).sqrt()
}

/// Each element's lumped point mass `m_T` (kg), `1/m_T = (1/m_i + 1/m_j)/2` over its two
/// nodes, each node holding half of every element at it plus its point mass (module docs: the
/// dashpot's reduced mass).
pub fn element_point_masses(st: &State) -> Vec<Real> {
    let mut node = st.lumped_mass.clone();
    for (slots, kind) in st.elements.slots.iter().zip(&st.elements.kind) {
        let kind = &st.element_kinds[*kind as usize];
        for s in [slots[0], slots[2]] {
            node[s as usize] += 0.5 * kind.rho_a * kind.cable.length;
        }
    }
    (st.elements.slots.iter())
        .map(|s| 2.0 / (1.0 / node[s[0] as usize] + 1.0 / node[s[2] as usize]))
        .collect()
}

/// `[Σ F·v, Σ F·a]` of generalized forces `(slot, F)` with the velocities `v` and the
/// accelerations `acc` (the energy audit's powers).
pub fn forces_dot(forces: &[(u32, Vec3)], v: &[Real], acc: &[Real]) -> [Real; 2] {
    [v, acc].map(|x| {
        (forces.iter())
            .map(|&(s, f)| f.dot(State::slot(x, s)))
            .sum::<Real>()
    })
}

/// The velocity-dependent forces of the contacts: a dashpot beside each penalty spring and
/// friction (module docs, [`crate::contact::friction`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactDamping {
    /// The damping ratio `ζ` of every contact's dashpot (0: none).
    pub zeta: Real,
    /// The friction of every contact, if any.
    pub friction: Option<Friction>,
    /// Each element's lumped point mass `m_T` (kg).
    element_mass: Vec<Real>,
    /// Each particle's mass (kg).
    sphere_mass: Vec<Real>,
}

impl ContactDamping {
    /// The dashpots of restitution `e ∈ (0, 1]` (none at 1) and the `friction` for the
    /// contacts of `st`.
    pub fn new(st: &State, restitution: Real, friction: Option<Friction>) -> Self {
        let sphere_mass = (st.particles.slots.iter())
            .map(|&s| st.lumped_mass[s as usize])
            .collect();
        ContactDamping {
            zeta: damping_ratio(restitution),
            friction,
            element_mass: element_point_masses(st),
            sphere_mass,
        }
    }

    /// `c = 2ζ √(k m_eff)` of a contact of stiffness `k` between `element` and `particle`,
    /// the thread point carrying `share` of its element's `m_T`
    /// ([`ContactSystem::thread_point_share`]).
    fn thread_coefficient(&self, k: Real, share: Real, element: u32, particle: u32) -> Real {
        let (mt, ms) = (
            self.element_mass[element as usize] * share,
            self.sphere_mass[particle as usize],
        );
        2.0 * self.zeta * (k * mt * ms / (mt + ms)).sqrt()
    }

    /// The spheres' dashpot and friction, with the velocities of `st`.
    fn spheres<'a>(&'a self, st: &'a State) -> SphereDamping<'a> {
        SphereDamping {
            zeta: self.zeta,
            friction: self.friction,
            mass: &self.sphere_mass,
            v: st.v[st.particle_dofs()].as_chunks::<3>().0,
        }
    }
}

/// What a contact evaluation returns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOutput {
    /// The penalty energy (J).
    pub energy: Real,
    /// The power the dashpots and the friction dissipate (W).
    pub dissipation: Real,
    /// The friction's part of `dissipation` (W).
    pub friction: Real,
}

/// Contact detection and forces for one scene.
pub struct ContactSystem {
    /// Penalty stiffness (N/m).
    pub penalty: Real,
    /// How threads press on spheres (the paper's point contact unless set).
    pub thread_model: ThreadContactModel,
    /// The broadphase.
    pub broadphase: Broadphase,
    /// Active thread–sphere contacts of the last evaluation.
    pub thread_contacts: Vec<ThreadContact>,
    /// Sphere–sphere forces of the last evaluation, per candidate pair and per sphere.
    pub spheres: SpherePairs,
    /// The generalized thread–sphere contact forces `(slot, −∂V/∂x)` of the last evaluation,
    /// for the energy audit's contact powers ([`ContactSystem::powers`]).
    pub forces: Vec<(u32, Vec3)>,
    /// The dashpots, if the contacts are damped.
    pub damping: Option<ContactDamping>,
    /// The thread–sphere dashpots' generalized forces `(slot, force)` of the last evaluation.
    pub damping_forces: Vec<(u32, Vec3)>,
    /// The thread–sphere friction's generalized forces `(slot, force)` of the last evaluation.
    pub friction_forces: Vec<(u32, Vec3)>,
    /// Each element–sphere candidate pair's narrowphase, in pair order.
    candidates: Vec<Candidate>,
    /// [`Broadphase::element_searches`] when `candidates` was last filled anew (their
    /// [`Candidate::until`] hold for that search's pairs only).
    candidates_of: usize,
    /// Each element's control points, their box and their travel (current for the
    /// broadphase's `near_elements` only): taken once per detection, not per candidate.
    hulls: Vec<Hull>,
    /// Partial sums of the spheres' contact power, per chunk.
    power_parts: Vec<Real>,
}

/// An element's Bézier [`control_points`] at its last detection, their box, and how far they
/// have travelled over all its detections (each adds the largest distance a control point
/// moved since the one before; m). Every point of the cubic is a weighted mean of the control
/// points, so no point of it moves farther between two detections than the travel between
/// them.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Hull {
    pub(crate) points: [Vec3; 4],
    pub(crate) bounds: (Vec3, Vec3),
    pub(crate) travelled: Real,
}

impl Hull {
    /// Move to the element's control points `points` at a new detection, adding the
    /// largest distance a control point moved to the travel.
    pub(crate) fn track(&mut self, points: [Vec3; 4]) {
        let moved = (points.iter().zip(&self.points))
            .map(|(p, was)| (*p - *was).length_squared())
            .fold(0.0, Real::max);
        self.travelled += moved.sqrt();
        (self.points, self.bounds) = (points, bounds(&points));
    }
}

/// The narrowphase of one element–sphere candidate pair.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// The closest point of the point contact; NaN for a pair proved apart (its nodes are
    /// then apart too, so no neighbour's node contact depends on it) and under the
    /// distributed contact.
    xi: Real,
    /// Whether `xi` is inside the element.
    interior: bool,
    /// The pair stays apart while its element's travel plus the spheres' motion since the
    /// element search ([`Broadphase::sphere_motion`]) is below this (m): proved apart by a
    /// clearance `c` at a detection where they were `T` and `S`, the curve has since moved by
    /// less than `travel − T` and the centre by less than `S + sphere_motion`, so it is
    /// `c + T − S`; −∞ until proved. A pair the boxes proved apart is then tested only once
    /// its element or a sphere has moved (the capture scene's box tests ran for every
    /// candidate every step, ~40 % of its contact stage, `docs/performance.md`).
    until: Real,
    /// A distributed contact's points that penetrate (bit `i`: `ξᵢ`), found in the parallel
    /// pass so that the pick in pair order only evaluates those.
    touching: u64,
}

/// What a contact evaluation adds to: the residual, which takes the generalized forces
/// `∂V/∂x`, and the stiffness, which takes the Hessian blocks.
pub struct ContactTerms<'a> {
    /// The residual (one entry per DOF).
    pub residual: &'a mut [Real],
    /// `(row slot, column slot, block)` to add to the stiffness, if wanted.
    pub blocks: Option<&'a mut dyn FnMut(u32, u32, Mat3)>,
    /// The same for the damping matrix `∂r/∂q̇` (the dashpots), if wanted.
    pub damping_blocks: Option<&'a mut dyn FnMut(u32, u32, Mat3)>,
}

impl ContactSystem {
    /// Set up for `st` with penalty `penalty` and broadphase `margin`.
    pub fn new(st: &State, penalty: Real, margin: Real) -> Self {
        ContactSystem {
            penalty,
            thread_model: ThreadContactModel::Point,
            broadphase: Broadphase::new(st, margin),
            thread_contacts: vec![],
            spheres: SpherePairs::default(),
            forces: vec![],
            damping: None,
            damping_forces: vec![],
            friction_forces: vec![],
            candidates: vec![],
            candidates_of: usize::MAX,
            hulls: vec![],
            power_parts: vec![],
        }
    }

    /// Detect the thread contacts of `st` (broadphase refit included; the sphere pairs are
    /// evaluated with their forces, [`ContactSystem::apply`]). The candidates' tests (kept
    /// proofs, boxes, closest points) run in parallel into a buffer in pair order; the thread
    /// contacts are then picked from it in that order on one thread, so the result does not
    /// depend on the thread count.
    pub fn detect(&mut self, st: &State) {
        self.broadphase.update(st);
        self.narrowphase(st);
    }

    /// The narrowphase of [`ContactSystem::detect`] over the broadphase's current pairs (the
    /// schedule's [`crate::schedule::Stage::Narrowphase`], after its broadphase stage).
    pub fn narrowphase(&mut self, st: &State) {
        self.thread_contacts.clear();
        let pairs = std::mem::take(&mut self.broadphase.element_sphere);
        let b = &self.broadphase;
        let (searches, sphere_motion) = (b.element_searches, b.sphere_motion);
        if self.candidates_of != searches || self.candidates.len() != pairs.len() {
            let fresh = Candidate {
                xi: Real::NAN,
                interior: false,
                until: Real::NEG_INFINITY,
                touching: 0,
            };
            self.candidates.clear();
            self.candidates.resize(pairs.len(), fresh);
            self.candidates_of = searches;
        }
        // The cubic lies in the hull of its Bézier control points: a centre farther than
        // `R_T + R_P` outside their box cannot touch, and needs no closest point (a candidate
        // is mostly such a pair, inside the broadphase's skin but apart). The boxes are taken
        // once per element in some candidate pair, not per candidate (such an element mostly
        // has a dozen candidates or more; the net's other elements are not boxed at all).
        self.hulls.resize(st.elements.slots.len(), Hull::default());
        for &el in &self.broadphase.near_elements {
            self.hulls[el as usize].track(control_points(st, el as usize));
        }
        let hulls = &self.hulls;
        let model = self.thread_model;
        let closest = |(&(el, p), c): (&(u32, u32), &mut Candidate)| {
            let hull = &hulls[el as usize];
            (c.xi, c.touching) = (Real::NAN, 0);
            if hull.travelled + sphere_motion < c.until {
                return;
            }
            let kind = &st.element_kinds[st.elements.kind[el as usize] as usize];
            let centre = State::slot(&st.q, st.particles.slots[p as usize]);
            let reach = kind.radius + st.particles.radius[p as usize];
            // Past the element's box, the boxes of its pieces (most candidates left are apart
            // too: `SUBDIVISIONS`).
            let reach2 = reach * reach;
            let d2 = box_distance2(hull.bounds, centre);
            let apart = if d2 >= reach2 {
                Some(d2)
            } else {
                apart_subdivided(&hull.points, centre, reach2, SUBDIVISIONS)
            };
            if let Some(d2) = apart {
                let clearance = d2.sqrt() - reach * (1.0 + CLEARANCE_ROUND_OFF);
                c.until = clearance + hull.travelled - sphere_motion;
            } else {
                let e = st.gather(&st.q, el as usize);
                let l = kind.cable.length;
                match model {
                    ThreadContactModel::Point => {
                        (c.xi, c.interior) = closest_point(&e, l, centre);
                    }
                    ThreadContactModel::Distributed { points, .. } => {
                        c.touching = (0..points)
                            .filter(|&i| {
                                let xi = midpoint(i, points);
                                (Shape::at(xi, l).position(&e) - centre).length() < reach
                            })
                            .fold(0, |m, i| m | 1 << i);
                    }
                }
            }
        };
        for_each_pair(&pairs, &mut self.candidates, closest);
        match self.thread_model {
            ThreadContactModel::Point => self.pick_contacts(st, &pairs),
            ThreadContactModel::Distributed { penalty, points } => {
                self.pick_distributed(st, &pairs, penalty, points)
            }
        }
        self.broadphase.element_sphere = pairs;
    }

    /// The active sphere–sphere contacts at `st` among the candidates of the last detection,
    /// in pair order.
    pub fn sphere_contacts<'a>(
        &'a self,
        st: &'a State,
    ) -> impl Iterator<Item = SphereContact> + 'a {
        let spheres = &st.particles;
        self.broadphase
            .sphere_sphere
            .iter()
            .filter_map(move |&(a, b)| {
                let (sa, sb) = (spheres.slots[a as usize], spheres.slots[b as usize]);
                let distance = (State::slot(&st.q, sa) - State::slot(&st.q, sb)).length();
                let gap = distance - spheres.radius[a as usize] - spheres.radius[b as usize];
                (gap < 0.0 && distance > 0.0).then_some(SphereContact {
                    pair: (a, b),
                    gap,
                    distance,
                })
            })
    }

    /// The thread contacts from the closest points of the candidates (`pairs`, in their
    /// order). A particle's candidate elements along a thread are consecutive pairs (the pairs
    /// are particle-major, elements ascending), so a closest point's neighbours on its thread
    /// are the pairs beside it, when they are candidates; the many pairs proved apart are
    /// passed over without a look at their thread.
    fn pick_contacts(&mut self, st: &State, pairs: &[(u32, u32)]) {
        let candidates = &self.candidates;
        for (k, c) in candidates.iter().enumerate() {
            let xi = c.xi;
            if xi.is_nan() {
                continue;
            }
            let (el, particle) = pairs[k];
            let elements = st
                .elements
                .of_thread(st.elements.thread[el as usize] as usize);
            let (first, last) = (elements.start as u32, elements.end as u32 - 1);
            let keep = c.interior
                || if xi == 0.0 {
                    // Start node: a thread end, or a node whose lower neighbour is no
                    // candidate. A candidate lower neighbour either ends here too (and keeps
                    // the contact) or comes closer inside (so the node is no minimum).
                    el == first || !(k > 0 && pairs[k - 1] == (el - 1, particle))
                } else {
                    // End node: keep it here only if the upper neighbour is not a candidate
                    // pulling away from it.
                    el == last
                        || !(k + 1 < candidates.len()
                            && pairs[k + 1] == (el + 1, particle)
                            && candidates[k + 1].xi > 0.0)
                };
            if !keep {
                continue;
            }
            let contact = contact_at(st, (el, particle), xi, self.penalty, true);
            self.thread_contacts.extend(contact);
        }
    }

    /// The distributed contacts of the candidates not proved apart (`pairs`, in their order):
    /// each element's midpoints `ξ_i = (i + ½)/n` that penetrate, each a fixed point of
    /// stiffness `k l/n` (the midpoint rule of `∫ k g²/2 ds` over the element). The points
    /// are fixed in the element, so the potential is exact for the rule (energy is conserved
    /// as with any conservative force), its Hessian has no closest-point motion term, and the
    /// elements' pieces tile each thread: no node is counted twice.
    fn pick_distributed(&mut self, st: &State, pairs: &[(u32, u32)], penalty: Real, n: u32) {
        for (c, &pair) in self.candidates.iter().zip(pairs) {
            let kind = &st.element_kinds[st.elements.kind[pair.0 as usize] as usize];
            let stiffness = penalty * kind.cable.length / n as Real;
            for i in (0..n).filter(|i| c.touching >> i & 1 == 1) {
                let contact = contact_at(st, pair, midpoint(i, n), stiffness, false);
                self.thread_contacts.extend(contact);
            }
        }
    }

    /// The share of its element's lumped mass `m_T` that one thread–sphere contact point
    /// carries in its dashpot: all of it at the paper's closest point, `1/n` at each of a
    /// distributed contact's `n` points (as its stiffness is `k l/n`).
    fn thread_point_share(&self) -> Real {
        match self.thread_model {
            ThreadContactModel::Point => 1.0,
            ThreadContactModel::Distributed { points, .. } => 1.0 / points as Real,
        }
    }

    /// The stiffness (N/m) of one thread–sphere contact point: `contact.penalty`, or a
    /// distributed contact's `k l/n` on the longest element (for the explicit limit).
    pub fn thread_point_stiffness(&self, st: &State) -> Real {
        match self.thread_model {
            ThreadContactModel::Point => self.penalty,
            ThreadContactModel::Distributed { penalty, points } => {
                let l = st.element_kinds.iter().map(|k| k.cable.length);
                penalty * l.fold(0.0, Real::max) / points as Real
            }
        }
    }

    /// The total contact force on each sphere in the last evaluation (N, in the cloud's
    /// order): its thread contacts' springs, dashpots and friction, and its sphere contacts'.
    pub fn sphere_forces(&self, st: &State) -> Vec<Vec3> {
        let first = st.particle_dofs().start / 3;
        let mut out = vec![Vec3::ZERO; st.particles.slots.len()];
        let lists = [&self.forces, &self.damping_forces, &self.friction_forces];
        for &(slot, f) in lists.into_iter().flatten() {
            if let Some(sum) = (slot as usize)
                .checked_sub(first)
                .and_then(|p| out.get_mut(p))
            {
                *sum += f;
            }
        }
        let per_sphere = self.spheres.chunks.iter().flat_map(|c| &c.force);
        for (sum, f) in out.iter_mut().zip(per_sphere) {
            // `force` is the residual's `∂V/∂x`: the force on the sphere is its negative.
            *sum -= Vec3::from_array(*f);
        }
        out
    }

    /// The last evaluation's contact forces dotted with the velocities of `st` and with the
    /// accelerations `acc`, `[F·v, F·a]`, of the penalty springs, of the dashpots and of the
    /// friction, over [`ContactSystem::forces`], [`ContactSystem::damping_forces`],
    /// [`ContactSystem::friction_forces`] and the spheres' totals (the energy audit's
    /// [`crate::metrics::audit::Powers`]).
    pub fn powers(&mut self, st: &State, acc: &[Real]) -> [[Real; 2]; 3] {
        let list = |forces: &[(u32, Vec3)]| forces_dot(forces, &st.v, acc);
        let threads = [
            list(&self.forces),
            list(&self.damping_forces),
            list(&self.friction_forces),
        ];
        let chunks = &self.spheres.chunks;
        let range = st.particle_dofs();
        let parts = &mut self.power_parts;
        let mut sum = |x: &[Real], part: usize| {
            // Over each chunk's coordinates as one flat slice (four lanes of one vector register).
            par::sum(chunks.len(), 1, parts, |c| {
                let chunk = &chunks[c.start];
                let f = [&chunk.force, &chunk.damping, &chunk.friction][part].as_flattened();
                -dot_lanes(f, &x[3 * spheres::CHUNK * c.start..][..f.len()])
            })
        };
        let (v, a) = (&st.v[range.clone()], &acc[range]);
        // The spheres' totals hold all three: the springs' part is the rest. A chunk's dashpot
        // or friction buffer is empty where the contacts have none, and sums to 0.
        let mut spheres = [[sum(v, 0), sum(a, 0)], [0.0; 2], [0.0; 2]];
        if self.damping.is_some() {
            for part in 1..3 {
                spheres[part] = [sum(v, part), sum(a, part)];
                spheres[0] = [
                    spheres[0][0] - spheres[part][0],
                    spheres[0][1] - spheres[part][1],
                ];
            }
        }
        std::array::from_fn(|p| [threads[p][0] + spheres[p][0], threads[p][1] + spheres[p][1]])
    }

    /// Add the forces (and, if asked, the Hessian and damping blocks) of the contacts detected
    /// last; returns the penalty energy and the dashpots' dissipation.
    pub fn apply(&mut self, st: &State, terms: ContactTerms<'_>) -> ContactOutput {
        let ContactTerms {
            residual,
            mut blocks,
            mut damping_blocks,
        } = terms;
        self.forces.clear();
        self.damping_forces.clear();
        self.friction_forces.clear();
        let share = self.thread_point_share();
        let (kept, kept_damping, kept_friction) = (
            &mut self.forces,
            &mut self.damping_forces,
            &mut self.friction_forces,
        );
        let mut add = |s: u32, f: Vec3| {
            let i = 3 * s as usize;
            residual[i] += f.x;
            residual[i + 1] += f.y;
            residual[i + 2] += f.z;
        };
        let pen = self.penalty;
        let damping = self.damping.as_ref();
        let friction = damping.and_then(|d| d.friction);
        let mut out = ContactOutput::default();
        for c in &self.thread_contacts {
            let k = c.stiffness;
            let kind = &st.element_kinds[st.elements.kind[c.element as usize] as usize];
            let e = st.gather(&st.q, c.element as usize);
            let sh = Shape::at(c.xi, kind.cable.length);
            let mut slots = [0u32; 5];
            slots[..4].copy_from_slice(&st.elements.slots[c.element as usize]);
            slots[4] = st.particles.slots[c.particle as usize];
            let s = [sh.s[0], sh.s[1], sh.s[2], sh.s[3], -1.0];
            let n = c.normal;
            out.energy += 0.5 * k * c.gap * c.gap;
            for i in 0..5 {
                let f = n * (k * c.gap * s[i]);
                kept.push((slots[i], -f));
                add(slots[i], f);
            }
            // The relative velocity of the thread point and the sphere, for the dashpot and
            // the friction.
            let (ev, dv, cd) = match damping {
                Some(d) => {
                    let ev = st.gather(&st.v, c.element as usize);
                    let dv = sh.position(&ev) - State::slot(&st.v, slots[4]);
                    (
                        ev,
                        dv,
                        d.thread_coefficient(k, share, c.element, c.particle),
                    )
                }
                None => ([Vec3::ZERO; 4], Vec3::ZERO, 0.0),
            };
            let rate = n.dot(dv);
            if cd > 0.0 {
                out.dissipation += cd * rate * rate;
                for i in 0..5 {
                    let f = n * (cd * rate * s[i]);
                    kept_damping.push((slots[i], -f));
                    add(slots[i], f);
                }
            }
            let slip = friction.map(|law| law.slip(k, c.gap, n, dv));
            if let Some(slip) = &slip {
                out.dissipation += slip.dissipation;
                out.friction += slip.dissipation;
                for i in 0..5 {
                    let f = slip.resistance * s[i];
                    kept_friction.push((slots[i], -f));
                    add(slots[i], f);
                }
            }
            if blocks.is_none() && damping_blocks.is_none() {
                continue;
            }
            let p = State::slot(&st.q, slots[4]);
            let u = sh.position(&e) - p;
            let dist = u.length();
            let rx = sh.gradient(&e);
            let vx = sh.gradient(&ev);
            let phi_xx = rx.dot(rx) + u.dot(sh.curvature_vector(&e));
            let moving = c.closest && c.xi > 0.0 && c.xi < 1.0 && phi_xx > 0.0;
            let dx = [sh.dx[0], sh.dx[1], sh.dx[2], sh.dx[3], 0.0];
            let b: [Vec3; 5] = std::array::from_fn(|i| rx * s[i] + u * dx[i]);
            // The friction's `(∂f/∂Δv, ∂f/∂u)`, [`crate::contact::friction`].
            let slip_jacobians = friction.zip(slip).map(|(law, slip)| {
                let (jv, ju) = law.jacobians(&slip, k, n, dist, dv);
                (slip.resistance, jv, ju)
            });
            if let Some(add) = blocks.as_deref_mut() {
                let core = (Mat3::IDENTITY * c.gap + outer(n, n) * (dist - c.gap)) * (k / dist);
                let pm = Mat3::IDENTITY - outer(n, n);
                // The dashpot's and the friction's position Jacobians at fixed ξ, and their
                // `∂R_i/∂x` for the closest point's motion (`∂u/∂x = r_x`, `∂Δv/∂x = v_x`).
                let mut dcore = (outer(n, pm * dv) + pm * rate) * (cd / dist);
                let rate_x = (rx / dist).dot(dv) + n.dot(vx);
                let mut d_dx: [Vec3; 5] = std::array::from_fn(|i| {
                    (n * (dx[i] * rate + s[i] * rate_x) + rx * (s[i] * rate / dist)) * cd
                });
                if let Some((f, jv, ju)) = slip_jacobians {
                    dcore += ju;
                    let f_x = jv * vx + ju * rx;
                    for i in 0..5 {
                        d_dx[i] += f * dx[i] + f_x * s[i];
                    }
                }
                for i in 0..5 {
                    for m in 0..5 {
                        let mut h = (core + dcore) * (s[i] * s[m]);
                        if moving {
                            h -= outer(b[i], b[m]) * (k * c.gap / (dist * phi_xx));
                            h -= outer(d_dx[i], b[m]) / phi_xx;
                        }
                        add(slots[i], slots[m], h);
                    }
                }
            }
            if let Some(add) = damping_blocks.as_deref_mut() {
                let mut nn = outer(n, n) * cd;
                if let Some((_, jv, _)) = slip_jacobians {
                    nn += jv;
                }
                for i in 0..5 {
                    for m in 0..5 {
                        add(slots[i], slots[m], nn * (s[i] * s[m]));
                    }
                }
            }
        }
        // Sphere–sphere: one total per sphere, added to the spheres' DOF range by the tasks
        // that compute them; not in the audit's list (its powers are taken from the totals).
        let b = &self.broadphase;
        let dofs = st.particle_dofs();
        let sphere_damping = damping.map(|d| d.spheres(st));
        (self.spheres).evaluate(
            st,
            &b.sphere_sphere,
            b.sphere_searches,
            pen,
            sphere_damping,
            &mut residual[dofs],
        );
        out.energy += self.spheres.energy();
        out.dissipation += self.spheres.dissipation();
        out.friction += self.spheres.friction();
        if blocks.is_none() && damping_blocks.is_none() {
            return out;
        }
        for c in self.sphere_contacts(st) {
            let (a, b) = (
                st.particles.slots[c.pair.0 as usize],
                st.particles.slots[c.pair.1 as usize],
            );
            let d = c.distance;
            let n = (State::slot(&st.q, a) - State::slot(&st.q, b)) / d;
            let mut h = (Mat3::IDENTITY * c.gap + outer(n, n) * (d - c.gap)) * (pen / d);
            let mut hc = Mat3::ZERO;
            if let Some(sd) = sphere_damping {
                let (ca, cb) = (c.pair.0 as usize, c.pair.1 as usize);
                let (cd, rate) = sd.of(pen, ca, cb, n);
                let dv = Vec3::from_array(sd.v[ca]) - Vec3::from_array(sd.v[cb]);
                let pm = Mat3::IDENTITY - outer(n, n);
                h += (outer(n, pm * dv) + pm * rate) * (cd / d);
                hc = outer(n, n) * cd;
                if let Some(law) = sd.friction {
                    let slip = law.slip(pen, c.gap, n, dv);
                    let (jv, ju) = law.jacobians(&slip, pen, n, d, dv);
                    h += ju;
                    hc += jv;
                }
            }
            let pair = |add: &mut dyn FnMut(u32, u32, Mat3), h: Mat3| {
                add(a, a, h);
                add(b, b, h);
                add(a, b, -h);
                add(b, a, -h);
            };
            if let Some(add) = blocks.as_deref_mut() {
                pair(add, h);
            }
            if let (Some(add), Some(_)) = (damping_blocks.as_deref_mut(), sphere_damping) {
                pair(add, hc);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The subdivided boxes never call a touching pair apart. Over 4,000 curved cubics, a
    /// centre just within `reach` of a point of the curve (0.99–0.999 of it: touching by
    /// construction) is never rejected, and every centre farther off (up to 1.7 reach) that
    /// [`apart_subdivided`] rejects is at least `reach` from the curve sampled at 4,097 points
    /// (samples only overestimate a distance), and at least the distance it proves; and a
    /// good share of the pairs apart that the whole control box keeps are rejected (else the
    /// pieces would be useless).
    #[test]
    fn subdivided_boxes_reject_only_pairs_apart() {
        let (l, reach) = (0.5, 0.15);
        let (mut rejected, mut apart_in_box) = (0, 0);
        for n in 0..4000 {
            let f = |k: u32| (n as Real * 0.731 + k as Real * 1.37).sin();
            let e = [
                Vec3::new(f(0), f(1), f(2)) * 0.1,
                Vec3::new(1.0 + f(3), f(4), f(5)) * 1.5,
                Vec3::new(0.5 + f(6) * 0.1, f(7) * 0.2, f(8) * 0.1),
                Vec3::new(1.0 + f(9), f(10), f(11)) * 1.5,
            ];
            let third = l / 3.0;
            let points = [e[0], e[0] + e[1] * third, e[2] - e[3] * third, e[2]];
            let on = Shape::at(0.5 + 0.5 * f(12), l).position(&e);
            let direction = Vec3::new(f(13), f(14), f(15)).normalize();
            let scale = if n % 2 == 0 {
                0.9945 + 0.0045 * f(16)
            } else {
                1.0 + 0.7 * f(16).abs()
            };
            let centre = on + direction * (reach * scale);
            let proved = apart_subdivided(&points, centre, reach * reach, SUBDIVISIONS);
            let rejects = proved.is_some();
            if scale < 1.0 {
                assert!(!rejects, "case {n}: a touching centre rejected");
                continue;
            }
            let distance = (0..=4096)
                .map(|i| (Shape::at(i as Real / 4096.0, l).position(&e) - centre).length())
                .fold(Real::INFINITY, Real::min);
            if let Some(d2) = proved {
                assert!(distance >= reach, "case {n}: {distance} < {reach}");
                assert!(
                    d2.sqrt() <= distance,
                    "case {n}: {} > {distance}",
                    d2.sqrt()
                );
            }
            if distance >= reach && box_distance2(bounds(&points), centre) < reach * reach {
                apart_in_box += 1;
                rejected += usize::from(rejects);
            }
        }
        println!("{rejected} of {apart_in_box} rejected");
        assert!(rejected > apart_in_box / 4, "{rejected} of {apart_in_box}");
    }
}
