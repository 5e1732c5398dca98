//! The packed structure-of-arrays state the systems run over, built from the hecs world.
//!
//! The state owns DOF numbering: hecs rows move on despawn (swap-remove), so nothing here is an
//! archetype row. Slots are numbered thread by thread along each thread (so the matrices are
//! banded within a thread), a shared knot once; slot `s` owns DOFs `3s, 3s+1, 3s+2`.

use crate::ancf::CableElement;
use crate::body::{Frame, Quat, rotational_energy};
use crate::components::*;
use crate::drawstring::Drawstring;
use crate::math::{Real, Vec3};
use crate::scene::BodyShape;
use crate::spring::Spring;
use crate::tether::{Tether, TetherState};
use hecs::{Entity, World};
use std::collections::HashMap;

/// What a slot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotKind {
    /// A node position (m).
    Position,
    /// A thread's position gradient at a node (1).
    Gradient,
}

/// A distinct element parameter set (elements of equal length and section share one).
#[derive(Debug, Clone, PartialEq)]
pub struct ElementKind {
    /// Stiffness parameters and precomputed matrices.
    pub cable: CableElement,
    /// Line density ρA (kg/m).
    pub rho_a: Real,
    /// Thread radius (m).
    pub radius: Real,
}

/// Packed element connectivity.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Elements {
    /// The four slots `[r_i, r'_i, r_j, r'_j]` of each element.
    pub slots: Vec<[u32; 4]>,
    /// Index into [`State::element_kinds`].
    pub kind: Vec<u32>,
    /// Which thread each element belongs to.
    pub thread: Vec<u32>,
    /// Thread `t`'s elements are `starts[t]..starts[t + 1]`: each thread's elements are
    /// consecutive, in order along it (empty for a mass–spring thread).
    pub starts: Vec<u32>,
}

impl Elements {
    /// The elements of thread `t`, in order along it.
    pub fn of_thread(&self, t: usize) -> std::ops::Range<usize> {
        self.starts[t] as usize..self.starts[t + 1] as usize
    }
}

/// Packed springs of mass–spring threads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Springs {
    /// The two position slots of each spring.
    pub slots: Vec<[u32; 2]>,
    /// Parameters of each spring.
    pub spring: Vec<Spring>,
    /// Which thread each spring belongs to.
    pub thread: Vec<u32>,
}

/// A packed drawstring: its rings' position slots in loop order, and its string and winch.
#[derive(Debug, Clone, PartialEq)]
pub struct Rings {
    /// The rings' slots, each once (the loop closes from the last to the first).
    pub slots: Vec<u32>,
    /// String and winch.
    pub string: Drawstring,
}

/// The packed main tether: the chaser's and the knot's position slots, line and reel, and the
/// brake's slip so far (the history the run carries from step to step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tie {
    /// `[chaser, knot]`.
    pub slots: [u32; 2],
    /// Line and reel.
    pub tether: Tether,
    /// The brake's slip `s` (m): the rest length is `ℓ_m(t) + s`.
    pub slip: Real,
}

impl Tie {
    /// The tether's state in `st`.
    pub fn evaluate(&self, st: &State) -> TetherState {
        let [a, b] = self.slots;
        (self.tether).evaluate(
            State::slot(&st.q, a),
            State::slot(&st.q, b),
            st.time,
            self.slip,
        )
    }
}

/// Packed debris spheres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// The position slot of each sphere: the state's last slots, in sphere order (so the
    /// spheres' DOFs are one contiguous range, [`State::particle_dofs`], that parallel loops
    /// split without gathering).
    pub slots: Vec<u32>,
    /// Radius of each sphere (m).
    pub radius: Vec<Real>,
    /// Each sphere's number ([`crate::components::Particle::id`]), for outputs and messages.
    pub id: Vec<u64>,
}

/// Packed rigid bodies (docs/rigid.md): the centre of mass is a position slot (its mass lumped
/// there); the rotation and angular momentum are carried here.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bodies {
    /// The position slot of each body's centre of mass, after the threads' and before the
    /// spheres'.
    pub slots: Vec<u32>,
    /// Each body's shape, in its own frame.
    pub shape: Vec<BodyShape>,
    /// Each shape's frame in its body's principal frame.
    pub frame: Vec<Frame>,
    /// Principal moments of inertia (kg m²).
    pub inertia: Vec<Vec3>,
    /// Principal frame to world.
    pub rotation: Vec<Quat>,
    /// Angular momentum about the centre of mass, world frame (kg m²/s).
    pub momentum: Vec<Vec3>,
}

