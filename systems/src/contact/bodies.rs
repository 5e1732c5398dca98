//! Contact of rigid bodies with the threads, the spheres and each other (docs/rigid.md):
//! penalty springs on parry's shape queries, with the scene's contact dashpots and friction.
//!
//! A point `x` with a radius `ρ` (a thread point, `ρ = R_T`; a sphere's centre, `ρ = R_P`)
//! against a body: parry projects `x` on the shape's surface at `p`, with the signed distance
//! `s = ±|x − p|` (negative inside) and the outward normal `n` (from `p` to `x` outside, from
//! `x` to `p` inside). The gap is `g = s − ρ`, and where `g < 0`
//!
//! ```text
//! V = w g²/2,   F_x = −w g n,   F_body = w g n at p,   τ = (p − c) × F_body
//! ```
//!
//! with `w = k l/n` at the `n` fixed points `ξᵢ = (i + ½)/n` of each thread element (the
//! midpoint rule of `∫ (k/2) g² ds`, as the distributed thread–sphere contact) and `w = p` for a
//! sphere. A convex shape's signed distance has the gradient `n` in `x`, `−n` in `c` and
//! `−(p − c) × n` in the body's rotation, so these are the exact forces of `V` and the contact
//! conserves energy and both momenta. Two bodies touch at the points of parry's contact
//! manifold (a face on a face: the corners of their overlap, so a flat contact pushes flat):
//! at each, the depth `δ = −dist` along the manifold's normal `n₁` from body 1 to body 2, with
//! witness points `p₁`, `p₂`: `F₂ = p δ n₁ = −F₁`, `τᵢ = (pᵢ − cᵢ) × Fᵢ`, `V = p δ²/2`
//! (`p₂ − p₁ ∥ n₁`, so the torques' sum balances the forces' moment). A manifold's points
//! come and go as the faces tilt, so body–body contact conserves energy to that resolution
//! only (measured in docs/rigid.md), and momenta exactly.
//!
//! Where `contact.restitution < 1` a dashpot `−c ġ n` acts beside each spring, with
//! `c = 2ζ √(k m)`, `ζ` the damping ratio of the restitution (the linear spring–dashpot's
//! closed form, as the thread–sphere contact) and `m` the reduced mass of the presser and the
//! body. A thread point's share of the mass is `m_T/n`, its lumped element mass over the
//! points: a body's face presses an element along its whole length, its `n` springs `k l/n`
//! in parallel on the one mass `m_T`, so the element's dashpots sum to the restitution's
//! `2ζ √(k l m_T)` (with `m_T` at every point they would sum to `√n` times it, overdamped
//! and, at the explicit step, unstable). A sphere's or a body's mass is its own. Where
//! `contact.friction > 0` the regularized Coulomb friction of the thread–sphere contact acts
//! against the tangential slip of the presser over the body's surface point (its velocity
//! `v + ω × (p − c)`). Both act equal and opposite on the body at `p`, so momenta are kept and
//! the audit books their work as dissipation.
//!
//! Candidates: an element whose control-point box comes within a body's reach (its bounding
//! radius about `c`) plus `R_T`, and whose control points' box in the shape's frame comes
//! within `R_T` of the shape's own box (the cubic lies in its control polygon's hull), then each
//! of its points within its radius of that box; a sphere within the reach plus `R_P`, two
//! bodies within the sum of their reaches; all tested every evaluation (a body count in the tens: the cost is
//! bodies × (elements + spheres + bodies)). The elements' points are searched in parallel,
//! chunk by chunk, and every contact is then applied on one thread in a fixed order (bodies,
//! then elements, points, spheres), so results do not depend on the thread count.

use crate::contact::broadphase::{bounds, control_points};
use crate::contact::friction::Friction;
use crate::contact::{ContactOutput, element_point_masses};
use crate::integrate::critical::{ContactPair, ContactStep, two_lightest};
use crate::par;
use parry3d_f64::math::Pose;
use parry3d_f64::query::{ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher};
use parry3d_f64::shape::SharedShape;
use snare_engine::ancf::Shape;
use snare_engine::body::parry_shape;
use snare_engine::scene::RigidSpec;
use snare_engine::state::State;
use snare_engine::{Real, Vec3};

