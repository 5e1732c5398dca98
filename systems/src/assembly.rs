//! Global assembly over the packed state (docs/theory.md §1–2). The equations of motion are
//!
//! ```text
//! M q̈ + r(q, q̇, t) = 0,     r = Q_int(q) + Q_visc(q, q̇) - λ (F_grav(q, t) + F_load)
//! ```
//!
//! and [`Assembler::residual`] returns `r` with, on request, `K = ∂r/∂q` and `C = ∂r/∂q̇` in the
//! values of the shared [`BlockPattern`]. Fixed DOFs get a zero residual and identity rows.

pub mod pattern;
pub mod projection;

use crate::assembly::pattern::BlockPattern;
use crate::assembly::projection::Projector;
use crate::contact::bodies::BodyContact;
use crate::contact::threads::SelfContact;
use crate::contact::{ContactOutput, ContactSystem, ContactTerms};
use crate::metrics::audit::Powers;
use crate::par;
use crate::schedule::{Schedule, Stage, StageTimers};
use rayon::prelude::*;
use snare_engine::ancf::{
    Coords, ElementJacobian, ElementResidual, LANES, element_discrete_gradient, element_forces,
    element_forces_lanes,
};
use snare_engine::gravity::Gravity;
use snare_engine::math::dot_lanes;
use snare_engine::state::{SlotKind, State};
use snare_engine::{Mat3, Real, Vec3};

/// Element loops at least this long run on rayon's threads: on the capture scene's 144
/// elements two threads were slower than one (waking the second costs more than half the loop).
const PARALLEL_ELEMENTS: usize = 512;

/// The contact pattern is rebuilt with only the pairs needed now when it holds more than this
/// many times as many ([`Assembler::ensure_contact_pattern`]).
pub const STALE_COUPLINGS: usize = 2;

/// The stale test counts at least this many pairs needed (a few contacts never shrink the
/// pattern).
const MIN_COUPLINGS: usize = 256;

/// Energies of one evaluation (J), the largest thread tension (N), and the powers the energy
/// audit integrates (W).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// Axial strain energy.
    pub axial: Real,
    /// Bending strain energy.
    pub bending: Real,
    /// Gravitational potential energy.
    pub gravity: Real,
    /// Potential of the dead loads, `-λ F·q`.
    pub load: Real,
    /// Penalty energy of the contacts.
    pub contact: Real,
    /// Largest axial tension at any Gauss point.
    pub max_tension: Real,
    /// Power dissipated by damping and friction (W, ≥ 0).
    pub dissipation: Real,
    /// The contacts' friction's part of `dissipation` (W, ≥ 0).
    pub friction: Real,
    /// Potential of the drawstring and its winch (J, `snare_engine::drawstring`).
    #[serde(default)]
    pub closing: Real,
    /// The drawstring's winch's pull `P` (N).
    #[serde(default)]
    pub winch_pull: Real,
    /// `∂U_closing/∂P` (m): the winch's work is its integral over the pull.
    #[serde(default)]
    pub winch_work_per_pull: Real,
    /// The drawstring's tension (N).
    #[serde(default)]
    pub drawstring_tension: Real,
    /// The drawstring's length round its rings (m).
    #[serde(default)]
    pub drawstring_length: Real,
    /// Potential of the tether's line and brake (J, `snare_engine::tether`).
    #[serde(default)]
    pub tether: Real,
    /// The tether's tension (N).
    #[serde(default)]
    pub tether_tension: Real,
    /// The tether's length from chaser to knot (m).
    #[serde(default)]
    pub tether_length: Real,
    /// The length its reel has paid out, `ℓ` (m).
    #[serde(default)]
    pub tether_paid_out: Real,
    /// `∂U_tether/∂ℓ` (N): the reel's motor does `∫ (∂U/∂ℓ) dℓ_m`.
    #[serde(default)]
    pub tether_per_length: Real,
    /// The motor's part of the paid-out length, `ℓ_m(t)` (m).
    #[serde(default)]
    pub tether_motor_length: Real,
    /// The energy the tether's brake dissipated when it took up the slip after the step that
    /// ended here (J; `snare_engine::tether::Tether::slip`).
    #[serde(default)]
    pub brake_released: Real,
}

impl Energies {
    /// Add a contact stage's penalty energy, dissipation and friction.
    fn add_contact(&mut self, out: ContactOutput) {
        self.contact += out.energy;
        self.dissipation += out.dissipation;
        self.friction += out.friction;
    }

    /// Strain plus gravity plus load plus contact potential, with the drawstring's and the
    /// tether's.
    pub fn potential(&self) -> Real {
        self.axial
            + self.bending
            + self.gravity
            + self.load
            + self.contact
            + self.closing
            + self.tether
    }
}

/// Which forces [`Assembler::evaluate`] forms.
#[derive(Debug, Clone, Copy)]
pub enum Forces<'a> {
    /// Every scheduled stage's: the residual.
    All,
    /// Every stage's but the elements'.
    AllButElements,
    /// Only the elements', as discrete gradients between these positions and the state's
    /// (the energy-consistent step's: `ancf::element_discrete_gradient`).
    ElementsBetween(&'a [Real]),
}

/// The matrices [`Assembler::residual`] may fill (values in pattern order, overwritten).
pub struct Jacobians<'a> {
    /// `K = ∂r/∂q`.
    pub stiffness: &'a mut [Real],
    /// `C = ∂r/∂q̇`, if wanted.
    pub damping: Option<&'a mut [Real]>,
    /// Add the contact stiffness to `K` (its blocks must be in the pattern: see
    /// [`Assembler::ensure_contact_pattern`]); without it `K` omits contact.
    pub contact: bool,
}