impl Bodies {
    /// How many bodies.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Body `k`'s shape pose in the world for its centre `c`: a shape point `y` is at
    /// `rotation·y + translation`.
    pub fn shape_pose(&self, k: usize, c: Vec3) -> (Quat, Vec3) {
        let (r, f) = (self.rotation[k], self.frame[k]);
        (r * f.rotation, c + r * f.translation)
    }

    /// Body `k`'s angular velocity (world frame, rad/s).
    pub fn angular_velocity(&self, k: usize) -> Vec3 {
        crate::body::angular_velocity(self.rotation[k], self.momentum[k], self.inertia[k])
    }

    /// The kinetic energy of the bodies' rotation (J).
    pub fn rotational_energy(&self) -> Real {
        (0..self.len())
            .map(|k| rotational_energy(self.rotation[k], self.momentum[k], self.inertia[k]))
            .sum()
    }

    /// `L += dt τ`: the torques' impulse over `dt`.
    pub fn kick(&mut self, torques: &[Vec3], dt: Real) {
        for (l, t) in self.momentum.iter_mut().zip(torques) {
            *l += *t * dt;
        }
    }

    /// Turn every body over `h` as a free body ([`crate::body::free_rotation`]).
    pub fn turn(&mut self, h: Real) {
        for k in 0..self.len() {
            let (r, l, i) = (self.rotation[k], self.momentum[k], self.inertia[k]);
            self.rotation[k] = crate::body::free_rotation(r, l, i, h);
        }
    }

    /// The bodies' spin: the sum of their angular momenta about their centres (kg m²/s).
    pub fn spin(&self) -> Vec3 {
        self.momentum.iter().sum()
    }
}

/// The packed state.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Simulated time (s).
    pub time: Real,
    /// Coordinates, 3 per slot.
    pub q: Vec<Real>,
    /// Design coordinates, 3 per slot (see [`Reference`]).
    pub q_reference: Vec<Real>,
    /// Velocities, 3 per slot.
    pub v: Vec<Real>,
    /// Whether each DOF is held fixed.
    pub fixed: Vec<bool>,
    /// Dead loads per DOF (N).
    pub load: Vec<Real>,
    /// Lumped point mass per slot (kg), added to the consistent element masses.
    pub lumped_mass: Vec<Real>,
    /// What each slot is.
    pub slot_kind: Vec<SlotKind>,
    /// The entity each slot came from ([`State::write_back`]).
    pub slot_entity: Vec<Entity>,
    /// Element connectivity.
    pub elements: Elements,
    /// Distinct element parameter sets.
    pub element_kinds: Vec<ElementKind>,
    /// Springs (mass–spring threads).
    pub springs: Springs,
    /// The position slots carrying bullets.
    pub bullets: Vec<u32>,
    /// The closing drawstring, if the scene has one.
    pub drawstring: Option<Rings>,
    /// The main tether, if the scene has one.
    pub tether: Option<Tie>,
    /// The corner units' thrusters and the position slots they push, by slot.
    pub thrusters: Vec<(u32, Thruster)>,
    /// Rigid debris bodies, after every thread slot.
    pub bodies: Bodies,
    /// Debris spheres, after every other slot.
    pub particles: Particles,
    /// For each thread, its position slots in order along it.
    pub thread_nodes: Vec<Vec<u32>>,
}