/// Contact of rigid bodies with everything else, for one scene.
pub struct BodyContact {
    shapes: Vec<SharedShape>,
    /// Each body's reach: the radius about its centre of mass of a sphere round its shape (m).
    reach: Vec<Real>,
    /// Each shape's box in its own frame, `(mins, maxs)` (m): a point farther from it than
    /// its radius cannot touch the shape, and is passed over before parry's projection.
    boxes: Vec<(Vec3, Vec3)>,
    /// `k` (N/m²) of a thread on a body.
    thread_penalty: Real,
    /// Points per element.
    points: u32,
    /// `p` (N/m) of a sphere or a body on a body.
    penalty: Real,
    /// The dashpots' damping ratio `ζ` (0: none).
    zeta: Real,
    /// The contacts' friction, if any.
    friction: Option<Friction>,
    /// Each element's lumped point mass `m_T` (kg), `n` times a thread point's share.
    element_mass: Vec<Real>,
    /// The torque on each body about its centre at the last evaluation (N m, world frame).
    pub torques: Vec<Vec3>,
    /// The last evaluation's forces on slots, each as its spring, dashpot and friction parts
    /// (N), in order of application.
    forces: Vec<(u32, [Vec3; 3])>,
    /// The same parts of each body's torque (N m).
    torque_parts: Vec<[Vec3; 3]>,
    /// How many contact points pressed at the last evaluation.
    pub contacts: usize,
    /// The deepest press so far of a thread point or a sphere into a body, as a fraction of
    /// its radius: past 1 its centre is inside the body, whose nearest face may then be the far
    /// one (tunnelling).
    pub deepest: Real,
    /// The largest rate so far at which a contact's friction eats its slip, `a/max(ε, |w|)`
    /// (1/s), `a = μ N/m` its deceleration (`m` the pair's reduced mass), `|w|` its slip speed:
    /// where an explicit step of `dt` has `a dt` above both `ε` and `|w|`, the step can reverse
    /// the slip and overshoot the friction's viscous branch `μ N/ε` (module docs).
    pub grip: Real,
    /// Scratch for parry's body–body contact manifolds.
    manifolds: Vec<ContactManifold<(), ()>>,
    /// Scratch: each element's points pressing the body at hand.
    hits: Vec<Vec<Hit>>,
    /// Scratch: each body's shape pose.
    poses: Vec<Pose>,
}

/// Where a point with a radius presses into a shape of the box `(mins, maxs)` (its own
/// frame): `(gap, normal, surface point)`, if it does.
fn press(
    shape: &SharedShape,
    (mins, maxs): (Vec3, Vec3),
    pose: &Pose,
    x: Vec3,
    radius: Real,
) -> Option<(Real, Vec3, Vec3)> {
    let local = pose.inverse_transform_point(x);
    if (local.clamp(mins, maxs) - local).length_squared() >= radius * radius {
        return None;
    }
    // parry's `project_point`, from the local point already at hand.
    let proj = shape.project_local_point(local, false).transform_by(pose);
    let d = x - proj.point;
    let dist = d.length();
    let s = if proj.is_inside { -dist } else { dist };
    let g = s - radius;
    if g >= 0.0 {
        return None;
    }
    // On the surface to round-off the normal is the direction from the centre of the pose.
    let n = if dist > 0.0 {
        if proj.is_inside { -d / dist } else { d / dist }
    } else {
        (x - pose.translation).normalize_or(Vec3::Z)
    };
    Some((g, n, proj.point))
}

/// Elements per task of the parallel search for the points that press a body.
const ELEMENTS_PER_CHUNK: usize = 16;

/// A thread point pressing a body: its index `i` on the element (at `ξ = (i + ½)/n`), the
/// gap, the normal and the body's surface point ([`press`]).
type Hit = (u32, Real, Vec3, Vec3);