/// Assembles global forces and Jacobians for one topology.
pub struct Assembler {
    /// The shared pattern of every global matrix.
    pub pattern: BlockPattern,
    /// Gravity model, fixed for the assembler (uniform gravity's force vector is cached, and
    /// the schedule's gravity stage is the scene's): read it with [`Assembler::gravity`].
    gravity: Gravity,
    /// Which stages run.
    pub schedule: Schedule,
    /// Wall time per stage.
    pub timers: StageTimers,
    /// Contact detection and forces (scenes with debris).
    pub contact: Option<ContactSystem>,
    /// Thread–thread contact (scenes with `contact.self_contact`).
    pub self_contact: Option<SelfContact>,
    /// Rigid bodies' contact with threads, spheres and each other (scenes with `rigid`).
    pub bodies: Option<BodyContact>,
    /// Contact slot pairs added to the pattern so far.
    couplings: Vec<(u32, u32)>,
    /// The contact slot pairs the broadphase needs now (a buffer of
    /// [`Assembler::ensure_contact_pattern`]).
    needed: Vec<(u32, u32)>,
    /// The broadphase's `(element, sphere)` and the self-contact's search counts when the
    /// pattern last held every candidate pair without being stale (`None`: not known).
    ensured_at: Option<[usize; 3]>,
    /// Use the HRZ lumped mass instead of the consistent one (see [`Assembler::mass`]).
    pub lumped_mass: bool,
    /// One evaluation's output per element, filled in parallel and scattered in element order.
    outputs: Vec<ElementResidual>,
    /// The element Jacobians of the last evaluation that asked for them (empty until then).
    jacobians: Vec<ElementJacobian>,
    /// The eigen-solver of [`Assembler::remove_negative_stiffness`] (built on first use).
    projector: Option<Box<Projector>>,
    /// The constant generalized force of uniform gravity (built on first use).
    uniform_gravity: Vec<Real>,
    /// The fixed DOFs (their residual is zero).
    fixed: Vec<u32>,
    /// The drawstring's rings' positions and length gradients `g_k` at the last evaluation
    /// (its force on ring `k` is `−T g_k`), and that tension.
    rings: (Vec<Vec3>, Vec<Vec3>, Real),
}

impl Assembler {
    /// An assembler for `state`'s topology.
    pub fn new(state: &State, gravity: Gravity, schedule: Schedule) -> Self {
        Assembler {
            pattern: BlockPattern::new(state),
            gravity,
            schedule,
            timers: StageTimers::default(),
            contact: None,
            self_contact: None,
            bodies: None,
            couplings: vec![],
            lumped_mass: false,
            outputs: vec![ElementResidual::default(); state.elements.slots.len()],
            jacobians: vec![],
            projector: None,
            needed: vec![],
            ensured_at: None,
            uniform_gravity: vec![],
            rings: (vec![], vec![], 0.0),
            fixed: (0..state.n_dofs() as u32)
                .filter(|&i| state.fixed[i as usize])
                .collect(),
        }
    }

    /// The gravity model.
    pub fn gravity(&self) -> Gravity {
        self.gravity
    }

    /// Make sure the pattern holds the contact blocks of every candidate pair the broadphase
    /// stage (the schedule's, run here first) finds at `st` (each element's four slots with the sphere's, sphere with sphere), so the
    /// Newton matrix can take the contact stiffness. Pairs are added as contact reaches them and
    /// kept while they are at most [`STALE_COUPLINGS`] times the pairs now needed, so the
    /// pattern settles; past that it is rebuilt with only the pairs now needed (a net sweeping
    /// through a cloud coupled every element to every sphere it had passed: the 5 m capture's
    /// Newton factor grew from 3,668 to over 24,000 blocks, 88 % of an implicit run's time).
    /// Returns true if it was rebuilt: every value array in the old order is then invalid
    /// (integrators rebuild their matrices and their symbolic factorization).
    pub fn ensure_contact_pattern(&mut self, st: &State) -> bool {
        self.contact_pattern(st, true)
    }

    /// [`Assembler::ensure_contact_pattern`] without the rebuild that drops pairs: for a step
    /// that needs the pairs of several states at once (the energy–momentum step's quadrature
    /// points), each of which would otherwise drop the others' in turn, without end.
    pub fn extend_contact_pattern(&mut self, st: &State) -> bool {
        self.contact_pattern(st, false)
    }

    fn contact_pattern(&mut self, st: &State, may_drop: bool) -> bool {
        self.broadphase_stage(st);
        if let Some(sc) = self.self_contact.as_mut() {
            self.timers.time(Stage::SelfContact, || sc.update(st));
        }
        if self.contact.is_none() && self.self_contact.is_none() {
            return false;
        }
        let b = self.contact.as_ref().map(|c| &c.broadphase);
        let sc = self.self_contact.as_ref();
        // The candidates change only with a search: between searches the pattern already holds
        // them, and nothing is sorted again (this runs every Newton iteration).
        let searches = [
            b.map_or(0, |b| b.element_searches),
            b.map_or(0, |b| b.sphere_searches),
            sc.map_or(0, |c| c.searches),
        ];
        if self.ensured_at == Some(searches) {
            return false;
        }
        let spheres = b.into_iter().flat_map(|b| {
            let threads = b.element_sphere.iter().flat_map(|&(el, p)| {
                let ps = st.particles.slots[p as usize];
                st.elements.slots[el as usize].map(|s| (s, ps))
            });
            threads.chain(b.sphere_sphere.iter().map(|&(a, c)| {
                (
                    st.particles.slots[a as usize],
                    st.particles.slots[c as usize],
                )
            }))
        });
        let needed = spheres.chain(sc.into_iter().flat_map(|c| c.couplings(st)));
        self.needed.clear();
        self.needed.extend(needed);
        self.needed.sort_unstable();
        self.needed.dedup();
        let pattern = &self.pattern;
        let missing = self
            .needed
            .iter()
            .any(|&(i, j)| pattern.block(i, j).is_none());
        let limit = STALE_COUPLINGS * self.needed.len().max(MIN_COUPLINGS);
        let stale = may_drop && self.couplings.len() > limit;
        if stale {
            self.couplings.clone_from(&self.needed);
        } else if missing {
            let new = self
                .needed
                .iter()
                .filter(|&&(i, j)| pattern.block(i, j).is_none());
            self.couplings.extend(new);
            self.couplings.sort_unstable();
            self.couplings.dedup();
        } else {
            self.ensured_at = Some(searches);
            return false;
        }
        self.pattern = BlockPattern::with_couplings(st, &self.couplings);
        // Settled for these candidates unless the pairs just added made the pattern stale (the
        // next call then rebuilds it with only the pairs needed).
        self.ensured_at = (self.couplings.len() <= limit).then_some(searches);
        true
    }

