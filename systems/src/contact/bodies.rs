//! Contact of rigid bodies with the threads, the spheres and each other (docs/rigid.md):
//! elastic penalty forces on parry's shape queries.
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
//! Candidates: an element whose control-point box comes within a body's reach (its bounding
//! radius about `c`) plus `R_T`, a sphere within its reach plus `R_P`, two bodies within the
//! sum of their reaches, all tested every evaluation (a body count in the tens: the cost is
//! bodies × (elements + spheres + bodies)). The contacts are summed in a fixed order (bodies,
//! then elements, points, spheres), so results do not depend on the thread count.

use crate::contact::broadphase::{bounds, control_points};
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
    /// `k` (N/m²) of a thread on a body.
    thread_penalty: Real,
    /// Points per element.
    points: u32,
    /// `p` (N/m) of a sphere or a body on a body.
    penalty: Real,
    /// The torque on each body about its centre at the last evaluation (N m, world frame).
    pub torques: Vec<Vec3>,
    /// The forces of the last evaluation on slots, in order of application (N).
    forces: Vec<(u32, Vec3)>,
    /// How many contact points pressed at the last evaluation.
    pub contacts: usize,
    /// The deepest press so far of a thread point or a sphere into a body, as a fraction of
    /// its radius: past 1 its centre is inside the body, whose nearest face may then be the far
    /// one (tunnelling).
    pub deepest: Real,
    /// Scratch for parry's body–body contact manifolds.
    manifolds: Vec<ContactManifold<(), ()>>,
}