/// The points of element `el` (of `n` along it) that press the shape of box `aabb` at `pose`,
/// whose body has its centre `c` and reach `reach`, into `found`, in point order.
fn element_hits(
    st: &State,
    el: usize,
    n: u32,
    (shape, aabb, pose): (&SharedShape, (Vec3, Vec3), &Pose),
    (c, reach): (Vec3, Real),
    found: &mut Vec<Hit>,
) {
    let kind = &st.element_kinds[st.elements.kind[el] as usize];
    let polygon = control_points(st, el);
    let (lo, hi) = bounds(&polygon);
    let rt = kind.radius;
    if (c.clamp(lo, hi) - c).length() > reach + rt {
        return;
    }
    // The cubic lies in its control polygon's hull: a polygon whose box in the shape's frame
    // is farther than `R_T` from the shape's box has no point on it.
    let (lo, hi) = bounds(&polygon.map(|x| pose.inverse_transform_point(x)));
    let pad = Vec3::splat(rt);
    if (lo - pad).cmpgt(aabb.1).any() || (hi + pad).cmplt(aabb.0).any() {
        return;
    }
    let e = st.gather(&st.q, el);
    let l = kind.cable.length;
    for i in 0..n {
        let x = Shape::at((i as Real + 0.5) / n as Real, l).position(&e);
        if (x - c).length() > reach + rt {
            continue;
        }
        if let Some((g, normal, p)) = press(shape, aabb, pose, x, rt) {
            found.push((i, g, normal, p));
        }
    }
}

/// What presses on a body: a point spread on slots by weights (a thread point on its
/// element's four slots, a sphere's centre on its slot), or another body at a point.
enum Presser<'a> {
    Points(&'a [(u32, Real)]),
    Body(usize, Vec3),
}

/// One contact's geometry: the gap `g < 0`, the normal `n` towards the presser, the pressed
/// body's point `p` and the spring's stiffness `k`.
struct Touch {
    g: Real,
    n: Vec3,
    p: Vec3,
    k: Real,
}

impl BodyContact {
    /// Set up for the bodies of `st` with the contact parameters of `spec`, the dashpots of
    /// the damping ratio `zeta` and `friction`.
    pub fn new(st: &State, spec: &RigidSpec, zeta: Real, friction: Option<Friction>) -> Self {
        let b = &st.bodies;
        let shapes: Vec<SharedShape> = (b.shape.iter())
            .map(|s| parry_shape(s).expect("validation refused degenerate bodies"))
            .collect();
        let reach = (shapes.iter().zip(&b.frame))
            .map(|(s, f)| {
                let sphere = s.compute_local_bounding_sphere();
                // The shape's origin is at `f.translation` in the body frame, so its points at
                // `f.rotation y + f.translation`.
                (f.rotation * sphere.center + f.translation).length() + sphere.radius
            })
            .collect();
        let boxes = (shapes.iter())
            .map(|s| {
                let aabb = s.compute_local_aabb();
                (aabb.mins, aabb.maxs)
            })
            .collect();
        BodyContact {
            shapes,
            reach,
            boxes,
            thread_penalty: spec.thread_penalty,
            points: spec.points,
            penalty: spec.penalty,
            zeta,
            friction,
            element_mass: element_point_masses(st),
            torques: vec![Vec3::ZERO; b.len()],
            forces: vec![],
            torque_parts: vec![[Vec3::ZERO; 3]; b.len()],
            contacts: 0,
            deepest: 0.0,
            grip: 0.0,
            manifolds: vec![],
            hits: vec![vec![]; st.elements.slots.len()],
            poses: vec![],
        }
    }