    /// The contact slot pairs added to the pattern so far (what a checkpoint saves).
    pub fn couplings(&self) -> &[(u32, u32)] {
        &self.couplings
    }

    /// Rebuild the pattern with the contact slot pairs `couplings` (from [`Assembler::couplings`]
    /// of a run of the same scene), so a resumed run factors in the same pattern.
    pub fn restore_couplings(&mut self, st: &State, couplings: &[(u32, u32)]) {
        self.couplings = couplings.to_vec();
        self.pattern = BlockPattern::with_couplings(st, &self.couplings);
        self.ensured_at = None;
    }

    /// A zeroed value array for a matrix of this pattern.
    pub fn matrix(&self) -> Vec<Real> {
        vec![0.0; self.pattern.nnz()]
    }

    /// The slot-level values `m` of the mass matrix `M = m ⊗ I₃` ([`Assembler::mass`],
    /// [`BlockPattern::scalar_part`]): what the mass solver, the products `M x` and the energy
    /// and momentum sums read (the blocks are a temporary here).
    pub fn mass_slots(&self, st: &State) -> Vec<Real> {
        self.pattern.scalar_part(&self.mass(st))
    }

    /// The mass matrix: consistent element masses (or their HRZ lumping, if
    /// [`Assembler::lumped_mass`]) plus the point masses, fixed DOFs as identity.
    pub fn mass(&self, st: &State) -> Vec<Real> {
        let mut m = self.matrix();
        for el in 0..st.elements.slots.len() {
            let kind = &st.element_kinds[st.elements.kind[el] as usize];
            let (rho_a, l) = (kind.rho_a, kind.cable.length);
            let blocks = &self.pattern.element_blocks[el];
            let me = element_mass_of(rho_a, l, self.lumped_mass);
            for k in 0..4 {
                for j in 0..4 {
                    self.pattern.add(
                        &mut m,
                        blocks[k][j],
                        &Mat3::from_diagonal(Vec3::splat(me[k][j])),
                    );
                }
            }
        }
        for (s, &mass) in st.lumped_mass.iter().enumerate() {
            if mass != 0.0 {
                self.pattern.add(
                    &mut m,
                    self.pattern.diagonal[s],
                    &Mat3::from_diagonal(Vec3::splat(mass)),
                );
            }
        }
        self.pattern.apply_fixed(&mut m, 1.0);
        m
    }

    /// The residual `r(q, q̇, t)` at load factor `lambda` (scaling gravity and loads) into `r`,
    /// and, if asked, its Jacobians. Returns the energies.
    pub fn residual(
        &mut self,
        st: &State,
        lambda: Real,
        r: &mut [Real],
        jac: Option<Jacobians<'_>>,
    ) -> Energies {
        self.evaluate(st, lambda, r, jac, Forces::All)
    }

    /// The part `forces` of the residual at `st` into `r` (and of its Jacobians, if asked),
    /// as [`Assembler::residual`] forms it all. Returns the energies of that part.
    pub fn evaluate(
        &mut self,
        st: &State,
        lambda: Real,
        r: &mut [Real],
        mut jac: Option<Jacobians<'_>>,
        forces: Forces<'_>,
    ) -> Energies {
        par::for_chunks(r, par::STREAM, |_, r| r.fill(0.0));
        if let Some(j) = jac.as_mut() {
            j.stiffness.iter_mut().for_each(|x| *x = 0.0);
            if let Some(c) = j.damping.as_deref_mut() {
                c.iter_mut().for_each(|x| *x = 0.0);
            }
        }
        let mut en = Energies::default();
        // The stages in the schedule's order ([`Stage::ALL`], only those the scene needs): the
        // force stages add into `r` in turn, so that order is also the order of the sums.
        // Only a scheduled stage is timed (two clock reads a call are a few per cent of a
        // small cloud's step).
        for stage in Stage::ALL {
            let wanted = match forces {
                Forces::All => true,
                Forces::AllButElements => stage != Stage::ElementResidual,
                Forces::ElementsBetween(_) => stage == Stage::ElementResidual,
            };
            if !wanted || !self.schedule.has(stage) {
                continue;
            }
            match stage {
                Stage::Broadphase => self.broadphase_stage(st),
                Stage::Narrowphase => {
                    if let Some(c) = self.contact.as_mut() {
                        self.timers.time(stage, || c.narrowphase(st));
                    }
                }
                Stage::ElementResidual => {
                    let start = match forces {
                        Forces::ElementsBetween(q0) => Some(q0),
                        _ => None,
                    };
                    self.element_stage(st, start, r, &mut jac, &mut en)
                }
                Stage::SpringForces => self.spring_stage(st, r, &mut jac, &mut en),
                Stage::Drawstring => self.drawstring_stage(st, lambda, r, &mut jac, &mut en),
                Stage::Tether => self.tether_stage(st, r, &mut jac, &mut en),
                Stage::Gravity => self.gravity_stage(st, lambda, r, &mut jac, &mut en),
                Stage::ContactForces => self.contact_stage(st, r, &mut jac, &mut en),
                Stage::SelfContact => self.self_contact_stage(st, r, &mut jac, &mut en),
                Stage::Bodies => {
                    if let Some(b) = self.bodies.as_mut() {
                        en.add_contact(self.timers.time(stage, || b.apply(st, r)));
                    }
                }
                Stage::Loads => {
                    self.timers.time(Stage::Loads, || {
                        for (i, &f) in st.load.iter().enumerate() {
                            r[i] -= lambda * f;
                            en.load -= lambda * f * st.q[i];
                        }
                    });
                }
                Stage::Thrust => {
                    self.timers.time(Stage::Thrust, || {
                        for (s, thruster) in &st.thrusters {
                            let f = thruster.force_at(st.time);
                            scatter(r, &[*s], &[f], -1.0);
                        }
                    });
                }
                Stage::Solve | Stage::Integrate | Stage::Observe | Stage::Output => {}
            }
        }
        for &i in &self.fixed {
            r[i as usize] = 0.0;
        }
        if let Some(j) = jac.as_mut() {
            self.pattern.apply_fixed(j.stiffness, 1.0);
            if let Some(c) = j.damping.as_deref_mut() {
                self.pattern.apply_fixed(c, 0.0);
            }
        }
        en
    }