impl State {
    /// Pack `world` into contiguous buffers.
    pub fn pack(world: &World) -> State {
        let mut threads: Vec<Thread> = world.query::<&Thread>().iter().cloned().collect();
        threads.sort_by_key(|t| t.index);
        let mut st = State {
            time: 0.0,
            q: Vec::new(),
            q_reference: Vec::new(),
            v: Vec::new(),
            fixed: Vec::new(),
            load: Vec::new(),
            lumped_mass: Vec::new(),
            slot_kind: Vec::new(),
            slot_entity: Vec::new(),
            elements: Elements::default(),
            element_kinds: Vec::new(),
            springs: Springs::default(),
            bullets: Vec::new(),
            drawstring: None,
            tether: None,
            thrusters: Vec::new(),
            bodies: Bodies::default(),
            particles: Particles::default(),
            thread_nodes: Vec::new(),
        };
        // Every buffer sized once (grown by pushes it would hold up to twice its length: ~65 B a
        // sphere of a big cloud's peak memory).
        let n = world.query::<&Position>().iter().len() + world.query::<&Gradient>().iter().len();
        for x in [&mut st.q, &mut st.q_reference, &mut st.v, &mut st.load] {
            x.reserve_exact(3 * n);
        }
        st.fixed.reserve_exact(3 * n);
        st.lumped_mass.reserve_exact(n);
        st.slot_kind.reserve_exact(n);
        st.slot_entity.reserve_exact(n);
        let mut slot_of: HashMap<Entity, u32> = HashMap::with_capacity(n);
        let mut slot = |st: &mut State, e: Entity| -> u32 {
            *slot_of.entry(e).or_insert_with(|| {
                let (kind, x, v) = if let Ok(p) = world.get::<&Position>(e) {
                    let v = world.get::<&Velocity>(e).map(|v| v.0).unwrap_or(Vec3::ZERO);
                    (SlotKind::Position, p.0, v)
                } else {
                    let g = world
                        .get::<&Gradient>(e)
                        .expect("a slot is a position or a gradient");
                    let v = world
                        .get::<&GradientRate>(e)
                        .map(|v| v.0)
                        .unwrap_or(Vec3::ZERO);
                    (SlotKind::Gradient, g.0, v)
                };
                let fixed = world.get::<&Fixed>(e).is_ok();
                // A held slot does not move, whatever velocity its thread was given.
                let v = if fixed { Vec3::ZERO } else { v };
                let load = world
                    .get::<&PointLoad>(e)
                    .map(|p| p.0)
                    .unwrap_or(Vec3::ZERO);
                let reference = world.get::<&Reference>(e).map(|r| r.0).unwrap_or(x);
                st.q.extend(x.to_array());
                st.q_reference.extend(reference.to_array());
                st.v.extend(v.to_array());
                st.fixed.extend([fixed; 3]);
                st.load.extend(load.to_array());
                let bullet = world.get::<&Bullet>(e).map(|b| b.mass).ok();
                if bullet.is_some() {
                    st.bullets.push((st.slot_kind.len()) as u32);
                }
                st.lumped_mass.push(bullet.unwrap_or(0.0));
                st.slot_kind.push(kind);
                st.slot_entity.push(e);
                (st.slot_kind.len() - 1) as u32
            })
        };
        st.elements.starts.push(0);
        for th in &threads {
            let mut nodes = Vec::with_capacity(th.nodes.len());
            for (k, n) in th.nodes.iter().enumerate() {
                nodes.push(slot(&mut st, *n));
                if let Some(g) = th.gradients.get(k) {
                    slot(&mut st, *g);
                }
            }
            st.thread_nodes.push(nodes);
            for &el in &th.elements {
                if let Ok(link) = world.get::<&SpringLink>(el) {
                    let ends = link.ends.map(|e| slot(&mut st, e));
                    // Half the spring's mass to each end node.
                    let half = 0.5 * link.rho_a * link.spring.rest;
                    for s in ends {
                        st.lumped_mass[s as usize] += half;
                    }
                    st.springs.slots.push(ends);
                    st.springs.spring.push(link.spring);
                    st.springs.thread.push(th.index as u32);
                    continue;
                }
                let cable = *world.get::<&Cable>(el).expect("thread elements are cables");
                let slots = cable.slots.map(|e| slot(&mut st, e));
                let s = cable.section;
                let kind = ElementKind {
                    cable: CableElement::new(
                        cable.length,
                        s.ea,
                        s.ei,
                        s.damping,
                        s.axial,
                        s.bending,
                    )
                    .with_axial_integration(s.axial_integration)
                    .with_axial_strain(s.axial_strain),
                    rho_a: s.rho_a,
                    radius: s.radius,
                };
                let k = match st.element_kinds.iter().position(|x| *x == kind) {
                    Some(k) => k,
                    None => {
                        st.element_kinds.push(kind);
                        st.element_kinds.len() - 1
                    }
                };
                st.elements.slots.push(slots);
                st.elements.kind.push(k as u32);
                st.elements.thread.push(th.index as u32);
            }
            st.elements.starts.push(st.elements.slots.len() as u32);
        }
        st.drawstring = world
            .query::<&DrawstringLoop>()
            .iter()
            .next()
            .map(|d| Rings {
                slots: d.rings.iter().map(|e| slot(&mut st, *e)).collect(),
                string: d.string,
            });
        let tether = (world.query::<(&TetherLine,)>().iter())
            .next()
            .map(|(t,)| *t);
        st.tether = tether.map(|t| {
            let slots = t.ends.map(|e| slot(&mut st, e));
            let chaser = world.get::<&Chaser>(t.ends[0]).map(|c| c.mass);
            st.lumped_mass[slots[0] as usize] += chaser.unwrap_or(0.0);
            Tie {
                slots,
                tether: t.tether,
                slip: 0.0,
            }
        });
        let thrusters: Vec<(Entity, Thruster)> = (world.query::<(Entity, &Thruster)>().iter())
            .map(|(e, t)| (e, *t))
            .collect();
        st.thrusters = (thrusters.iter())
            .map(|(e, t)| (slot(&mut st, *e), *t))
            .collect();
        st.thrusters.sort_by_key(|(s, _)| *s);
        let mut bodies: Vec<(Entity, Body)> = (world.query::<(Entity, &Body)>().iter())
            .map(|(e, b)| (e, b.clone()))
            .collect();
        bodies.sort_by_key(|(_, b)| b.index);
        for (e, b) in bodies {
            let s = slot(&mut st, e);
            st.lumped_mass[s as usize] += b.mass;
            let into = &mut st.bodies;
            into.slots.push(s);
            into.shape.push(b.shape);
            into.frame.push(b.frame);
            into.inertia.push(b.inertia);
            into.rotation.push(b.rotation);
            into.momentum.push(b.momentum);
        }
        let mut cloud: Vec<(Entity, Particle)> = world
            .query::<(Entity, &Particle)>()
            .iter()
            .map(|(e, p)| (e, *p))
            .collect();
        cloud.sort_by_key(|(_, p)| p.index);
        st.particles.slots.reserve_exact(cloud.len());
        st.particles.radius.reserve_exact(cloud.len());
        st.particles.id.reserve_exact(cloud.len());
        for (e, p) in cloud {
            let s = slot(&mut st, e);
            st.lumped_mass[s as usize] += p.mass;
            st.particles.slots.push(s);
            st.particles.radius.push(p.radius);
            st.particles.id.push(p.id);
        }
        st
    }