/// Where a point with a radius presses into a shape: `(gap, normal, surface point)`, if it does.
fn press(shape: &SharedShape, pose: &Pose, x: Vec3, radius: Real) -> Option<(Real, Vec3, Vec3)> {
    let proj = shape.project_point(pose, x, false);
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

impl BodyContact {
    /// Set up for the bodies of `st` with the contact parameters of `spec`.
    pub fn new(st: &State, spec: &RigidSpec) -> Self {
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
        BodyContact {
            shapes,
            reach,
            thread_penalty: spec.thread_penalty,
            points: spec.points,
            penalty: spec.penalty,
            torques: vec![Vec3::ZERO; b.len()],
            forces: vec![],
            contacts: 0,
            deepest: 0.0,
            manifolds: vec![],
        }
    }

    /// Each body's shape pose at `st`.
    fn poses(&self, st: &State) -> Vec<Pose> {
        let b = &st.bodies;
        (0..b.len())
            .map(|k| {
                let (rotation, translation) = b.shape_pose(k, State::slot(&st.q, b.slots[k]));
                Pose::from_parts(translation, rotation)
            })
            .collect()
    }

    /// Add the contact forces at `st` to the residual `r` (`r −= F`), keep the torques, and
    /// return the penalty energy (J).
    pub fn apply(&mut self, st: &State, r: &mut [Real]) -> Real {
        self.torques.fill(Vec3::ZERO);
        self.forces.clear();
        self.contacts = 0;
        let poses = self.poses(st);
        let centres: Vec<Vec3> = (st.bodies.slots.iter())
            .map(|&s| State::slot(&st.q, s))
            .collect();
        let mut energy = 0.0;
        for k in 0..st.bodies.len() {
            let (shape, pose, c, reach) = (&self.shapes[k], &poses[k], centres[k], self.reach[k]);
            let shape = shape.clone();
            for el in 0..st.elements.slots.len() {
                let kind = &st.element_kinds[st.elements.kind[el] as usize];
                let (lo, hi) = bounds(&control_points(st, el));
                let rt = kind.radius;
                if (c.clamp(lo, hi) - c).length() > reach + rt {
                    continue;
                }
                let e = st.gather(&st.q, el);
                let l = kind.cable.length;
                let n = self.points;
                let w = self.thread_penalty * l / n as Real;
                let slots = st.elements.slots[el];
                for i in 0..n {
                    let sh = Shape::at((i as Real + 0.5) / n as Real, l);
                    let x = sh.position(&e);
                    if (x - c).length() > reach + rt {
                        continue;
                    }
                    if let Some(hit) = press(&shape, pose, x, rt) {
                        self.deepest = self.deepest.max(-hit.0 / rt);
                        let sw: [(u32, Real); 4] = std::array::from_fn(|m| (slots[m], sh.s[m]));
                        energy += self.press_on(k, c, st.bodies.slots[k], &sw, w, hit);
                    }
                }
            }
            let p = &st.particles;
            for (j, &s) in p.slots.iter().enumerate() {
                let x = State::slot(&st.q, s);
                if (x - c).length() > reach + p.radius[j] {
                    continue;
                }
                if let Some(hit) = press(&shape, pose, x, p.radius[j]) {
                    self.deepest = self.deepest.max(-hit.0 / p.radius[j]);
                    let (slot, w) = (st.bodies.slots[k], self.penalty);
                    energy += self.press_on(k, c, slot, &[(s, 1.0)], w, hit);
                }
            }
            for j in k + 1..st.bodies.len() {
                if (centres[j] - c).length() > reach + self.reach[j] {
                    continue;
                }
                let pos12 = pose.inv_mul(&poses[j]);
                self.manifolds.clear();
                let dispatch = DefaultQueryDispatcher.contact_manifolds(
                    &pos12,
                    &*shape,
                    &*self.shapes[j],
                    0.0,
                    &mut self.manifolds,
                    &mut None,
                );
                dispatch.expect("parry answers contact manifolds for its convex shapes");
                let manifolds = std::mem::take(&mut self.manifolds);
                for m in &manifolds {
                    let n = pose.rotation * m.local_n1;
                    for point in m.points.iter().filter(|p| p.dist < 0.0) {
                        let depth = -point.dist;
                        energy += 0.5 * self.penalty * depth * depth;
                        let f = n * (self.penalty * depth);
                        let (p1, p2) = (
                            pose.transform_point(point.local_p1),
                            poses[j].transform_point(point.local_p2),
                        );
                        self.forces.push((st.bodies.slots[k], -f));
                        self.forces.push((st.bodies.slots[j], f));
                        self.torques[k] += (p1 - c).cross(-f);
                        self.torques[j] += (p2 - centres[j]).cross(f);
                        self.contacts += 1;
                    }
                }
                self.manifolds = manifolds;
            }
        }
        for &(s, f) in &self.forces {
            let i = 3 * s as usize;
            r[i] -= f.x;
            r[i + 1] -= f.y;
            r[i + 2] -= f.z;
        }
        energy
    }

    /// The warning for a run whose thread points or spheres went as deep as their own radius
    /// into a body (their centres inside it), if they did.
    pub fn warning(&self) -> Option<String> {
        (self.deepest >= 1.0).then(|| {
            format!(
                "rigid: a thread point or sphere was pressed {:.1} times its radius into a body \
                 (its centre inside, where the nearest face may be the far one): the contact \
                 may have let it through; raise rigid.thread_penalty or rigid.penalty, or \
                 reduce solver.dt",
                self.deepest
            )
        })
    }

    /// Body `k` (centre `c`, slot `slot`) pressed at `hit = (g, n, p)` by a point spread on
    /// `weights` (slot, weight) with penalty `w`: its forces kept, its torque added. Returns its
    /// energy (J).
    fn press_on(
        &mut self,
        k: usize,
        c: Vec3,
        slot: u32,
        weights: &[(u32, Real)],
        w: Real,
        (g, n, p): (Real, Vec3, Vec3),
    ) -> Real {
        let f = n * (-w * g);
        for &(s, weight) in weights {
            self.forces.push((s, f * weight));
        }
        self.forces.push((slot, -f));
        self.torques[k] += (p - c).cross(-f);
        self.contacts += 1;
        0.5 * w * g * g
    }

    /// `[F·v, F·a]` of the last evaluation's contact forces with the velocities of `st` and
    /// the accelerations `acc`, the torques' `τ·ω` added to the first (the audit's
    /// [`crate::metrics::audit::Powers`]).
    pub fn powers(&self, st: &State, acc: &[Real]) -> [Real; 2] {
        let mut p = [0.0; 2];
        for &(s, f) in &self.forces {
            p[0] += f.dot(State::slot(&st.v, s));
            p[1] += f.dot(State::slot(acc, s));
        }
        for (k, t) in self.torques.iter().enumerate() {
            p[0] += t.dot(st.bodies.angular_velocity(k));
        }
        p
    }
}