    /// Subtract from the Newton matrix `s` (pattern order) the negative part of every element
    /// stiffness of the last evaluation that formed Jacobians ([`projection`]), leaving each
    /// element's positive part in it. Fixed DOFs' rows stay identity. Returns how many elements
    /// had a negative part.
    pub fn remove_negative_stiffness(&mut self, s: &mut [Real]) -> usize {
        let projector = self.projector.get_or_insert_with(Default::default);
        let mut negative = ElementJacobian::default().stiffness;
        let mut count = 0;
        for (ej, blocks) in self.jacobians.iter().zip(&self.pattern.element_blocks) {
            if projector.negative_part(&ej.stiffness, &mut negative) {
                add_blocks(&self.pattern, s, blocks, &negative, -1.0);
                count += 1;
            }
        }
        self.pattern.apply_fixed(s, 1.0);
        count
    }

    /// The broadphase stage: the element BVH refit and the sphere grid, pairs searched again
    /// past the skin. Idempotent at one `q` (a second call only measures the motion since the
    /// search), so [`Assembler::ensure_contact_pattern`] runs it before the pattern is checked
    /// and the evaluation that follows at the same iterate searches nothing again.
    fn broadphase_stage(&mut self, st: &State) {
        if let Some(c) = self.contact.as_mut() {
            self.timers
                .time(Stage::Broadphase, || c.broadphase.update(st));
        }
    }

    /// The element stage: every cable element's internal forces (and Jacobians), evaluated in
    /// parallel and summed in element order; with `start`, their discrete gradients between
    /// the positions `start` and `st.q` (whose Newton blocks are always formed).
    fn element_stage(
        &mut self,
        st: &State,
        start: Option<&[Real]>,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        let want = jac.is_some();
        let pattern = &self.pattern;
        let outputs = &mut self.outputs;
        // The Jacobian blocks, allocated by the first evaluation that asks for them (explicit
        // runs never do).
        if want {
            self.jacobians
                .resize_with(outputs.len(), ElementJacobian::default);
        }
        let jacobians = &mut self.jacobians;
        self.timers.time(Stage::ElementResidual, || {
            // Elements are independent: evaluate them in parallel (rayon), then sum in element
            // order on one thread, so the result is the same bits whatever the thread count.
            // Work stealing, not `par`'s blocks: the outputs are summed on this thread
            // anyway, and on the scale study's 3,280 elements blocks took 2.34 s against
            // stealing's 1.93 s.
            let evaluate =
                |el: usize, out: &mut ElementResidual, jac: Option<&mut ElementJacobian>| {
                    let kind = &st.element_kinds[st.elements.kind[el] as usize];
                    let e = st.gather(&st.q, el);
                    let edot = (kind.cable.damping > 0.0).then(|| st.gather(&st.v, el));
                    match start {
                        Some(q0) => {
                            let e0 = st.gather(q0, el);
                            element_discrete_gradient(&kind.cable, &e0, &e, edot.as_ref(), out, jac)
                        }
                        None => element_forces(&kind.cable, &e, edot.as_ref(), out, jac),
                    }
                };
            // Without the Jacobian, four consecutive elements at once (the kernel's lanes;
            // the same bits as one at a time), split where the kind changes (elements of a
            // thread share one, so a four spans two kinds only at a thread's end).
            let evaluate_four = |(four, outs): (usize, &mut [ElementResidual])| {
                let first = LANES * four;
                let kinds = &st.elements.kind[first..first + outs.len()];
                let mut at = 0;
                let (mut e, mut edot) = ([Coords::default(); LANES], [Coords::default(); LANES]);
                for run in kinds.chunk_by(|a, b| a == b) {
                    let (n, els) = (run.len(), first + at);
                    let cable = &st.element_kinds[run[0] as usize].cable;
                    gather_lanes(st, &st.q, els..els + n, &mut e);
                    let damped = cable.damping > 0.0;
                    if damped {
                        gather_lanes(st, &st.v, els..els + n, &mut edot);
                    }
                    let edot = damped.then_some(&edot[..n]);
                    element_forces_lanes(cable, &e[..n], edot, &mut outs[at..at + n]);
                    at += n;
                }
            };
            let parallel = outputs.len() >= PARALLEL_ELEMENTS && rayon::current_num_threads() > 1;
            let min_len = PARALLEL_ELEMENTS / 2;
            match (want, start.is_some(), parallel) {
                (true, _, true) => (outputs.par_iter_mut().zip(jacobians.par_iter_mut()))
                    .enumerate()
                    .with_min_len(min_len)
                    .for_each(|(el, (out, jac))| evaluate(el, out, Some(jac))),
                (true, _, false) => (outputs.iter_mut().zip(jacobians.iter_mut()))
                    .enumerate()
                    .for_each(|(el, (out, jac))| evaluate(el, out, Some(jac))),
                // Discrete gradients have no lanes kernel.
                (false, true, true) => (outputs.par_iter_mut().enumerate())
                    .with_min_len(min_len)
                    .for_each(|(el, out)| evaluate(el, out, None)),
                (false, true, false) => {
                    (outputs.iter_mut().enumerate()).for_each(|(el, out)| evaluate(el, out, None))
                }
                (false, false, true) => outputs
                    .par_chunks_mut(LANES)
                    .enumerate()
                    .with_min_len(PARALLEL_ELEMENTS / 2 / LANES)
                    .for_each(evaluate_four),
                (false, false, false) => outputs
                    .chunks_mut(LANES)
                    .enumerate()
                    .for_each(evaluate_four),
            }
            for (el, out) in outputs.iter().enumerate() {
                en.axial += out.axial_energy;
                en.bending += out.bending_energy;
                en.max_tension = en.max_tension.max(out.max_tension);
                en.dissipation += out.dissipation;
                scatter(r, &st.elements.slots[el], &out.residual, 1.0);
                if let Some(j) = jac.as_mut() {
                    let kind = &st.element_kinds[st.elements.kind[el] as usize];
                    let damped = kind.cable.damping > 0.0;
                    let (blocks, ej) = (&pattern.element_blocks[el], &jacobians[el]);
                    add_blocks(pattern, j.stiffness, blocks, &ej.stiffness, 1.0);
                    if let (true, Some(c)) = (damped, j.damping.as_deref_mut()) {
                        add_blocks(pattern, c, blocks, &ej.damping, 1.0);
                    }
                }
            }
        });
    }