    /// The explicit limit the bodies' contacts set, `2/ω` with [`ContactStep`]'s `ω² = p (μ_a +
    /// μ_b)`: a thread element pressed along its length on a face (its `n` springs `k l/n` in
    /// parallel on its mass `m_T`, as its dashpots see it: `ω² = k l (1/m_T + 1/M)`, for the
    /// element of the least mass per length on the lightest body), a sphere on a body
    /// (`p (1/m + 1/M)`, the lightest of each) and two bodies (`p (1/M_a + 1/M_b)`, the two
    /// lightest), lowered by the dashpots. The lumped `m_T` is lighter than the element's
    /// consistent mass, so the thread's limit errs low: a thread falling flat on a face blows
    /// up between 1.2 and 1.3 times it (tests/rigid.rs). `None` where nothing can touch a body.
    pub fn step_limit(&self, st: &State) -> Option<ContactStep> {
        let light = two_lightest(st.bodies.slots.iter().map(|&s| st.lumped_mass[s as usize]));
        let thread = (st.elements.kind.iter().zip(&self.element_mass))
            .map(|(&kind, &m)| {
                let l = st.element_kinds[kind as usize].cable.length;
                self.thread_penalty * l * (1.0 / m + 1.0 / light[0])
            })
            .max_by(Real::total_cmp)
            .map(|omega2| (ContactPair::ThreadBody, omega2));
        let sphere = (st.particles.slots.iter())
            .map(|&s| st.lumped_mass[s as usize])
            .min_by(Real::total_cmp)
            .map(|m| {
                (
                    ContactPair::SphereBody,
                    self.penalty * (1.0 / m + 1.0 / light[0]),
                )
            });
        let bodies = (light[1].is_finite()).then(|| {
            (
                ContactPair::BodyBody,
                self.penalty * (1.0 / light[0] + 1.0 / light[1]),
            )
        });
        let step = ContactStep::stiffest([thread, sphere, bodies].into_iter().flatten())?;
        Some(step.damped(self.zeta))
    }

    /// Whether the contacts have velocity-dependent forces (dashpots or friction).
    pub fn damped(&self) -> bool {
        self.zeta > 0.0 || self.friction.is_some()
    }

    /// Each body's shape pose at `st`, into `poses`.
    fn poses(st: &State, poses: &mut Vec<Pose>) {
        let b = &st.bodies;
        poses.clear();
        poses.extend((0..b.len()).map(|k| {
            let (rotation, translation) = b.shape_pose(k, State::slot(&st.q, b.slots[k]));
            Pose::from_parts(translation, rotation)
        }));
    }

    /// Add the contact forces at `st` to the residual `r` (`r −= F`) and keep the torques.
    pub fn apply(&mut self, st: &State, r: &mut [Real]) -> ContactOutput {
        self.forces.clear();
        self.torque_parts.fill([Vec3::ZERO; 3]);
        self.contacts = 0;
        let mut poses = std::mem::take(&mut self.poses);
        Self::poses(st, &mut poses);
        let mut out = ContactOutput::default();
        for k in 0..st.bodies.len() {
            let (shape, pose, reach) = (self.shapes[k].clone(), poses[k], self.reach[k]);
            let aabb = self.boxes[k];
            let c = State::slot(&st.q, st.bodies.slots[k]);
            // The points pressing the body, found element by element in parallel (the
            // shape queries), then applied in element and point order on this thread.
            let mut hits = std::mem::take(&mut self.hits);
            let n = self.points;
            par::for_chunks(&mut hits, ELEMENTS_PER_CHUNK, |chunk, part| {
                for (j, found) in part.iter_mut().enumerate() {
                    let el = chunk * ELEMENTS_PER_CHUNK + j;
                    found.clear();
                    element_hits(st, el, n, (&shape, aabb, &pose), (c, reach), found);
                }
            });
            for (el, found) in hits.iter().enumerate() {
                if found.is_empty() {
                    continue;
                }
                let kind = &st.element_kinds[st.elements.kind[el] as usize];
                let (l, rt) = (kind.cable.length, kind.radius);
                let k_point = self.thread_penalty * l / n as Real;
                let slots = st.elements.slots[el];
                let (mut pressed, mut slowest) = (0.0, Real::INFINITY);
                for &(i, g, normal, p) in found {
                    let sh = Shape::at((i as Real + 0.5) / n as Real, l);
                    self.deepest = self.deepest.max(-g / rt);
                    let weights: [(u32, Real); 4] = std::array::from_fn(|m| (slots[m], sh.s[m]));
                    let touch = Touch {
                        g,
                        n: normal,
                        p,
                        k: k_point,
                    };
                    let mass = self.element_mass[el] / n as Real;
                    pressed -= k_point * g;
                    let slip = self.touch(st, k, Presser::Points(&weights), mass, touch, &mut out);
                    slowest = slowest.min(slip);
                }
                if pressed > 0.0 {
                    self.grip(st, k, pressed, self.element_mass[el], slowest);
                }
            }
            self.hits = hits;
            let spheres = &st.particles;
            for (j, &s) in spheres.slots.iter().enumerate() {
                let (x, rp) = (State::slot(&st.q, s), spheres.radius[j]);
                if (x - c).length() > reach + rp {
                    continue;
                }
                if let Some((g, n, p)) = press(&shape, aabb, &pose, x, rp) {
                    self.deepest = self.deepest.max(-g / rp);
                    let touch = Touch {
                        g,
                        n,
                        p,
                        k: self.penalty,
                    };
                    let mass = st.lumped_mass[s as usize];
                    let slip =
                        self.touch(st, k, Presser::Points(&[(s, 1.0)]), mass, touch, &mut out);
                    self.grip(st, k, -self.penalty * g, mass, slip);
                }
            }
            for j in k + 1..st.bodies.len() {
                let cj = State::slot(&st.q, st.bodies.slots[j]);
                if (cj - c).length() > reach + self.reach[j] {
                    continue;
                }
                let pos12 = pose.inv_mul(&poses[j]);
                let mut manifolds = std::mem::take(&mut self.manifolds);
                manifolds.clear();
                let dispatch = DefaultQueryDispatcher.contact_manifolds(
                    &pos12,
                    &*shape,
                    &*self.shapes[j],
                    0.0,
                    &mut manifolds,
                    &mut None,
                );
                dispatch.expect("parry answers contact manifolds for its convex shapes");
                let mass = st.lumped_mass[st.bodies.slots[j] as usize];
                for m in &manifolds {
                    // Body j presses on body k along k's outward normal.
                    let n = pose.rotation * m.local_n1;
                    for point in m.points.iter().filter(|p| p.dist < 0.0) {
                        let (pk, pj) = (
                            pose.transform_point(point.local_p1),
                            poses[j].transform_point(point.local_p2),
                        );
                        let touch = Touch {
                            g: point.dist,
                            n,
                            p: pk,
                            k: self.penalty,
                        };
                        let slip = self.touch(st, k, Presser::Body(j, pj), mass, touch, &mut out);
                        self.grip(st, k, -self.penalty * point.dist, mass, slip);
                    }
                }
                self.manifolds = manifolds;
            }
        }
        for &(s, parts) in &self.forces {
            let f = parts[0] + parts[1] + parts[2];
            let i = 3 * s as usize;
            r[i] -= f.x;
            r[i + 1] -= f.y;
            r[i + 2] -= f.z;
        }
        self.torques.clear();
        (self.torques).extend(self.torque_parts.iter().map(|t| t[0] + t[1] + t[2]));
        self.poses = poses;
        out
    }