    /// Write the coordinates and velocities back to the entities they were packed from: a
    /// node's, bullet's or sphere's [`Position`] and [`Velocity`], a gradient's [`Gradient`] and
    /// [`GradientRate`] (the rates added where the world had none). The world is then the
    /// live view of the model for what is not a hot loop: an embedder or an observer reads a
    /// node or a sphere by its entity, and sphere ids, threads and their node lists survive
    /// packing there. The hot loops never read it.
    pub fn write_back(&self, world: &mut World) {
        for (s, &e) in self.slot_entity.iter().enumerate() {
            let (x, v) = (Self::slot(&self.q, s as u32), Self::slot(&self.v, s as u32));
            // Replaced in place; added (the entity moving archetype) the first time only.
            let written = match self.slot_kind[s] {
                SlotKind::Position => world.insert(e, (Position(x), Velocity(v))),
                SlotKind::Gradient => world.insert(e, (Gradient(x), GradientRate(v))),
            };
            debug_assert!(written.is_ok(), "a packed slot's entity is alive");
        }
        for (k, &s) in self.bodies.slots.iter().enumerate() {
            let e = self.slot_entity[s as usize];
            if let Ok(mut b) = world.get::<&mut Body>(e) {
                b.rotation = self.bodies.rotation[k];
                b.momentum = self.bodies.momentum[k];
            }
        }
    }