    /// The spring stage: the forces of mass–spring threads (and their Jacobians).
    fn spring_stage(
        &mut self,
        st: &State,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        let pattern = &self.pattern;
        let springs = &st.springs;
        self.timers.time(Stage::SpringForces, || {
            for (k, ends) in springs.slots.iter().enumerate() {
                let [i, j] = *ends;
                let f = springs.spring[k].forces(
                    State::slot(&st.q, i),
                    State::slot(&st.q, j),
                    State::slot(&st.v, i),
                    State::slot(&st.v, j),
                );
                en.axial += f.energy;
                en.max_tension = en.max_tension.max(f.tension);
                en.dissipation += f.dissipation;
                scatter(r, &[j, i], &[f.force, -f.force], 1.0);
                if let Some(jac) = jac.as_mut() {
                    let b = &pattern.spring_blocks[k];
                    add_pair(pattern, jac.stiffness, b, &f.stiffness);
                    if let Some(c) = jac.damping.as_deref_mut() {
                        add_pair(pattern, c, b, &f.damping);
                    }
                }
            }
        });
    }

    /// The drawstring stage: its pull on the rings at load factor `lambda` (which scales the
    /// winch's pull), and its tangent: every ring pair's `(dT/dL) g gᵀ` and each segment's
    /// transverse term (`snare_engine::drawstring`).
    fn drawstring_stage(
        &mut self,
        st: &State,
        lambda: Real,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        let Some(d) = &st.drawstring else {
            return;
        };
        let pattern = &self.pattern;
        let (x, g, tension) = &mut self.rings;
        self.timers.time(Stage::Drawstring, || {
            x.clear();
            x.extend(d.slots.iter().map(|&s| State::slot(&st.q, s)));
            let s = d.string.evaluate(x, st.time, lambda, g);
            *tension = s.tension;
            en.closing = s.energy;
            en.winch_pull = s.pull;
            en.winch_work_per_pull = s.work_per_pull;
            en.drawstring_tension = s.tension;
            en.drawstring_length = s.length;
            for (gk, &k) in g.iter().zip(&d.slots) {
                scatter(r, &[k], &[*gk], s.tension);
            }
            if let Some(j) = jac.as_mut() {
                d.string.stiffness_blocks(x, &s, g, |a, b, m| {
                    let block = pattern
                        .block(d.slots[a], d.slots[b])
                        .expect("the pattern couples every pair of rings");
                    pattern.add(j.stiffness, block, &m);
                });
            }
        });
    }

    /// The tether stage: its pull on chaser and knot, and a spring's tangent
    /// (`snare_engine::tether`).
    fn tether_stage(
        &mut self,
        st: &State,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        let Some(t) = &st.tether else {
            return;
        };
        let pattern = &self.pattern;
        self.timers.time(Stage::Tether, || {
            let s = t.evaluate(st);
            en.tether = s.law.energy;
            en.tether_tension = s.law.tension;
            en.tether_length = s.length;
            en.tether_paid_out = s.rest;
            en.tether_per_length = s.law.per_rest;
            en.tether_motor_length = t.tether.motor_length(st.time);
            let [a, b] = t.slots;
            scatter(r, &[a, b], &[-s.force, s.force], 1.0);
            if let Some(j) = jac.as_mut() {
                let block =
                    |i, k| (pattern.block(i, k)).expect("the pattern couples a tether's ends");
                let blocks = [[block(a, a), block(a, b)], [block(b, a), block(b, b)]];
                add_pair(pattern, j.stiffness, &blocks, &s.stiffness);
            }
        });
    }