    /// Keep the rate `a/max(ε, |w|)` of a presser of mass `mass` pressing body `k` with the
    /// normal force `normal` at the slip speed `slip`, `a = μ N/m` its friction deceleration
    /// (`m` the pair's reduced mass): a thread element's points summed on its lumped mass, as
    /// they move it together, at their slowest slip.
    fn grip(&mut self, st: &State, k: usize, normal: Real, mass: Real, slip: Real) {
        if let Some(f) = self.friction {
            let body = st.lumped_mass[st.bodies.slots[k] as usize];
            let a = f.mu * normal * (1.0 / mass + 1.0 / body);
            self.grip = self.grip.max(a / slip.max(f.slip));
        }
    }

    /// The velocity of body `k` at its point `p` (m/s).
    fn point_velocity(st: &State, k: usize, p: Vec3) -> Vec3 {
        let s = st.bodies.slots[k];
        let arm = p - State::slot(&st.q, s);
        State::slot(&st.v, s) + st.bodies.angular_velocity(k).cross(arm)
    }

    /// Body `k` pressed by `presser` (of mass `mass`) at `touch`: the spring `−k g n`, the
    /// dashpot `−c ġ n` and the friction on the presser, the opposite on `k` at `p`; their
    /// energy and dissipation into `out`. Returns the slip speed `|w|` (m/s; infinite without
    /// friction).
    fn touch(
        &mut self,
        st: &State,
        k: usize,
        presser: Presser<'_>,
        mass: Real,
        Touch {
            g,
            n,
            p,
            k: stiffness,
        }: Touch,
        out: &mut ContactOutput,
    ) -> Real {
        self.contacts += 1;
        let mut speed = Real::INFINITY;
        out.energy += 0.5 * stiffness * g * g;
        let spring = n * (-stiffness * g);
        let mut parts = [spring, Vec3::ZERO, Vec3::ZERO];
        if self.damped() {
            let v = match presser {
                Presser::Points(weights) => (weights.iter())
                    .map(|&(s, w)| State::slot(&st.v, s) * w)
                    .sum(),
                Presser::Body(j, pj) => Self::point_velocity(st, j, pj),
            };
            let dv = v - Self::point_velocity(st, k, p);
            let body = st.lumped_mass[st.bodies.slots[k] as usize];
            let reduced = 1.0 / (1.0 / mass + 1.0 / body);
            if self.zeta > 0.0 {
                let c = 2.0 * self.zeta * (stiffness * reduced).sqrt();
                let rate = n.dot(dv);
                parts[1] = n * (-c * rate);
                out.dissipation += c * rate * rate;
            }
            if let Some(f) = self.friction {
                let slip = f.slip(stiffness, g, n, dv);
                speed = (dv - n * n.dot(dv)).length();
                parts[2] = -slip.resistance;
                out.dissipation += slip.dissipation;
                out.friction += slip.dissipation;
            }
        }
        let c = State::slot(&st.q, st.bodies.slots[k]);
        match presser {
            Presser::Points(weights) => {
                for &(s, w) in weights {
                    self.forces.push((s, parts.map(|f| f * w)));
                }
            }
            Presser::Body(j, pj) => {
                let cj = State::slot(&st.q, st.bodies.slots[j]);
                self.forces.push((st.bodies.slots[j], parts));
                for (t, f) in self.torque_parts[j].iter_mut().zip(parts) {
                    *t += (pj - cj).cross(f);
                }
            }
        }
        self.forces.push((st.bodies.slots[k], parts.map(|f| -f)));
        for (t, f) in self.torque_parts[k].iter_mut().zip(parts) {
            *t += (p - c).cross(-f);
        }
        speed
    }