    /// After an accepted step: the tether's brake takes up what its line slid
    /// ([`Tether::slip`]), which leaves the forces as they are. Returns, if the line slid, the
    /// energy the brake dissipated (J) and the tether's state after the slip.
    pub fn take_up_slip(&mut self) -> Option<(Real, TetherState)> {
        let mut tie = self.tether?;
        let s = tie.evaluate(self);
        let (ds, released) = tie.tether.slip(s.length, s.rest);
        if released <= 0.0 {
            return None;
        }
        tie.slip += ds;
        self.tether = Some(tie);
        Some((released, tie.evaluate(self)))
    }

    /// This state without its spheres. They take the last slots, so every other slot keeps its
    /// index (what the critical-step estimate iterates: a sphere has no stiffness of its own).
    pub fn without_particles(&self) -> State {
        let dofs = self.particle_dofs().start;
        let slots = dofs / 3;
        State {
            time: self.time,
            q: self.q[..dofs].to_vec(),
            q_reference: self.q_reference[..dofs].to_vec(),
            v: self.v[..dofs].to_vec(),
            fixed: self.fixed[..dofs].to_vec(),
            load: self.load[..dofs].to_vec(),
            lumped_mass: self.lumped_mass[..slots].to_vec(),
            slot_kind: self.slot_kind[..slots].to_vec(),
            slot_entity: self.slot_entity[..slots].to_vec(),
            elements: self.elements.clone(),
            element_kinds: self.element_kinds.clone(),
            springs: self.springs.clone(),
            bullets: self.bullets.clone(),
            drawstring: self.drawstring.clone(),
            tether: self.tether,
            thrusters: self.thrusters.clone(),
            bodies: self.bodies.clone(),
            particles: Particles::default(),
            thread_nodes: self.thread_nodes.clone(),
        }
    }

    /// The slots of kind `kind` below the spheres' (the threads' nodes or gradients, bullets
    /// included), ascending: the lists the skin test and the tunnelling watch run over.
    pub fn thread_slots(&self, kind: SlotKind) -> Vec<u32> {
        let below = 0..self.particle_dofs().start as u32 / 3;
        below
            .filter(|&s| self.slot_kind[s as usize] == kind)
            .collect()
    }

    /// The DOFs of the spheres: `3 s₀ .. 3 (s₀ + n)`, the last ones of the state.
    pub fn particle_dofs(&self) -> std::ops::Range<usize> {
        let n = self.particles.slots.len();
        let first = self.n_slots() - n;
        debug_assert!(
            self.particles
                .slots
                .iter()
                .enumerate()
                .all(|(k, &s)| s as usize == first + k)
        );
        3 * first..3 * (first + n)
    }

    /// Number of slots.
    pub fn n_slots(&self) -> usize {
        self.slot_kind.len()
    }

    /// The strain energy that rounding `q` alone can hold (J): each element's axial energy
    /// `EA/(2l) δ²` at a length change `δ = ε (1 + |q|∞)`, one rounding of the largest
    /// coordinate, summed. A thread at rest on a fine mesh holds about this much (1e-20 J for
    /// the paper's thread in 1,000 elements); energy balances near it are round-off.
    pub fn roundoff_energy(&self) -> Real {
        let q_max = self.q.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
        let delta = Real::EPSILON * (1.0 + q_max);
        (self.elements.kind.iter())
            .map(|&k| {
                let c = &self.element_kinds[k as usize].cable;
                0.5 * c.ea / c.length * delta * delta
            })
            .sum()
    }

    /// Number of DOFs (3 per slot).
    pub fn n_dofs(&self) -> usize {
        self.q.len()
    }

    /// The 3-vector of slot `s` in a DOF-sized buffer.
    #[inline]
    pub fn slot(buf: &[Real], s: u32) -> Vec3 {
        let i = 3 * s as usize;
        Vec3::new(buf[i], buf[i + 1], buf[i + 2])
    }

    /// The element coordinates `e` (or rates, from `v`) of element `el` from buffer `buf`.
    #[inline(always)]
    pub fn gather(&self, buf: &[Real], el: usize) -> [Vec3; 4] {
        // Written out (`array::map` was not inlined away in the element loop) and always
        // inlined (as a call it was 6 % of a capture step: element stage −14 %).
        let [a, b, c, d] = self.elements.slots[el];
        let slot = |s| Self::slot(buf, s);
        [slot(a), slot(b), slot(c), slot(d)]
    }
}