    /// The gravity stage at load factor `lambda`.
    fn gravity_stage(
        &mut self,
        st: &State,
        lambda: Real,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        if matches!(self.gravity, Gravity::Uniform { .. }) {
            // Uniform gravity is a constant generalized force `F` (∫ ρA g S_k dx per slot, m g
            // per point mass) with the potential `−F·q`: built once, applied as a vector.
            if self.uniform_gravity.is_empty() {
                self.uniform_gravity = self.gravity_vector(st);
            }
            let f = &self.uniform_gravity;
            self.timers.time(Stage::Gravity, || {
                for (r, &fi) in r.iter_mut().zip(f) {
                    *r -= lambda * fi;
                }
                // In four lanes: one running sum is a chain of additions over every DOF.
                en.gravity -= lambda * dot_lanes(f, &st.q);
            });
        } else {
            let pattern = &self.pattern;
            let g = self.gravity;
            let (stiffness, damping) = match jac.as_mut() {
                Some(j) => (Some(&mut *j.stiffness), j.damping.as_deref_mut()),
                None => (None, None),
            };
            let lumped = self.lumped_mass;
            self.timers.time(Stage::Gravity, || {
                gravity_terms(g, st, lambda, r, stiffness, pattern, en);
                if let Some(omega) = g.rotation() {
                    coriolis_terms(omega, st, lumped, r, damping, pattern);
                }
            });
        }
    }

    /// The contact force stage: the penalty forces (and dashpots, friction, Jacobians) of
    /// the contacts the narrowphase found, thread–sphere and sphere–sphere.
    fn contact_stage(
        &mut self,
        st: &State,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        let pattern = &self.pattern;
        let Some(contact) = self.contact.as_mut() else {
            return;
        };
        self.timers.time(Stage::ContactForces, || {
            en.add_contact(apply_contact(pattern, r, jac, |terms| {
                contact.apply(st, terms)
            }));
        });
    }

    /// The self-contact stage: the thread–thread pairs searched past the skin, detected and
    /// applied (their energy, dissipation and friction added to the other contacts').
    fn self_contact_stage(
        &mut self,
        st: &State,
        r: &mut [Real],
        jac: &mut Option<Jacobians<'_>>,
        en: &mut Energies,
    ) {
        let pattern = &self.pattern;
        let Some(sc) = self.self_contact.as_mut() else {
            return;
        };
        self.timers.time(Stage::SelfContact, || {
            sc.update(st);
            sc.detect(st);
            en.add_contact(apply_contact(pattern, r, jac, |terms| sc.apply(st, terms)));
        });
    }

    /// The generalized force of a uniform gravity field at `st` (independent of `st` but for
    /// the topology): `∫ ρA g S_k dx` on every element slot, `m g` on every point mass.
    fn gravity_vector(&self, st: &State) -> Vec<Real> {
        let mut f = vec![0.0; st.n_dofs()];
        // `r −= λ F` with λ = −1 on a zero vector leaves F.
        let mut energies = Energies::default();
        gravity_terms(
            self.gravity,
            st,
            -1.0,
            &mut f,
            None,
            &self.pattern,
            &mut energies,
        );
        f
    }

    /// Whether any force depends on the velocities (contact dashpots or friction, Kelvin–Voigt
    /// elements, damped springs, a rotating frame's Coriolis force): without one the damping
    /// matrix `C` is zero.
    pub fn has_velocity_forces(&self, st: &State) -> bool {
        self.gravity.rotation().is_some()
            || self.contact.as_ref().is_some_and(|c| c.damping.is_some())
            || (self.self_contact.as_ref()).is_some_and(|c| c.zeta > 0.0 || c.friction.is_some())
            || self.bodies.as_ref().is_some_and(BodyContact::damped)
            || st.element_kinds.iter().any(|k| k.cable.damping > 0.0)
            || st.springs.spring.iter().any(|s| s.damping > 0.0)
    }

    /// Whether the only velocity-dependent forces of `st` are the contacts' (dashpots or
    /// friction, and there are some): no thread or spring damping.
    pub fn only_contact_velocity_forces(&self, st: &State) -> bool {
        self.gravity.rotation().is_none()
            && (self.contact.as_ref().is_some_and(|c| c.damping.is_some())
                || self.bodies.as_ref().is_some_and(BodyContact::damped))
            && !st.element_kinds.iter().any(|k| k.cable.damping > 0.0)
            && !st.springs.spring.iter().any(|s| s.damping > 0.0)
    }

    /// The torque on each rigid body at the last evaluation (N m, about its centre, world
    /// frame; empty without bodies).
    pub fn torques(&self) -> &[Vec3] {
        self.bodies.as_ref().map_or(&[], |b| &b.torques)
    }