    /// The warnings for a run stepped at `dt`: thread points or spheres that went as deep as
    /// their own radius into a body (their centres inside it), and a friction that could
    /// reverse a slip within one step (the explicit step then overshoots the viscous branch
    /// and pumps energy in or out).
    pub fn warnings(&self, dt: Real) -> impl Iterator<Item = String> {
        let deep = (self.deepest >= 1.0).then(|| {
            format!(
                "rigid: a thread point or sphere was pressed {:.1} times its radius into a body \
                 (its centre inside, where the nearest face may be the far one): the contact \
                 may have let it through; raise rigid.thread_penalty or rigid.penalty, or \
                 reduce solver.dt",
                self.deepest
            )
        });
        let stiff = (self.grip * dt > 1.0).then(|| {
            format!(
                "rigid: friction on a body could reverse a contact's slip within one step (its \
                 deceleration μ N/m over max(contact.slip_velocity, slip) reached {:.3e} 1/s, \
                 {:.2} per step of {dt:e} s): the explicit step overshoots the friction's \
                 viscous branch and the energy balance does not hold; raise \
                 contact.slip_velocity or reduce solver.dt below {:.2e} s",
                self.grip,
                self.grip * dt,
                1.0 / self.grip
            )
        });
        deep.into_iter().chain(stiff)
    }

    /// `[F·v, F·a]` of the last evaluation's springs, dashpots and friction with the
    /// velocities of `st` and the accelerations `acc`, each with its torques' `τ·ω` added to
    /// the first (the audit's [`crate::metrics::audit::Powers`]).
    pub fn powers(&self, st: &State, acc: &[Real]) -> [[Real; 2]; 3] {
        let mut p = [[0.0; 2]; 3];
        for &(s, parts) in &self.forces {
            let (v, a) = (State::slot(&st.v, s), State::slot(acc, s));
            for (p, f) in p.iter_mut().zip(parts) {
                p[0] += f.dot(v);
                p[1] += f.dot(a);
            }
        }
        for (k, parts) in self.torque_parts.iter().enumerate() {
            let omega = st.bodies.angular_velocity(k);
            for (p, t) in p.iter_mut().zip(parts) {
                p[0] += t.dot(omega);
            }
        }
        p
    }
}