    /// Each mechanism's `[F·v, F·a]` at the last evaluation, with the velocities of `st` and
    /// the accelerations `acc` (the energy audit's [`Powers`]; `F` the physical force, the
    /// residual's part negated). Elements in order on one thread: the same bits on any count.
    pub fn powers(&mut self, st: &State, acc: &[Real]) -> Powers {
        let mut p = Powers::default();
        if self.schedule.has(Stage::ElementResidual) {
            let damped = st.element_kinds.iter().any(|k| k.cable.damping > 0.0);
            // Products summed componentwise per element and reduced once: a running scalar
            // sum over every slot was a chain of dependent additions (~10 % of a capture run).
            let sum = |x: Vec3| x.x + x.y + x.z;
            let (mut total, mut axial, mut viscous) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            for (el, out) in self.outputs.iter().enumerate() {
                let (v, a) = (st.gather(&st.v, el), st.gather(acc, el));
                let [mut tv, mut ta, mut av, mut aa] = [Vec3::ZERO; 4];
                for k in 0..4 {
                    tv += out.residual[k] * v[k];
                    ta += out.residual[k] * a[k];
                    av += out.axial[k] * v[k];
                    aa += out.axial[k] * a[k];
                }
                total[0] -= sum(tv);
                total[1] -= sum(ta);
                axial[0] -= sum(av);
                axial[1] -= sum(aa);
                if damped {
                    let [mut vv, mut va] = [Vec3::ZERO; 2];
                    for k in 0..4 {
                        vv += out.viscous[k] * v[k];
                        va += out.viscous[k] * a[k];
                    }
                    viscous[0] -= sum(vv);
                    viscous[1] -= sum(va);
                }
            }
            for i in 0..2 {
                p.axial[i] = axial[i];
                p.viscous[i] = viscous[i];
                p.bending[i] = total[i] - axial[i] - viscous[i];
            }
        }
        if self.schedule.has(Stage::Thrust) {
            for (s, thruster) in &st.thrusters {
                let f = thruster.force_at(st.time);
                p.thrust[0] += f.dot(State::slot(&st.v, *s));
                p.thrust[1] += f.dot(State::slot(acc, *s));
            }
        }
        if let (true, Some(d)) = (self.schedule.has(Stage::Drawstring), &st.drawstring) {
            // The force on ring k is −T g_k.
            let (_, g, tension) = &self.rings;
            for (gk, &s) in g.iter().zip(&d.slots) {
                let f = *gk * -*tension;
                p.closing[0] += f.dot(State::slot(&st.v, s));
                p.closing[1] += f.dot(State::slot(acc, s));
            }
        }
        if let (true, Some(t)) = (self.schedule.has(Stage::Tether), &st.tether) {
            // The force on the knot is −T e, on the chaser +T e.
            let f = t.evaluate(st).force;
            let [a, b] = t.slots;
            let dv = State::slot(&st.v, b) - State::slot(&st.v, a);
            let da = State::slot(acc, b) - State::slot(acc, a);
            p.tether = [-f.dot(dv), -f.dot(da)];
        }
        if let (true, Some(c)) = (
            self.schedule.has(Stage::ContactForces),
            self.contact.as_mut(),
        ) {
            let [springs, dashpots, friction] = c.powers(st, acc);
            p.contact = springs;
            p.viscous = [p.viscous[0] + dashpots[0], p.viscous[1] + dashpots[1]];
            p.friction = friction;
        }
        if let (true, Some(b)) = (self.schedule.has(Stage::Bodies), &self.bodies) {
            p.add_contact(b.powers(st, acc));
        }
        if let (true, Some(c)) = (self.schedule.has(Stage::SelfContact), &self.self_contact) {
            p.add_contact(c.powers(st, acc));
        }
        p
    }

    /// Kinetic energy `½ q̇ᵀ M q̇` for the mass's slot-level values `mass`; `tmp` is scratch of
    /// DOF length.
    pub fn kinetic_energy(&self, mass: &[Real], v: &[Real], tmp: &mut [Real]) -> Real {
        self.pattern.mul_mass(mass, v, tmp);
        0.5 * v.iter().zip(tmp.iter()).map(|(a, b)| a * b).sum::<Real>()
    }
}

/// Run a contact evaluation `apply` on the residual `r` and, where `jac` asks for the contact
/// stiffness (the implicit Newton matrix, whose pattern the integrator has extended to the
/// contacts first), on its stiffness and damping values.
fn apply_contact(
    pattern: &BlockPattern,
    r: &mut [Real],
    jac: &mut Option<Jacobians<'_>>,
    apply: impl FnOnce(ContactTerms<'_>) -> ContactOutput,
) -> ContactOutput {
    let (mut stiffness, mut damping) = match jac.as_mut().filter(|j| j.contact) {
        Some(j) => (Some(&mut *j.stiffness), j.damping.as_deref_mut()),
        None => (None, None),
    };
    let adder = |values: &mut [Real], i: u32, k: u32, m: Mat3| {
        let b = pattern
            .block(i, k)
            .expect("the contact blocks were added to the pattern");
        pattern.add(values, b, &m);
    };
    let (with_k, with_c) = (stiffness.is_some(), damping.is_some());
    let mut add_k = |i: u32, k: u32, m: Mat3| {
        if let Some(v) = stiffness.as_deref_mut() {
            adder(v, i, k, m)
        }
    };
    let mut add_c = |i: u32, k: u32, m: Mat3| {
        if let Some(v) = damping.as_deref_mut() {
            adder(v, i, k, m)
        }
    };
    apply(ContactTerms {
        residual: r,
        blocks: with_k.then_some(&mut add_k as &mut dyn FnMut(u32, u32, Mat3)),
        damping_blocks: with_c.then_some(&mut add_c as &mut dyn FnMut(u32, u32, Mat3)),
    })
}

/// Gravity at load factor `lambda`: `r −= λ F_grav` (elements and point masses), its potential
/// into `en`, and, if `stiffness` is given and the field has a gradient, `−λ ∂F/∂q`.
fn gravity_terms(
    g: Gravity,
    st: &State,
    lambda: Real,
    r: &mut [Real],
    mut stiffness: Option<&mut [Real]>,
    pattern: &BlockPattern,
    en: &mut Energies,
) {
    let want_k = stiffness.is_some() && g.has_gradient();
    for el in 0..st.elements.slots.len() {
        let kind = &st.element_kinds[st.elements.kind[el] as usize];
        let e = st.gather(&st.q, el);
        let l = kind.cable.length;
        let mut f = [Vec3::ZERO; 4];
        let mut k = [[Mat3::ZERO; 4]; 4];
        g.element_force(kind.rho_a, l, &e, st.time, &mut f, want_k.then_some(&mut k));
        en.gravity += lambda * g.element_potential(kind.rho_a, l, &e, st.time);
        scatter(r, &st.elements.slots[el], &f, -lambda);
        if let (true, Some(kv)) = (want_k, stiffness.as_deref_mut()) {
            add_blocks(pattern, kv, &pattern.element_blocks[el], &k, -lambda);
        }
    }
    for (s, &m) in st.lumped_mass.iter().enumerate() {
        if m == 0.0 || st.slot_kind[s] != SlotKind::Position {
            continue;
        }
        let x = State::slot(&st.q, s as u32);
        let a = g.acceleration(x, st.time) * (m * lambda);
        en.gravity += lambda * m * g.potential(x, st.time);
        for i in 0..3 {
            r[3 * s + i] -= a[i];
        }
        if let (true, Some(kv)) = (want_k, stiffness.as_deref_mut()) {
            let kk = g.gradient(x, st.time) * (-m * lambda);
            pattern.add(kv, pattern.diagonal[s], &kk);
        }
    }
}

/// The mass coefficients `m_km` of an element of line density `rho_a` and length `l`
/// (`M_e = m ⊗ I₃`): consistent, or its HRZ lumping (diagonal) if `lumped`, as the integrator
/// uses it.
fn element_mass_of(rho_a: Real, l: Real, lumped: bool) -> [[Real; 4]; 4] {
    if lumped {
        let d = snare_engine::ancf::mass::element_mass_lumped(rho_a, l);
        std::array::from_fn(|k| std::array::from_fn(|m| if k == m { d[k] } else { 0.0 }))
    } else {
        snare_engine::ancf::element_mass(rho_a, l)
    }
}

/// The Coriolis force of a frame turning at `omega` ([`Gravity::rotation`]): `r += 2 (M ⊗
/// [Ω]×) q̇` with the mass the integrator uses (each element's consistent mass, or its HRZ
/// lumping if `lumped`, and the point masses), and, if `damping` is given, its Jacobian
/// `C += 2 M ⊗ [Ω]×`. `M` is symmetric and `[Ω]×` skew, so `q̇ᵀ C q̇ = 0`: the force does no
/// work.
fn coriolis_terms(
    omega: Vec3,
    st: &State,
    lumped: bool,
    r: &mut [Real],
    mut damping: Option<&mut [Real]>,
    pattern: &BlockPattern,
) {
    let skew = snare_engine::gravity::cross_matrix(omega) * 2.0;
    for el in 0..st.elements.slots.len() {
        let kind = &st.element_kinds[st.elements.kind[el] as usize];
        let me = element_mass_of(kind.rho_a, kind.cable.length, lumped);
        let turned = st.gather(&st.v, el).map(|v| skew * v);
        let f: [Vec3; 4] =
            std::array::from_fn(|k| (0..4).map(|m| turned[m] * me[k][m]).sum::<Vec3>());
        scatter(r, &st.elements.slots[el], &f, 1.0);
        if let Some(c) = damping.as_deref_mut() {
            let blocks = &pattern.element_blocks[el];
            for k in 0..4 {
                for m in 0..4 {
                    pattern.add(c, blocks[k][m], &(skew * me[k][m]));
                }
            }
        }
    }
    for (s, &m) in st.lumped_mass.iter().enumerate() {
        if m == 0.0 || st.slot_kind[s] != SlotKind::Position {
            continue;
        }
        let f = skew * State::slot(&st.v, s as u32) * m;
        scatter(r, &[s as u32], &[f], 1.0);
        if let Some(c) = damping.as_deref_mut() {
            pattern.add(c, pattern.diagonal[s], &(skew * m));
        }
    }
}

/// The coordinates (or rates) of elements `els` (at most [`LANES`]) from `x`, into the first
/// `els.len()` entries of `e` (the kernel fills its lanes left over itself). A function, always
/// inlined: as a closure it was left as a call (2.4 % of a capture step); into the caller's
/// array, not returned: the returned 384 bytes were copied again (`memcpy`, 6 % of the Exudyn
/// cantilever at 64 elements and 1e-4 s).
#[inline(always)]
fn gather_lanes(st: &State, x: &[Real], els: std::ops::Range<usize>, e: &mut [Coords; LANES]) {
    for (e, el) in e.iter_mut().zip(els) {
        *e = st.gather(x, el);
    }
}

fn scatter(r: &mut [Real], slots: &[u32], f: &[Vec3], scale: Real) {
    let r = r.as_chunks_mut::<3>().0;
    for (s, fk) in slots.iter().zip(f) {
        let r = &mut r[*s as usize];
        r[0] += scale * fk.x;
        r[1] += scale * fk.y;
        r[2] += scale * fk.z;
    }
}

/// `K_ii += m, K_jj += m, K_ij −= m, K_ji −= m`: the pattern of a two-node spring.
fn add_pair(
    p: &BlockPattern,
    values: &mut [Real],
    b: &[[crate::assembly::pattern::BlockId; 2]; 2],
    m: &Mat3,
) {
    p.add(values, b[0][0], m);
    p.add(values, b[1][1], m);
    p.add(values, b[0][1], &-*m);
    p.add(values, b[1][0], &-*m);
}

fn add_blocks(
    p: &BlockPattern,
    values: &mut [Real],
    blocks: &[[crate::assembly::pattern::BlockId; 4]; 4],
    m: &[[Mat3; 4]; 4],
    scale: Real,
) {
    for k in 0..4 {
        for j in 0..4 {
            p.add(values, blocks[k][j], &(m[k][j] * scale));
        }
    }
}
